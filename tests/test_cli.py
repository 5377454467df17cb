"""The ``twolink-pin`` command line: reproduce, simulate, and every bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from _cli import assert_user_error, run
from _shared_runs import REPRODUCE_GROUP

from twolink_pin import Trajectory
from twolink_pin.studies.paper import TABLE1, TABLE2


@REPRODUCE_GROUP
@pytest.mark.usefixtures("one_run_per_scenario")
def test_reproduce_json(capsys):
    status, out, _ = run(capsys, "reproduce", "--format", "json")
    assert status == 0
    doc = json.loads(out)
    assert [r["w0"] for r in doc["table1"]] == [r.w0 for r in TABLE1]
    assert [r["R"] for r in doc["table2"]] == pytest.approx([r.R for r in TABLE2])
    row = doc["table1"][2]
    for key in ("h", "rho", "k1", "k2"):
        assert key in row
    for key in ("tau_min", "tau_max", "settling_time", "overshoot"):
        assert len(row[key]) == 2 and len(row["paper"][key]) == 2
    assert row["paper"]["overshoot"] == [0.005, 0.005]  # radians (D = 0.5 %)
    assert row["tau_max"][0] == pytest.approx(96.97, abs=0.01)
    assert doc["table2"][2]["k1"] == pytest.approx(12.247, abs=5e-4)


@REPRODUCE_GROUP
@pytest.mark.usefixtures("one_run_per_scenario")
def test_reproduce_table_prints_ours_paper_and_difference(capsys):
    status, out, _ = run(capsys, "reproduce")
    assert status == 0
    assert "Table 1" in out and "Table 2" in out
    assert "h = 0.1961 s (paper 0.1961)" in out
    line = next(ln for ln in out.splitlines() if "max tau1" in ln and "96.969" in ln)
    assert line.split()[-3:] == ["96.969", "96.97", "-0.001"]


def test_simulate_json_and_save(capsys, tmp_path):
    path = tmp_path / "run.csv"
    status, out, _ = run(
        capsys, "simulate", "--controller", "lq", "--R", "1/150", "--gravity", "10",
        "--duration", "5", "--format", "json", "--save", str(path),
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    assert doc["controller"]["name"] == "lq"
    np.testing.assert_allclose(doc["controller"]["k1"], [12.2474487] * 2, rtol=1e-6)
    assert doc["controller"]["R"] == pytest.approx([1 / 150] * 2)
    for key in ("tau_min", "tau_max", "settling_time", "overshoot", "iae", "ise", "effort", "work"):
        assert len(doc["metrics"][key]) == 2
    traj = Trajectory.load(path)
    assert traj.n_samples == 5001
    assert doc["metrics"]["tau_max"][0] == pytest.approx(traj.tau[:, 0].max(), rel=1e-12)


@pytest.mark.parametrize(
    "argv,gains",
    [
        # --h/--rho: Eq. (16) gives k1 = 2/(h^2 + 4 rho), k2 = (2h^2 + 4rho)/(h^3 + 4 rho h).
        (["--controller", "mpc", "--h", "0.1961", "--rho", "0.0312"], ([12.25] * 2, [6.30] * 2)),
        (["--controller", "pd", "--kp", "12.25", "--kd", "7"], ([12.25] * 2, [7.0] * 2)),
        (["--controller", "pd", "--w0", "2", "--zeta", "0.5"], ([4.0] * 2, [2.0] * 2)),
        (["--controller", "mpc", "--w0", "3.5", "2", "--zeta", "0.9"], ([12.25, 4.0], [6.3, 3.6])),
        (["--controller", "lq", "--R", "1", "1/100"], ([1.0, 10.0], [2**0.5, 2**0.5 * 10**0.5])),
    ],
)
def test_simulate_tunings_reach_the_controller(capsys, argv, gains):
    status, out, _ = run(capsys, "simulate", *argv, "--duration", "8", "--format", "json")
    assert status == 0
    doc = json.loads(out)
    np.testing.assert_allclose(doc["controller"]["k1"], gains[0], rtol=2e-3)
    np.testing.assert_allclose(doc["controller"]["k2"], gains[1], rtol=2e-3)
    # Faster gains settle sooner: the run used them, not only the report.
    ts = doc["metrics"]["settling_time"]
    if gains[0][0] != gains[0][1]:
        assert (ts[0] < ts[1]) == (gains[0][0] > gains[0][1])


def test_simulate_control_rate_and_initial_state(capsys):
    argv = ["--q0", "0", "0", "--qref", "0.5", "-0.3", "--duration", "3"]
    status, out, _ = run(capsys, "simulate", *argv, "--control-rate", "50")
    assert status == 0
    assert "control 50 Hz (ZOH)" in out and "q0 = [0, 0]" in out and "q_ref = [0.5, -0.3]" in out
    sampled = json.loads(
        run(capsys, "simulate", *argv, "--control-rate", "50", "--format", "json")[1]
    )
    continuous = json.loads(run(capsys, "simulate", *argv, "--format", "json")[1])
    # A 50 Hz hold changes the run (the peak torque at t = 0 is the same in both).
    assert sampled["metrics"]["effort"] != pytest.approx(continuous["metrics"]["effort"], rel=1e-3)


def test_simulate_npz(capsys, tmp_path):
    status, _, _ = run(capsys, "simulate", "--duration", "1", "--save", str(tmp_path / "run.npz"))
    assert status == 0
    assert Trajectory.load(tmp_path / "run.npz").v_cmd.shape == (1001, 2)


BAD_INPUTS = [
    (["--urdf", "missing.urdf"], ["missing.urdf", "no such file"]),
    (["--zeta", "0.6"], ["zeta", "0.6", "sqrt(2)/2"]),
    (["--w0", "0"], ["--w0", "[0.0001, 10000] [rad/s]"]),
    (["--w0", "-2"], ["--w0", "[0.0001, 10000] [rad/s]"]),
    (["--controller", "lq", "--R", "0"], ["--R", "[1e-16, 1e+16] [s^4]"]),
    (["--controller", "lq", "--R=-1/100"], ["--R", "[1e-16, 1e+16] [s^4]"]),
    (["--h", "0", "--rho", "0.1"], ["--h", "[1e-06, 10000] [s]"]),
    (["--h", "0.1", "--rho", "-0.1"], ["--rho", "[1e-12, 1e+08] [s^2]"]),
    (["--duration", "0"], ["duration", "> 0"]),
    (["--duration", "-3"], ["duration", "> 0"]),
    (["--q0", "0", "0", "0"], ["q0", "expected 2", "joint1, joint2"]),
    (["--qref", "1"], ["--qref", "expected 2"]),
    (["--q0", "nan", "0"], ["--q0", "nan"]),
    (["--qref", "inf", "0"], ["--qref", "inf"]),
    (["--w0", "inf"], ["--w0", "inf"]),
    (["--controller", "ilqr"], ["--controller", "ilqr"]),
    (["--R", "1"], ["--R", "does not apply"]),
    (["--w0", "3", "--h", "0.1", "--rho", "0.1"], ["either"]),
    (["--w0", "100", "--control-rate", "20", "--duration", "5"], ["diverged", "exceeds"]),
    (["--settling-band", "0"], ["--settling-band", "> 0"]),
    (["--control-rate", "0"], ["--control-rate", "> 0"]),
]


@pytest.mark.parametrize("argv,fragments", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_simulate_bad_input(capsys, tmp_path, argv, fragments):
    out_file = tmp_path / "run.csv"
    status, _, err = run(capsys, "simulate", *argv, "--save", str(out_file))
    assert_user_error(status, err, *fragments)
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file


def test_malformed_urdf(capsys, tmp_path):
    bad = tmp_path / "arm.urdf"
    bad.write_text("<robot name='arm'><link name='a'>")
    status, _, err = run(capsys, "simulate", "--urdf", str(bad))
    assert_user_error(status, err, str(bad))


@pytest.mark.parametrize(
    "save,fragment", [("run.txt", "suffix"), ("nowhere/run.csv", "does not exist")]
)
def test_bad_save_path_fails_before_simulating(capsys, tmp_path, save, fragment):
    status, out, err = run(capsys, "simulate", "--save", str(tmp_path / save))
    assert_user_error(status, err, fragment)
    assert out == ""


def test_console_script_exit_status_and_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "twolink_pin.cli", "simulate", "--zeta", "0.5"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "twolink-pin: error: --zeta = 0.5 is invalid: expected numbers in "
        "(sqrt(2)/2 = 0.707107, 10000] (Eqs. 26-28 need 4 zeta^2 > 2)"
    ]


def test_simulate_html_writes_a_replay(capsys, tmp_path):
    out = tmp_path / "run.html"
    status, _, _ = run(capsys, "simulate", "--duration", "1", "--html", str(out))
    assert status == 0
    page = out.read_text()
    assert "MeshCat.Viewer" in page and "<script src=" not in page
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.html"]


def test_simulate_html_bad_suffix(capsys, tmp_path):
    status, out, err = run(capsys, "simulate", "--html", str(tmp_path / "run.png"))
    assert_user_error(status, err, ".html")
    assert out == "" and list(tmp_path.iterdir()) == []


def test_replay_of_another_robot(capsys, tmp_path):
    traj = tmp_path / "pendulum.csv"
    argv = ["--robot", "double_pendulum", "--duration", "1", "--save", str(traj)]
    assert run(capsys, "simulate", *argv)[0] == 0
    status, _, _ = run(
        capsys,
        "replay",
        str(traj),
        "--robot",
        "double_pendulum",
        "--html",
        str(tmp_path / "r.html"),
    )
    assert status == 0 and (tmp_path / "r.html").stat().st_size > 0
    # The default two-link arm has the same joint count but other joint names: still drawable;
    # a 6-DOF robot is not.
    status, _, err = run(
        capsys, "replay", str(traj), "--robot", "ur5", "--html", str(tmp_path / "u.html")
    )
    assert_user_error(status, err, "2 joint coordinates", "ur5")
    assert not (tmp_path / "u.html").exists()


def test_unwritable_output_fails_before_any_output(capsys, tmp_path, monkeypatch):
    """/proc refuses new files even to root: nothing is printed and --save leaves no file."""
    monkeypatch.chdir(tmp_path)
    status, out, err = run(capsys, "simulate", "--duration", "1", "--save", "run.csv",
                           "--html", "/proc/run.html")  # fmt: skip
    assert_user_error(status, err, "/proc/run.html", "not writable")
    assert out == "" and list(tmp_path.iterdir()) == []


def test_lock_a_joint_of_the_bundled_arm(capsys):
    status, out, _ = run(capsys, "simulate", "--lock", "joint1", "--duration", "2")
    assert status == 0
    assert "joint2" in out and "joint1 " not in out


def test_runs_shorter_than_one_sample_period(capsys):
    status, out, _ = run(capsys, "simulate", "--duration", "0.0005", "--format", "json")
    assert status == 0
    assert json.loads(out)["metrics"]["tau_max"][0] == pytest.approx(
        2 * np.pi * 12.25 + 19.62, rel=1e-3
    )


def test_absurd_duration_is_refused_before_allocating(capsys):
    status, _, err = run(capsys, "simulate", "--duration", "1e9")
    assert_user_error(status, err, "duration", "output samples")


def test_replay_of_an_npz(capsys, tmp_path):
    npz = tmp_path / "run.npz"
    assert run(capsys, "simulate", "--duration", "1", "--save", str(npz))[0] == 0
    status, _, _ = run(capsys, "replay", str(npz), "--html", str(tmp_path / "r.html"))
    assert status == 0 and (tmp_path / "r.html").stat().st_size > 0


@pytest.mark.parametrize("value", ["-1e-1", "-2.5E+0", "-.5"])
def test_negative_numbers_in_any_notation(capsys, value):
    status, out, _ = run(
        capsys, "simulate", "--qref", value, "0", "--duration", "1", "--format", "json"
    )
    assert status == 0, value
    assert json.loads(out)["robot"]["q_ref"][0] == pytest.approx(float(value))


@pytest.mark.parametrize(
    "argv,line",
    [
        (
            ["--controller", "cmpc", "--tau-max", "100", "--duration", "0.3"],
            r"QP: 30 steps, 0 fallbacks to the saturated analytic law, median solve \d+\.\d{3} ms",
        ),
        (
            ["--controller", "adaptive", "--duration", "0.3"],
            r"adaptation: 299 updates, \d+ projected; final estimate payload\.mass = \S+ kg",
        ),
        (
            ["--controller", "pid", "--duration", "0.3"],
            r"integral action: 300 steps, \d+ clipped to tau_max, \d+ with the integral held "
            r"\(anti-windup\)",
        ),
    ],
    ids=["cmpc", "adaptive", "pid"],
)
def test_simulate_prints_the_controllers_own_summary_line(capsys, argv, line):
    import re

    status, out, err = run(capsys, "simulate", *argv)
    assert status == 0, err
    lines = out.splitlines()
    assert re.fullmatch(line, lines[3]), lines[3]
    assert "None" not in out
    for other in ("QP:", "adaptation:", "integral action:"):
        assert sum(x.startswith(other) for x in lines) == (1 if line.startswith(other) else 0)


def test_simulate_of_a_law_without_statistics_prints_no_summary_line(capsys):
    status, out, err = run(capsys, "simulate", "--controller", "lq", "--duration", "0.2")
    assert status == 0, err
    assert out.splitlines()[3] == ""
    summaries = ("QP:", "adaptation:", "integral action:")
    assert not any(x.startswith(summaries) for x in out.splitlines())
