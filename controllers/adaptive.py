"""Adaptive computed torque: the law of Slotine and Li (1987).

With the tangent-space tracking error ``e = q_d (-) q`` [rad] and ``de = qd_d - qd``
[rad/s], the law of Slotine and Li (Eqs. 8-12 of the reference) is

.. math::

    s &= \\dot e + \\Lambda e, \\qquad
    v_r = \\dot q_d + \\Lambda e, \\qquad
    a_r = \\ddot q_d + \\Lambda \\dot e, \\\\
    \\tau &= Y(q, \\dot q, v_r, a_r)\\,\\hat\\theta + \\tau_0 + K_D\\, s, \\\\
    \\dot{\\hat\\theta} &= \\Gamma\\, Y^T s \\quad\\text{(projected on the consistent set)},

with ``Y theta + tau_0 = M(q) a_r + C(q, qd) v_r + G(q)`` the reference form of
the dynamics (:class:`~twolink_pin.controllers.regressor.RegressorDynamics`).
``s`` is the sliding variable: the robot's velocity ``qd = v_r - s``. Along the
closed loop ``M s' + (C + K_D) s = Y theta~`` (``theta~ = theta - theta^``), and
with ``dM/dt - 2 C`` skew-symmetric

.. math::

    V = \\tfrac12 s^T M(q) s + \\tfrac12 \\tilde\\theta^T \\Gamma^{-1} \\tilde\\theta,
    \\qquad \\dot V = -s^T K_D s \\le 0,

so ``s -> 0`` and then ``e -> 0`` (``e' = -Lambda e + s``) whatever the
parameter error, and ``theta^`` converges to ``theta`` when the reference
excites every parameter (persistent excitation). The projection (the nearest
consistent point in the metric ``P``, with ``Gamma = gamma P^-1``) never
increases ``theta~^T Gamma^-1 theta~``, so ``V`` stays non-increasing.

Gains and units:

- ``lam`` (``Lambda``) [1/s]: the bandwidth of ``e`` once ``s = 0``;
- ``sliding_gain`` (``K_D``) [N m s/rad]: the damping on ``s``;
- ``gamma`` [(parameter unit)^2 / (N m)], ``Gamma = gamma P^-1``: the adaptation
  gain (for a payload mass, ``P = 1`` and ``Gamma = gamma`` [kg^2/(N m)]).

The estimate is state: the controller runs at a control rate (zero-order hold,
``stateless = False``). At each call the update of the previous period is
integrated first (explicit Euler over the elapsed time, then projected), then
the torque is computed with the new estimate.

References:
    J.-J. E. Slotine and W. Li, "On the adaptive control of robot
    manipulators", The International Journal of Robotics Research 6(3),
    49-59, 1987.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .controller import Controller, ControlOutput
from .exceptions import DimensionError, InvalidParameterError
from .reference import ReferenceSample
from .regressor import RegressorDynamics
from .signals import ControllerSignals
from .step_log import StepLog

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
PerJoint = float | tuple[float, ...]

#: Default control period [s] when a scenario gives no control rate (1 kHz).
DEFAULT_DT: float = 1e-3


@dataclass(frozen=True)
class AdaptiveSettings:
    """Gains of :class:`AdaptiveComputedTorque`.

    Attributes:
        lam: ``Lambda`` [1/s], one number or one per joint, in (0, 1e4].
        sliding_gain: ``K_D`` [N m s/rad], one number or one per joint, in (0, 1e9].
        gamma: adaptation gain ``gamma`` [(parameter unit)^2/(N m)], in (0, 1e12];
            ``Gamma = gamma P^-1`` with ``P`` the model's parameter metric.
        dt: the control period [s] used when the simulation gives no rate, in (0, 10].
    """

    lam: PerJoint = 5.0
    sliding_gain: PerJoint = 20.0
    gamma: float = 1.0
    dt: float = DEFAULT_DT

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", _per_joint("lam", self.lam, "1/s", 1e4))
        object.__setattr__(
            self, "sliding_gain", _per_joint("sliding_gain", self.sliding_gain, "N m s/rad", 1e9)
        )
        _scalar("gamma", self.gamma, "(parameter unit)^2/(N m)", 1e12)
        _scalar("dt", self.dt, "s", 10.0)

    def as_dict(self) -> dict:
        def plain(x: PerJoint) -> float | list[float]:
            return list(x) if isinstance(x, tuple) else x

        return {
            "lam": plain(self.lam),
            "sliding_gain": plain(self.sliding_gain),
            "gamma": self.gamma,
            "dt": self.dt,
        }


@dataclass(frozen=True)
class AdaptiveStats:
    """The estimate's trajectory since the last :meth:`AdaptiveComputedTorque.reset`.

    Attributes:
        names: one name per parameter.
        initial: the estimate at the start.
        t: the control instants [s], shape ``(n,)``.
        theta: the estimate in effect at each instant, shape ``(n, p)``.
        projected: updates that the projection changed (a bound was reached).
    """

    names: tuple[str, ...]
    initial: Vector = field(repr=False)
    t: Vector = field(repr=False)
    theta: Matrix = field(repr=False)
    projected: int = 0

    @property
    def final(self) -> Vector:
        """The last estimate (the initial one before any step)."""
        return self.theta[-1] if len(self.t) else self.initial

    def columns(self) -> dict[str, Vector]:
        """The trajectory as named columns (``t`` [s], then one per parameter), for a
        CSV file or a figure of the estimate."""
        return {"t": self.t, **{name: self.theta[:, i] for i, name in enumerate(self.names)}}

    def as_dict(self) -> dict:
        """The initial and final estimates by name, for reports (JSON-ready)."""
        return {
            "updates": int(max(len(self.t) - 1, 0)),
            "projected": int(self.projected),
            "initial": dict(zip(self.names, map(float, self.initial))),
            "estimate": dict(zip(self.names, map(float, self.final))),
        }

    def signals(self) -> ControllerSignals:
        """The estimate at each control instant, one column per parameter with its SI unit."""
        units = tuple(parameter_unit(name) for name in self.names)
        return ControllerSignals("parameter estimate", self.names, units, self.t, self.theta)

    def summary(self) -> str:
        """One line for a run's summary: the updates and the final estimate."""
        shown = list(zip(self.names, self.final))
        final = ", ".join(f"{n} = {v:.4g} {parameter_unit(n)}" for n, v in shown[:3])
        if len(shown) > 3:
            final += f" (and {len(shown) - 3} more parameters)"
        return (
            f"adaptation: {max(len(self.t) - 1, 0)} updates, {self.projected} projected; "
            f"final estimate {final}"
        )


