"""The controller interface used by the simulator.

A :class:`Controller` maps the measured state ``(q, v)`` and the reference at
time ``t`` to joint torques. The simulator calls :meth:`Controller.compute`

- inside every stage of its integrator when the control law is evaluated
  continuously (the paper's continuous-time setting) -- only allowed for
  controllers with ``stateless = True``, since a stage is not a step;
- once per control period with a zero-order hold when a control rate is
  given; then a controller may keep state between calls (filters, integrators,
  warm starts of a receding-horizon solver) and set ``stateless = False``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .reference import ReferenceSample

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class ControlOutput:
    """What a controller commands at one instant.

    Attributes:
        tau: joint torques [N m], shape ``(nv,)``.
        v_cmd: the synthetic control (commanded joint acceleration, Eq. 7)
            [rad/s^2], shape ``(nv,)``; NaN for controllers without one.
    """

    tau: Vector
    v_cmd: Vector


class Controller(ABC):
    """Joint-torque controller: ``(t, q, v, reference) -> tau``.

    Attributes:
        stateless: True when :meth:`compute` has no side effect and depends
            only on its arguments, so that it may be evaluated at any instant
            (integrator stages, output samples) in any order.
    """

    stateless: bool = True

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget any internal state (called by the simulator before a run)."""

    @abstractmethod
    def compute(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> ControlOutput:
        """Torques for state ``(q [rad], v [rad/s])`` at time ``t`` [s]."""

    def torque(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> Vector:
        """Only the torque of :meth:`compute` (the simulator's inner loop calls this)."""
        return self.compute(t, q, v, ref).tau

    def compute_batch(
        self,
        t: Vector,
        q: Matrix,
        v: Matrix,
        q_ref: Matrix,
        v_ref: Matrix,
        a_ref: Matrix,
    ) -> tuple[Matrix, Matrix]:
        """:meth:`compute` for many states at once (rows); returns ``(tau, v_cmd)``.

        Only meaningful for stateless controllers. The default loops over the
        rows; subclasses vectorize it.
        """
        outs = [
            self.compute(float(ti), qi, vi, ReferenceSample(qr, vr, ar))
            for ti, qi, vi, qr, vr, ar in zip(t, q, v, q_ref, v_ref, a_ref)
        ]
        return np.array([o.tau for o in outs]), np.array([o.v_cmd for o in outs])

    def describe(self) -> dict:
        """Parameters for reports (JSON-serializable)."""
        return {"name": type(self).__name__}

    @property
    def label(self) -> str:
        """A short name for legends and replays (the default label of a trajectory)."""
        return type(self).__name__
