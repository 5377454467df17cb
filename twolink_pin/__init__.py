"""twolink-pin: computed-torque control of robot arms with Pinocchio.

Reproduces Guechi, Blazic, Zennir and Bouzoualegh, "MPC Control and LQ Optimal
Control of a Two-Link Robot Arm: A Comparative Study", and runs the same
controllers (:mod:`controllers`) on any URDF.
"""

from .exceptions import (
    OutputPathError,
    ParameterError,
    SimulationDiverged,
    TrajectoryFileError,
    TwoLinkPinError,
    UrdfError,
    UrdfNotFoundError,
)
from .models.assets import PAPER_GRAVITY, TWO_LINK_URDF, load_two_link
from .models.robot_model import ExtraFrame, RobotModel
from .models.robots import ROBOTS, RobotSpec, load_robot
from .models.urdf_builder import TwoLinkParameters, write_two_link
from .models.urdf_check import validate_urdf
from .simulation.integrator import IntegrationCounters, IntegratorSettings
from .simulation.metrics import DEFAULT_BAND, StepMetrics, settling_time, step_metrics
from .simulation.simulator import SimulationOptions, simulate
from .simulation.trajectory import Trajectory

__all__ = [
    "DEFAULT_BAND",
    "ExtraFrame",
    "IntegrationCounters",
    "IntegratorSettings",
    "OutputPathError",
    "PAPER_GRAVITY",
    "ParameterError",
    "ROBOTS",
    "RobotModel",
    "RobotSpec",
    "SimulationDiverged",
    "SimulationOptions",
    "StepMetrics",
    "TWO_LINK_URDF",
    "Trajectory",
    "TrajectoryFileError",
    "TwoLinkParameters",
    "TwoLinkPinError",
    "UrdfError",
    "UrdfNotFoundError",
    "load_robot",
    "load_two_link",
    "settling_time",
    "simulate",
    "step_metrics",
    "validate_urdf",
    "write_two_link",
]
