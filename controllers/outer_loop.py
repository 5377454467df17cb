"""Outer loops: the linear controllers of the feedback-linearized arm.

After computed torque (Guechi et al., Eq. 8) each joint is a double integrator
``qdd_i = v_i`` (Eqs. 9-10). An outer loop chooses the synthetic control ``v``
from the tangent-space error ``e = q_d (-) q`` [rad], the velocity error
``de = qd_d - qd`` [rad/s] and the reference acceleration ``a_d`` [rad/s^2].

Every outer loop of the paper is, in the end, the PD law of Eq. (11); with
the reference acceleration as a feed-forward term (the generalization of
Eqs. 11 and 17 to moving references) it reads

.. math::

    v = a_d + k_1 e + k_2 \\dot e ,

and differs only in how ``k1`` [1/s^2] and ``k2`` [1/s] are chosen: directly
(:class:`~controllers.pd.PD`), from the one-step predictive cost
(:class:`~controllers.analytic_mpc.AnalyticMPC`, Eqs. 14-16) or from the
Riccati equation (:class:`~controllers.lq_regulator.LQRegulator`, Eqs. 33-37).
For a constant reference ``de = -qd`` and ``a_d = 0``, which is Eq. (15)/(17).
The closed loop of each joint is then ``e'' + k2 e' + k1 e = 0`` (Eq. 19).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import DimensionError, InvalidParameterError

Vector = NDArray[np.float64]


class OuterLoop(ABC):
    """Synthetic control of the linearized robot: ``(e, de, a_d) -> v``.

    Attributes:
        stateless: True when :meth:`synthetic_control` keeps no memory.
    """

    stateless: bool = True

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget internal state, if any."""

    @abstractmethod
    def synthetic_control(self, e: Vector, de: Vector, a_ref: Vector) -> Vector:
        """Synthetic control ``v`` [rad/s^2]; arrays of shape ``(nv,)`` or ``(N, nv)``."""

    def describe(self) -> dict:
        """Parameters for reports (JSON-serializable)."""
        return {"name": type(self).__name__}


class LinearOuterLoop(OuterLoop):
    """``v = a_d + k1 e + k2 de`` with per-joint gains (Eq. 11).

    Args:
        k1: position gain [1/s^2], a scalar (all joints) or one value per joint.
        k2: velocity gain [1/s], a scalar or one value per joint.

    Raises:
        InvalidParameterError: a gain is not finite or not positive.
    """

    def __init__(self, k1: ArrayLike, k2: ArrayLike) -> None:
        self.k1 = positive_array("k1", k1, "1/s^2")
        self.k2 = positive_array("k2", k2, "1/s")
        self._gains: dict[int, tuple[Vector, Vector]] = {}

    def gains(self, nv: int) -> tuple[Vector, Vector]:
        """``(k1, k2)`` broadcast to ``nv`` joints (error if a per-joint size differs)."""
        cached = self._gains.get(nv)
        if cached is None:
            cached = broadcast("k1", self.k1, nv), broadcast("k2", self.k2, nv)
            self._gains[nv] = cached
        return cached

    def synthetic_control(self, e: Vector, de: Vector, a_ref: Vector) -> Vector:
        k1, k2 = self.gains(e.shape[-1])
        return a_ref + k1 * e + k2 * de

    @property
    def natural_frequency(self) -> Vector:
        """``w0 = sqrt(k1)`` [rad/s] of the closed loop (Eq. 12)."""
        return np.sqrt(self.k1)

    @property
    def damping(self) -> Vector:
        """``zeta = k2 / (2 sqrt(k1))`` of the closed loop (Eq. 12)."""
        return self.k2 / (2.0 * np.sqrt(self.k1))

    def describe(self) -> dict:
        return {"name": type(self).__name__, "k1": _list(self.k1), "k2": _list(self.k2)}


def positive_array(name: str, value: ArrayLike, unit: str, *, allow_zero: bool = False) -> Vector:
    """A 0-d or 1-d float array of finite positive numbers, or :class:`InvalidParameterError`."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidParameterError(
            name, value, f"a number or a list of numbers [{unit}]"
        ) from error
    if arr.ndim > 1 or arr.size == 0:
        raise InvalidParameterError(name, value, f"a number or one number per joint [{unit}]")
    bad = ~np.isfinite(arr) | ((arr < 0.0) if allow_zero else (arr <= 0.0))
    if np.any(bad):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidParameterError(name, value, f"finite numbers {bound} [{unit}]")
    return arr


def broadcast(name: str, arr: Vector, nv: int) -> Vector:
    """Broadcast a scalar or per-joint array to ``nv`` joints."""
    if arr.ndim == 0 or arr.size == 1:
        return np.full(nv, float(arr.reshape(-1)[0]))
    if arr.size != nv:
        raise DimensionError(name, arr.size, nv)
    return arr


def _list(arr: Vector) -> list[float] | float:
    return arr.tolist() if arr.ndim else float(arr)


def check_finite_positive(name: str, value: float, unit: str) -> float:
    """A finite scalar > 0 or :class:`InvalidParameterError`."""
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
        raise InvalidParameterError(name, value, f"a finite number > 0 [{unit}]")
    return float(value)
