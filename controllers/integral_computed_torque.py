"""Computed torque around an outer loop with integral action, sampled, with anti-windup.

The law is ``tau = sat(M(q) v + C(q, qd) + G(q))`` (Guechi et al., Eq. 8) with
``v = a_d + kp e + ki z + kd de`` from a :class:`~twolink_pin.controllers.pid.PID`
(or its LQ-designed subclass :class:`~twolink_pin.controllers.lqi.LQI`) and
``sat`` the clip to ``|tau| <= tau_max``.

**Sampling.** The integral ``z`` is state, so the law is evaluated once per
control period on the measured state and held (zero-order hold): the
simulator's sampled mode. The integral advances by forward Euler with the
time that really elapsed, ``z_{k+1} = z_k + (t_{k+1} - t_k) e_k``. Scenario
files run it at ``simulation.control_rate`` or, when none is given, at
:data:`DEFAULT_CONTROL_RATE` (1 kHz: 3 orders of magnitude above the
closed-loop bandwidth of the paper's tunings, so the sampled response is
within about ``w0 / rate`` of the continuous one).

**Anti-windup: conditional integration (clamping).** When the torque of any
joint is clipped, the acceleration the robot gets is not the ``v`` the law
asked for; integrating the error then charges the integral with an error the
loop cannot act on, and the charge is released as overshoot once the torque
comes off its limit. So, while a limit is active, the integral of joint ``i``
is held whenever integrating would increase ``|z_i|`` (``e_i z_i >= 0``) and
integrates only to discharge. With ``anti_windup = "none"`` it always
integrates (for comparison).

**The integral's own overshoot.** On the nominal plant the integral ends at
``z = 0``, so ``int_0^inf e dt = 0``: a step from rest *must* overshoot, by
about 25 % of the step with the default tuning (``(s + w0)^3``). That is the
law, not windup. ``integral_band`` [rad] integrates a joint only while its
error is within the band (integral separation), which removes most of it for
large steps; it is off by default so that the law is the linear PID.

The reported ``v_cmd`` of a clipped step is the
acceleration of the clipped torque on the model, ``M^-1 (tau - C - G)``.

**Cost of a period.** The torque is one inverse-dynamics call ``ID(q, qd, v)``
(``M v + C + G``); ``M`` and ``C + G`` are asked of the model only in a
clipped step; the integral in effect at each instant is written into a
:class:`~twolink_pin.controllers.step_log.StepLog`, not copied into a list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .computed_torque import ComputedTorque
from .controller import ControlOutput
from .dynamics import RobotDynamics
from .exceptions import InvalidParameterError
from .pid import PID
from .reference import ReferenceSample
from .signals import ControllerSignals
from .step_log import StepLog

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Accepted values of ``anti_windup``.
ANTI_WINDUP: tuple[str, ...] = ("clamping", "none")
#: Control rate [Hz] of a law with integral action when the run gives none.
DEFAULT_CONTROL_RATE: float = 1000.0


@dataclass(frozen=True)
class IntegralActionSettings:
    """Saturation, anti-windup and control period of :class:`IntegralComputedTorque`.

    Attributes:
        tau_max: torque limits [N m], a number or one per joint (``inf``: none), or
            ``None``: no limits (then anti-windup never acts).
        anti_windup: ``"clamping"`` (conditional integration) or ``"none"``.
        dt: control period [s] the law is sampled at when the run gives no
            control rate (default ``1 / DEFAULT_CONTROL_RATE`` = 1 ms).
        integral_band: integrate joint ``i`` only while ``|e_i| <= integral_band``
            [rad] (integral separation), or ``None``: always (the default).

    Raises:
        InvalidParameterError: ``tau_max`` not positive, ``anti_windup`` unknown or
            ``dt`` not a finite number > 0.
    """

    tau_max: float | tuple[float, ...] | None = None
    anti_windup: str = "clamping"
    dt: float = 1.0 / DEFAULT_CONTROL_RATE
    integral_band: float | None = None

    def __post_init__(self) -> None:
        if self.anti_windup not in ANTI_WINDUP:
            raise InvalidParameterError(
                "anti_windup", self.anti_windup, f"one of {', '.join(ANTI_WINDUP)}"
            )
        dt = self.dt
        if isinstance(dt, bool) or not (
            isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0
        ):
            raise InvalidParameterError("dt", dt, "a finite control period > 0 [s]")
        object.__setattr__(self, "dt", float(dt))
        band = self.integral_band
        if band is not None:
            if isinstance(band, bool) or not (
                isinstance(band, (int, float, np.floating)) and band > 0 and not math.isnan(band)
            ):
                raise InvalidParameterError("integral_band", band, "a number > 0 [rad] or None")
            object.__setattr__(self, "integral_band", float(band))
        if self.tau_max is not None:
            arr = _limits(self.tau_max)
            value = float(arr[0]) if arr.size == 1 else tuple(float(x) for x in arr)
            object.__setattr__(self, "tau_max", value)

    def as_dict(self) -> dict:
        """JSON-serializable values (``inf`` as ``None``)."""
        tau = self.tau_max
        if tau is not None:
            tau = [None if math.isinf(x) else x for x in np.atleast_1d(tau).tolist()]
        band = self.integral_band
        return {
            "tau_max": tau,
            "anti_windup": self.anti_windup,
            "dt": self.dt,
            "integral_band": None if band is None or math.isinf(band) else band,
        }


@dataclass(frozen=True)
class IntegralActionStats:
    """What :class:`IntegralComputedTorque` did since its last reset.

    Attributes:
        steps: control steps computed.
        clipped: steps whose torque was clipped to ``tau_max``.
        held: steps in which anti-windup held at least one joint's integral.
    """

    steps: int
    clipped: int
    held: int
    t: Vector = field(default_factory=lambda: np.zeros(0), repr=False)
    integral: Matrix = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    def as_dict(self) -> dict:
        """The counts, for reports."""
        return {"steps": self.steps, "clipped": self.clipped, "anti_windup_steps": self.held}

    def signals(self) -> ControllerSignals | None:
        """The error integral ``z_i`` [rad s] in effect at each control instant."""
        if not len(self.t):
            return None
        nv = self.integral.shape[1]
        names = tuple(f"z{i + 1}" for i in range(nv))
        return ControllerSignals("error integral", names, ("rad s",) * nv, self.t, self.integral)

    def summary(self) -> str:
        """One line for a run's summary: the clipped and anti-windup steps."""
        return (
            f"integral action: {self.steps} steps, {self.clipped} clipped to tau_max, "
            f"{self.held} with the integral held (anti-windup)"
        )


