"""The dynamics interface of a controller that estimates inertial parameters.

The rigid-body equations of motion are linear in the inertial parameters
(mass, first moment of mass, rotational inertia of each body). An adaptive law
needs them in the reference form of Slotine and Li (1987), Eq. (9),

.. math::

    M(q)\\,a_r + C(q, \\dot q)\\,v_r + G(q) = Y(q, \\dot q, v_r, a_r)\\,\\theta + \\tau_0 ,

where ``v_r`` and ``a_r`` are a reference velocity and acceleration (not the
robot's own), ``C`` is the Coriolis matrix built from the Christoffel symbols of
``M`` (so that ``dM/dt - 2 C`` is skew-symmetric), ``theta`` is the estimated
parameter set and ``tau_0`` the torque of the parameters that are not
estimated (zero when all are). :class:`RegressorDynamics` is that interface;
``twolink_pin`` implements it with Pinocchio's joint-torque regressor, for a
payload at the end effector or for every link's ten parameters.

References:
    J.-J. E. Slotine and W. Li, "On the adaptive control of robot
    manipulators", The International Journal of Robotics Research 6(3),
    49-59, 1987.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@runtime_checkable
class RegressorDynamics(Protocol):
    """Equations of motion linear in an estimated parameter vector ``theta``.

    Units: configurations [rad or m], velocities [rad/s], accelerations
    [rad/s^2], torques [N m]; parameters in SI units of their kind (mass [kg],
    first moment [kg m], rotational inertia [kg m^2]).
    """

    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        ...

    @property
    def nv(self) -> int:
        """Size of a velocity, acceleration and torque vector."""
        ...

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """One name per entry of ``theta`` (``"payload.mass"``, ``"elbow.m"``...)."""
        ...

    def nominal_parameters(self) -> Vector:
        """``theta`` of the model as loaded: the initial estimate, shape ``(p,)``."""
        ...

    def parameter_metric(self) -> Matrix:
        """Symmetric positive-definite ``P`` (shape ``(p, p)``) in which :meth:`project`
        is the nearest-point map: ``project(x) = argmin (y - x)^T P (y - x)`` over the
        physically consistent set. An adaptation gain ``Gamma = gamma P^-1`` makes
        the projected update non-expansive in ``theta~^T Gamma^-1 theta~``."""
        ...

    def project(self, theta: Vector) -> Vector:
        """The physically consistent parameter vector nearest to ``theta`` (in the
        metric of :meth:`parameter_metric`); ``theta`` itself when it is consistent."""
        ...

    def regressor(
        self, q: Vector, v: Vector, v_ref: Vector, a_ref: Vector
    ) -> tuple[Matrix, Vector]:
        """``(Y, tau_0)`` with ``Y theta + tau_0 = M(q) a_ref + C(q, v) v_ref + G(q)``.

        ``Y`` has shape ``(nv, p)`` [N m per parameter unit]; ``tau_0`` (shape
        ``(nv,)``, [N m]) is the torque of the parameters that are not estimated.
        """
        ...

    def difference(self, q0: Vector, q1: Vector) -> Vector:
        """Tangent vector ``dq`` (shape ``(nv,)``) such that ``q1 = q0 (+) dq``."""
        ...
