"""studies/grid.py: --param ranges and lists, the [sweep] table, rows per controller, bad paths."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import pytest

from twolink_pin.exceptions import ParameterError
from twolink_pin.studies import paths
from twolink_pin.studies.controller_specs import LQSpec, MPCSpec
from twolink_pin.studies.grid import MAX_ROWS, Axis, Grid, parse_values
from twolink_pin.studies.scenario import Scenario


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return Scenario(controllers=(MPCSpec(label="fast", w0=3.5, zeta=0.9), LQSpec(label="LQ")))


def exact_range(start: str, stop: str, step: str) -> list[float]:
    """The values of start:stop:step by exact rational arithmetic, stop included if on the grid."""
    a, b, h = Fraction(start), Fraction(stop), Fraction(step)
    n = math.floor((b - a) / h) + 1
    return [float(a + k * h) for k in range(n)]


@pytest.mark.parametrize(
    "spec, start, stop, step",
    [
        ("1:8:0.25", "1", "8", "0.25"),
        ("0:1:0.1", "0", "1", "0.1"),  # 1.0 is reached although 10 x 0.1 != 1 in floats
        ("0:1:0.3", "0", "1", "0.3"),  # 1 is not on the grid: 0, 0.3, 0.6, 0.9
        ("5:1:-0.5", "5", "1", "-0.5"),
        ("-0.3:0.3:0.1", "-0.3", "0.3", "0.1"),  # 0 exactly, not 5.55e-17
        ("2:2:0.1", "2", "2", "0.1"),
    ],
)
def test_ranges_match_exact_arithmetic(spec, start, stop, step):
    values = parse_values(spec)
    assert list(values) == exact_range(start, stop, step)


def test_range_counts_and_ends():
    assert len(parse_values("1:8:0.25")) == 29
    assert parse_values("0:1:0.1")[-1] == 1.0
    assert parse_values("0:0.3:0.1") == (0.0, 0.1, 0.2, 0.3)
    assert 0.0 in parse_values("-0.3:0.3:0.1")


def test_whole_numbers_stay_integers():
    seeds = parse_values("1:50")
    assert seeds == tuple(range(1, 51))
    assert all(type(s) is int for s in seeds)
    assert all(type(v) is float for v in parse_values("1:2:0.5"))
    assert parse_values("1,2.0") == (1.0, 2.0)


def test_lists_and_fractions():
    assert parse_values("1, 1/100,1/150") == (1.0, 0.01, 1 / 150)
    assert parse_values("-1e-3") == (-0.001,)


@pytest.mark.parametrize(
    "spec, fragment",
    [
        ("1:2:0", "non-zero step"),
        ("2:1:0.5", "sign"),
        ("1:2:-1", "sign"),
        ("", "values"),
        ("1:2:3:4", "range"),
        ("a,b", "number"),
        ("1,1", "each value once"),
        ("1/0", "division by zero"),
    ],
)
def test_bad_values_are_refused(spec, fragment):
    with pytest.raises(ParameterError) as error:
        Axis.parse(f"plant.payload={spec}")
    assert fragment in str(error.value)


def test_axis_needs_path_and_equals():
    with pytest.raises(ParameterError, match="PATH=VALUES"):
        Axis.parse("plant.payload")
    with pytest.raises(ParameterError, match="at least one axis"):
        Grid(())


def test_sweep_table_flattens_nested_keys_and_reads_every_form():
    table = {
        "controllers": {"mpc": {"w0": "1:2:0.5"}},  # TOML's unquoted dotted key
        "controllers.mpc.zeta": [0.8, 0.9],
        "controllers.lq.R": ["1", "1/100"],
        "plant.payload": 0.5,
    }
    grid = Grid.from_table(table)
    assert grid.to_dict() == {
        "controllers.mpc.w0": [1.0, 1.5, 2.0],
        "controllers.mpc.zeta": [0.8, 0.9],
        "controllers.lq.R": [1.0, 0.01],
        "plant.payload": [0.5],
    }
    with pytest.raises(ParameterError, match="list of numbers"):
        Grid.from_table({"plant.payload": [True]})
    with pytest.raises(ParameterError, match="a number, a list"):
        Grid.from_table({"plant.payload": None})


def test_merged_replaces_same_path_and_keeps_order():
    table = Grid.parse(["plant.payload=0,1", "controllers.mpc.w0=1,2"])
    extra = Grid.parse(["controllers.mpc.w0=3", "plant.mass_scale=1,2"])
    merged = table.merged(extra)
    assert merged.to_dict() == {
        "plant.payload": [0.0, 1.0],
        "controllers.mpc.w0": [3.0],
        "plant.mass_scale": [1.0, 2.0],
    }


def test_controller_axes_multiply_only_their_controller(scenario):
    grid = Grid.parse([
        "controllers.mpc.w0=1:2:0.5",      # addresses "fast" by its kind
        "controllers.fast.zeta=0.8,0.9",   # and by its label
        "plant.payload=0,0.5",             # shared by both controllers
        "controllers[1].R=1,1/100",        # LQ by index
    ])  # fmt: skip
    rows = grid.plan(scenario)
    mpc = [r for r in rows if r.controller == "fast"]
    lq = [r for r in rows if r.controller == "LQ"]
    assert len(mpc) == 3 * 2 * 2 and len(lq) == 2 * 2
    assert [r.id for r in rows] == list(range(len(rows)))
    # Controllers in the scenario's order; within one, the product with the last axis fastest.
    expected = list(itertools.product([1.0, 1.5, 2.0], [0.8, 0.9], [0.0, 0.5]))
    assert [tuple(v for _, v in r.values) for r in mpc] == expected
    assert [r.value("controllers[1].R") for r in lq] == [1.0, 0.01, 1.0, 0.01]
    assert [r.value("plant.payload") for r in lq] == [0.0, 0.0, 0.5, 0.5]
    assert all(r.value("controllers.mpc.w0") is None for r in lq)
    # Deterministic: planning again gives the same rows.
    assert grid.plan(scenario) == rows


def test_a_controller_without_axes_runs_once_per_shared_combination(scenario):
    rows = Grid.parse(["controllers.mpc.w0=1:8:0.25"]).plan(scenario)
    assert sum(r.controller == "LQ" for r in rows) == 1
    assert sum(r.controller == "fast" for r in rows) == 29


def test_canonical_paths_name_the_controller_by_label(scenario):
    assert paths.canonical(scenario, "controllers.mpc.w0") == "controllers.fast.w0"
    assert paths.canonical(scenario, "controllers[1].R") == "controllers.LQ.R"
    assert paths.canonical(scenario, "plant.payload") == "plant.payload"
    with pytest.raises(ParameterError, match="each value once"):
        Grid.parse(["controllers.mpc.w0=1", "controllers.fast.w0=2"]).plan(scenario)


def test_unknown_path_lists_close_ones(scenario):
    with pytest.raises(ParameterError) as error:
        Grid.parse(["plant.paylod=0,1"]).plan(scenario)
    assert "plant.payload" in str(error.value)
    with pytest.raises(ParameterError) as error:
        Grid.parse(["controllers.mpc.w00=1"]).plan(scenario)
    assert "controllers.mpc.w0" in str(error.value)


def test_more_than_a_million_rows_needs_yes(scenario):
    grid = Grid.parse(["plant.payload=0:1000", "plant.mass_scale=1:1000"])  # 1001 x 1000 x 2
    with pytest.raises(ParameterError) as error:
        grid.plan(scenario)
    assert "2002000 rows" in str(error.value) and "--yes" in str(error.value)
    assert MAX_ROWS == 1_000_000
