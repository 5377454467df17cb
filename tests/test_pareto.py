"""studies/pareto.py and SweepResult.pareto: the front against a brute-force definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twolink_pin.studies.grid import Grid, GridRow
from twolink_pin.studies.pareto import dominated_by_front, pareto_front
from twolink_pin.studies.sweep_results import SweepResult, SweepRow


def brute_force_front(x, y) -> list[int]:
    """Indices of the points that no other point dominates (the definition, O(n^2))."""
    out = []
    for i in range(len(x)):
        if not (math.isfinite(x[i]) and math.isfinite(y[i])):
            continue
        dominated = any(
            x[j] <= x[i] and y[j] <= y[i] and (x[j] < x[i] or y[j] < y[i])
            for j in range(len(x))
            if j != i and math.isfinite(x[j]) and math.isfinite(y[j])
        )
        if not dominated:
            out.append(i)
    return out


@pytest.mark.parametrize("seed", range(20))
def test_front_equals_the_definition_on_random_tables_with_ties(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    # Small integers: many equal x, equal y and exact duplicates.
    x = rng.integers(0, 8, n).astype(float)
    y = rng.integers(0, 8, n).astype(float)
    x[rng.random(n) < 0.1] = np.nan
    y[rng.random(n) < 0.1] = np.inf
    front = pareto_front(x, y)
    assert sorted(front.tolist()) == brute_force_front(x, y)
    # Sorted by x, then y; y never increases along the front.
    assert np.all(np.diff(x[front]) >= 0)
    assert np.all(np.diff(y[front]) <= 0)


def test_handmade_table():
    #            0    1    2    3    4    5    6       7
    x = np.array([1.0, 2.0, 2.0, 3.0, 1.0, 4.0, np.nan, 0.5])
    y = np.array([5.0, 3.0, 4.0, 3.0, 5.0, 1.0, 0.0, np.inf])
    # 2 is dominated by 1 (same x, larger y), 3 by 1 (same y, larger x); 0 and 4 are
    # duplicates, both kept; 6 (NaN) and 7 (never settles) are never on the front.
    assert pareto_front(x, y).tolist() == [0, 4, 1, 5]


def test_degenerate_inputs():
    assert pareto_front([], []).tolist() == []
    assert pareto_front([np.nan], [1.0]).tolist() == []
    assert pareto_front([2.0], [3.0]).tolist() == [0]
    with pytest.raises(ValueError):
        pareto_front([1.0, 2.0], [1.0])


def test_dominated_by_front():
    fx, fy = [1.0, 2.0, 4.0], [5.0, 3.0, 1.0]
    assert dominated_by_front((2.0, 3.0), fx, fy)  # on the front
    assert dominated_by_front((3.0, 4.0), fx, fy)  # above it
    assert not dominated_by_front((1.5, 3.5), fx, fy)  # below it
    assert dominated_by_front((1.95, 3.0), fx, fy, atol=(0.1, 0.0))


def synthetic_result(points: dict[str, list[tuple[float, float]]]) -> SweepResult:
    """A SweepResult with the given (peak_torque, settling_time) per controller."""
    grid = Grid.parse(["plant.payload=0"])
    names = ("peak_torque", "settling_time")
    rows = []
    for label, pts in points.items():
        for x, y in pts:
            row = GridRow(len(rows), label, (("plant.payload", 0),))
            status = "ok" if math.isfinite(x) else "failed"
            rows.append(SweepRow(row.id, label, label.lower(), row.values,
                                 (("peak_torque", x), ("settling_time", y)), status))  # fmt: skip
    return SweepResult(grid, grid.paths, names, tuple(rows))


def test_sweep_result_fronts_per_controller():
    result = synthetic_result({
        "MPC": [(30.0, 4.0), (50.0, 2.0), (60.0, 2.5), (100.0, 1.0), (math.nan, math.nan)],
        "LQ": [(30.0, 5.0), (80.0, 2.0), (80.0, 2.0), (90.0, math.inf)],
    })  # fmt: skip
    fronts = result.pareto("peak_torque", "settling_time", by="controller")
    assert list(fronts) == ["MPC", "LQ"]
    assert [r.id for r in fronts["MPC"]] == [0, 1, 3]
    assert [r.id for r in fronts["LQ"]] == [5, 6, 7]
    everything = result.pareto(by=None)[""]
    assert [r.id for r in everything] == [0, 1, 3]  # LQ's points are all dominated by MPC's
