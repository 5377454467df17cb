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

written once, in :func:`linear_law`, and differs only in how ``k1`` [1/s^2] and
``k2`` [1/s] are chosen: directly
(:class:`~twolink_pin.controllers.pd.PD`), from the one-step predictive cost
(:class:`~twolink_pin.controllers.analytic_mpc.AnalyticMPC`, Eqs. 14-16) or from the
Riccati equation (:class:`~twolink_pin.controllers.lq_regulator.LQRegulator`, Eqs. 33-37).
For a constant reference ``de = -qd`` and ``a_d = 0``, which is Eq. (15)/(17).
The closed loop of each joint is then ``e'' + k2 e' + k1 e = 0`` (Eq. 19).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import DimensionError, InvalidParameterError

Vector = NDArray[np.float64]

#: Largest position gain ``k1`` [1/s^2]: a natural frequency of 1e4 rad/s (1.6 kHz),
#: beyond any actuator's bandwidth. The cost of integrating the closed loop grows
#: with its fastest pole, so these bounds also bound a simulation's time.
MAX_K1: float = 1e8
#: Smallest position gain ``k1`` [1/s^2]: a natural frequency of 1e-4 rad/s (17 h period).
MIN_K1: float = 1e-8
#: Largest velocity gain ``k2`` [1/s]: a closed-loop pole at about -2e4 rad/s
#: (critical damping at the largest natural frequency).
MAX_K2: float = 2e4
#: Accepted natural frequencies ``w0`` [rad/s] (``k1 = w0^2`` in [MIN_K1, MAX_K1]).
W0_RANGE: tuple[float, float] = (1e-4, 1e4)
#: Largest damping ratio ``zeta`` [-] accepted by the tunings.
MAX_DAMPING: float = 1e4
#: Relative slack of the range checks: a gain computed at a bound (``R = 1e16`` gives
#: ``k1 = 1e-8`` to rounding) is inside it.
RANGE_RTOL: float = 1e-9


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

    @property
    def label(self) -> str:
        """A short name for legends and replays (subclasses add their tuning)."""
        return type(self).__name__


class LinearOuterLoop(OuterLoop):
    """``v = a_d + k1 e + k2 de`` with per-joint gains (Eq. 11), through :func:`linear_law`.

    The class declares its law with :meth:`linear_gains`: a simulator may then
    evaluate ``v`` (and computed torque around it) without calling
    :meth:`synthetic_control`. A subclass that writes its own
    :meth:`synthetic_control` or :meth:`gains` is not declared linear (its
    :meth:`linear_gains` returns ``None``) unless it defines :meth:`linear_gains`
    itself.

    Args:
        k1: position gain [1/s^2], a scalar (all joints) or one value per joint.
        k2: velocity gain [1/s], a scalar or one value per joint.

    Raises:
        InvalidParameterError: a gain is not finite or not positive.
    """

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        own = vars(cls)
        if ("synthetic_control" in own or "gains" in own) and "linear_gains" not in own:
            cls.linear_gains = _not_declared_linear  # type: ignore[method-assign]

    def __init__(
        self, k1: ArrayLike, k2: ArrayLike, *, names: tuple[str, str] = ("k1", "k2")
    ) -> None:
        self.k1 = positive_array(names[0], k1, "1/s^2", low=MIN_K1, high=MAX_K1)
        self.k2 = positive_array(names[1], k2, "1/s", high=MAX_K2)
        self._gains: dict[int, tuple[Vector, Vector]] = {}

    @property
    def label(self) -> str:
        """A short name with the tuning, for legends: ``"k1 = 12.25, k2 = 6.3"``."""
        return f"{type(self).__name__} ({tuning_text(k1=self.k1, k2=self.k2)})"

    def gains(self, nv: int) -> tuple[Vector, Vector]:
        """``(k1, k2)`` broadcast to ``nv`` joints (error if a per-joint size differs)."""
        cached = self._gains.get(nv)
        if cached is None:
            cached = broadcast("k1", self.k1, nv), broadcast("k2", self.k2, nv)
            self._gains[nv] = cached
        return cached

    def linear_gains(self, nv: int) -> tuple[Vector, Vector] | None:
        """``(k1 [1/s^2], k2 [1/s])`` for ``nv`` joints when :meth:`synthetic_control` is
        exactly ``linear_law(k1, k2, e, de, a_d)`` and keeps no state, else ``None``.

        Raises:
            DimensionError: per-joint gains of another size than ``nv``.
        """
        return self.gains(nv) if self.stateless else None

    def synthetic_control(self, e: Vector, de: Vector, a_ref: Vector) -> Vector:
        k1, k2 = self.gains(e.shape[-1])
        return linear_law(k1, k2, e, de, a_ref)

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


