"""Closed-form dynamics of the paper's two-link arm (point masses at the link tips).

Used as an independent check of what Pinocchio computes from the URDF.
Angles are measured from the upward vertical (Guechi et al., Eq. 1).

- Tip position (Eq. 1): ``x = L1 sin q1 + L2 sin(q1 + q2)``,
  height ``z = L1 cos q1 + L2 cos(q1 + q2)``.
- Inertia matrix (Eq. 6): ``D1 = (M1 + M2) L1^2 + M2 L2^2 + 2 M2 L1 L2 cos q2``,
  ``D2 = D3 = M2 L2^2 + M2 L1 L2 cos q2``, ``D4 = M2 L2^2``.
- Gravity (Eq. 6): ``G = [-(M1 + M2) g L1 sin q1 - M2 g L2 sin(q1 + q2),
  -M2 g L2 sin(q1 + q2)]``.
- Coriolis/centrifugal vector derived from the kinetic energy (Eq. 2) with the
  Euler-Lagrange equations (Eq. 5):
  ``C = [-M2 L1 L2 (2 qd1 qd2 + qd2^2) sin q2,  M2 L1 L2 qd1^2 sin q2]``.
  The vector *printed* in Eq. (6), ``[-M2 L1 L2 (2 qd1 qd2 + qd1^2) sin q2,
  -M2 L1 L2 qd1 qd2 sin q2]``, equals it only when ``qd2 = -qd1``
  (:func:`coriolis_as_printed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class PointMassParameters:
    """Masses [kg], lengths [m] and gravity [m/s^2] of the point-mass two-link arm.

    Defaults are the paper's simulation values (Section 5) with g = 10.
    """

    m1: float = 1.0
    m2: float = 1.0
    l1: float = 1.0
    l2: float = 1.0
    g: float = 10.0

    def __post_init__(self) -> None:
        for name in ("m1", "m2", "l1", "l2"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "a finite number > 0")
        if not (math.isfinite(self.g) and self.g >= 0):
            raise ParameterError("g", self.g, "a finite number >= 0 [m/s^2]")


def mass_matrix(q: ArrayLike, p: PointMassParameters = PointMassParameters()) -> Matrix:
    """``M(q)`` [kg m^2] of Eq. (6)."""
    c2 = math.cos(q[1])
    d2 = p.m2 * p.l2**2 + p.m2 * p.l1 * p.l2 * c2
    d1 = (p.m1 + p.m2) * p.l1**2 + p.m2 * p.l2**2 + 2.0 * p.m2 * p.l1 * p.l2 * c2
    return np.array([[d1, d2], [d2, p.m2 * p.l2**2]])


def gravity(q: ArrayLike, p: PointMassParameters = PointMassParameters()) -> Vector:
    """``G(q)`` [N m] of Eq. (6)."""
    s1, s12 = math.sin(q[0]), math.sin(q[0] + q[1])
    return np.array(
        [-(p.m1 + p.m2) * p.g * p.l1 * s1 - p.m2 * p.g * p.l2 * s12, -p.m2 * p.g * p.l2 * s12]
    )


def coriolis(q: ArrayLike, qd: ArrayLike, p: PointMassParameters = PointMassParameters()) -> Vector:
    """``C(q, qd)`` [N m] derived from the kinetic energy (Eq. 2)."""
    k = p.m2 * p.l1 * p.l2 * math.sin(q[1])
    return np.array([-k * (2.0 * qd[0] * qd[1] + qd[1] ** 2), k * qd[0] ** 2])


def coriolis_as_printed(
    q: ArrayLike, qd: ArrayLike, p: PointMassParameters = PointMassParameters()
) -> Vector:
    """The Coriolis vector exactly as printed in Eq. (6) (wrong unless ``qd2 = -qd1``)."""
    k = p.m2 * p.l1 * p.l2 * math.sin(q[1])
    return np.array([-k * (2.0 * qd[0] * qd[1] + qd[0] ** 2), -k * qd[0] * qd[1]])


def kinetic_energy(
    q: ArrayLike, qd: ArrayLike, p: PointMassParameters = PointMassParameters()
) -> float:
    """Kinetic energy [J], ``1/2 qd^T M(q) qd`` (Eq. 2)."""
    qd = np.asarray(qd, dtype=float)
    return float(0.5 * qd @ mass_matrix(q, p) @ qd)


def potential_energy(q: ArrayLike, p: PointMassParameters = PointMassParameters()) -> float:
    """Potential energy [J] (Eq. 3)."""
    h1 = p.l1 * math.cos(q[0])
    return float(p.m1 * p.g * h1 + p.m2 * p.g * (h1 + p.l2 * math.cos(q[0] + q[1])))


def tip_position(q: ArrayLike, p: PointMassParameters = PointMassParameters()) -> Vector:
    """Tip position ``(x, z)`` [m] in the vertical plane (Eq. 1)."""
    return np.array(
        [
            p.l1 * math.sin(q[0]) + p.l2 * math.sin(q[0] + q[1]),
            p.l1 * math.cos(q[0]) + p.l2 * math.cos(q[0] + q[1]),
        ]
    )
