"""The ``pid`` and ``lqi`` controller kinds: their tables, defaults, refusals and the law
they build."""

from __future__ import annotations

import numpy as np
import pytest
from twolink_pin.controllers import LQI, PID, IntegralComputedTorque

from twolink_pin.exceptions import ScenarioError
from twolink_pin.studies.controller_specs import CONTROLLER_KINDS
from twolink_pin.studies.fields import Where
from twolink_pin.studies.paper import paper_robot
from twolink_pin.studies.specs_robust import LQISpec, PIDSpec

WHERE = Where("test.toml", "controllers[0]")


@pytest.fixture(scope="module")
def arm():
    return paper_robot()


def test_both_kinds_are_registered():
    assert CONTROLLER_KINDS["pid"] is PIDSpec
    assert CONTROLLER_KINDS["lqi"] is LQISpec


def test_pid_defaults_are_a_triple_pole_at_the_papers_w0_under_the_urdf_limits(arm):
    spec = PIDSpec.from_table({"kind": "pid"}, WHERE)
    controller = spec.build(arm)
    assert isinstance(controller, IntegralComputedTorque)
    expected = PID.from_natural_frequency(3.5, 1.0, 1.0)
    np.testing.assert_array_equal(controller.outer_loop.gains(2), expected.gains(2))
    np.testing.assert_array_equal(controller.tau_max, arm.torque_limits)
    assert controller.settings.anti_windup == "clamping"
    assert spec.own_period() == ("dt", 1e-3)
    assert spec.default_label() == "PID (w0 = 3.5, zeta = 1)"


def test_pid_takes_explicit_gains_and_settings(arm):
    entry = {
        "kind": "pid", "kp": 20.0, "ki": [5.0, 6.0], "kd": 8.0, "tau_max": 50.0,
        "anti_windup": "none", "integral_band": 0.2, "dt": 0.002,
    }  # fmt: skip
    spec = PIDSpec.from_table(entry, WHERE)
    controller = spec.build(arm)
    np.testing.assert_array_equal(controller.outer_loop.gains(2)[1], [5.0, 6.0])
    assert controller.settings.as_dict() == {
        "tau_max": [50.0], "anti_windup": "none", "dt": 0.002, "integral_band": 0.2,
    }  # fmt: skip
    assert spec.default_label() == "PID (kp = 20, ki = [5, 6], kd = 8)"
    assert PIDSpec.from_table(spec.to_dict(), WHERE) == spec


def test_lqi_defaults_are_the_papers_R_with_the_scaled_integral_weight(arm):
    spec = LQISpec.from_table({"kind": "lqi"}, WHERE)
    outer = spec.build(arm).outer_loop
    expected = LQI(1.0 / 150.0)
    np.testing.assert_array_equal(outer.gains(2), expected.gains(2))
    assert spec.default_label() == "LQI (R = 1/150)"
    zero = LQISpec.from_table({"kind": "lqi", "R": "1/150", "qi": 0.0}, WHERE)
    assert zero.default_label() == "LQI (R = 1/150, qi = 0)"
    assert float(zero.build(arm).outer_loop.ki) == 0.0


@pytest.mark.parametrize(
    ("entry", "key", "message"),
    [
        ({"kind": "pid", "kp": 1.0, "kd": 2.0}, "ki", "go together"),
        ({"kind": "pid", "kp": 1.0, "ki": 1.0, "kd": 2.0, "w0": 3.0}, "kp", "not both"),
        ({"kind": "pid", "a": 0.0}, "a", "> 0"),
        ({"kind": "pid", "anti_windup": "back"}, "anti_windup", "clamping"),
        ({"kind": "pid", "integral_band": -1.0}, "integral_band", "> 0"),
        ({"kind": "pid", "dt": 0.0}, "dt", "> 0"),
        ({"kind": "pid", "zeat": 1.0}, "zeat", "did you mean 'zeta'"),
        ({"kind": "lqi", "qi": -1.0}, "qi", ">= 0"),
        ({"kind": "lqi", "R": 1e-20}, "R", "1e-16"),
        ({"kind": "lqi", "tau_max": 0.0}, "tau_max", "> 0"),
    ],
)
def test_refusals_name_the_key(entry, key, message):
    cls = CONTROLLER_KINDS[entry["kind"]]
    with pytest.raises(ScenarioError, match=message) as info:
        cls.from_table(entry, WHERE)
    assert info.value.key == f"controllers[0].{key}"
