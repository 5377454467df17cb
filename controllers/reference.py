"""Joint references: what the outer loop tracks.

A reference gives, at time ``t``, the desired configuration ``q_d(t)`` and its
first two derivatives. The paper's maneuver is a constant reference (a step at
``t = 0``); moving references (ramps, polynomial or sampled trajectories)
implement the same :class:`Reference` interface.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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
