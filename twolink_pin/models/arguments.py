"""The argument checks of a robot's public methods: sizes and numbers, named in the error.

A :class:`RobotModel <twolink_pin.models.robot_model.RobotModel>` method checks
each vector where it enters, once, with :meth:`ArgumentCheck.q` or
:meth:`ArgumentCheck.v` (one state) or :meth:`ArgumentCheck.rows` (``N``
states), then calls Pinocchio on the checked arrays. An argument that already
is a float vector of the right size (what the simulator passes) costs an
identity test and a shape comparison (about 0.2 us here); anything else (a
list, ints, another size) is converted or refused with a
:class:`~twolink_pin.exceptions.ParameterError` that names the argument, says
the size expected and the joints, and quotes what was given.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_FLOAT64 = np.dtype(np.float64)
_NDARRAY = np.ndarray
#: Arrays up to this many entries are quoted in full in an error; larger ones by shape.
QUOTED_ENTRIES: int = 12


class ArgumentCheck:
    """The expected sizes of one robot's vectors, and the words of its errors.

    Args:
        nq: size of a configuration vector.
        nv: size of a velocity, acceleration or torque vector.
        joint_names: the movable joints, named in the errors.
    """

    __slots__ = ("nq", "nv", "joint_names", "_q_shape", "_v_shape")

    def __init__(self, nq: int, nv: int, joint_names: Sequence[str]) -> None:
        self.nq, self.nv = int(nq), int(nv)
        self.joint_names = tuple(joint_names)
        self._q_shape, self._v_shape = (self.nq,), (self.nv,)

    def q(self, value: ArrayLike, name: str = "q") -> Vector:
        """``value`` as a configuration: a float vector of ``nq`` entries (:meth:`vector`)."""
        if value.__class__ is _NDARRAY and value.shape == self._q_shape:
            if value.dtype is _FLOAT64:  # type: ignore[union-attr]
                return value  # type: ignore[return-value]
        return self.vector(name, value, self.nq)

    def v(self, value: ArrayLike, name: str = "v") -> Vector:
        """``value`` as a velocity, acceleration or torque: ``nv`` floats (:meth:`vector`)."""
        if value.__class__ is _NDARRAY and value.shape == self._v_shape:
            if value.dtype is _FLOAT64:  # type: ignore[union-attr]
                return value  # type: ignore[return-value]
        return self.vector(name, value, self.nv)

    def vector(self, name: str, value: ArrayLike, size: int) -> Vector:
        """``value`` as a float vector of ``size`` entries, converted if it is not one.

        Raises:
            ParameterError: ``value`` is not numbers, or has another shape.
        """
        expected = self.expected_numbers(name, size)
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as error:
            raise ParameterError(name, value, expected) from error
        if arr.shape != (size,):
            shown = arr.tolist() if arr.size <= QUOTED_ENTRIES else f"an array of shape {arr.shape}"
            raise ParameterError(name, shown, expected + f", got shape {arr.shape}")
        return arr

    def rows(self, name: str, value: ArrayLike, size: int, n: int | None = None) -> Matrix:
        """``value`` as an ``(N, size)`` float array, one row per state (``N = n`` when given).

        Raises:
            ParameterError: ``value`` is not numbers, or has another shape.
        """
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as error:
            raise ParameterError(name, value, f"an (N, {size}) array of numbers") from error
        if arr.ndim != 2 or arr.shape[1] != size or (n is not None and arr.shape[0] != n):
            count = "N" if n is None else str(n)
            raise ParameterError(
                name,
                f"an array of shape {arr.shape}",
                f"shape ({count}, {size}): one row per state",
            )
        return arr

    def expected_numbers(self, name: str, size: int) -> str:
        """What a vector argument must hold, in words (for the error of a wrong size)."""
        names = ", ".join(self.joint_names)
        if size == self.nq and name.startswith("q") and self.nq != self.nv:
            return f"{size} configuration numbers ((cos, sin) for continuous joints; {names})"
        return f"{size} numbers, one per joint ({names})"

    def expected_values(self) -> str:
        """What :meth:`RobotModel.configuration` accepts, in words."""
        names = ", ".join(self.joint_names)
        text = f"{self.nv} values, one per joint (joints: {names})"
        if self.nq != self.nv:
            text += f", or {self.nq} configuration values (cos, sin for continuous joints)"
        return text


__all__ = ["ArgumentCheck", "QUOTED_ENTRIES"]
