"""Proportional-derivative outer loop (Guechi et al., Eqs. 11-12)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .outer_loop import (
    MAX_DAMPING,
    W0_RANGE,
    LinearOuterLoop,
    _list,
    check_gains,
    positive_array,
    tuning_text,
)


class PD(LinearOuterLoop):
    """``v = a_d + kp (q_d - q) + kd (qd_d - qd)`` (Eq. 11).

    Args:
        kp: proportional gain ``k1`` [1/s^2], scalar or per joint, in
            ``[MIN_K1, MAX_K1]`` (:mod:`twolink_pin.controllers.outer_loop`).
        kd: derivative gain ``k2`` [1/s], scalar or per joint, in ``(0, MAX_K2]``.

    Attributes:
        zeta, w0: the damping and natural frequency [rad/s] it was made from
            (:meth:`from_natural_frequency`), else ``None``.
    """

    def __init__(self, kp: ArrayLike, kd: ArrayLike) -> None:
        super().__init__(kp, kd, names=("kp", "kd"))
        self.zeta: np.ndarray | None = None
        self.w0: np.ndarray | None = None

    @classmethod
    def from_natural_frequency(cls, w0: ArrayLike, zeta: ArrayLike = 1.0) -> PD:
        """Gains that place the poles of ``s^2 + 2 zeta w0 s + w0^2`` (Eq. 12).

        ``kp = w0^2``, ``kd = 2 zeta w0`` with ``w0`` [rad/s] and ``zeta`` [-].
        """
        w0 = positive_array("w0", w0, "rad/s", low=W0_RANGE[0], high=W0_RANGE[1])
        zeta = positive_array("zeta", zeta, "-", high=MAX_DAMPING)
        check_gains(w0**2, 2.0 * zeta * w0, "zeta, w0", [_list(zeta), _list(w0)])
        pd = cls(w0**2, 2.0 * zeta * w0)
        pd.zeta, pd.w0 = zeta, w0
        return pd

    @property
    def label(self) -> str:
        """``"PD (w0 = 3.5, ζ = 1)"`` or ``"PD (kp = 12.25, kd = 6.3)"``."""
        if self.w0 is not None and self.zeta is not None:
            return f"PD ({tuning_text(w0=self.w0, zeta=self.zeta)})"
        return f"PD ({tuning_text(kp=self.k1, kd=self.k2)})"

    @property
    def kp(self) -> np.ndarray:
        """Proportional gain [1/s^2]."""
        return self.k1

    @property
    def kd(self) -> np.ndarray:
        """Derivative gain [1/s]."""
        return self.k2
