"""Joint references: what the outer loop tracks.

A reference gives, at time ``t``, the desired configuration ``q_d(t)`` and its
first two derivatives. The paper's maneuver is a constant reference (a step at
``t = 0``); moving references implement the same :class:`Reference` interface:

- :class:`ConstantReference`: a step to a fixed target;
- :class:`RampReference`: constant velocity from a start configuration;
- :class:`SineReference`: ``q_d = c + A sin(2 pi f t + phi)`` per joint;
- :class:`QuinticReference`: a rest-to-rest quintic blend.

:class:`WithoutFeedforward` wraps any of them and drops ``qd_d`` and
``qdd_d`` (both set to zero), so that the outer loop
``v = qdd_d + k1 e + k2 (qd_d - qd)`` becomes ``v = k1 e - k2 qd``: the
paper's constant-reference law (Eqs. 15, 17) applied to a moving target.
Every class has a vectorized :meth:`Reference.sample_batch`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidParameterError

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class ReferenceSample:
    """The reference at one instant.

    Attributes:
        q: desired configuration ``q_d`` [rad], shape ``(nq,)``.
        v: desired velocity ``qd_d`` [rad/s], shape ``(nv,)``.
        a: desired acceleration ``qdd_d`` [rad/s^2] (feed-forward), shape ``(nv,)``.
    """

    q: Vector
    v: Vector
    a: Vector


class Reference(ABC):
    """A reference trajectory ``t -> (q_d, qd_d, qdd_d)``."""

    @abstractmethod
    def sample(self, t: float) -> ReferenceSample:
        """The reference at time ``t`` [s]."""

    def sample_batch(self, t: Vector) -> tuple[Vector, Vector, Vector]:
        """The reference at many times: arrays ``q (N, nq)``, ``v (N, nv)``, ``a (N, nv)``."""
        samples = [self.sample(float(ti)) for ti in t]
        return (
            np.array([s.q for s in samples]),
            np.array([s.v for s in samples]),
            np.array([s.a for s in samples]),
        )


class ConstantReference(Reference):
    """A fixed target ``q_d`` with zero desired velocity and acceleration.

    This is the paper's setting (Sections 3.2 and 4: "the desired angle is
    constant"), e.g. ``q_d = (pi/2, -pi/2)``.

    Args:
        q: target configuration [rad], shape ``(nq,)``.
        nv: size of the velocity vector (default ``len(q)``; smaller for
            continuous joints, whose configuration has two entries).
    """

    def __init__(self, q: Vector, nv: int | None = None) -> None:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.size == 0 or not np.all(np.isfinite(q)):
            raise InvalidParameterError("q_ref", q, "a non-empty vector of finite numbers")
        self.q = q
        self.nv = q.size if nv is None else int(nv)
        self._zero = np.zeros(self.nv)
        self._sample = ReferenceSample(q=self.q, v=self._zero, a=self._zero)

    def sample(self, t: float) -> ReferenceSample:
        return self._sample

    def sample_batch(self, t: Vector) -> tuple[Vector, Vector, Vector]:
        n = len(t)
        zeros = np.zeros((n, self.nv))
        return np.tile(self.q, (n, 1)), zeros, zeros.copy()

    def __repr__(self) -> str:
        return f"ConstantReference(q={self.q.tolist()})"


class QuinticReference(Reference):
    """A rest-to-rest quintic blend from ``q_start`` to ``q_end`` over ``duration`` seconds.

    ``q_d(t) = q_start + (q_end - q_start) s(t / T)`` with
    ``s(x) = 10 x^3 - 15 x^4 + 6 x^5``: zero velocity and acceleration at both
    ends. After ``T`` the reference stays at ``q_end``. Only for joints whose
    configuration is a vector (``nq == nv``).
    """

    def __init__(self, q_start: Vector, q_end: Vector, duration: float) -> None:
        q_start = np.asarray(q_start, dtype=float).reshape(-1)
        q_end = np.asarray(q_end, dtype=float).reshape(-1)
        if q_start.shape != q_end.shape:
            raise InvalidParameterError("q_end", q_end, f"{q_start.size} values, like q_start")
        if not (math.isfinite(duration) and duration > 0.0):
            raise InvalidParameterError("duration", duration, "a finite number > 0 [s]")
        self.q_start, self.q_end, self.duration = q_start, q_end, float(duration)

    def sample(self, t: float) -> ReferenceSample:
        x = min(max(t / self.duration, 0.0), 1.0)
        d = self.q_end - self.q_start
        s = x**3 * (10 - 15 * x + 6 * x**2)
        ds = 30 * x**2 * (1 - x) ** 2 / self.duration if 0.0 < x < 1.0 else 0.0
        dds = 60 * x * (1 - x) * (1 - 2 * x) / self.duration**2 if 0.0 < x < 1.0 else 0.0
        return ReferenceSample(q=self.q_start + s * d, v=ds * d, a=dds * d)

    def sample_batch(self, t: Vector) -> tuple[Vector, Vector, Vector]:
        x = np.clip(np.asarray(t, dtype=float) / self.duration, 0.0, 1.0)[:, None]
        inside = (x > 0.0) & (x < 1.0)
        d = self.q_end - self.q_start
        s = x**3 * (10 - 15 * x + 6 * x**2)
        ds = np.where(inside, 30 * x**2 * (1 - x) ** 2 / self.duration, 0.0)
        dds = np.where(inside, 60 * x * (1 - x) * (1 - 2 * x) / self.duration**2, 0.0)
        return self.q_start + s * d, ds * d, dds * d

    def __repr__(self) -> str:
        return (
            f"QuinticReference(q_start={self.q_start.tolist()}, q_end={self.q_end.tolist()}, "
            f"duration={self.duration})"
        )


class RampReference(Reference):
    """Constant velocity: ``q_d(t) = q_start + velocity (t - start_time)`` for ``t >= start_time``.

    Before ``start_time`` the reference rests at ``q_start`` (zero velocity);
    from then on ``qd_d = velocity`` and ``qdd_d = 0`` (the velocity steps at
    ``start_time``). The LQ derivation of the paper covers constant and ramp
    references (Section 4). Only for joints whose configuration is a vector
    (``nq == nv``).

    Args:
        q_start: configuration at ``start_time`` [rad], shape ``(n,)``.
        velocity: ``qd_d`` [rad/s], a number (every joint) or one per joint.
        start_time: when the ramp starts [s] (finite, >= 0).
    """

    def __init__(self, q_start: ArrayLike, velocity: ArrayLike, start_time: float = 0.0) -> None:
        self.q_start = _finite_vector("q_start", q_start)
        self.velocity = _per_joint("velocity", velocity, self.q_start.size, "rad/s")
        if not (_is_number(start_time) and math.isfinite(start_time) and start_time >= 0.0):
            raise InvalidParameterError("start_time", start_time, "a finite number >= 0 [s]")
        self.start_time = float(start_time)
        self._zero = np.zeros(self.q_start.size)

    def sample(self, t: float) -> ReferenceSample:
        if t < self.start_time:
            return ReferenceSample(q=self.q_start, v=self._zero, a=self._zero)
        return ReferenceSample(
            q=self.q_start + self.velocity * (t - self.start_time), v=self.velocity, a=self._zero
        )

    def sample_batch(self, t: Vector) -> tuple[Vector, Vector, Vector]:
        dt = np.asarray(t, dtype=float)[:, None] - self.start_time
        moving = dt >= 0.0
        q = self.q_start + np.where(moving, dt, 0.0) * self.velocity
        v = np.where(moving, self.velocity, 0.0)
        return q, v, np.zeros_like(v)

    def __repr__(self) -> str:
        return (
            f"RampReference(q_start={self.q_start.tolist()}, velocity={self.velocity.tolist()}, "
            f"start_time={self.start_time})"
        )


class SineReference(Reference):
    """A sine about a centre, per joint: ``q_d(t) = c + A sin(2 pi f t + phi)``.

    ``qd_d = A w cos(w t + phi)``, ``qdd_d = -A w^2 sin(w t + phi)`` with
    ``w = 2 pi f``. Only for joints whose configuration is a vector (``nq == nv``).

    Args:
        center: ``c`` [rad], shape ``(n,)``.
        amplitude: ``A`` [rad], a number (every joint) or one per joint (finite).
        frequency: ``f`` [Hz], a number or one per joint (finite, > 0).
        phase: ``phi`` [rad], a number or one per joint (finite).
    """

    def __init__(
        self,
        center: ArrayLike,
        amplitude: ArrayLike,
        frequency: ArrayLike,
        phase: ArrayLike = 0.0,
    ) -> None:
        self.center = _finite_vector("center", center)
        n = self.center.size
        self.amplitude = _per_joint("amplitude", amplitude, n, "rad")
        self.frequency = _per_joint("frequency", frequency, n, "Hz")
        if np.any(self.frequency <= 0.0):
            raise InvalidParameterError(
                "frequency", self.frequency.tolist(), "finite numbers > 0 [Hz]"
            )
        self.phase = _per_joint("phase", phase, n, "rad")
        self.omega = 2.0 * math.pi * self.frequency

    def sample(self, t: float) -> ReferenceSample:
        angle = self.omega * t + self.phase
        s, c = np.sin(angle), np.cos(angle)
        return ReferenceSample(
            q=self.center + self.amplitude * s,
            v=self.amplitude * self.omega * c,
            a=-self.amplitude * self.omega**2 * s,
        )

    def sample_batch(self, t: Vector) -> tuple[Vector, Vector, Vector]:
        angle = np.asarray(t, dtype=float)[:, None] * self.omega + self.phase
        s, c = np.sin(angle), np.cos(angle)
        return (
            self.center + self.amplitude * s,
            self.amplitude * self.omega * c,
            -self.amplitude * self.omega**2 * s,
        )

    def __repr__(self) -> str:
        return (
            f"SineReference(center={self.center.tolist()}, amplitude={self.amplitude.tolist()}, "
            f"frequency={self.frequency.tolist()}, phase={self.phase.tolist()})"
        )


class WithoutFeedforward(Reference):
    """Another reference's ``q_d`` with ``qd_d = 0`` and ``qdd_d = 0``.

    With it the outer loop ``v = qdd_d + k1 e + k2 (qd_d - qd)`` becomes
    ``v = k1 (q_d - q) - k2 qd``; on an exact model each joint is then
    ``Q / Q_d = k1 / (s^2 + k2 s + k1)``, which lags a moving reference.

    Args:
        reference: the reference whose position is tracked.
    """

    def __init__(self, reference: Reference) -> None:
        if not isinstance(reference, Reference):
            raise InvalidParameterError(
                "reference", type(reference).__name__, "a controllers.Reference"
            )
        self.reference = reference

    def sample(self, t: float) -> ReferenceSample:
        s = self.reference.sample(t)
        zero = np.zeros_like(s.v)
        return ReferenceSample(q=s.q, v=zero, a=zero)

    def sample_batch(self, t: Vector) -> tuple[Vector, Vector, Vector]:
        q, v, _ = self.reference.sample_batch(t)
        return q, np.zeros_like(v), np.zeros_like(v)

    def __repr__(self) -> str:
        return f"WithoutFeedforward({self.reference!r})"


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _finite_vector(name: str, value: ArrayLike) -> Vector:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InvalidParameterError(name, value, "a non-empty vector of finite numbers") from error
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "a non-empty vector of finite numbers")
    return arr


def _per_joint(name: str, value: ArrayLike, n: int, unit: str) -> Vector:
    """A number or ``n`` finite numbers, broadcast to shape ``(n,)``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidParameterError(name, value, f"a number or {n} numbers [{unit}]") from error
    if arr.ndim > 1 or arr.size not in (1, n) or isinstance(value, (bool, str)):
        raise InvalidParameterError(name, value, f"a number or {n} numbers [{unit}]")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, arr.tolist(), f"finite numbers [{unit}]")
    return np.broadcast_to(arr.reshape(-1), (n,)).astype(float)
