"""Computed-torque feedback linearization (Guechi et al., Eqs. 7-8)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from .controller import Controller, ControlOutput
from .dynamics import RobotDynamics, difference_batch, inverse_dynamics_batch
from .outer_loop import LinearOuterLoop, OuterLoop, _not_declared_linear
from .reference import ReferenceSample

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


class LinearComputedTorque(ABC):
    """Capability: ``tau = ID_model(q, qd, v)`` with ``v = linear_law(k1, k2, e, de, a_d)``.

    That is computed torque (Eq. 8) around the PD law of Eq. (11) with
    ``e = q_d (-) q`` and ``de = qd_d - qd``, on the controller's ``model``.
    A simulator may evaluate such a law in one expression with the same
    arithmetic, without the calls between (a fast path): it checks
    ``isinstance(controller, LinearComputedTorque)`` and takes the gains from
    :meth:`linear_gains`, which says whether the law is that one right now.
    """

    model: RobotDynamics

    @abstractmethod
    def linear_gains(self, nv: int) -> tuple[Vector, Vector] | None:
        """``(k1 [1/s^2], k2 [1/s])`` for ``nv`` joints, or ``None`` when the law is not
        (or not now) computed torque around ``v = a_d + k1 e + k2 de`` without state."""


class ComputedTorque(Controller, LinearComputedTorque):
    """``tau = M(q) v + C(q, qd) + G(q)`` around an outer loop (Eq. 8).

    With an exact model the robot becomes ``qdd = v`` (Eq. 10), one double
    integrator per joint, and the outer loop sets ``v`` from the tangent-space
    error ``e = q_d (-) q``, the velocity error ``de = qd_d - qd`` and the
    reference acceleration. The whole law is one inverse-dynamics call,
    ``tau = ID(q, qd, v)``.

    Args:
        model: the controller's model of the robot (may differ from the plant).
        outer_loop: the law for the synthetic control ``v`` [rad/s^2].
    """

    def __init__(self, model: RobotDynamics, outer_loop: OuterLoop) -> None:
        self.model = model
        self.outer_loop = outer_loop
        self.stateless = outer_loop.stateless

    def reset(self) -> None:
        self.outer_loop.reset()

    def compute(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> ControlOutput:
        e = self.model.difference(q, ref.q)
        v_cmd = self.outer_loop.synthetic_control(e, ref.v - v, ref.a)
        return ControlOutput(tau=self.model.inverse_dynamics(q, v, v_cmd), v_cmd=v_cmd)

    def torque(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> Vector:
        model = self.model
        v_cmd = self.outer_loop.synthetic_control(model.difference(q, ref.q), ref.v - v, ref.a)
        return model.inverse_dynamics(q, v, v_cmd)

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        own = vars(cls)
        writes_law = any(name in own for name in ("compute", "torque", "compute_batch"))
        if writes_law and "linear_gains" not in own:
            cls.linear_gains = _not_declared_linear  # type: ignore[method-assign]

    def linear_gains(self, nv: int) -> tuple[Vector, Vector] | None:
        """``(k1, k2)`` [1/s^2, 1/s] for ``nv`` joints when the law is exactly
        ``tau = ID(q, qd, a_d + k1 e + k2 de)`` (Eqs. 8 and 11), else ``None``.

        That is the case for a stateless
        :class:`~twolink_pin.controllers.outer_loop.LinearOuterLoop` (MPC, LQ, PD)
        that declares its law (:meth:`LinearOuterLoop.linear_gains`), under this
        class's own :meth:`compute` and :meth:`torque`; a subclass that writes
        its own law is not declared linear unless it defines this method.

        Raises:
            DimensionError: per-joint gains of another size than ``nv``.
        """
        outer = self.outer_loop
        if not (self.stateless and isinstance(outer, LinearOuterLoop)):
            return None
        return outer.linear_gains(nv)

    def pd_gains(self, nv: int) -> tuple[Vector, Vector] | None:
        """The same as :meth:`linear_gains` (the older name)."""
        return self.linear_gains(nv)

    def compute_batch(
        self,
        t: Vector,
        q: Matrix,
        v: Matrix,
        q_ref: Matrix,
        v_ref: Matrix,
        a_ref: Matrix,
    ) -> tuple[Matrix, Matrix]:
        if not self.outer_loop.stateless:
            return super().compute_batch(t, q, v, q_ref, v_ref, a_ref)
        e = difference_batch(self.model, q, q_ref)
        v_cmd = self.outer_loop.synthetic_control(e, v_ref - v, a_ref)
        return inverse_dynamics_batch(self.model, q, v, v_cmd), v_cmd

    def describe(self) -> dict:
        return self.outer_loop.describe()

    @property
    def label(self) -> str:
        """The outer loop's label (``"MPC (w0 = 3.5, ζ = 0.9)"``): the default
        label of a simulated trajectory."""
        return getattr(self.outer_loop, "label", type(self.outer_loop).__name__)
