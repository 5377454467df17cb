"""Proportional-derivative outer loop (Guechi et al., Eqs. 11-12)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .outer_loop import LinearOuterLoop, positive_array


class PD(LinearOuterLoop):
    """``v = a_d + kp (q_d - q) + kd (qd_d - qd)`` (Eq. 11).

    Args:
        kp: proportional gain ``k1`` [1/s^2], scalar or per joint.
        kd: derivative gain ``k2`` [1/s], scalar or per joint.
    """

    def __init__(self, kp: ArrayLike, kd: ArrayLike) -> None:
        super().__init__(kp, kd)

    @classmethod
    def from_natural_frequency(cls, w0: ArrayLike, zeta: ArrayLike = 1.0) -> PD:
        """Gains that place the poles of ``s^2 + 2 zeta w0 s + w0^2`` (Eq. 12).

        ``kp = w0^2``, ``kd = 2 zeta w0`` with ``w0`` [rad/s] and ``zeta`` [-].
        """
        w0 = positive_array("w0", w0, "rad/s")
        zeta = positive_array("zeta", zeta, "-")
        return cls(w0**2, 2.0 * zeta * w0)

    @property
    def kp(self) -> np.ndarray:
        """Proportional gain [1/s^2]."""
        return self.k1

    @property
    def kd(self) -> np.ndarray:
        """Derivative gain [1/s]."""
        return self.k2
