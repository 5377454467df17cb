"""A sweep row's scenario is the one the plain construction makes, with less rebuilding.

- :class:`~twolink_pin.studies.sweep_variants.Variants` gives every row the
  scenario :func:`variant` builds by setting its values one by one on the base
  restricted to its controller (valid, refused and combined values, one- and
  two-value rows, a value given as an integer).
- A spec of a stateless law makes its law once per object: the scenario's check,
  the run-cost bounds and the controller share it; a copy, a pickle and an equal
  spec made again carry no law of their own and compare equal.
"""

from __future__ import annotations

import pickle

import pytest

from twolink_pin.studies import paths
from twolink_pin.studies.controller_specs import LQSpec, MPCSpec, PDSpec
from twolink_pin.studies.grid import Grid
from twolink_pin.studies.scenario import Scenario, SimulationSection
from twolink_pin.studies.sweep_variants import Invalid, Variants, validate_values, variant


def base() -> Scenario:
    return Scenario(
        simulation=SimulationSection(duration=0.5),
        controllers=(MPCSpec(label="MPC", w0=3.5, zeta=0.9), LQSpec(label="LQ", R=1 / 150)),
    )


def plain(scenario: Scenario, row, values) -> Scenario | Invalid:
    """The row's scenario built the plain way: each value checked, then set in turn."""
    spec = next(s for s in scenario.controllers if s.label == row.controller)
    out = scenario.with_controllers((spec,))
    for key in row.values:
        path, raw = values[key][0], key[1]
        index = paths.controller_index(key[0], scenario.controllers)
        checked_on = scenario.with_controllers((scenario.controllers[index or 0],))
        try:
            typed = paths.get(paths.replace(checked_on, path, raw, keep_label=True), path)
        except Exception as error:  # noqa: BLE001 - refused: an invalid row
            return Invalid(str(error))
        out = paths.replace(out, path, typed, keep_label=True)
    return out


@pytest.mark.parametrize(
    "axes",
    [
        ["controllers.mpc.w0=1,2.5,-1,4"],  # one value a row, one refused
        ["controllers.mpc.w0=1,3", "controllers.mpc.zeta=0.5,0.9,1.2"],  # two, zeta 0.5 refused
        ["controllers.mpc.w0=2,3", "plant.payload=0,0.5"],  # a plant axis beside it
        ["controllers.LQ.R=1,2"],  # integers: read back as floats
    ],
)
def test_every_row_scenario_equals_the_plain_construction(axes):
    scenario = base()
    grid = Grid.parse(axes)
    values = validate_values(scenario, grid)
    variants = Variants(scenario, dict(values))
    for row in grid.plan(scenario):
        expected = plain(scenario, row, values)
        got = variants.variant(row)
        if isinstance(expected, Invalid):
            assert isinstance(got, Invalid), row
            continue
        assert got == expected, row
        assert got == variant(scenario, row, dict(values)), row


def test_a_one_value_row_is_the_scenario_its_value_was_checked_on():
    scenario = base()
    grid = Grid.parse(["controllers.mpc.w0=1.5,2.5"])
    variants = Variants(scenario, dict(validate_values(scenario, grid)))
    rows = [r for r in grid.plan(scenario) if r.controller == "MPC"]
    made = variants.variant(rows[0])
    assert made is variants.variant(rows[0])  # made once, then kept
    assert made.controllers[0].w0 == 1.5 and made.controllers[0].label == "MPC"


@pytest.mark.parametrize(
    "spec",
    [MPCSpec(label="m", w0=2.0, zeta=0.9), LQSpec(label="l", R=0.01), PDSpec(label="p", w0=2.0)],
)
def test_a_stateless_law_is_made_once_per_spec(spec):
    law = spec.outer_loop()
    assert law.stateless and spec.outer_loop() is law
    again = pickle.loads(pickle.dumps(spec))
    assert again == spec and "_law" not in vars(again)
    assert again.outer_loop() is not law
    assert again.outer_loop().linear_gains(2)[0].tolist() == law.linear_gains(2)[0].tolist()
