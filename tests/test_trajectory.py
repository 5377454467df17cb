"""Trajectory files: CSV header, round trips, atomic writes, bad files."""

from __future__ import annotations

import os

import numpy as np
import pytest

from twolink_pin import OutputPathError, Trajectory, TrajectoryFileError


@pytest.fixture
def traj():
    rng = np.random.default_rng(0)
    n = 50
    return Trajectory(
        t=np.arange(n) * 1e-3, q=rng.normal(size=(n, 2)), v=rng.normal(size=(n, 2)),
        tau=rng.normal(size=(n, 2)), v_cmd=rng.normal(size=(n, 2)),
        q_ref=np.tile([1.0, -1.0], (n, 1)), ee=rng.normal(size=(n, 3)),
        joint_names=("joint1", "joint2"), label="demo",
    )  # fmt: skip


def test_csv_header_and_round_trip(traj, tmp_path):
    path = traj.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0]
    assert header == "t,q1,q2,v1,v2,tau1,tau2,qref1,qref2,ee_x,ee_y,ee_z"
    back = Trajectory.load(path)
    for name in ("t", "q", "v", "tau", "q_ref", "ee", "error"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert len(path.read_text().splitlines()) == 1 + traj.n_samples


def test_npz_keeps_everything(traj, tmp_path):
    back = Trajectory.load(traj.to_npz(tmp_path / "run.npz"))
    np.testing.assert_array_equal(back.v_cmd, traj.v_cmd)
    assert back.joint_names == traj.joint_names and back.label == "demo"


def test_written_files_have_normal_permissions(traj, tmp_path):
    path = traj.to_csv(tmp_path / "run.csv")
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_failed_write_leaves_nothing(traj, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("twolink_pin.trajectory.os.replace", boom)
    with pytest.raises(OutputPathError, match="No space left"):
        traj.to_csv(tmp_path / "run.csv")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "name,reason", [("missing/run.csv", "does not exist"), ("run.txt", "suffix")]
)
def test_bad_output_paths(traj, tmp_path, name, reason):
    with pytest.raises(OutputPathError, match=reason):
        traj.save(tmp_path / name)


@pytest.mark.parametrize(
    "text,reason",
    [
        ("", "empty"),
        ("a,b,c\n1,2,3\n", "unexpected columns"),
        ("t,q1,v1,tau1,qref1,ee_x,ee_y,ee_z\n", "no data rows"),
        ("t,q1,v1,tau1,qref1,ee_x,ee_y,ee_z\n0,1,2,3,x,5,6,7\n", "numeric"),
        ("t,q1,v1,tau1,qref1,ee_x,ee_y,ee_z\n0,nan,2,3,4,5,6,7\n", "NaN"),
        ("t,q1,v1,tau1,qref1,ee_x,ee_y,ee_z\n0,1,2,3,4,5,6,7\n0,1,2,3,4,5,6,7\n", "increasing"),
    ],
)
def test_bad_csv_files(tmp_path, text, reason):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(TrajectoryFileError, match=reason) as info:
        Trajectory.load(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(TrajectoryFileError, match="no such file"):
        Trajectory.load(tmp_path / "nope.csv")
