"""The small dynamics interface that every controller relies on.

A controller of this package never imports a rigid-body library: it talks to
the robot through :class:`RobotDynamics`, the equations of motion in the
manipulator form of Guechi et al., Eq. (6),

.. math::

    M(q)\\,\\ddot q + C(q, \\dot q) + G(q) = \\tau ,

with ``C`` the vector of Coriolis and centrifugal torques. ``twolink_pin``
implements it with Pinocchio (CRBA, RNEA, ABA); a test double or another
library can implement it just as well.

Configurations live on a manifold: for continuous (unbounded) joints the
configuration vector has more entries than the velocity (``nq != nv``), so
errors are taken in the tangent space with :meth:`RobotDynamics.difference`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@runtime_checkable
class RobotDynamics(Protocol):
    """Joint-space rigid-body dynamics of a fixed-base robot.

    Units: configurations [rad or m], velocities [rad/s or m/s],
    accelerations [rad/s^2], torques [N m or N].
    """

    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        ...

    @property
    def nv(self) -> int:
        """Size of a velocity, acceleration and torque vector."""
        ...

    def mass_matrix(self, q: Vector) -> Matrix:
        """Joint-space inertia matrix ``M(q)``, symmetric, shape ``(nv, nv)``."""
        ...

    def nonlinear_effects(self, q: Vector, v: Vector) -> Vector:
        """``C(q, v) + G(q)``: Coriolis, centrifugal and gravity torques, shape ``(nv,)``."""
        ...

    def inverse_dynamics(self, q: Vector, v: Vector, a: Vector) -> Vector:
        """``M(q) a + C(q, v) + G(q)``: the torque that produces acceleration ``a``."""
        ...

    def difference(self, q0: Vector, q1: Vector) -> Vector:
        """Tangent vector ``dq`` (shape ``(nv,)``) such that ``q1 = q0 (+) dq``."""
        ...


def inverse_dynamics_batch(dynamics: RobotDynamics, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
    """``M a + C + G`` for a batch of states, one row each (shape ``(N, nv)``).

    Uses ``dynamics.inverse_dynamics_batch`` when the implementation offers one
    (Pinocchio's parallel RNEA does), else loops over the rows.
    """
    batch = getattr(dynamics, "inverse_dynamics_batch", None)
    if callable(batch):
        return batch(q, v, a)
    return np.array([dynamics.inverse_dynamics(qi, vi, ai) for qi, vi, ai in zip(q, v, a)])


def difference_batch(dynamics: RobotDynamics, q0: Matrix, q1: Matrix) -> Matrix:
    """Row-wise :meth:`RobotDynamics.difference` (shape ``(N, nv)``)."""
    batch = getattr(dynamics, "difference_batch", None)
    if callable(batch):
        return batch(q0, q1)
    return np.array([dynamics.difference(a, b) for a, b in zip(q0, q1)])
