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
        ScenarioError,
        SimulationDiverged,
        TrajectoryFileError,
        TwoLinkPinError,
        UrdfError,
        UrdfNotFoundError,
    )
    from .models.assets import PAPER_GRAVITY, TWO_LINK_URDF, load_two_link
    from .models.payload import add_payload
    from .models.robot_model import ExtraFrame, RobotModel
    from .models.robots import ROBOTS, RobotSpec, load_robot
    from .models.urdf_builder import TwoLinkParameters, write_two_link
    from .models.urdf_check import validate_urdf
    from .simulation.batch import simulate_batch
    from .simulation.integrator import IntegrationCounters, IntegratorSettings
    from .simulation.metrics import DEFAULT_BAND, StepMetrics, settling_time, step_metrics
    from .simulation.plant import Friction, MeasurementNoise, Plant
    from .simulation.simulator import SimulationOptions, simulate
    from .simulation.trajectory import Trajectory
    from .studies.comparison import Comparison
    from .studies.min_time import minimum_time
    from .studies.runner import run_scenario
    from .studies.scenario import Scenario, load_scenario
    from .studies.sweep import sweep

#: Public name -> the module that defines it.
_LAZY = {
    "Comparison": ".studies.comparison",
    "DEFAULT_BAND": ".simulation.metrics",
    "ExtraFrame": ".models.robot_model",
    "Friction": ".simulation.plant",
    "IntegrationCounters": ".simulation.integrator",
    "IntegratorSettings": ".simulation.integrator",
    "MeasurementNoise": ".simulation.plant",
    "OutputPathError": ".exceptions",
    "PAPER_GRAVITY": ".models.assets",
    "ParameterError": ".exceptions",
    "Plant": ".simulation.plant",
    "ROBOTS": ".models.robots",
    "RobotModel": ".models.robot_model",
    "RobotSpec": ".models.robots",
    "Scenario": ".studies.scenario",
    "ScenarioError": ".exceptions",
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
    "add_payload": ".models.payload",
    "load_robot": ".models.robots",
    "load_scenario": ".studies.scenario",
    "load_two_link": ".models.assets",
    "minimum_time": ".studies.min_time",
    "run_scenario": ".studies.runner",
    "settling_time": ".simulation.metrics",
    "simulate": ".simulation.simulator",
    "simulate_batch": ".simulation.batch",
    "step_metrics": ".simulation.metrics",
    "sweep": ".studies.sweep",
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
    "Comparison",
    "DEFAULT_BAND",
    "ExtraFrame",
    "Friction",
    "IntegrationCounters",
    "IntegratorSettings",
    "MeasurementNoise",
    "OutputPathError",
    "PAPER_GRAVITY",
    "ParameterError",
    "Plant",
    "ROBOTS",
    "RobotModel",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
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
    "add_payload",
    "load_robot",
    "load_scenario",
    "load_two_link",
    "minimum_time",
    "run_scenario",
    "settling_time",
    "simulate",
    "simulate_batch",
    "step_metrics",
    "sweep",
    "validate_urdf",
    "write_two_link",
]