def linear_law(
    k1: ArrayLike,
    k2: ArrayLike,
    e: ArrayLike,
    de: ArrayLike | None = None,
    a_ref: ArrayLike | None = None,
    qd: ArrayLike | None = None,
) -> Vector:
    """The outer law of every linear outer loop: ``v = a_d + k1 e + k2 de`` [rad/s^2] (Eq. 11).

    The one place where the law is written: the outer loops, the fused closed
    loop, the law at the output samples and the lock-step batch all call it, so
    they give the same numbers. Elementwise, on any shapes that broadcast (one
    state ``(nv,)``, samples ``(N, nv)``, a batch's columns ``(nv, B)``).

    Args:
        k1: position gain [1/s^2].
        k2: velocity gain [1/s].
        e: tangent-space error ``q_d (-) q`` [rad].
        de: velocity error ``qd_d - qd`` [rad/s].
        a_ref: reference acceleration ``a_d`` [rad/s^2]; ``None`` for ``a_d = 0``.
        qd: instead of ``de`` and ``a_ref``, for a constant reference
            (``qd_d = 0``, ``a_d = 0``): the joint velocity [rad/s], and then
            ``v = k1 e - k2 qd`` (Eqs. 15 and 17), which is ``0 + k1 e + k2 (0 - qd)``
            in floating point up to the sign of a zero.

    Returns:
        The synthetic control ``v`` [rad/s^2], evaluated as ``(a_d + k1 e) + k2 de``.

    A closed loop evaluated at every integrator stage passes all six arguments by
    position (``linear_law(k1, k2, e, None, None, qd)``): Python's call with
    keywords costs about as much as a fifth of the law's own arithmetic.
    """
    if qd is not None:
        return k1 * e - k2 * qd
    if a_ref is None:
        return k1 * e + k2 * de
    return a_ref + k1 * e + k2 * de


#: Most joints for which :func:`constant_law_in_floats` pays: its loop over joints costs
#: about as much as the four numpy calls of :func:`linear_law` on one state at 6-8 joints.
MAX_FLOAT_LAW_JOINTS: int = 6


def constant_law_in_floats(
    k1: Vector, k2: Vector, q_ref: Vector
) -> Callable[[Vector, Vector], Vector]:
    """``(q, qd) -> v = k1 (q_d - q) - k2 qd`` [rad/s^2] for one state of ordinary joints
    and a constant reference ``q_d``: :func:`linear_law` with ``qd``, in plain floats.

    Each joint's ``k1 (q_d - q) - k2 qd`` is the same correctly rounded operations in the
    same order as numpy's, so the values are those of ``linear_law(k1, k2, q_d - q,
    None, None, qd)`` to the bit; for a closed loop evaluated at every integrator stage
    of a few-joint arm, two ``tolist`` calls and float arithmetic cost less than four
    numpy calls on small vectors (see :data:`MAX_FLOAT_LAW_JOINTS`).

    Args:
        k1, k2: per-joint gains [1/s^2, 1/s], ``(nv,)``.
        q_ref: the constant reference [rad], ``(nv,)``.

    Returns:
        The law, which writes ``v`` into one array of its own and returns that array:
        the caller uses it before the next call (as an argument to inverse dynamics).
    """
    gains = list(zip(k1.tolist(), k2.tolist(), q_ref.tolist()))
    out = np.empty(len(gains))
    joints = list(enumerate(gains))

    def law(q: Vector, qd: Vector) -> Vector:
        e, w = q.tolist(), qd.tolist()
        for j, (a, b, r) in joints:
            out[j] = a * (r - e[j]) - b * w[j]
        return out

    return law


def _not_declared_linear(self: object, nv: int) -> None:
    """``linear_gains`` of a subclass (of :class:`LinearOuterLoop` or of
    ``ComputedTorque``) that writes its own law: not declared linear."""
    return None


