"""What a closed loop of :class:`~twolink_pin.controllers.ConstrainedMPC` costs, estimated.

Each control step builds the condensed QP along the prediction and solves it
(:mod:`twolink_pin.controllers.constrained_mpc`); its wall time grows as
``a + b N + c (N nv)^3`` for a horizon of ``N`` steps on ``nv`` joints
(:data:`QP_STEP_SECONDS`). :func:`check_qp_size` and :func:`check_qp_time`
refuse, before anything is allocated, a QP above
:data:`~twolink_pin.controllers.constrained_mpc.MAX_QP_UNKNOWNS` unknowns and a
closed loop expected to take more than :data:`MAX_QP_SECONDS`.
"""

from __future__ import annotations

from .constrained_mpc import MAX_QP_UNKNOWNS
from .exceptions import InvalidParameterError

#: Seconds of one constrained-MPC step, ``a + b N + c (N nv)^3`` for a horizon of ``N``
#: steps on ``nv`` joints: the fixed work (Pinocchio calls, warm start), the stage
#: dynamics along the prediction, and the dense QP solve. Measured on the shared 2-core
#: machine with the torque limits active on most stages (two-link arm: 1.1 ms at N = 30,
#: 17 ms at 100, 0.34 s at 300, 3.4 s at 600, 7.9 s at 1000); with few active limits it
#: is less (Panda, N = 300: 0.64 s against 14 s estimated): an upper estimate.
QP_STEP_SECONDS: tuple[float, float, float] = (5e-4, 2e-5, 1.5e-9)
#: Longest closed loop of a constrained MPC, estimated by :func:`qp_step_seconds` [s]: five
#: minutes of the upper estimate, whose steps take a third of it or less when few limits
#: are active (the paper's run: 1.4 ms estimated at N = 30, a median step of 0.4 ms), so
#: that a run refused would have taken minutes.
MAX_QP_SECONDS: float = 300.0


def qp_step_seconds(horizon: int, nv: int) -> float:
    """Estimated wall time [s] of one constrained-MPC step (:data:`QP_STEP_SECONDS`)."""
    a, b, c = QP_STEP_SECONDS
    return a + b * horizon + c * float(horizon * nv) ** 3


def check_qp_size(horizon: int, nv: int, *, horizon_name: str = "horizon") -> int:
    """Refuse a QP of more than ``MAX_QP_UNKNOWNS`` unknowns ``N nv``; returns their number.

    The QP is dense: its Hessian and its constraint matrix hold ``(N nv)^2``
    floats each, built before the first step.

    Raises:
        InvalidParameterError: named ``horizon_name``, with the longest horizon that fits.
    """
    unknowns = int(horizon) * int(nv)
    if unknowns <= MAX_QP_UNKNOWNS:
        return unknowns
    raise InvalidParameterError(
        horizon_name,
        horizon,
        f"at most {MAX_QP_UNKNOWNS} QP unknowns (horizon x joints, a dense QP): "
        f"{horizon} steps x {nv} joints = {unknowns}; a horizon of at most "
        f"{MAX_QP_UNKNOWNS // nv} steps for {nv} joints",
    )


def check_qp_time(periods: int, horizon: int, nv: int, *, horizon_name: str = "horizon") -> float:
    """Refuse a closed loop expected to take more than :data:`MAX_QP_SECONDS`.

    ``periods`` control steps of :func:`qp_step_seconds` each. Returns the estimate [s].

    Raises:
        InvalidParameterError: named ``horizon_name``, with the estimate and what to lower.
    """
    step = qp_step_seconds(horizon, nv)
    seconds = periods * step
    if seconds <= MAX_QP_SECONDS:
        return seconds
    raise InvalidParameterError(
        horizon_name,
        horizon,
        f"a closed loop of at most ~{MAX_QP_SECONDS:g} s: {periods} control steps of a "
        f"{horizon}-step horizon on {nv} joints take ~{step:.2g} s each here, "
        f"~{seconds:.3g} s in all; lower the horizon, the duration or the control rate",
    )


__all__ = ["MAX_QP_SECONDS", "QP_STEP_SECONDS", "check_qp_size", "check_qp_time", "qp_step_seconds"]
