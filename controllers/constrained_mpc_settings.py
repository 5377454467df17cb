"""Settings, statistics and step record of the constrained MPC, and their checks.

:class:`ConstrainedMPCSettings` holds the horizon, weights, limits, solver and
offset-free options of :class:`~twolink_pin.controllers.constrained_mpc.ConstrainedMPC`
(the law is described there), validated at construction;
:class:`ConstrainedMPCStats` says what the controller did and :class:`MPCStep`
keeps one control step for inspection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .analytic_mpc import AnalyticMPC
from .exceptions import InvalidParameterError
from .qp import DEFAULT_EPS_ABS, DEFAULT_MAX_ITER, QP_SOLVERS, QPProblem, QPResult

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Accepted values of :attr:`ConstrainedMPCSettings.terminal`.
TERMINAL_COSTS: tuple[str | None, ...] = ("lq", None)
#: Accepted values of :attr:`ConstrainedMPCSettings.torque_model`.
TORQUE_MODELS: tuple[str, ...] = ("prediction", "current")
#: Most unknowns ``N nv`` of the condensed QP. It is dense: the Hessian and the
#: constraint matrix hold ``(N nv)^2`` floats each (8 MB each at 1000) and a solve
#: costs about ``(N nv)^3`` (seconds per step at 1000), so larger ones are refused
#: before anything is allocated.
MAX_QP_UNKNOWNS: int = 1000

PerJoint = float | tuple[float, ...]


@dataclass(frozen=True)
class ConstrainedMPCSettings:
    """Parameters of :class:`ConstrainedMPC` (per-joint values: one number or one per joint).

    Attributes:
        horizon: number of prediction steps ``N`` (integer >= 1).
        dt: prediction sample time [s] (> 0); normally the control period.
        q_weight: weight ``q_w`` of the position error [1/rad^2] (> 0).
        v_weight: weight ``v_w`` of the velocity error [s^2/rad^2] (>= 0); the default
            0.01 damps the approach as a velocity error of 0.1 s would.
        a_weight: weight ``a_w`` of the feedback acceleration [s^4/rad^2] (> 0).
        terminal: ``"lq"`` (discrete Riccati cost-to-go) or ``None`` (``P = Q``).
        tau_max: torque limits [N m] (> 0, ``inf`` allowed), or ``None``: none.
        v_max: joint speed limits [rad/s] (> 0), or ``None``.
        q_min, q_max: joint position limits [rad] (one per joint, ``q_min <
            q_max``), or ``None``; only for robots whose configuration is a vector.
        torque_model: where ``M`` and the bias of stages ``k >= 1`` are taken
            (``"prediction"`` or ``"current"``, see the module docstring).
        solver: ``"proxsuite"`` or ``"osqp"``.
        eps_abs: absolute tolerance of the QP solver; ``None``: the solver's
            default (:data:`twolink_pin.controllers.qp.DEFAULT_EPS_ABS`: 1e-9 for proxsuite).
        max_iter: iteration cap of the QP solver; ``None``: the solver's default
            (:data:`twolink_pin.controllers.qp.DEFAULT_MAX_ITER`).
        torque_margin: the torque bounds of the QP are tightened by this much
            plus ``2 eps_abs`` [N m] (>= 0), so that the solver's primal residue
            never pushes the output past a limit.
        fallback_w0: natural frequency of the fallback law [rad/s] (> 0).
        fallback_zeta: damping of the fallback law (> sqrt(2)/2, Eqs. 22-26).
        offset_free: estimate the acceleration the model fails to predict and
            compensate it in the prediction and the torque constraints (module docstring).
        disturbance_time_constant: time constant [s] of the disturbance
            observer's low-pass filter (> 0; default 0.05 s, five periods of
            the default ``dt``: fast enough to remove an offset in about a
            second, slow enough to average the velocity noise of one period).

    Raises:
        InvalidParameterError: any field out of range (naming it, its value and
            what was expected).
    """

    horizon: int = 30
    dt: float = 0.01
    q_weight: PerJoint = 1.0
    v_weight: PerJoint = 0.01
    a_weight: PerJoint = 1e-6
    terminal: str | None = "lq"
    tau_max: PerJoint | None = None
    v_max: PerJoint | None = None
    q_min: tuple[float, ...] | None = None
    q_max: tuple[float, ...] | None = None
    torque_model: str = "prediction"
    solver: str = "proxsuite"
    eps_abs: float | None = None
    max_iter: int | None = None
    torque_margin: float = 1e-7
    fallback_w0: float = 10.0
    fallback_zeta: float = 1.0
    offset_free: bool = False
    disturbance_time_constant: float = 0.05

    def __post_init__(self) -> None:
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, (int, np.integer)):
            raise InvalidParameterError("horizon", self.horizon, "an integer >= 1 (steps)")
        if not 1 <= self.horizon <= MAX_QP_UNKNOWNS:
            raise InvalidParameterError(
                "horizon",
                self.horizon,
                f"an integer in [1, {MAX_QP_UNKNOWNS}] (steps; at most {MAX_QP_UNKNOWNS} "
                "QP unknowns, horizon x joints)",
            )
        _scalar("dt", self.dt, "s")
        self._set("q_weight", _per_joint("q_weight", self.q_weight, "1/rad^2"))
        self._set("v_weight", _per_joint("v_weight", self.v_weight, "s^2/rad^2", zero=True))
        self._set("a_weight", _per_joint("a_weight", self.a_weight, "s^4/rad^2"))
        if self.terminal not in TERMINAL_COSTS:
            raise InvalidParameterError("terminal", self.terminal, "'lq' or None")
        if self.tau_max is not None:
            self._set("tau_max", _per_joint("tau_max", self.tau_max, "N m", inf=True))
        if self.v_max is not None:
            self._set("v_max", _per_joint("v_max", self.v_max, "rad/s", inf=True))
        if (self.q_min is None) != (self.q_max is None):
            raise InvalidParameterError(
                "q_min" if self.q_min is None else "q_max", None, "q_min and q_max together"
            )
        if self.q_min is not None:
            q_min = _finite_tuple("q_min", self.q_min)
            q_max = _finite_tuple("q_max", self.q_max)
            if len(q_min) != len(q_max) or any(a >= b for a, b in zip(q_min, q_max)):
                raise InvalidParameterError(
                    "q_max", q_max, f"as many values as q_min = {list(q_min)}, each above it"
                )
            self._set("q_min", q_min)
            self._set("q_max", q_max)
        if self.torque_model not in TORQUE_MODELS:
            raise InvalidParameterError(
                "torque_model", self.torque_model, f"one of {', '.join(TORQUE_MODELS)}"
            )
        if self.solver not in QP_SOLVERS:
            raise InvalidParameterError("solver", self.solver, f"one of {', '.join(QP_SOLVERS)}")
        if self.eps_abs is None:
            self._set("eps_abs", DEFAULT_EPS_ABS[self.solver])
        _scalar("eps_abs", self.eps_abs, "-")
        if self.max_iter is None:
            self._set("max_iter", DEFAULT_MAX_ITER[self.solver])
        bad_int = isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int)
        if bad_int or self.max_iter < 1:
            raise InvalidParameterError("max_iter", self.max_iter, "an integer >= 1")
        _scalar("torque_margin", self.torque_margin, "N m", zero=True)
        _scalar("fallback_w0", self.fallback_w0, "rad/s")
        AnalyticMPC.from_damping(zeta=self.fallback_zeta, w0=self.fallback_w0)
        if not isinstance(self.offset_free, (bool, np.bool_)):
            raise InvalidParameterError("offset_free", self.offset_free, "true or false")
        self._set("offset_free", bool(self.offset_free))
        _scalar("disturbance_time_constant", self.disturbance_time_constant, "s")

    def _set(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)

    def as_dict(self) -> dict:
        """The settings as JSON-serializable values (tuples as lists, ``inf`` as ``None``)."""
        out: dict = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if isinstance(value, tuple):
                value = [None if math.isinf(x) else x for x in value]
            elif isinstance(value, float) and math.isinf(value):
                value = None
            out[name] = value
        return out


@dataclass(frozen=True)
class ConstrainedMPCStats:
    """What the controller did since its last :meth:`ConstrainedMPC.reset`.

    Attributes:
        steps: control steps computed.
        fallbacks: steps that used the saturated analytic law instead of the QP.
        fallback_events: ``(t [s], solver status)`` of each fallback.
        clipped: steps whose QP torque exceeded a limit (by a solver residue
            beyond ``torque_margin``) and was clipped.
        solve_times: wall time of each QP call [s] (update and solve).
        iterations: solver iterations of each QP call.
        disturbance: the last estimate ``d^`` [rad/s^2] of an offset-free
            controller, one per joint (empty otherwise).
    """

    steps: int
    fallbacks: int
    fallback_events: tuple[tuple[float, str], ...]
    clipped: int
    solve_times: Vector = field(repr=False)
    iterations: NDArray[np.int64] = field(repr=False)
    disturbance: tuple[float, ...] = ()

    @property
    def median_solve_time(self) -> float:
        """Median QP time per step [s] (NaN before any step)."""
        return float(np.median(self.solve_times)) if self.solve_times.size else math.nan

    @property
    def max_solve_time(self) -> float:
        """Longest QP time [s] (NaN before any step)."""
        return float(self.solve_times.max()) if self.solve_times.size else math.nan

    def as_dict(self) -> dict:
        """Counts and solve times [s] for reports."""
        return {
            "steps": self.steps,
            "fallbacks": self.fallbacks,
            "fallback_events": [list(e) for e in self.fallback_events],
            "clipped": self.clipped,
            "median_solve_time": self.median_solve_time,
            "max_solve_time": self.max_solve_time,
            "median_iterations": float(np.median(self.iterations)) if self.iterations.size else 0,
            **({"disturbance": list(self.disturbance)} if self.disturbance else {}),
        }

    def summary(self) -> str:
        """One line for a run's summary: QP steps, fallbacks and the median solve time."""
        line = (
            f"QP: {self.steps} steps, {self.fallbacks} fallbacks to the saturated "
            f"analytic law, median solve {1e3 * (self.median_solve_time or 0):.3f} ms"
        )
        if self.disturbance:
            values = ", ".join(f"{d:.4g}" for d in self.disturbance)
            line += f"; disturbance estimate [{values}] rad/s^2"
        return line


