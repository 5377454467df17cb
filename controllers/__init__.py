"""Robot-agnostic controllers: computed torque with analytic-MPC, LQ and PD outer loops.

This package depends on numpy and scipy only. It talks to a robot through the
:class:`RobotDynamics` protocol (mass matrix, nonlinear effects, inverse
dynamics, configuration difference), which :mod:`twolink_pin` implements with
Pinocchio.
"""

from .analytic_mpc import MIN_DAMPING, AnalyticMPC, mpc_gains, mpc_tuning
from .computed_torque import ComputedTorque
from .constrained_mpc import ConstrainedMPC, ConstrainedMPCSettings, ConstrainedMPCStats, MPCStep
from .controller import Controller, ControlOutput
from .dynamics import RobotDynamics
from .exceptions import ControllerError, DimensionError, InvalidParameterError
from .lq_regulator import PAPER_Q, LQRegulator, closed_form_solution, riccati_solution
from .outer_loop import LinearOuterLoop, OuterLoop
from .pd import PD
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

__all__ = [
    "MIN_DAMPING",
    "PAPER_Q",
    "PD",
    "QP_SOLVERS",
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
    "InvalidParameterError",
    "KKTResiduals",
    "LQRegulator",
    "LinearOuterLoop",
    "MPCStep",
    "OuterLoop",
    "QPProblem",
    "QPResult",
    "QuinticReference",
    "RampReference",
    "Reference",
    "ReferenceSample",
    "RobotDynamics",
    "SineReference",
    "WithoutFeedforward",
    "closed_form_solution",
    "make_qp_solver",
    "mpc_gains",
    "mpc_tuning",
    "riccati_solution",
]
