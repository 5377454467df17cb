"""Robot-agnostic controllers: computed torque with analytic-MPC, LQ and PD outer loops.

This package depends on numpy and scipy only. It talks to a robot through the
:class:`RobotDynamics` protocol (mass matrix, nonlinear effects, inverse
dynamics, configuration difference), which :mod:`twolink_pin` implements with
Pinocchio.
"""

import importlib

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (start-up time)
if TYPE_CHECKING:  # pragma: no cover
    from .adaptive import AdaptiveComputedTorque, AdaptiveSettings, AdaptiveStats
    from .analytic_mpc import MIN_DAMPING, AnalyticMPC, mpc_gains, mpc_tuning
    from .computed_torque import ComputedTorque, LinearComputedTorque
    from .constrained_mpc import (
        ConstrainedMPC,
        ConstrainedMPCSettings,
        ConstrainedMPCStats,
        MPCStep,
    )
    from .controller import Controller, ControlOutput
    from .disturbance_observer import AccelerationDisturbanceObserver
    from .dynamics import RobotDynamics
    from .exceptions import ControllerError, DimensionError, InvalidParameterError
    from .integral_computed_torque import (
        IntegralActionSettings,
        IntegralActionStats,
        IntegralComputedTorque,
    )
    from .lq_regulator import PAPER_Q, LQRegulator, closed_form_solution, riccati_solution
    from .lqi import LQI, lqi_gains
    from .outer_loop import LinearOuterLoop, OuterLoop, linear_law
    from .pd import PD
    from .pid import PID, pid_gains
    from .qp import QP_SOLVERS, KKTResiduals, QPProblem, QPResult, make_qp_solver
    from .reference import (
        ConstantReference,
        QuinticReference,
        RampReference,
        Reference,
        ReferenceSample,
        SineReference,
        WithoutFeedforward,
    )
    from .regressor import RegressorDynamics

#: Public name -> the module that defines it. Names are imported on first use
#: (PEP 562): ``import controllers.exceptions`` (every error of the package)
#: then costs nothing, and the constrained MPC and its QP layer load only for
#: the code that uses them.
_LAZY = {
    "LQI": ".lqi",
    "MIN_DAMPING": ".analytic_mpc",
    "PAPER_Q": ".lq_regulator",
    "PD": ".pd",
    "PID": ".pid",
    "QP_SOLVERS": ".qp",
    "AccelerationDisturbanceObserver": ".disturbance_observer",
    "AdaptiveComputedTorque": ".adaptive",
    "AdaptiveSettings": ".adaptive",
    "AdaptiveStats": ".adaptive",
    "AnalyticMPC": ".analytic_mpc",
    "ComputedTorque": ".computed_torque",
    "ConstantReference": ".reference",
    "ConstrainedMPC": ".constrained_mpc",
    "ConstrainedMPCSettings": ".constrained_mpc",
    "ConstrainedMPCStats": ".constrained_mpc",
    "ControlOutput": ".controller",
    "Controller": ".controller",
    "ControllerError": ".exceptions",
    "DimensionError": ".exceptions",
    "IntegralActionSettings": ".integral_computed_torque",
    "IntegralActionStats": ".integral_computed_torque",
    "IntegralComputedTorque": ".integral_computed_torque",
    "InvalidParameterError": ".exceptions",
    "KKTResiduals": ".qp",
    "LQRegulator": ".lq_regulator",
    "LinearComputedTorque": ".computed_torque",
    "LinearOuterLoop": ".outer_loop",
    "MPCStep": ".constrained_mpc",
    "OuterLoop": ".outer_loop",
    "QPProblem": ".qp",
    "QPResult": ".qp",
    "QuinticReference": ".reference",
    "RampReference": ".reference",
    "Reference": ".reference",
    "ReferenceSample": ".reference",
    "RegressorDynamics": ".regressor",
    "RobotDynamics": ".dynamics",
    "SineReference": ".reference",
    "WithoutFeedforward": ".reference",
    "closed_form_solution": ".lq_regulator",
    "lqi_gains": ".lqi",
    "linear_law": ".outer_loop",
    "make_qp_solver": ".qp",
    "mpc_gains": ".analytic_mpc",
    "mpc_tuning": ".analytic_mpc",
    "pid_gains": ".pid",
    "riccati_solution": ".lq_regulator",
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
    "LQI",
    "MIN_DAMPING",
    "PAPER_Q",
    "PD",
    "PID",
    "QP_SOLVERS",
    "AccelerationDisturbanceObserver",
    "AdaptiveComputedTorque",
    "AdaptiveSettings",
    "AdaptiveStats",
    "AnalyticMPC",
    "ComputedTorque",
    "ConstantReference",
    "ConstrainedMPC",
    "ConstrainedMPCSettings",
    "ConstrainedMPCStats",
    "ControlOutput",
    "Controller",
    "ControllerError",
    "DimensionError",
    "IntegralActionSettings",
    "IntegralActionStats",
    "IntegralComputedTorque",
    "InvalidParameterError",
    "KKTResiduals",
    "LQRegulator",
    "LinearComputedTorque",
    "LinearOuterLoop",
    "MPCStep",
    "OuterLoop",
    "QPProblem",
    "QPResult",
    "QuinticReference",
    "RampReference",
    "Reference",
    "ReferenceSample",
    "RegressorDynamics",
    "RobotDynamics",
    "SineReference",
    "WithoutFeedforward",
    "closed_form_solution",
    "lqi_gains",
    "linear_law",
    "make_qp_solver",
    "mpc_gains",
    "mpc_tuning",
    "pid_gains",
    "riccati_solution",
]
