"""The batch forms of one robot: its dynamics and kinematics over ``N`` states at once.

:class:`BatchForms` is owned by a
:class:`~twolink_pin.models.robot_model.RobotModel` (``robot.batch``) and holds
everything built from its Pinocchio model for many states: the ``pin.ModelPool``
of the batched RNEA, the traced RNEA
(:class:`~twolink_pin.models.batch_dynamics.BatchInverseDynamics`), the
vectorized kinematics of the end effector
(:class:`~twolink_pin.models.kinematics.FrameKinematics`) and the joint layout
of the Lie-group operations (:class:`~twolink_pin.models.kinematics.JointLayout`).
Each is built on first use from the model's numbers at that time, and kept
until :meth:`BatchForms.invalidate` (after the model is edited in place).

Each form has a plain path, Pinocchio's own (``pin.rneaInParallel``, or one
``pin`` call per state), and a fast path that computes the same numbers with
fewer operations: the traced RNEA, chosen by the cost model of
:mod:`twolink_pin.measured_costs`, the vectorized kinematics and Lie-group
operations. Every fast path is taken only when
:func:`twolink_pin.fast_paths.enabled`; with ``fast_paths.disabled()`` the
results are Pinocchio's, state by state (equal to the fast ones to 1e-12
relative, ``tests/test_batch_dynamics.py``).

The arguments are ``(N, nq)`` and ``(N, nv)`` float arrays, checked by the
caller (``RobotModel``'s ``*_batch`` methods check them where they enter).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .. import fast_paths
from ..measured_costs import BATCH_THREADS, MIN_TRACED_STATES
from .kinematics import FrameKinematics, JointLayout

if TYPE_CHECKING:  # pragma: no cover
    from .batch_dynamics import BatchInverseDynamics

Matrix = NDArray[np.float64]

#: What a form holds before its first use.
_UNBUILT = object()


class BatchForms:
    """Row-wise dynamics and kinematics of one Pinocchio model (module docstring).

    Args:
        model: the robot's Pinocchio model (read, never modified).
        ee_frame_id: index of the end-effector frame.
        threads: OpenMP threads of ``pin.rneaInParallel``
            (:data:`~twolink_pin.measured_costs.BATCH_THREADS`).
    """

    def __init__(self, model: pin.Model, ee_frame_id: int, threads: int = BATCH_THREADS) -> None:
        self.model = model
        self.ee_frame_id = int(ee_frame_id)
        self.threads = int(threads)
        self.nq, self.nv = model.nq, model.nv
        self.is_euclidean = model.nq == model.nv
        self.invalidate()

    def invalidate(self) -> None:
        """Forget every form built from the model's numbers (pool, traced RNEA,
        kinematics, layout): call it after editing the model in place. The next
        use builds them again from the model as it is then."""
        self._pool: pin.ModelPool | None = None
        self._data: pin.Data | None = None
        self._traced: object = _UNBUILT
        self._kinematics: object = _UNBUILT
        self._layout: object = _UNBUILT

    # ------------------------------------------------------------- dynamics
    def inverse_dynamics(self, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
        """Torques ``M(q) a + C(q, v) + G(q)`` ``(N, nv)`` [N m] of ``N`` states.

        The traced RNEA where :meth:`traced_rnea` offers it, else
        :meth:`pinocchio_inverse_dynamics`.
        """
        traced = self.traced_rnea(len(q))
        if traced is not None:
            return traced(q, v, a)
        return self.pinocchio_inverse_dynamics(q, v, a)

    def pinocchio_inverse_dynamics(self, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
        """The plain path of :meth:`inverse_dynamics`: ``pin.rneaInParallel``, one C++ call."""
        n = len(q)
        if n == 0:
            return np.zeros((0, self.nv))
        q, v, a = (np.ascontiguousarray(x.T) for x in (q, v, a))
        tau = np.asarray(pin.rneaInParallel(self.threads, self.pool, q, v, a))
        # A one-joint model comes back as a vector: shape it (nv, N) before transposing.
        return tau.reshape(self.nv, n).T.copy()

    def traced_rnea(self, n: int) -> BatchInverseDynamics | None:
        """The traced RNEA of the model, when it is to be used for ``n`` states, else ``None``.

        It is used when the fast paths are enabled, every joint has one degree
        of freedom (:meth:`BatchInverseDynamics.supports`), ``n`` is at least
        :data:`~twolink_pin.measured_costs.MIN_TRACED_STATES` and the cost model
        expects it to beat Pinocchio's batch (:meth:`BatchInverseDynamics.pays_off`).
        Built on first use.
        """
        if n < MIN_TRACED_STATES or not fast_paths.enabled():
            return None
        if self._traced is _UNBUILT:
            from .batch_dynamics import BatchInverseDynamics  # on the first batch only

            supported = BatchInverseDynamics.supports(self.model)
            self._traced = BatchInverseDynamics(self.model) if supported else None
        traced = self._traced
        return traced if traced is not None and traced.pays_off(n) else None  # type: ignore[attr-defined]

    def traced_torques_and_ee(
        self, q: Matrix, v: Matrix, a: Matrix
    ) -> tuple[Matrix, Matrix] | None:
        """The fast path of :meth:`torques_and_ee`: torques ``(N, nv)`` [N m] and
        end-effector positions ``(N, 3)`` [m] from one traced pass (they share the
        joint placements), or ``None`` where :meth:`traced_rnea` offers no traced RNEA."""
        traced = self.traced_rnea(len(q))
        if traced is None:
            return None
        return traced.torques_and_position(q, v, a, self.ee_frame_id)

    def torques_and_ee(self, q: Matrix, v: Matrix, a: Matrix) -> tuple[Matrix, Matrix]:
        """Torques ``(N, nv)`` [N m] and end-effector positions ``(N, 3)`` [m] of ``N`` states:
        one traced pass where it applies, else :meth:`inverse_dynamics` and :meth:`ee_positions`."""
        both = self.traced_torques_and_ee(q, v, a)
        if both is not None:
            return both
        return self.inverse_dynamics(q, v, a), self.ee_positions(q)

    # ----------------------------------------------------------- kinematics
    def ee_positions(self, q: Matrix) -> Matrix:
        """World positions ``(N, 3)`` [m] of the end-effector frame.

        Vectorized over the rows (:class:`FrameKinematics`) when the fast paths
        are enabled and the chain has only revolute, prismatic and continuous
        joints; one ``pin.forwardKinematics`` call per row otherwise.
        """
        if fast_paths.enabled():
            if self._kinematics is _UNBUILT:
                model, frame = self.model, self.ee_frame_id
                supported = FrameKinematics.supports(model, frame)
                self._kinematics = FrameKinematics(model, frame) if supported else None
            if self._kinematics is not None:
                return self._kinematics.positions(q)  # type: ignore[attr-defined]
        model, data, frame = self.model, self.data, self.ee_frame_id
        out = np.empty((len(q), 3))
        for i, qi in enumerate(q):
            pin.forwardKinematics(model, data, qi)
            out[i] = pin.updateFramePlacement(model, data, frame).translation
        return out

    def difference(self, q0: Matrix, q1: Matrix) -> Matrix:
        """Tangent vectors ``(N, nv)`` from the rows of ``q0`` to those of ``q1``
        (``q1 - q0`` for ordinary joints; :meth:`JointLayout.difference` or
        ``pin.difference`` per row for continuous ones)."""
        if self.is_euclidean:
            return q1 - q0
        layout = self.layout if fast_paths.enabled() else None
        if layout is None:
            return np.array([pin.difference(self.model, a, b) for a, b in zip(q0, q1)])
        return layout.difference(q0, q1)

    def integrate(self, q: Matrix, dq: Matrix) -> Matrix:
        """Configurations ``(N, nq)`` reached from the rows of ``q`` along those of ``dq``."""
        if self.is_euclidean:
            return q + dq
        layout = self.layout if fast_paths.enabled() else None
        if layout is None:
            return np.array([pin.integrate(self.model, a, b) for a, b in zip(q, dq)])
        return layout.integrate(q, dq)

    # ------------------------------------------------------------ the forms
    @property
    def pool(self) -> pin.ModelPool:
        """The ``pin.ModelPool`` of :meth:`pinocchio_inverse_dynamics` (built on first use)."""
        if self._pool is None:
            self._pool = pin.ModelPool(self.model, self.threads)
        return self._pool

    @property
    def data(self) -> pin.Data:
        """A data buffer of its own for the per-row plain paths."""
        if self._data is None:
            self._data = self.model.createData()
        return self._data

    @property
    def layout(self) -> JointLayout | None:
        """The joint layout of the vectorized Lie-group operations; ``None`` when a
        joint has several degrees of freedom."""
        if self._layout is _UNBUILT:
            self._layout = JointLayout.of(self.model)
        return self._layout  # type: ignore[return-value]


__all__ = ["BatchForms"]
