"""The analytic one-step "MPC" outer loop of Guechi et al., Section 3.2.

Over a horizon ``h`` the synthetic control is held constant and the double
integrator predicts (Eq. 13)

    qd(t+h) = qd(t) + v h,   q(t+h) = q(t) + qd(t) h + v h^2 / 2 .

Minimizing ``J = e(t+h)^2 + rho de(t+h)^2`` (Eq. 14) over ``v`` gives the PD law
(Eqs. 15-17)

    v = k1 (q_d - q) - k2 qd,   k1 = 2 / (h^2 + 4 rho),
    k2 = (2 h^2 + 4 rho) / (h^3 + 4 rho h) .

Matching the closed loop ``k1 / (s^2 + k2 s + k1)`` (Eq. 19) to a second-order
system with damping ``zeta`` and natural frequency ``w0`` gives (Eqs. 22-26)

    lambda = w0 h = 2 zeta - sqrt(4 zeta^2 - 2)  (the smaller root),
    rho = (2 - lambda^2) / (4 w0^2),

real only for ``zeta >= sqrt(2)/2``, with ``rho > 0`` only for ``zeta > sqrt(2)/2``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidParameterError
from .outer_loop import LinearOuterLoop, _list, positive_array

Vector = NDArray[np.float64]

#: Smallest damping for which the tuning of Eqs. (22)-(26) has a real horizon.
MIN_DAMPING: float = float(np.sqrt(2.0) / 2.0)


def mpc_gains(h: ArrayLike, rho: ArrayLike) -> tuple[Vector, Vector]:
    """``(k1 [1/s^2], k2 [1/s])`` of Eq. (16) for horizon ``h`` [s] and weight ``rho`` [s^2]."""
    h = positive_array("h", h, "s")
    rho = positive_array("rho", rho, "s^2")
    k1 = 2.0 / (h**2 + 4.0 * rho)
    k2 = (2.0 * h**2 + 4.0 * rho) / (h**3 + 4.0 * rho * h)
    return k1, k2


def mpc_tuning(zeta: ArrayLike, w0: ArrayLike) -> tuple[Vector, Vector]:
    """``(h [s], rho [s^2])`` from damping ``zeta`` and natural frequency ``w0`` (Eqs. 22-26).

    Raises:
        InvalidParameterError: ``zeta <= sqrt(2)/2`` (no real horizon, or
            ``rho = 0``) or ``w0 <= 0``.
    """
    zeta = positive_array("zeta", zeta, "-")
    w0 = positive_array("w0", w0, "rad/s")
    if np.any(zeta <= MIN_DAMPING):
        raise InvalidParameterError(
            "zeta", _list(zeta), f"> sqrt(2)/2 = {MIN_DAMPING:.6f} (Eqs. 26-28 need 4 zeta^2 > 2)"
        )
    lam = 2.0 * zeta - np.sqrt(4.0 * zeta**2 - 2.0)
    h = lam / w0
    rho = (2.0 - lam**2) / (4.0 * w0**2)
    return h, rho


class AnalyticMPC(LinearOuterLoop):
    """One-step predictive outer loop, ``v = k1 (q_d - q) - k2 qd`` (Eqs. 15-18).

    With a moving reference the law is ``v = a_d + k1 e + k2 de`` (the
    feed-forward generalization of Eq. 17).

    Args:
        h: prediction horizon [s], scalar or per joint.
        rho: weight of the predicted velocity error [s^2], scalar or per joint.
    """

    def __init__(self, h: ArrayLike, rho: ArrayLike) -> None:
        k1, k2 = mpc_gains(h, rho)
        super().__init__(k1, k2)
        self.h = positive_array("h", h, "s")
        self.rho = positive_array("rho", rho, "s^2")

    @classmethod
    def from_damping(cls, zeta: ArrayLike, w0: ArrayLike) -> AnalyticMPC:
        """The controller tuned for damping ``zeta`` and natural frequency ``w0`` [rad/s]."""
        h, rho = mpc_tuning(zeta, w0)
        return cls(h, rho)

    def describe(self) -> dict:
        return {**super().describe(), "h": _list(self.h), "rho": _list(self.rho)}
