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
from .outer_loop import (
    MAX_DAMPING,
    W0_RANGE,
    LinearOuterLoop,
    _list,
    check_gains,
    positive_array,
    tuning_text,
)

Vector = NDArray[np.float64]

#: Smallest damping for which the tuning of Eqs. (22)-(26) has a real horizon.
MIN_DAMPING: float = float(np.sqrt(2.0) / 2.0)
#: Accepted horizons ``h`` [s] and velocity-error weights ``rho`` [s^2]; the gains
#: they give must also be in the ranges of :mod:`twolink_pin.controllers.outer_loop`.
H_RANGE: tuple[float, float] = (1e-6, 1e4)
RHO_RANGE: tuple[float, float] = (1e-12, 1e8)


def mpc_gains(h: ArrayLike, rho: ArrayLike) -> tuple[Vector, Vector]:
    """``(k1 [1/s^2], k2 [1/s])`` of Eq. (16) for horizon ``h`` [s] and weight ``rho`` [s^2].

    Raises:
        InvalidParameterError: ``h`` outside :data:`H_RANGE`, ``rho`` outside
            :data:`RHO_RANGE`, or gains outside the accepted ranges (named ``"h, rho"``).
    """
    h_arr = positive_array("h", h, "s", low=H_RANGE[0], high=H_RANGE[1])
    rho_arr = positive_array("rho", rho, "s^2", low=RHO_RANGE[0], high=RHO_RANGE[1])
    k1 = 2.0 / (h_arr**2 + 4.0 * rho_arr)
    k2 = (2.0 * h_arr**2 + 4.0 * rho_arr) / (h_arr**3 + 4.0 * rho_arr * h_arr)
    check_gains(k1, k2, "h, rho", [_list(h_arr), _list(rho_arr)])
    return k1, k2


def mpc_tuning(zeta: ArrayLike, w0: ArrayLike) -> tuple[Vector, Vector]:
    """``(h [s], rho [s^2])`` from damping ``zeta`` and natural frequency ``w0`` (Eqs. 22-26).

    ``lambda = w0 h`` is the smaller root ``2 zeta - sqrt(4 zeta^2 - 2)``,
    computed as ``2 / (2 zeta + sqrt(4 zeta^2 - 2))`` (the same number, without
    the cancellation of the difference for large ``zeta``).

    Raises:
        InvalidParameterError: ``zeta`` not in ``(sqrt(2)/2, MAX_DAMPING]`` (no
            real horizon, or ``rho = 0``), ``w0`` outside ``W0_RANGE``, or a
            closed loop ``k1 = w0^2``, ``k2 = 2 zeta w0`` outside the gain ranges.
    """
    zeta = positive_array("zeta", zeta, "-")
    w0 = positive_array("w0", w0, "rad/s", low=W0_RANGE[0], high=W0_RANGE[1])
    if np.any(zeta <= MIN_DAMPING) or np.any(zeta > MAX_DAMPING):
        raise InvalidParameterError(
            "zeta",
            _list(zeta),
            f"numbers in (sqrt(2)/2 = {MIN_DAMPING:.6f}, {MAX_DAMPING:g}] "
            "(Eqs. 26-28 need 4 zeta^2 > 2)",
        )
    check_gains(w0**2, 2.0 * zeta * w0, "zeta, w0", [_list(zeta), _list(w0)])
    lam = 2.0 / (2.0 * zeta + np.sqrt(4.0 * zeta**2 - 2.0))
    h = lam / w0
    rho = (2.0 - lam**2) / (4.0 * w0**2)
    return h, rho


class AnalyticMPC(LinearOuterLoop):
    """One-step predictive outer loop, ``v = k1 (q_d - q) - k2 qd`` (Eqs. 15-18).

    With a moving reference the law is ``v = a_d + k1 e + k2 de`` (the
    feed-forward generalization of Eq. 17).

    Args:
        h: prediction horizon [s], scalar or per joint, in :data:`H_RANGE`.
        rho: weight of the predicted velocity error [s^2], scalar or per joint,
            in :data:`RHO_RANGE`.

    Attributes:
        zeta, w0: the damping and natural frequency [rad/s] it was tuned for
            (:meth:`from_damping`), else ``None``.
    """

    def __init__(self, h: ArrayLike, rho: ArrayLike) -> None:
        k1, k2 = mpc_gains(h, rho)
        super().__init__(k1, k2)
        self.h = positive_array("h", h, "s")
        self.rho = positive_array("rho", rho, "s^2")
        self.zeta: Vector | None = None
        self.w0: Vector | None = None

    @classmethod
    def from_damping(cls, zeta: ArrayLike, w0: ArrayLike) -> AnalyticMPC:
        """The controller tuned for damping ``zeta`` and natural frequency ``w0`` [rad/s]."""
        h, rho = mpc_tuning(zeta, w0)
        try:
            mpc = cls(h, rho)
        except InvalidParameterError as error:  # e.g. zeta so close to sqrt(2)/2 that rho = 0
            raise InvalidParameterError(
                "zeta, w0", [_list(np.asarray(zeta, float)), _list(np.asarray(w0, float))],
                f"a tuning with h and rho in range ({error})",
            ) from None  # fmt: skip
        mpc.zeta = np.asarray(zeta, dtype=float)
        mpc.w0 = np.asarray(w0, dtype=float)
        return mpc

    @property
    def label(self) -> str:
        """``"MPC (w0 = 3.5, ζ = 0.9)"``, or ``"MPC (h = 0.1961, ρ = 0.03122)"``."""
        if self.w0 is not None and self.zeta is not None:
            return f"MPC ({tuning_text(w0=self.w0, zeta=self.zeta)})"
        return f"MPC ({tuning_text(h=self.h, rho=self.rho)})"

    def describe(self) -> dict:
        return {**super().describe(), "h": _list(self.h), "rho": _list(self.rho)}