def positive_array(
    name: str,
    value: ArrayLike,
    unit: str,
    *,
    allow_zero: bool = False,
    low: float | None = None,
    high: float | None = None,
) -> Vector:
    """A 0-d or 1-d float array of finite positive numbers, or :class:`InvalidParameterError`.

    With ``low``/``high`` the numbers must also lie in ``[low, high]``; the
    message then states that range (``finite numbers in [1e-08, 1e+08] [1/s^2]``).
    A single float (or an integer that a float holds exactly) that passes is checked
    with Python's float comparisons, the same IEEE comparisons as numpy's, without
    numpy's reductions (~30 us a call otherwise); anything else, and every refusal,
    takes the array checks.
    """
    if _passes_as_float(value, allow_zero, low, high):
        return np.asarray(value, dtype=float)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as error:
        raise InvalidParameterError(
            name, value, f"a number or a list of numbers [{unit}]"
        ) from error
    if arr.ndim > 1 or arr.size == 0:
        raise InvalidParameterError(name, value, f"a number or one number per joint [{unit}]")
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(arr) | ((arr < 0.0) if allow_zero else (arr <= 0.0))
        if low is not None:
            bad |= arr < low * (1.0 - RANGE_RTOL)
        if high is not None:
            bad |= arr > high * (1.0 + RANGE_RTOL)
    if np.any(bad):
        raise InvalidParameterError(
            name, value, f"finite numbers {_range(allow_zero, low, high)} [{unit}]"
        )
    return arr


def _passes_as_float(
    value: object, allow_zero: bool, low: float | None, high: float | None
) -> bool:
    """True when ``value`` is one float (or an exactly convertible int) that
    :func:`positive_array` accepts; False for anything it must look at as an array."""
    if isinstance(value, float):  # numpy's float64 scalars included
        x = float(value)
    elif type(value) is int and -(2**53) <= value <= 2**53:
        x = float(value)
    else:
        return False
    if not math.isfinite(x) or not (x >= 0.0 if allow_zero else x > 0.0):
        return False
    if low is not None and x < low * (1.0 - RANGE_RTOL):
        return False
    return high is None or x <= high * (1.0 + RANGE_RTOL)


def _range(allow_zero: bool, low: float | None, high: float | None) -> str:
    if low is None and high is None:
        return ">= 0" if allow_zero else "> 0"
    left = f"[{low:g}" if low is not None else ("[0" if allow_zero else "(0")
    right = f"{high:g}]" if high is not None else "inf)"
    return f"in {left}, {right}"


def check_gains(k1: Vector, k2: Vector, names: str, values: object) -> None:
    """Raise :class:`InvalidParameterError` naming the tuning ``names`` when the gains it
    gives are outside ``[MIN_K1, MAX_K1]`` x ``(0, MAX_K2]``."""
    with np.errstate(all="ignore"):
        lo, hi = 1.0 - RANGE_RTOL, 1.0 + RANGE_RTOL
        k1_ok = np.all(np.isfinite(k1) & (k1 >= MIN_K1 * lo) & (k1 <= MAX_K1 * hi))
        k2_ok = np.all(np.isfinite(k2) & (k2 > 0.0) & (k2 <= MAX_K2 * hi))
    if k1_ok and k2_ok:
        return
    raise InvalidParameterError(
        names,
        values,
        f"a tuning whose gains are in range: it gives k1 = {_text(k1)} 1/s^2 and "
        f"k2 = {_text(k2)} 1/s, but k1 must be in [{MIN_K1:g}, {MAX_K1:g}] "
        f"(natural frequency {W0_RANGE[0]:g}..{W0_RANGE[1]:g} rad/s) and k2 in (0, {MAX_K2:g}]",
    )


def tuning_text(**values: ArrayLike) -> str:
    """``w0 = 3.5, ζ = 0.9`` from ``w0=3.5, zeta=0.9`` (per-joint values as lists)."""
    symbols = {"zeta": "ζ", "rho": "ρ"}
    return ", ".join(f"{symbols.get(k, k)} = {_text(v)}" for k, v in values.items())


def _text(value: ArrayLike) -> str:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size > 1 and np.all(arr == arr[0]):
        arr = arr[:1]
    parts = [f"{x:.4g}" for x in arr]
    return parts[0] if len(parts) == 1 else "[" + ", ".join(parts) + "]"


def broadcast(name: str, arr: Vector, nv: int) -> Vector:
    """Broadcast a scalar or per-joint array to ``nv`` joints."""
    if arr.ndim == 0 or arr.size == 1:
        return np.full(nv, float(arr.reshape(-1)[0]))
    if arr.size != nv:
        raise DimensionError(name, arr.size, nv)
    return arr


def _list(arr: Vector) -> list[float] | float:
    return arr.tolist() if arr.ndim else float(arr)
