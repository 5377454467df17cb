"""twolink-pin: computed-torque control of robot arms with Pinocchio.

Reproduces Guechi, Blazic, Zennir and Bouzoualegh, "MPC Control and LQ Optimal
Control of a Two-Link Robot Arm: A Comparative Study", and runs the same
controllers (:mod:`controllers`) on any URDF.

The names below are imported on first use (PEP 562), so that ``import
twolink_pin.cli`` costs nothing until a command needs numpy or Pinocchio (the
command line installs its Ctrl-C handling first).
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (start-up time)
if TYPE_CHECKING:  # pragma: no cover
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

#: Public name -> the module that defines it.
_LAZY = {
    "DEFAULT_BAND": ".simulation.metrics",
    "ExtraFrame": ".models.robot_model",
    "IntegrationCounters": ".simulation.integrator",
    "IntegratorSettings": ".simulation.integrator",
    "OutputPathError": ".exceptions",
    "PAPER_GRAVITY": ".models.assets",
    "ParameterError": ".exceptions",
    "ROBOTS": ".models.robots",
    "RobotModel": ".models.robot_model",
    "RobotSpec": ".models.robots",
    "SimulationDiverged": ".exceptions",
    "SimulationOptions": ".simulation.simulator",
    "StepMetrics": ".simulation.metrics",
    "TWO_LINK_URDF": ".models.assets",
    "Trajectory": ".simulation.trajectory",
    "TrajectoryFileError": ".exceptions",
    "TwoLinkParameters": ".models.urdf_builder",
    "TwoLinkPinError": ".exceptions",
    "UrdfError": ".exceptions",
    "UrdfNotFoundError": ".exceptions",
    "load_robot": ".models.robots",
    "load_two_link": ".models.assets",
    "settling_time": ".simulation.metrics",
    "simulate": ".simulation.simulator",
    "step_metrics": ".simulation.metrics",
    "validate_urdf": ".models.urdf_check",
    "write_two_link": ".models.urdf_builder",
}


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as error:
        if error.name != f"{__name__}.{name}":
            raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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
