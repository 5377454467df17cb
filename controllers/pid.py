"""PID outer loop: integral action on the feedback-linearized joints.

Under computed torque (Guechi et al., Eq. 8) each joint is a double integrator
``qdd = v`` (Eq. 10). The paper's laws (Eqs. 11, 17, 37) are PD laws, so a
plant whose masses differ from the model stops short of its target. Adding
the integral of the error ``z = int e dt`` [rad s] gives

.. math::

    v = a_d + k_p e + k_i z + k_d \\dot e ,

and, for a constant reference, the closed loop of each joint
``e''' + k_d e'' + k_p e' + k_i e = 0``. The default tuning places its poles
at the roots of

.. math::

    (s + a w_0) (s^2 + 2 \\zeta w_0 s + w_0^2) ,

the paper's second-order pair (Eq. 12) and a real integral pole ``-a w0``:
``k_d = (2 zeta + a) w0``, ``k_p = (1 + 2 zeta a) w0^2``, ``k_i = a w0^3``.
The default ``a = 1`` puts the integral pole at the pair's natural frequency
(with ``zeta = 1``: a triple pole at ``-w0``), so the integral removes a
constant acceleration error as fast as the loop settles. A constant
acceleration error ``d`` (``qdd = v + d``: the plant's masses or a payload the
model does not know) leaves no steady-state error.

The integral is controller state. It is advanced once per control period
(forward Euler, ``z_{k+1} = z_k + (t_{k+1} - t_k) e_k``), so the law runs
sampled with a zero-order hold (:class:`IntegralComputedTorque`), never inside
integrator stages. Anti-windup is documented there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidParameterError
from .outer_loop import (
    MAX_DAMPING,
    MAX_K1,
    RANGE_RTOL,
    W0_RANGE,
    OuterLoop,
    _list,
    broadcast,
    check_gains,
    positive_array,
    tuning_text,
)

Vector = NDArray[np.float64]

#: Default ratio ``a`` of the integral pole to ``w0``: ``(s + w0)(s^2 + 2 zeta w0 s + w0^2)``.
DEFAULT_INTEGRAL_RATIO: float = 1.0
#: Accepted integral-pole ratios ``a`` [-].
INTEGRAL_RATIO_RANGE: tuple[float, float] = (1e-3, 1e3)
#: Largest integral gain ``k_i`` [1/s^3]: ``w0^3`` at the largest natural frequency
#: (``MAX_K1^(3/2)``).
MAX_KI: float = MAX_K1**1.5


class PID(OuterLoop):
    """``v = a_d + kp e + ki z + kd de`` with the error integral ``z`` as state.

    Args:
        kp: proportional gain [1/s^2], scalar or per joint, in ``[MIN_K1, MAX_K1]``.
        ki: integral gain [1/s^3], scalar or per joint, in ``[0, MAX_KI]`` (0: a PD law).
        kd: derivative gain [1/s], scalar or per joint, in ``(0, MAX_K2]``.

    Attributes:
        integral: the error integral ``z`` [rad s], one per joint (empty before
            the first :meth:`accumulate`).
        w0, zeta, a: the tuning the gains came from (:meth:`from_natural_frequency`),
            else ``None``.
    """

    stateless = False

    def __init__(self, kp: ArrayLike, ki: ArrayLike, kd: ArrayLike) -> None:
        kp_arr = positive_array("kp", kp, "1/s^2")
        kd_arr = positive_array("kd", kd, "1/s")
        check_gains(kp_arr, kd_arr, "kp, kd", [_list(kp_arr), _list(kd_arr)])
        self.kp, self.kd = kp_arr, kd_arr
        self.ki = positive_array("ki", ki, "1/s^3", allow_zero=True, high=MAX_KI)
        self.w0: Vector | None = None
        self.zeta: Vector | None = None
        self.a: Vector | None = None
        self._gains: dict[int, tuple[Vector, Vector, Vector]] = {}
        self.integral: Vector = np.zeros(0)

    @classmethod
    def from_natural_frequency(
        cls, w0: ArrayLike, zeta: ArrayLike = 1.0, a: ArrayLike = DEFAULT_INTEGRAL_RATIO
    ) -> PID:
        """Gains whose closed loop has the poles of ``(s + a w0)(s^2 + 2 zeta w0 s + w0^2)``.

        Args:
            w0: natural frequency [rad/s] of the second-order pair, in :data:`W0_RANGE`.
            zeta: its damping [-] (> 0).
            a: the integral pole ``-a w0`` as a multiple of ``w0`` [-], in
                :data:`INTEGRAL_RATIO_RANGE`.
        """
        w0 = positive_array("w0", w0, "rad/s", low=W0_RANGE[0], high=W0_RANGE[1])
        zeta = positive_array("zeta", zeta, "-", high=MAX_DAMPING)
        a = positive_array("a", a, "-", low=INTEGRAL_RATIO_RANGE[0], high=INTEGRAL_RATIO_RANGE[1])
        kp, ki, kd = pid_gains(w0, zeta, a)
        if np.any(ki > MAX_KI * (1.0 + RANGE_RTOL)):
            raise InvalidParameterError(
                "w0, a", [_list(w0), _list(a)], f"a tuning with ki = a w0^3 <= {MAX_KI:g} 1/s^3"
            )
        check_gains(kp, kd, "w0, zeta, a", [_list(w0), _list(zeta), _list(a)])
        pid = cls(kp, ki, kd)
        pid.w0, pid.zeta, pid.a = w0, zeta, a
        return pid

    def gains(self, nv: int) -> tuple[Vector, Vector, Vector]:
        """``(kp, ki, kd)`` broadcast to ``nv`` joints (error if a per-joint size differs)."""
        cached = self._gains.get(nv)
        if cached is None:
            cached = (
                broadcast("kp", self.kp, nv),
                broadcast("ki", self.ki, nv),
                broadcast("kd", self.kd, nv),
            )
            self._gains[nv] = cached
        return cached

    def reset(self) -> None:
        """Zero the integral (before a run)."""
        self.integral = np.zeros(0)

    def synthetic_control(self, e: Vector, de: Vector, a_ref: Vector) -> Vector:
        """``v = a_d + kp e + ki z + kd de`` [rad/s^2] with the current integral ``z``.

        Pure: it reads the integral, it does not advance it (:meth:`accumulate` does).
        """
        kp, ki, kd = self.gains(e.shape[-1])
        z = self.integral if self.integral.size else 0.0
        return a_ref + kp * e + ki * z + kd * de

    def accumulate(self, e: Vector, dt: float, hold: NDArray[np.bool_] | None = None) -> None:
        """Advance the integral by ``dt`` [s] with the error ``e`` [rad] held over it.

        ``hold``: joints whose integral stays as it is (anti-windup).
        """
        step = np.asarray(e, dtype=float) * float(dt)
        if hold is not None:
            step = np.where(hold, 0.0, step)
        self.integral = step if not self.integral.size else self.integral + step

    @property
    def label(self) -> str:
        """``"PID (w0 = 3.5, ζ = 1, a = 1)"`` or ``"PID (kp = .., ki = .., kd = ..)"``."""
        if self.w0 is not None:
            return f"PID ({tuning_text(w0=self.w0, zeta=self.zeta, a=self.a)})"
        return f"PID ({tuning_text(kp=self.kp, ki=self.ki, kd=self.kd)})"

    def describe(self) -> dict:
        out = {
            "name": type(self).__name__,
            "kp": _list(self.kp),
            "ki": _list(self.ki),
            "kd": _list(self.kd),
        }
        if self.w0 is not None:
            out.update(w0=_list(self.w0), zeta=_list(self.zeta), a=_list(self.a))
        return out


def pid_gains(w0: ArrayLike, zeta: ArrayLike, a: ArrayLike) -> tuple[Vector, Vector, Vector]:
    """``(kp, ki, kd)`` of ``(s + a w0)(s^2 + 2 zeta w0 s + w0^2) = s^3 + kd s^2 + kp s + ki``.

    ``kp = (1 + 2 zeta a) w0^2`` [1/s^2], ``ki = a w0^3`` [1/s^3],
    ``kd = (2 zeta + a) w0`` [1/s]. No range checks (see :meth:`PID.from_natural_frequency`).
    """
    w0, zeta, a = (np.asarray(x, dtype=float) for x in (w0, zeta, a))
    return (1.0 + 2.0 * zeta * a) * w0**2, a * w0**3, (2.0 * zeta + a) * w0