def parameter_unit(name: str) -> str:
    """SI unit of an inertial parameter named ``"<body>.<m|mc*|I*|mass>"``."""
    last = name.rsplit(".", 1)[-1]
    if last.startswith("mc"):
        return "kg m"
    if last.startswith("I"):
        return "kg m^2"
    return "kg"


class AdaptiveComputedTorque(Controller):
    """``tau = Y(q, qd, v_r, a_r) theta^ + tau_0 + K_D s``, ``theta^' = Gamma Y^T s``.

    Args:
        model: the regressor of the controller's model and its parameter set.
        settings: the gains (default :class:`AdaptiveSettings`).
        theta0: the initial estimate (default: ``model.nominal_parameters()``).

    Raises:
        DimensionError: per-joint gains or ``theta0`` of the wrong length.
        InvalidParameterError: a parameter metric that is not symmetric positive definite.
    """

    stateless = False

    def __init__(
        self,
        model: RegressorDynamics,
        settings: AdaptiveSettings | None = None,
        theta0: ArrayLike | None = None,
    ) -> None:
        self.model = model
        self.settings = AdaptiveSettings() if settings is None else settings
        nv = model.nv
        self.lam = _broadcast("lam", self.settings.lam, nv)
        self.kd = _broadcast("sliding_gain", self.settings.sliding_gain, nv)
        names = tuple(model.parameter_names)
        p = len(names)
        theta0 = model.nominal_parameters() if theta0 is None else theta0
        self.theta0 = np.asarray(theta0, dtype=float).reshape(-1).copy()
        if self.theta0.size != p:
            raise DimensionError("theta0", self.theta0.size, p)
        metric = np.asarray(model.parameter_metric(), dtype=float)
        try:
            chol = np.linalg.cholesky(metric)
        except np.linalg.LinAlgError:
            raise InvalidParameterError(
                "parameter_metric", metric, "a symmetric positive-definite matrix"
            ) from None
        inv_chol = np.linalg.inv(chol)
        #: The adaptation gain ``Gamma = gamma P^-1``, shape ``(p, p)``.
        self.gain = self.settings.gamma * (inv_chol.T @ inv_chol)
        self._names = names
        self.reset()

    def reset(self) -> None:
        self.theta = self.model.project(self.theta0.copy())
        self._t_prev: float | None = None
        self._rate: Vector | None = None
        self._log = StepLog(self.theta.size)
        self._projected = 0

    def sliding(self, e: Vector, de: Vector) -> Vector:
        """``s = de + Lambda e`` [rad/s]."""
        return de + self.lam * e

    def compute(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> ControlOutput:
        if self._rate is not None and self._t_prev is not None and t > self._t_prev:
            raw = self.theta + (t - self._t_prev) * self._rate
            self.theta = self.model.project(raw)
            if (self.theta != raw).any():  # not numpy.array_equal: the same test, fewer calls
                self._projected += 1
        e = self.model.difference(q, ref.q)
        de = ref.v - v
        v_r = ref.v + self.lam * e
        a_r = ref.a + self.lam * de
        s = de + self.lam * e
        Y, tau0 = self.model.regressor(q, v, v_r, a_r)
        tau = Y @ self.theta + tau0 + self.kd * s
        self._rate = self.gain @ (Y.T @ s)
        self._t_prev = float(t)
        self._log.append(t, self.theta)
        return ControlOutput(tau=tau, v_cmd=a_r)

    @property
    def stats(self) -> AdaptiveStats:
        """The estimate's trajectory (read by reports: ``stats.as_dict()``)."""
        return AdaptiveStats(
            names=self._names,
            initial=self.model.project(self.theta0.copy()),
            t=self._log.times,
            theta=self._log.rows,
            projected=self._projected,
        )

    def describe(self) -> dict:
        return {
            "name": type(self).__name__,
            **self.settings.as_dict(),
            "parameters": list(self._names) if len(self._names) <= 10 else len(self._names),
        }

    @property
    def label(self) -> str:
        return "Adaptive (Slotine-Li)"


# ---------------------------------------------------------------- validation
def _scalar(name: str, value: object, unit: str, maximum: float) -> None:
    ok = (
        isinstance(value, (int, float, np.floating))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and 0.0 < value <= maximum
    )
    if not ok:
        raise InvalidParameterError(name, value, f"a number in (0, {maximum:g}] [{unit}]")


def _per_joint(name: str, value: ArrayLike, unit: str, maximum: float) -> PerJoint:
    what = f"a number in (0, {maximum:g}] or one per joint [{unit}]"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, what) from None
    if (
        isinstance(value, bool)
        or arr.ndim > 1
        or arr.size == 0
        or not np.all(np.isfinite(arr))
        or np.any(arr <= 0.0)
        or np.any(arr > maximum)
    ):
        raise InvalidParameterError(name, value, what)
    return float(arr) if arr.ndim == 0 else tuple(float(x) for x in arr)


def _broadcast(name: str, value: PerJoint, nv: int) -> Vector:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size not in (1, nv):
        raise DimensionError(name, arr.size, nv)
    return np.broadcast_to(arr, (nv,)).copy()