@dataclass(frozen=True)
class MPCStep:
    """One control step, kept in :attr:`ConstrainedMPC.last_step` for inspection.

    Attributes:
        t: time of the step [s].
        problem: the QP that was solved (stage-major unknowns ``u[k * nv + i]``).
        result: the solver's answer.
        fallback: True when the fallback law was applied instead.
        u: the optimal feedback accelerations, shape ``(N, nv)`` [rad/s^2].
        tau_predicted: ``M_k (a_d + u_k) + b_k`` with the constraint's model, ``(N, nv)``.
    """

    t: float
    problem: QPProblem
    result: QPResult
    fallback: bool
    u: Matrix
    tau_predicted: Matrix


# ---------------------------------------------------------------- validation
def _scalar(name: str, value: object, unit: str, *, zero: bool = False) -> None:
    ok = (
        isinstance(value, (int, float, np.floating))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and (value >= 0 if zero else value > 0)
    )
    if not ok:
        bound = ">= 0" if zero else "> 0"
        raise InvalidParameterError(name, value, f"a finite number {bound} [{unit}]")


def _per_joint(
    name: str, value: ArrayLike, unit: str, *, zero: bool = False, inf: bool = False
) -> PerJoint:
    """A number or a tuple of numbers > 0 (``>= 0`` with ``zero``; ``inf`` only with ``inf``)."""
    bound = ">= 0" if zero else "> 0"
    what = f"a number {bound} or one per joint [{unit}]" + (" (inf: no limit)" if inf else "")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidParameterError(name, value, what) from error
    if arr.ndim > 1 or arr.size == 0 or isinstance(value, bool):
        raise InvalidParameterError(name, value, what)
    bad = np.isnan(arr) | (arr < 0 if zero else arr <= 0)
    if not inf:
        bad |= np.isinf(arr)
    if np.any(bad):
        raise InvalidParameterError(name, value, what)
    return float(arr) if arr.ndim == 0 else tuple(float(x) for x in arr)


def _finite_tuple(name: str, value: object) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InvalidParameterError(name, value, "one finite number per joint [rad]") from error
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "one finite number per joint [rad]")
    return tuple(float(x) for x in arr)


def _joints(name: str, value: PerJoint, n: int, *, broadcast: bool = True) -> Vector:
    """``value`` as ``n`` per-joint values (a scalar is broadcast)."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1 and broadcast:
        return np.full(n, float(arr[0]))
    if arr.size != n:
        expected = f"{n} values (one per joint)"
        if broadcast:
            expected = "1 or " + expected
        raise InvalidParameterError(name, arr.tolist(), expected)
    return arr.copy()