class IntegralComputedTorque(ComputedTorque):
    """``tau = sat(M v + C + G)`` with ``v`` from a PID-type outer loop (see the module).

    Args:
        model: the controller's model of the robot.
        outer_loop: the PID (or LQI) law; its integral is this controller's state.
        settings: torque limits, anti-windup and control period.

    Raises:
        InvalidParameterError: per-joint limits of another size than ``model.nv``.
    """

    stateless = False

    def __init__(
        self,
        model: RobotDynamics,
        outer_loop: PID,
        settings: IntegralActionSettings | None = None,
    ) -> None:
        super().__init__(model, outer_loop)
        self.stateless = False
        self.settings = settings if settings is not None else IntegralActionSettings()
        nv = int(model.nv)
        tau = self.settings.tau_max
        self.tau_max: Vector | None = None
        if tau is not None:
            arr = np.atleast_1d(np.asarray(tau, dtype=float))
            if arr.size not in (1, nv):
                raise InvalidParameterError(
                    "tau_max", arr.tolist(), f"1 or {nv} values (one per joint) [N m]"
                )
            self.tau_max = np.broadcast_to(arr, (nv,)).copy()
        self._limits = None if self.tau_max is None else self.tau_max.tolist()
        self.reset()

    def reset(self) -> None:
        self.outer_loop.reset()
        self._t_prev: float | None = None
        self._e_prev: Vector | None = None
        self._hold_prev: NDArray[np.bool_] | None = None
        self._steps = self._clipped = self._held = 0
        self._log = StepLog(int(self.model.nv))

    def compute(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> ControlOutput:
        outer, model = self.outer_loop, self.model
        if self._t_prev is not None:
            outer.accumulate(self._e_prev, t - self._t_prev, self._hold_prev)
        z = outer.integral
        self._log.append(t, z if z.size else 0.0)
        e = model.difference(q, ref.q)
        v_cmd = outer.synthetic_control(e, ref.v - v, ref.a)
        hold = None
        self._steps += 1
        tau = model.inverse_dynamics(q, v, v_cmd)
        limits = self._limits
        if limits is not None and any(abs(x) > m for x, m in zip(tau.tolist(), limits)):
            self._clipped += 1
            tau = np.clip(tau, -self.tau_max, self.tau_max)
            v_cmd = np.linalg.solve(model.mass_matrix(q), tau - model.nonlinear_effects(q, v))
            if self.settings.anti_windup == "clamping":
                hold = e * (z if z.size else np.zeros_like(e)) >= 0.0
                self._held += bool(np.any(hold))
        band = self.settings.integral_band
        if band is not None and any(abs(x) > band for x in e.tolist()):
            outside = np.abs(e) > band  # a joint inside the band integrates as without one
            hold = outside if hold is None else hold | outside
        self._t_prev, self._e_prev, self._hold_prev = float(t), e, hold
        return ControlOutput(tau=tau, v_cmd=v_cmd)

    def torque(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> Vector:
        return self.compute(t, q, v, ref).tau

    @property
    def integral(self) -> Vector:
        """The error integral ``z`` [rad s] (zeros before the first period)."""
        z = self.outer_loop.integral
        return z.copy() if z.size else np.zeros(int(self.model.nv))

    @property
    def stats(self) -> IntegralActionStats:
        """Steps, clipped steps and anti-windup steps since the last reset."""
        return IntegralActionStats(
            self._steps, self._clipped, self._held, self._log.times, self._log.rows
        )

    def describe(self) -> dict:
        return {**self.outer_loop.describe(), **self.settings.as_dict()}


def _limits(value: ArrayLike) -> Vector:
    expected = "a number > 0 or one per joint [N m] (inf: no limit)"
    if isinstance(value, bool):
        raise InvalidParameterError("tau_max", value, expected)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidParameterError("tau_max", value, expected) from error
    if arr.ndim > 1 or arr.size == 0 or np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise InvalidParameterError("tau_max", value, expected)
    return arr.reshape(-1)
