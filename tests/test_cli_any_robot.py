"""``twolink-pin simulate --robot/--urdf ...`` on n joints, and ``twolink-pin urdf``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from _cli import assert_user_error, run

from twolink_pin import RobotModel, Trajectory
from twolink_pin.models.robots import load_robot, robot_files, robot_names

#: Recorded end-effector positions against forward kinematics of the recorded q [m].
EE_TOL = 1e-12
#: Final error of a settled run [rad].
SETTLED_TOL = 1e-3
#: The generated URDF's masses against the flags [kg].
MASS_TOL = 1e-12

UR5_JOINTS = (
    "shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, "
    "wrist_3_joint"
)


# ------------------------------------------------------------------ success
def test_ur5_json_and_csv_with_the_end_effector(capsys, tmp_path):
    path = tmp_path / "ur5.csv"
    status, out, _ = run(
        capsys, "simulate", "--robot", "ur5", "--duration", "1.5", "--format", "json",
        "--save", str(path),
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    robot = load_robot("ur5")
    assert doc["robot"]["joints"] == list(robot.joint_names)
    assert doc["robot"]["ee_frame"] == "tool0"
    assert doc["robot"]["q_ref"] == pytest.approx([0.5] * 6)
    assert doc["metrics"]["peak_torque_fraction"][0] == pytest.approx(
        max(abs(doc["metrics"]["tau_min"][0]), abs(doc["metrics"]["tau_max"][0])) / 150.0
    )
    traj = Trajectory.load(path)
    assert traj.q.shape[1] == 6
    np.testing.assert_allclose(traj.ee, robot.ee_positions(traj.q), atol=EE_TOL)


def test_panda_saturate_clips_to_the_effort_limits(capsys):
    fractions = {}
    for flags in ((), ("--saturate",)):
        status, out, _ = run(
            capsys, "simulate", "--robot", "panda", "--w0", "15", "--duration", "1",
            "--format", "json", *flags,
        )  # fmt: skip
        assert status == 0
        fractions[flags] = json.loads(out)["metrics"]["peak_torque_fraction"]
    assert len(fractions[()]) == 7
    assert fractions[()][2] > 1.1  # panda_joint3 asks for more than its 87 N m
    assert fractions[("--saturate",)][2] == pytest.approx(1.0)
    assert all(f <= 1.0 + 1e-12 for f in fractions[("--saturate",)])


def test_table_reports_the_peak_torque_fraction(capsys):
    status, out, _ = run(capsys, "simulate", "--robot", "ur5", "--duration", "1")
    assert status == 0
    assert "peak/lim" in out and "tool0" in out
    for name in UR5_JOINTS.split(", "):
        assert name in out


def test_per_joint_tuning_lock_and_frame(capsys):
    status, out, _ = run(
        capsys, "simulate", "--robot", "panda", "--lock", "panda_joint7",
        "--ee-frame", "panda_link8", "--w0", "1", "2", "3", "4", "5", "6",
        "--duration", "0.5", "--format", "json",
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    assert len(doc["robot"]["joints"]) == 6 and "panda_joint7" in doc["robot"]["locked_joints"]
    assert doc["robot"]["ee_frame"] == "panda_link8"
    np.testing.assert_allclose(doc["controller"]["k1"], np.arange(1, 7) ** 2.0)


def test_continuous_pendulum_goes_the_short_way(capsys, tmp_path):
    path = tmp_path / "pendulum.npz"
    status, out, _ = run(
        capsys, "simulate", "--robot", "double_pendulum_continuous", "--q0", "2.8", "0.5",
        "--qref", "-2.8", "-0.5", "--duration", "4", "--format", "json", "--save", str(path),
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    assert doc["robot"]["q_ref"] == pytest.approx([-2.8, -0.5])
    traj = Trajectory.load(path)
    assert traj.q.shape[1] == 4 and traj.v.shape[1] == 2
    np.testing.assert_allclose(traj.error[-1], 0.0, atol=SETTLED_TOL)
    np.testing.assert_allclose(traj.error[0], [2 * np.pi - 5.6, -1.0], atol=1e-12)


def test_any_urdf_with_package_dirs_and_locks(capsys):
    files = robot_files("panda")
    status, out, _ = run(
        capsys, "simulate", "--urdf", str(files.urdf), "--package-dir", str(files.package_dirs[0]),
        "--lock", "panda_finger_joint1", "panda_finger_joint2", "--q0", *["0"] * 3, "-2", "0",
        "1.5", "0", "--duration", "0.5", "--format", "json",
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    assert len(doc["robot"]["joints"]) == 7
    assert doc["robot"]["q_ref"] == pytest.approx([0.5, 0.5, 0.5, -1.5, 0.5, 2.0, 0.5])


# ---------------------------------------------------------------- bad input
def _urdf_without_inertia(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(
        '<robot name="arm"><link name="base"/>'
        '<joint name="j1" type="continuous"><parent link="base"/><child link="stick"/></joint>'
        '<link name="stick"/></robot>'
    )
    return path


def _not_xml(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text("<robot name='arm'>\n  <link name='a'>\n</robot>\n")
    return path


BAD_SIMULATE = [
    (["--robot", "ur6"], ["robot", "ur6", *robot_names()]),
    (["--robot", "ur5", "--q0", "0", "0"], ["q0", "expected 6", UR5_JOINTS]),
    (["--robot", "ur5", "--qref", "1", "2", "3"], ["--qref", "expected 6", UR5_JOINTS]),
    (["--robot", "double_pendulum_continuous", "--q0", "1", "2", "3"],
     ["q0", "expected 2", "joint1, joint2", "or 4 configuration values"]),
    (["--robot", "panda", "--ee-frame", "hand"], ["--ee-frame", "'hand'", "panda_hand_tcp"]),
    (["--robot", "panda", "--lock", "panda_joint9"], ["panda_joint9", "panda_joint7"]),
    (["--robot", "ur5", "--w0", "1", "2"], ["--w0", "expected 1", "or 6", UR5_JOINTS]),
    (["--robot", "double_pendulum", "--saturate"], ["--saturate", "no effort limit"]),
    (["--robot", "ur5", "--urdf", "arm.urdf"], ["either --robot or --urdf"]),
    (["--robot", "ur5", "--package-dir", "."], ["--package-dir", "--urdf"]),
    (["--package-dir", "/no/such/dir"], ["--package-dir", "no such folder"]),
]  # fmt: skip


@pytest.mark.parametrize("argv,fragments", BAD_SIMULATE, ids=[" ".join(a) for a, _ in BAD_SIMULATE])
def test_simulate_bad_input(capsys, tmp_path, argv, fragments):
    out_file = tmp_path / "run.csv"
    status, _, err = run(capsys, "simulate", *argv, "--save", str(out_file))
    assert_user_error(status, err, *fragments)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "make,fragments",
    [
        (_not_xml, ["malformed XML", "line 3"]),
        (_urdf_without_inertia, ["link 'stick'", "joint 'j1'", "singular"]),
    ],
)
def test_simulate_broken_urdf(capsys, tmp_path, make, fragments):
    urdf = make(tmp_path)
    out_file = tmp_path / "run.csv"
    status, _, err = run(capsys, "simulate", "--urdf", str(urdf), "--save", str(out_file))
    assert_user_error(status, err, str(urdf), *fragments)
    assert not out_file.exists()


def test_broken_urdf_from_the_console_script_has_no_parser_noise(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text('<robot name="a"><link name="b"/><joint name="j" type="fixed">'
                    '<parent link="b"/><child link="c"/></joint></robot>')  # fmt: skip
    proc = subprocess.run(
        [sys.executable, "-m", "twolink_pin.cli", "simulate", "--urdf", str(urdf)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "joint 'j'" in lines[0] and "child link 'c'" in lines[0]


# --------------------------------------------------------------------- urdf
def test_urdf_to_stdout_loads_with_the_given_masses(capsys, tmp_path):
    status, out, err = run(capsys, "urdf", "--m1", "2", "--m2", "0.5", "--l1", "0.8", "--l2", "1.2")
    assert status == 0 and err == ""
    path = tmp_path / "arm.urdf"
    path.write_text(out)
    robot = RobotModel.from_urdf(path)
    masses = [robot.model.inertias[j].mass for j in (1, 2)]
    np.testing.assert_allclose(masses, [2.0, 0.5], atol=MASS_TOL)
    np.testing.assert_allclose(robot.ee_position(np.zeros(2)), [0, 0, 2.0], atol=EE_TOL)


def test_urdf_to_file(capsys, tmp_path):
    path = tmp_path / "heavy.urdf"
    status, out, err = run(capsys, "urdf", "--m2", "1.5", "--out", str(path))
    assert status == 0 and out == "" and f"twolink-pin: wrote {path} (two-link arm" in err
    assert RobotModel.from_urdf(path).model.inertias[2].mass == pytest.approx(1.5)
    status, _, _ = run(capsys, "simulate", "--urdf", str(path), "--duration", "0.5")
    assert status == 0


BAD_URDF = [
    (["--m1", "-1"], ["--m1", "-1", "> 0"]),
    (["--m2", "0"], ["--m2", "> 0"]),
    (["--l1", "-0.5"], ["--l1", "> 0"]),
    (["--l2", "0"], ["--l2", "> 0"]),
    (["--l2", "nan"], ["--l2", "nan"]),
    (["--m1", "abc"], ["--m1", "abc"]),
]


@pytest.mark.parametrize("argv,fragments", BAD_URDF, ids=[" ".join(a) for a, _ in BAD_URDF])
def test_urdf_bad_input_writes_nothing(capsys, tmp_path, argv, fragments):
    status, out, err = run(capsys, "urdf", *argv, "--out", str(tmp_path / "arm.urdf"))
    assert_user_error(status, err, *fragments)
    assert out == "" and list(tmp_path.iterdir()) == []
    status, out, err = run(capsys, "urdf", *argv)  # stdout: nothing half-written either
    assert_user_error(status, err, *fragments)
    assert out == ""


def test_urdf_into_a_missing_folder(capsys, tmp_path):
    status, out, err = run(capsys, "urdf", "--out", str(tmp_path / "no" / "arm.urdf"))
    assert_user_error(status, err, "does not exist")
    assert list(tmp_path.iterdir()) == []
