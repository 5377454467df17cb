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

    monkeypatch.setattr("twolink_pin.outputs.os.replace", boom)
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
        ("t,q1,v1,tau1,qref1,ee_x,ee_y,ee_z\n0,nan,2,3,4,5,6,7\n", "row 1, column q1 holds nan"),
        (
            "t,q1,v1,tau1,qref1,ee_x,ee_y,ee_z\n0,1,2,3,4,5,6,7\n1,1,2,3\n",
            "data row 2 has 4 values, expected 8",
        ),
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


def test_npz_errors_name_the_file(traj, tmp_path):
    good = traj.to_npz(tmp_path / "good.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:1000])
    with pytest.raises(TrajectoryFileError, match="truncated.npz: not a valid .npz"):
        Trajectory.load(truncated)
    fields = {k: getattr(traj, k) for k in ("t", "q", "v", "tau", "v_cmd", "q_ref", "ee", "error")}
    cases = {
        "narrow_ref.npz": ({"q_ref": traj.q_ref[:, :1]}, "q_ref has 1 columns, expected 2"),
        "reversed.npz": ({"t": traj.t[::-1]}, "not strictly increasing"),
        "ee2.npz": ({"ee": traj.ee[:, :2]}, "ee has 2 columns, expected 3"),
        "t2d.npz": ({"t": np.column_stack([traj.t, traj.t])}, "t must be a non-empty vector"),
        "nan.npz": ({"q": np.where(np.arange(50)[:, None] == 7, np.nan, traj.q)}, "row 7"),
    }
    for name, (change, reason) in cases.items():
        path = tmp_path / name
        np.savez(path, **{**fields, **change})
        with pytest.raises(TrajectoryFileError, match=reason) as info:
            Trajectory.load(path)
        assert name in str(info.value)


def test_folder_is_not_a_trajectory(tmp_path):
    with pytest.raises(TrajectoryFileError, match="it is a folder"):
        Trajectory.load(tmp_path)
