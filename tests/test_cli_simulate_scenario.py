"""``twolink-pin simulate``'s plant, reference and constrained-MPC flags: the scenario path."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _cli import assert_user_error, run

from twolink_pin.models.robots import robot_files
from twolink_pin.simulation.trajectory import Trajectory

PAPER = ("--gravity", "10")


def metrics_of(capsys, *argv) -> dict:
    status, out, err = run(capsys, "simulate", *argv, "--format", "json")
    assert status == 0, err
    return json.loads(out)["metrics"]


def test_flags_and_scenario_file_are_the_same_run(tmp_path, capsys):
    """simulate's flags become the scenario a file would give: identical metrics."""
    flags = metrics_of(
        capsys, *PAPER, "--payload", "0.3", "--friction-viscous", "0.2", "--noise-q-std", "1e-4",
        "--seed", "3", "--duration", "4", "--controller", "lq", "--R", "1/100",
    )  # fmt: skip
    scenario = tmp_path / "same.toml"
    scenario.write_text(
        "[robot]\ngravity = 10\n[plant]\npayload = 0.3\nfriction = { viscous = 0.2 }\n"
        "noise = { q_std = 1e-4, seed = 3 }\n[simulation]\nduration = 4\n"
        '[[controllers]]\nkind = "lq"\nR = "1/100"\n'
    )
    status, out, err = run(capsys, "compare", str(scenario), "--format", "json")
    assert status == 0, err
    from_file = json.loads(out)["runs"][0]["metrics"]
    for key in ("tau_min", "tau_max", "settling_time", "overshoot", "iae", "effort"):
        assert flags[key] == from_file[key], key


def test_plant_flags_change_the_plant_not_the_model(capsys):
    exact = metrics_of(capsys, *PAPER, "--duration", "6")
    heavy = metrics_of(capsys, *PAPER, "--duration", "6", "--payload", "0.5")
    # Without integral action the heavier plant stops short of the target.
    assert max(exact["max_error"]) == pytest.approx(np.pi, abs=1e-9)
    assert heavy["settling_time"] == [None, None]
    assert heavy["tau_max"][0] == pytest.approx(exact["tau_max"][0], abs=1e-9)  # same law at t=0


def test_moving_reference_with_and_without_feedforward(tmp_path, capsys):
    sine = (*PAPER, "--q0", "0", "0", "--qref", "0", "0", "--reference", "sine",
            "--ref-amplitude", "0.2", "--ref-frequency", "0.5", "--duration", "8",
            "--w0", "8")  # fmt: skip
    late = {}
    for name, extra in (("ff", ()), ("no_ff", ("--no-feedforward",))):
        path = tmp_path / f"{name}.csv"
        status, _, err = run(capsys, "simulate", *sine, *extra, "--save", str(path))
        assert status == 0, err
        traj = Trajectory.load(path)
        late[name] = np.max(np.abs(traj.error[traj.t >= 4.0]))
    # Exact model: feed-forward tracks to the integrator's tolerance; without it, a lag.
    assert late["ff"] < 1e-5
    assert late["no_ff"] > 1e-2


def test_constrained_mpc_settles_within_its_limits_on_the_saved_trajectory(tmp_path, capsys):
    saved = tmp_path / "cmpc.csv"
    status, out, err = run(
        capsys, "simulate", *PAPER, "--controller", "cmpc", "--tau-max", "100",
        "--v-weight", "0.006", "0.01", "--duration", "3", "--save", str(saved),
    )  # fmt: skip
    assert status == 0, err
    assert "QP: 300 steps, 0 fallbacks" in out
    traj = Trajectory.load(saved)
    assert np.max(np.abs(traj.tau)) <= 100.0 + 1e-9
    e = np.abs(traj.error)
    last_out = traj.t[np.nonzero(np.any(e > 0.05, axis=1))[0][-1] + 1]
    assert last_out <= 0.6


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (("--controller", "cmpc", "--horizon", "0"), ["--horizon", ">= 1"]),
        (("--controller", "cmpc", "--tau-max", "100", "100", "100"), ["--tau-max", "got 3"]),
        (("--friction-viscous", "-1"), ["--friction-viscous", ">= 0"]),
        (("--payload", "-0.5"), ["--payload", ">= 0"]),
        (("--noise-q-std", "-1"), ["--noise-q-std", ">= 0"]),
        (("--reference", "sine", "--ref-frequency", "1"), ["--ref-amplitude", "missing"]),
        (("--reference", "step", "--ref-velocity", "1"), ["--ref-velocity", "step"]),
        (("--mass-scale", "0"), ["--mass-scale", "> 0"]),
    ],
)
def test_bad_plant_reference_and_cmpc_flags(capsys, argv, fragments):
    status, _, err = run(capsys, "simulate", "--duration", "0.5", *argv)
    assert_user_error(status, err, *fragments)


def test_plant_urdf_with_other_joints_names_the_flag(capsys):
    ur5 = str(robot_files("ur5").urdf)
    status, _, err = run(capsys, "simulate", "--duration", "0.5", "--plant-urdf", ur5)
    assert_user_error(status, err, "--plant-urdf", "shoulder_pan_joint", "joint1")


def test_plant_urdf_that_does_not_exist(capsys, tmp_path):
    missing = Path(tmp_path / "none.urdf")
    status, _, err = run(capsys, "simulate", "--duration", "0.5", "--plant-urdf", str(missing))
    assert_user_error(status, err, "--plant-urdf", "none.urdf")


def test_cmpc_period_too_small_names_mpc_dt(capsys):
    status, _, err = run(capsys, "simulate", "--controller", "cmpc", "--mpc-dt", "1e-9")
    assert_user_error(status, err, "--mpc-dt 1e-09", "dt >= 1e-05 s")


def test_summary_lines_hold_robot_and_file_names_with_commas(capsys, tmp_path):
    """The plant line comes from structured notes: names with ', ' or '; plant: ' stay whole."""
    from twolink_pin.models.assets import TWO_LINK_URDF

    text = TWO_LINK_URDF.read_text()
    assert 'name="two_link"' in text
    urdf = tmp_path / "arm, v2.urdf"
    urdf.write_text(text.replace('name="two_link"', 'name="arm, v2; plant: none"', 1))
    status, out, err = run(
        capsys, "simulate", "--urdf", str(urdf), "--plant-urdf", str(urdf), "--payload", "0.5",
        "--reference", "ramp", "--ref-velocity", "0.1", "--duration", "0.5",
    )  # fmt: skip
    assert status == 0, err
    lines = out.splitlines()
    assert lines[0].startswith(f"robot: arm, v2; plant: none ({urdf}), 2 joints")
    assert lines[3] == "plant: urdf arm, v2.urdf, payload 0.5 kg; reference: ramp"
