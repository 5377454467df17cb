"""twolink_pin.studies.scenario: TOML scenario files into typed, validated dataclasses."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from twolink_pin.exceptions import ScenarioError
from twolink_pin.studies.controller_specs import CMPCSpec, LQSpec, MPCSpec, PDSpec
from twolink_pin.studies.scenario import Scenario, load_scenario, scenario_from_dict
from twolink_pin.studies.specs_robust import PIDSpec

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
MINIMAL = '[[controllers]]\nkind = "mpc"\n'


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path: Path, text: str) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text, "bad.toml"))
    return str(info.value)


def test_paper_file_loads_into_typed_sections():
    s = load_scenario(EXAMPLES / "paper.toml")
    assert s.robot.name == "two_link" and s.robot.gravity == 10.0
    assert s.reference.kind == "step"
    assert s.reference.q0 == pytest.approx((-math.pi / 2, math.pi / 2), abs=1e-15)
    assert [type(c) for c in s.controllers] == [MPCSpec, LQSpec, CMPCSpec, PIDSpec]
    assert s.controllers[1].R == pytest.approx(1 / 150, rel=1e-15)
    assert [c.label for c in s.controllers][:2] == ["MPC", "LQ"]
    assert s.controllers[2].v_weight == (0.006, 0.01) and s.controllers[2].horizon == 30


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_every_example_scenario_loads_and_round_trips(path):
    s = load_scenario(path)
    again = scenario_from_dict(s.to_dict(), source=s.source)
    assert again.to_dict() == s.to_dict()


def test_default_labels_follow_the_tuning():
    s = scenario_from_dict(
        {"controllers": [{"kind": "mpc", "w0": 2.0}, {"kind": "lq", "R": "1/100"}, {"kind": "pd"}]}
    )
    assert [c.label for c in s.controllers] == [
        "MPC (w0 = 2, zeta = 0.9)",
        "LQ (R = 1/100)",
        "PD (w0 = 3.5, zeta = 1)",
    ]
    assert s.replace("controllers.mpc.w0", 4.0).controllers[0].label == "MPC (w0 = 4, zeta = 0.9)"


def test_replace_by_dotted_path_validates_again():
    s = load_scenario(EXAMPLES / "paper.toml")
    assert s.replace("plant.payload", 0.5).plant.payload == 0.5
    assert s.replace("plant.noise.seed", 7).plant.noise.seed == 7
    assert s.replace("plant.friction.viscous", 0.1).plant.friction.viscous == 0.1
    assert s.replace("controllers.MPC.w0", 4.0).controllers[0].w0 == 4.0
    assert s.replace("controllers.lq.R", 0.01).controllers[1].R == 0.01
    assert s.replace("controllers[1].R", 0.02).controllers[1].R == 0.02
    assert s.replace("simulation.control_rate", 100).simulation.control_rate == 100.0
    assert s.plant.payload == 0.0  # frozen: the original is unchanged
    with pytest.raises(ScenarioError, match=r"controllers\[1\]\.R: expected a number > 0, got -1"):
        s.replace("controllers.lq.R", -1)


def test_replace_unknown_path_lists_close_ones():
    s = load_scenario(EXAMPLES / "paper.toml")
    with pytest.raises(ScenarioError, match="did you mean plant.payload"):
        s.replace("plant.paylod", 1.0)


def test_numeric_paths_cover_sections_and_controllers():
    paths = load_scenario(EXAMPLES / "paper.toml").numeric_paths()
    for expected in ("plant.payload", "plant.noise.seed", "controllers.mpc.w0", "controllers.LQ.R"):
        assert expected in paths


def test_relative_paths_start_at_the_scenario_file(tmp_path):
    (tmp_path / "sub").mkdir()
    urdf = EXAMPLES / "two_link_m2_1.5.urdf"
    (tmp_path / "sub" / "heavy.urdf").write_bytes(urdf.read_bytes())
    s = load_scenario(write(tmp_path / "sub", '[plant]\nurdf = "heavy.urdf"\n' + MINIMAL))
    assert s.plant.urdf == (tmp_path / "sub" / "heavy.urdf").resolve()


def test_scenario_built_in_python_needs_a_controller():
    with pytest.raises(ScenarioError, match="no controller"):
        Scenario()
    assert Scenario(controllers=(PDSpec(kp=1.0, kd=2.0),)).controllers[0].label.startswith("PD")


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ('[[controllers]]\nkind = "lq"\nR = -1\n', ["bad.toml: controllers[0].R", "> 0, got -1"]),
        ('[[controllers]]\nkind = "lq"\nR = "1/0"\n', ["controllers[0].R", "division by zero"]),
        ('[[controllers]]\nkind = "lq"\nR = "abc"\n', ["controllers[0].R", "expected a number"]),
        ('[[controllers]]\nkind = "mpc"\nzeta = 0.5\n', ["controllers[0].zeta", "sqrt(2)/2"]),
        ('[[controllers]]\nkind = "mcp"\n', ["controllers[0].kind", "did you mean 'mpc'"]),
        ('[[controllers]]\nlabel = "x"\n', ["controllers[0].kind", "missing"]),
        ('[[controllers]]\nkind = "mpc"\nw00 = 3\n', ["controllers[0].w00", "did you mean 'w0'"]),
        ('[[controllers]]\nkind = "mpc"\nh = 0.2\n', ["controllers[0].rho", "go together"]),
        ('[[controllers]]\nkind = "mpc"\nh = 0.2\nrho = 0.1\nw0 = 3\n', ["either h/rho or w0"]),
        ("[robot]\ngravity = 10\n", ["controllers", "no controller"]),
        ('[plant]\npaylod = 1\n' + MINIMAL, ["plant.paylod", "did you mean 'payload'"]),
        ("[plant]\npayload = -1\n" + MINIMAL, ["plant.payload", ">= 0, got -1"]),
        ("[plant]\nfriction = { viscous = -0.1 }\n" + MINIMAL, ["plant.friction.viscous", ">= 0"]),
        ("[plant]\nnoise = { q_std = -1 }\n" + MINIMAL, ["plant.noise.q_std", ">= 0"]),
        ("[plant]\nnoise = { seed = 1.5 }\n" + MINIMAL, ["plant.noise.seed", "whole number"]),
        ('[plant]\ntorque_limit = "max"\n' + MINIMAL, ["plant.torque_limit", '"urdf"']),
        ('[plant]\nurdf = "missing.urdf"\n' + MINIMAL, ["plant.urdf", "no such file", "missing.urdf"]),  # noqa: E501
        ("[robot]\ngravity = 1e300\n" + MINIMAL, ["robot.gravity", "<= 100"]),
        ('[robot]\nname = "ur5"\nurdf = "x.urdf"\n' + MINIMAL, ["robot.urdf"]),
        ('[reference]\nkind = "sine"\namplitude = 1\n' + MINIMAL, ["reference.frequency", "missing"]),  # noqa: E501
        ('[reference]\nkind = "step"\nvelocity = 1\n' + MINIMAL, ["reference.velocity", "step"]),
        ('[reference]\nkind = "circle"\n' + MINIMAL, ["reference.kind", "step, ramp, sine"]),
        ("[reference]\nq0 = 1\n" + MINIMAL, ["reference.q0", "list of numbers"]),
        ("[simulation]\nduration = 0\n" + MINIMAL, ["simulation.duration", "> 0"]),
        ('[simulation]\nduration = "long"\n' + MINIMAL, ["simulation.duration", "number"]),
        ("[simulaton]\n" + MINIMAL, ["simulaton", "did you mean 'simulation'"]),
        ('[[controllers]]\nkind = "pd"\nlabel = "a"\n[[controllers]]\nkind = "lq"\nlabel = "a"\n',
         ["controllers[1].label", "unique"]),
        ("controllers = 3\n", ["controllers", "[[controllers]]"]),
        ("[robot\n", ["bad.toml", "not valid TOML"]),
    ],
)  # fmt: skip
def test_bad_scenarios_name_file_key_and_expectation(tmp_path, text, fragments):
    message = error_of(tmp_path, text)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="not a file"):
        load_scenario(tmp_path)
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ScenarioError, match="not a text file"):
        load_scenario(binary)


def test_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + MINIMAL.encode())
    assert load_scenario(path).controllers[0].kind == "mpc"


@pytest.mark.parametrize(
    ("entry", "fragments"),
    [
        ("horizon = 0", ["controllers[0].horizon", ">= 1"]),
        ("horizon = 2.5", ["controllers[0].horizon", "whole number"]),
        ("dt = -0.01", ["controllers[0].dt", "> 0"]),
        ("a_weight = 0", ["controllers[0].a_weight", "> 0"]),
        ("tau_max = [100, -1]", ["controllers[0].tau_max[1]", "> 0"]),
        ('solver = "cvx"', ["controllers[0].solver", "proxsuite, osqp"]),
        ('terminal = "lqr"', ["controllers[0].terminal", "lq, none"]),
    ],
)
def test_bad_constrained_mpc_settings(tmp_path, entry, fragments):
    message = error_of(tmp_path, f'[[controllers]]\nkind = "cmpc"\n{entry}\n')
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_a_kind_unregistered_after_use_is_refused_again():
    """Checked specs are looked up, not trusted: a kind taken out of the registry is refused."""
    from dataclasses import dataclass
    from typing import ClassVar

    from twolink_pin.studies.controller_specs import register_kind, unregister_kind

    @dataclass(frozen=True)
    class ToySpec(PDSpec):
        kind: ClassVar[str] = "toy_unregistered"

    register_kind(ToySpec)
    try:
        made = Scenario(controllers=(ToySpec(label="toy", kp=1.0, kd=2.0),))
    finally:
        unregister_kind("toy_unregistered")
    with pytest.raises(ScenarioError, match=r"controllers\[0\]\.kind"):
        Scenario(controllers=made.controllers)
