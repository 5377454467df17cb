"""The Pareto front of two quantities to minimize (peak torque against settling time).

A point ``i`` is **dominated** when another point ``j`` is at least as good on
both quantities and strictly better on one:
``x_j <= x_i and y_j <= y_i and (x_j < x_i or y_j < y_i)``. The front is the set
of points no other point dominates: for a torque budget, the fastest tuning
that respects it; for a settling time, the gentlest tuning that reaches it.

Ties: points with *equal* ``x`` and ``y`` do not dominate each other, so every
copy of a front point is on the front; of points with the same ``x``, only
those with the smallest ``y`` can be (and symmetrically in ``y``). Points where
either quantity is not finite (NaN for a failed run, ``inf`` for a run that
never settles) are never on the front.

The front is found in ``O(n log n)``: sort by ``(x, y)``, then keep a point when
its ``y`` is below every ``y`` seen before it, or equals the best one at the
same ``x`` (a duplicate of the point that set it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError


def pareto_front(x: ArrayLike, y: ArrayLike) -> NDArray[np.intp]:
    """Indices of the non-dominated points (minimizing ``x`` and ``y``), by increasing ``x``.

    Args:
        x, y: the two quantities, one value per point (same length).

    Returns:
        The indices into ``x``/``y`` of the points on the front, sorted by ``x``
        then ``y`` then index (so ``y`` decreases along the result, or stays
        equal over duplicates).
    """
    xs = np.asarray(x, dtype=float).reshape(-1)
    ys = np.asarray(y, dtype=float).reshape(-1)
    if xs.shape != ys.shape:
        raise ParameterError("pareto y", ys.size, f"as many values as x ({xs.size})")
    candidates = np.flatnonzero(np.isfinite(xs) & np.isfinite(ys))
    # lexsort sorts by the last key first: x, then y, then index (stable, deterministic).
    order = candidates[np.lexsort((candidates, ys[candidates], xs[candidates]))]
    front: list[int] = []
    best_y = np.inf
    best_x = np.nan
    for i in order.tolist():
        if ys[i] < best_y:
            best_y, best_x = ys[i], xs[i]
            front.append(i)
        elif ys[i] == best_y and xs[i] == best_x:
            front.append(i)  # an exact duplicate of the point that set best_y
    return np.asarray(front, dtype=np.intp)


def dominated_by_front(
    point: tuple[float, float],
    front_x: ArrayLike,
    front_y: ArrayLike,
    *,
    atol: tuple[float, float] = (0.0, 0.0),
) -> bool:
    """Whether ``point`` lies on or above the front (some front point is as good on both).

    ``atol`` loosens the comparison per quantity: a front point ``(fx, fy)``
    counts when ``fx <= px + atol[0]`` and ``fy <= py + atol[1]``.
    """
    fx = np.asarray(front_x, dtype=float)
    fy = np.asarray(front_y, dtype=float)
    px, py = point
    return bool(np.any((fx <= px + atol[0]) & (fy <= py + atol[1])))
