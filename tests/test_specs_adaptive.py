"""``kind = "adaptive"`` in scenario files: reading, defaults, the runner and the report."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from twolink_pin.exceptions import ScenarioError
from twolink_pin.models import robots
from twolink_pin.studies.controller_specs import CONTROLLER_KINDS
from twolink_pin.studies.fields import Where
from twolink_pin.studies.runner import run_scenario
from twolink_pin.studies.scenario import scenario_from_dict
from twolink_pin.studies.specs_adaptive import DEFAULT_LAMBDA, AdaptiveSpec


def _scenario(controller: dict, duration: float = 3.0, **simulation) -> dict:
    return {
        "robot": {"name": "two_link", "gravity": 10.0},
        "plant": {"payload": 0.5},
        "reference": {"q0": [-math.pi / 2, math.pi / 2], "target": [math.pi / 4, -math.pi / 4]},
        "simulation": {"duration": duration, **simulation},
        "controllers": [controller],
    }


def test_registered():
    assert CONTROLLER_KINDS["adaptive"] is AdaptiveSpec


def test_table_reads_every_key():
    entry = {
        "kind": "adaptive", "estimate": "inertia", "lam": [4.0, 5.0], "sliding_gain": 30.0,
        "gamma": 0.5, "dt": 0.002, "payload0": 0.1, "payload_max": 3.0,
    }  # fmt: skip
    spec = AdaptiveSpec.from_table(entry, Where("test.toml").child("controllers").child(0))
    assert spec.estimate == "inertia" and spec.lam == (4.0, 5.0) and spec.gamma == 0.5
    assert spec.own_period() == ("dt", 0.002)
    assert spec.to_dict() == entry


@pytest.mark.parametrize(
    ("entry", "key"),
    [
        ({"estimate": "mass"}, "estimate"),
        ({"lam": 0.0}, "lam"),
        ({"gamma": -1.0}, "gamma"),
        ({"payload0": 2.0, "payload_max": 1.0}, "payload0"),
        ({"kd": 3.0}, "kd"),
    ],
)
def test_table_errors_name_the_key(entry, key):
    where = Where("test.toml").child("controllers").child(0)
    with pytest.raises(ScenarioError, match=rf"controllers\[0\]\.{key}"):
        AdaptiveSpec.from_table({"kind": "adaptive", **entry}, where)


def test_default_sliding_gain_follows_the_mass_matrix():
    """``K_D = 2 Lambda M_ii(q_n)``: the paper's arm at q = 0 has M = [[5, 2], [2, 1]]."""
    arm = robots.load_robot("two_link", gravity=10.0)
    law = AdaptiveSpec().build(arm)
    np.testing.assert_allclose(law.kd, 2 * DEFAULT_LAMBDA * np.array([5.0, 1.0]), rtol=1e-8)
    assert law.settings.dt == 1e-3 and law.model.estimate == "payload"


def test_runner_samples_at_dt_and_reports_the_estimate():
    data = _scenario({"kind": "adaptive", "lam": 5.0, "dt": 0.002}, duration=2.0)
    comparison = run_scenario(scenario_from_dict(data))
    (run,) = comparison.runs
    assert run.ok
    doc = json.loads(json.dumps(run.to_dict()))
    stats = doc["controller"]["stats"]
    assert stats["updates"] == 999  # 1000 periods of 2 ms, the last one not integrated
    estimate = stats["estimate"]["payload.mass"]
    assert stats["initial"] == {"payload.mass": 0.0} and 0.3 < estimate < 0.7
    assert doc["kind"] == "adaptive" and doc["label"].startswith("Adaptive (payload")


def test_runner_uses_the_scenario_control_rate():
    data = _scenario({"kind": "adaptive"}, duration=0.5, control_rate=500.0)
    (run,) = run_scenario(scenario_from_dict(data)).runs
    assert run.ok and run.to_dict()["controller"]["stats"]["updates"] == 249


@pytest.mark.parametrize(
    ("entry", "simulation", "fragment"),
    [
        # 1e6 periods of the Panda's 70 inertial parameters: ~4.2 GB of estimate trajectory
        ({"estimate": "inertia"}, {"duration": 1000.0}, "GB"),
        # 1e6 periods of one parameter: ~620 s of closed loop
        ({}, {"duration": 10.0, "control_rate": 1e5}, "closed loop of at most"),
    ],
)
def test_runs_too_long_or_too_large_are_refused_before_building(entry, simulation, fragment):
    """The adaptive law records its estimate every period and costs ~0.6-2 ms a period:
    a run whose estimate trajectory or run time is out of bounds is refused up front,
    naming the controller's dt."""
    from twolink_pin.studies.runner import prepare
    from twolink_pin.studies.scenario import scenario_from_dict

    robot = {"name": "panda"} if entry.get("estimate") == "inertia" else {}
    scenario = scenario_from_dict(
        {"robot": robot, "simulation": simulation, "controllers": [{"kind": "adaptive", **entry}]}
    )
    with pytest.raises(ScenarioError) as caught:
        prepare(scenario)
    assert "controllers[0].dt" in str(caught.value) and fragment in str(caught.value)


def test_a_default_run_is_within_the_bounds():
    from twolink_pin.studies.specs_adaptive import MAX_ADAPTIVE_SECONDS, adaptive_step_seconds

    assert 10_000 * adaptive_step_seconds(1) < MAX_ADAPTIVE_SECONDS / 50  # 10 s at 1 kHz
