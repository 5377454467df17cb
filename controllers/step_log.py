"""A record of one row of numbers per control step, kept in arrays that grow by doubling.

A sampled law that reports a signal at every control instant (the error
integral of :class:`~twolink_pin.controllers.integral_computed_torque.IntegralComputedTorque`,
the estimate of :class:`~twolink_pin.controllers.adaptive.AdaptiveComputedTorque`)
writes that row into preallocated memory, one slice assignment a step, instead
of making a Python float and a copied array each step: 10,000 steps make about
14 allocations in all.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Rows allocated before the first step.
INITIAL_ROWS: int = 1024


class StepLog:
    """Times [s] and rows of ``width`` values, appended once a control step.

    Args:
        width: values in a row.
    """

    def __init__(self, width: int) -> None:
        self.width = int(width)
        self.clear()

    def clear(self) -> None:
        """Forget every row (before a run)."""
        self._t = np.empty(INITIAL_ROWS)
        self._rows = np.empty((INITIAL_ROWS, self.width))
        self.count = 0

    def append(self, t: float, row: ArrayLike) -> None:
        """Add time ``t`` and ``row`` (a scalar fills the row)."""
        k = self.count
        if k == len(self._t):
            self._t = np.concatenate([self._t, np.empty(k)])
            self._rows = np.concatenate([self._rows, np.empty((k, self.width))])
        self._t[k] = t
        self._rows[k] = row
        self.count = k + 1

    @property
    def times(self) -> Vector:
        """The times recorded, a copy ``(count,)``."""
        return self._t[: self.count].copy()

    @property
    def rows(self) -> Matrix:
        """The rows recorded, a copy ``(count, width)``."""
        return self._rows[: self.count].copy()


__all__ = ["StepLog"]
