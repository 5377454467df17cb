"""studies/paths.py: one way to name, read and replace a numeric value of a scenario."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from twolink_pin.exceptions import ScenarioError
from twolink_pin.studies import paths
from twolink_pin.studies.controller_specs import LQSpec, MPCSpec
from twolink_pin.studies.scenario import ReferenceSection, Scenario, load_scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return Scenario(
        reference=ReferenceSection(q0=(-1.0, 1.0)),
        controllers=(MPCSpec(label="a.b", w0=(3.0, 4.0)), LQSpec(label="LQ")),
    )


def test_parse_splits_once_without_a_scenario():
    assert paths.parse("plant.noise.seed") == paths.Parsed(None, ("plant", "noise", "seed"), None)
    assert paths.parse("reference.q0[1]") == paths.Parsed(None, ("reference", "q0"), 1)
    assert paths.parse("controllers[1].R") == paths.Parsed(1, ("R",), None)
    assert paths.parse("controllers.a.b.w0[0]") == paths.Parsed("a.b", ("w0",), 0)


@pytest.mark.parametrize(
    ("path", "value"),
    [
        ("controllers.a.b.w0", (3.0, 4.0)),  # a label with a dot
        ("controllers.mpc.w0[1]", 4.0),  # by kind, one element
        ("controllers[1].R", None),
        ("reference.q0[0]", -1.0),
        ("plant.noise.rate", 1000.0),
        ("simulation.duration", 10.0),
    ],
)
def test_get_reads_every_form(scenario, path, value):
    assert paths.get(scenario, path) == value


def test_every_numeric_path_is_an_address_and_nothing_else(scenario):
    known = scenario.numeric_paths()
    for path in known:
        assert paths.address(scenario, path).path == path
    refused = ("plant.friction", "plant.urdf", "reference.kind", "robot.name",
               "controllers.a.b.label", "controllers[2].R", "controllers.pd.kp",
               "reference.target[0]", "reference.q0[2]", "plant.payload[0]", "nope.x")  # fmt: skip
    for path in refused:
        assert path not in known
        with pytest.raises(paths.PathError):
            paths.address(scenario, path)


def test_replace_rebuilds_along_the_path_and_checks_again(scenario):
    new = paths.replace(scenario, "controllers.mpc.w0[1]", 5)
    assert new.controllers[0].w0 == (3.0, 5.0) and isinstance(new.controllers[0].w0[1], float)
    assert scenario.controllers[0].w0 == (3.0, 4.0)  # frozen: the original is unchanged
    assert new.controllers[1] is scenario.controllers[1]
    assert paths.replace(scenario, "reference.q0[1]", 2).reference.q0 == (-1.0, 2.0)
    assert paths.replace(scenario, "plant.noise.seed", 7.0).plant.noise.seed == 7
    with pytest.raises(ScenarioError) as caught:
        paths.replace(scenario, "plant.friction.coulomb", -1.0)
    assert caught.value.key == "plant.friction.coulomb"
    with pytest.raises(ScenarioError) as caught:
        paths.replace(scenario, "controllers.LQ.R", math.inf)
    assert caught.value.key == "controllers[1].R"


def test_a_default_label_follows_the_tuning_unless_kept():
    s = Scenario(controllers=(MPCSpec(w0=2.0),))
    assert s.controllers[0].label == "MPC (w0 = 2, zeta = 0.9)"
    assert (
        paths.replace(s, "controllers.mpc.w0", 3.0).controllers[0].label.startswith("MPC (w0 = 3,")
    )
    kept = paths.replace(s, "controllers.mpc.w0", 3.0, keep_label=True)
    assert kept.controllers[0].label == "MPC (w0 = 2, zeta = 0.9)"


def test_canonical_names_the_controller_by_label(scenario):
    assert paths.canonical(scenario, "controllers[0].w0[1]") == "controllers.a.b.w0[1]"
    assert paths.canonical(scenario, "controllers.lq.R") == "controllers.LQ.R"
    assert paths.canonical(scenario, "plant.payload") == "plant.payload"
    with pytest.raises(paths.PathError) as caught:
        paths.canonical(scenario, "controllers.cmpc.dt")
    assert caught.value.controller


def test_scenario_replace_equals_paths_replace_and_names_the_file():
    s = load_scenario(EXAMPLES / "paper.toml")
    for path, value in (("controllers.MPC.w0", 4.0), ("plant.payload", 0.5)):
        assert s.replace(path, value) == paths.replace(s, path, value)
    with pytest.raises(ScenarioError, match=r"^paper\.toml: plant\.payload: expected a number"):
        s.replace("plant.payload", -1.0)


def test_the_sweep_report_reads_the_nominal_value_by_path():
    from twolink_pin.studies.sweep_report import nominal_value

    s = load_scenario(EXAMPLES / "paper.toml")
    assert nominal_value(s, "plant.payload") == 0.0
    assert nominal_value(s, "reference.q0[1]") == pytest.approx(math.pi / 2, abs=1e-15)
    assert nominal_value(s, "plant.gravity") is None  # not set: the robot's
    assert nominal_value(s, "plant.paylod") is None
