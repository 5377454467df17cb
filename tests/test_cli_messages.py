"""Each bad input ends in one line naming what the user typed.

Every case: exit status 2, exactly one stderr line naming the flag or file and
what is accepted, no traceback, no RuntimeWarning (warnings are errors here),
no output file; cases about size or time finish inside a deadline, before
anything is allocated.
"""

from __future__ import annotations

import errno
import json
import warnings

import numpy as np
import pytest
from _cli import assert_user_error, deadline, peak_traced_bytes, run
from _shared_runs import REPRODUCE_GROUP

from twolink_pin import limits

#: Refusals do no work: they finish well inside this bound [s].
REFUSAL_SECONDS = 30.0
#: ... and allocate far less than one array of the refused run [bytes].
REFUSAL_PEAK_BYTES = 5_000_000
#: A replay imports Meshcat, tornado and Pinocchio's visualizers first (~50 MB traced);
#: the refused animations would have needed gigabytes.
REPLAY_PEAK_BYTES = 150_000_000

HEADER = "t,q1,q2,v1,v2,tau1,tau2,qref1,qref2,ee_x,ee_y,ee_z\n"
ZERO_ROW = ",0,0,0,0,0,0,0,0,0,0,0\n"


@pytest.fixture(autouse=True)
def _warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def _refused(capsys, tmp_path, *argv, fragments, max_peak=REFUSAL_PEAK_BYTES):
    """Run a command that must be refused quickly, leaving ``tmp_path`` as it was.

    The command is run once before the measured run, so that the modules it
    imports on its way (Pinocchio, a robot's loader, yourdfpy for a URDF, Meshcat
    for a replay) are loaded whichever test of the run came first, and the traced
    peak is the refusal's own: ``max_peak`` is set per case, far below what the
    refused work would allocate.
    """
    before = sorted(p.name for p in tmp_path.iterdir())
    run(capsys, *argv)  # imports made on the command's way, outside the measurement
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        status, _, err = run(capsys, *argv)
    assert_user_error(status, err, *fragments)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert peak() < max_peak, peak()
    return err


def _csv(tmp_path, name, times, bom=False):
    path = tmp_path / name
    text = HEADER + "".join(f"{t!r}{ZERO_ROW}" for t in times)
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    return path


# ------------------------------------------------------ section 2: time, memory
def test_panda_for_9999_s_is_refused_naming_duration_and_output_step(capsys, tmp_path):
    err = _refused(
        capsys, tmp_path, "simulate", "--robot", "panda", "--duration", "9999",
        "--save", str(tmp_path / "p.csv"),
        fragments=["--duration", "7 joints", "GB of samples", "at most 2 GB", "--output-step"],
    )  # fmt: skip
    assert "--duration = 9999" in err


def test_a_coarser_output_step_makes_a_long_run_fit(capsys):
    status, out, _ = run(
        capsys, "simulate", "--duration", "100", "--output-step", "0.5", "--format", "json"
    )
    assert status == 0
    assert json.loads(out)["metrics"]["settling_time"][0] == pytest.approx(1.3855, abs=0.5)


def test_a_stiff_tuning_for_a_long_run_is_refused_before_integrating(capsys, tmp_path):
    """w0 = 1e4 rad/s for 1000 s: ~3e6 stable steps (an hour), refused at once."""
    _refused(
        capsys, tmp_path, "simulate", "--w0", "1e4", "--duration", "1000",
        fragments=["--duration", "integrator steps", "at most 330 s", "--w0"],
    )  # fmt: skip


def test_control_rate_with_no_whole_period_is_an_error(capsys, tmp_path):
    _refused(
        capsys, tmp_path, "simulate", "--control-rate", "1e-10", "--duration", "1",
        fragments=["--control-rate", "at least one control period", "--duration"],
    )  # fmt: skip


def test_replay_of_a_two_row_csv_spanning_1e7_s(capsys, tmp_path):
    traj = _csv(tmp_path, "long.csv", [0.0, 1e7])
    _refused(
        capsys, tmp_path, "replay", str(traj), "--html", str(tmp_path / "r.html"),
        fragments=[str(traj), "1e+07 s", "86400 s", "--speed"], max_peak=REPLAY_PEAK_BYTES,
    )  # fmt: skip


def test_replay_of_a_csv_spanning_1e300_s(capsys, tmp_path):
    traj = _csv(tmp_path, "huge.csv", [0.0, 1e300])
    _refused(
        capsys, tmp_path, "replay", str(traj), "--html", str(tmp_path / "r.html"),
        fragments=[str(traj), "1e+300 s", "cut it"], max_peak=REPLAY_PEAK_BYTES,
    )  # fmt: skip


@pytest.mark.parametrize("speed", ["1e-6", "1e-300", "1e6"])
def test_replay_speed_out_of_range(capsys, tmp_path, speed):
    traj = _csv(tmp_path, "t.csv", [0.0, 1.0])
    _refused(
        capsys, tmp_path, "replay", str(traj), "--html", str(tmp_path / "r.html"), "--speed", speed,
        fragments=["--speed", "[0.001, 1000]", speed],
    )  # fmt: skip


def test_reproduce_speed_is_refused_before_simulating(capsys, tmp_path):
    _refused(
        capsys, tmp_path, "reproduce", "--out", str(tmp_path / "d"), "--speed", "1e-5",
        fragments=["--speed", "[0.001, 1000]"],
    )  # fmt: skip


def test_a_long_replay_at_a_high_speed_is_decimated(capsys, tmp_path):
    traj = _csv(tmp_path, "long.csv", [0.0, 1e6])
    out = tmp_path / "r.html"
    with deadline(120.0):
        status, _, _ = run(capsys, "replay", str(traj), "--html", str(out), "--speed", "100")
    assert status == 0 and out.stat().st_size > 0


def test_a_urdf_with_too_many_links_is_refused_before_parsing(capsys, tmp_path):
    path = tmp_path / "many.urdf"
    links = "".join(
        f'<link name="f{i}"/><joint name="j{i}" type="fixed"><parent link="base"/>'
        f'<child link="f{i}"/></joint>'
        for i in range(limits.MAX_URDF_LINKS + 1)
    )
    path.write_text(f'<robot name="many"><link name="base"/>{links}</robot>')
    _refused(
        capsys, tmp_path, "simulate", "--urdf", str(path),
        fragments=[str(path), "<link> elements", f"at most {limits.MAX_URDF_LINKS}"],
    )  # fmt: skip


def test_a_urdf_above_the_size_limit_is_refused_unread(capsys, tmp_path):
    path = tmp_path / "big.urdf"
    with path.open("wb") as f:
        f.write(b"<robot name='big'>")
        f.truncate(limits.MAX_URDF_BYTES + 1)
    _refused(capsys, tmp_path, "simulate", "--urdf", str(path),
             fragments=[str(path), "at most 10 MB"])  # fmt: skip


# ----------------------------------------------- section 4: the thing typed is named
@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--w0", "1e300"], ["--w0", "1e300"]),
        (["--w0", "1e10"], ["--w0", "[0.0001, 10000] [rad/s]"]),
        (["--zeta", "1e200"], ["--zeta", "1e200"]),
        (["--zeta", "1e5"], ["--zeta", "(sqrt(2)/2 = 0.707107, 10000]"]),
        (["--zeta", "100", "--w0", "1000"], ["--zeta, --w0", "k2 = 2e+05"]),
        (["--h", "1e200", "--rho", "1e200"], ["--h", "1e200"]),
        (["--h", "1e5", "--rho", "1"], ["--h", "[1e-06, 10000]"]),
        (["--h", "1e-5", "--rho", "1e-12"], ["--h, --rho", "k1 = 1.923e+10"]),
        (["--controller", "lq", "--R", "1e-300"], ["--R", "[1e-16, 1e+16] [s^4]"]),
        (["--controller", "lq", "--R", "1e300"], ["--R", "1e300"]),
        (["--controller", "lq", "--R", "1e-20"], ["--R", "[1e-16, 1e+16] [s^4]"]),
        (["--controller", "lq", "--R", "1" + "0" * 400 + "/1"], ["--R", "characters"]),
        (["--controller", "pd", "--kp", "1e9", "--kd", "1"], ["--kp", "[1e-08, 1e+08]"]),
        (["--controller", "pd", "--kp", "1", "--kd", "1e5"], ["--kd", "(0, 20000]"]),
        (["--gravity", "1e300"], ["--gravity", "[0, 100] [m/s^2]"]),
        (["--gravity", "5000"], ["--gravity", "[0, 100] [m/s^2]"]),
        (["--gravity", "-1"], ["--gravity", "[0, 100] [m/s^2]"]),
        (["--q0", "1e5", "0"], ["--q0", "[-1000, 1000]"]),
        (["--output-step", "0"], ["--output-step", "> 0"]),
        (["--output-step", "20"], ["--output-step", "at most the duration"]),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) and len(" ".join(v)) < 60 else None,
)
def test_tunings_and_physical_values_name_the_flag(capsys, tmp_path, argv, fragments):
    _refused(capsys, tmp_path, "simulate", *argv, "--save", str(tmp_path / "r.csv"),
             fragments=fragments)  # fmt: skip


def test_negative_fractions_are_numbers(capsys):
    status, out, err = run(
        capsys, "simulate", "--q0", "-1/2", "1/2", "--qref", "1/4", "-3/4", "--duration", "1",
        "--format", "json",
    )  # fmt: skip
    assert status == 0, err
    robot = json.loads(out)["robot"]
    np.testing.assert_allclose(robot["q0"], [-0.5, 0.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(robot["q_ref"], [0.25, -0.75], rtol=0, atol=1e-15)


def _urdf(tmp_path, root_type=None, mass1="1"):
    inertial = (
        '<inertial><origin xyz="0 0 1"/><mass value="{m}"/>'
        '<inertia ixx="1e-9" iyy="1e-9" izz="1e-9" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    root = ""
    base = "base"
    if root_type is not None:
        root = (
            f'<link name="world"/><joint name="root" type="{root_type}"><parent link="world"/>'
            '<child link="base"/><axis xyz="0 0 1"/></joint>'
        )
    text = (
        f'<robot name="r">{root}<link name="{base}">{inertial.format(m=1)}</link>'
        f'<link name="l1">{inertial.format(m=mass1)}</link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 1 0"/><limit effort="10" velocity="1" lower="-3" upper="3"/></joint>'
        f'<link name="l2">{inertial.format(m=1)}</link>'
        '<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>'
        '<origin xyz="0 0 1"/><axis xyz="0 1 0"/>'
        '<limit effort="10" velocity="1" lower="-3" upper="3"/></joint></robot>'
    )
    path = tmp_path / f"{root_type or 'heavy'}.urdf"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("kind", "dof"), [("floating", 6), ("planar", 3)])
def test_a_floating_or_planar_root_joint_is_named(capsys, tmp_path, kind, dof):
    path = _urdf(tmp_path, root_type=kind)
    _refused(
        capsys, tmp_path, "simulate", "--urdf", str(path),
        fragments=[str(path), "joint 'root'", f"{kind} joint ({dof} degrees of freedom)",
                   "not supported"],
    )  # fmt: skip


def test_an_absurd_mass_is_named_not_called_singular(capsys, tmp_path):
    path = _urdf(tmp_path, mass1="1e300")
    err = _refused(
        capsys, tmp_path, "simulate", "--urdf", str(path),
        fragments=[str(path), "link 'l1'", "mass 1e+300 kg", "[0, 1e+06] kg"],
    )  # fmt: skip
    assert "singular" not in err


def test_a_port_without_permission_says_permission_denied(capsys, tmp_path, monkeypatch):
    """Binding a port below 1024 as a normal user fails with EACCES (simulated: tests run
    as root in CI); that is not a busy port, and no other port is tried."""
    import tornado.netutil

    real_bind = tornado.netutil.bind_sockets
    tried = []

    def bind(port, *args, **kwargs):
        tried.append(port)
        if 0 < port < 1024:
            raise OSError(errno.EACCES, "Permission denied")
        return real_bind(port, *args, **kwargs)

    monkeypatch.setattr(tornado.netutil, "bind_sockets", bind)
    traj = _csv(tmp_path, "t.csv", [0.0, 1.0])
    _refused(
        capsys, tmp_path, "replay", str(traj), "--live", "--port", "80",
        fragments=["permission denied for port 80", "1024"], max_peak=REPLAY_PEAK_BYTES,
    )  # fmt: skip
    assert tried == [80, 80]  # port 80 alone, in the warm-up run and in the measured one


def test_a_csv_header_with_a_utf8_bom_is_read(capsys, tmp_path):
    traj = _csv(tmp_path, "bom.csv", [0.0, 0.5, 1.0], bom=True)
    out = tmp_path / "r.html"
    status, _, err = run(capsys, "replay", str(traj), "--html", str(out))
    assert status == 0, err
    assert out.stat().st_size > 0


# --------------------------------------------------------------- section 5
def test_simulate_reports_the_robot_name_typed(capsys):
    argv = ["simulate", "--robot", "double_pendulum_continuous", "--duration", "0.5"]
    status, out, _ = run(capsys, *argv)
    assert status == 0
    assert out.splitlines()[0].startswith("robot: double_pendulum_continuous (")
    status, out, _ = run(capsys, *argv, "--format", "json")
    robot = json.loads(out)["robot"]
    assert robot["name"] == "double_pendulum_continuous"
    assert robot["urdf_name"] == "2dof_planar"  # the URDF's own name, still given


def test_reproduce_help_has_no_doubled_percent(capsys):
    with pytest.raises(SystemExit):
        run(capsys, "reproduce", "--help")
    out = capsys.readouterr().out
    assert "D (%) = 100" in out and "%%" not in out


def _effort_limits(urdf_text: str) -> list[float]:
    """The ``effort`` of each ``<limit>`` in a URDF, read with the XML parser (independent of
    Pinocchio)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(urdf_text)
    return [
        float(j.find("limit").get("effort"))
        for j in root.iter("joint")
        if j.find("limit") is not None
    ]


@pytest.mark.slow
@REPRODUCE_GROUP
@pytest.mark.usefixtures("one_run_per_scenario")
def test_reproduce_metrics_give_the_peak_torque_fraction(tmp_path):
    """metrics.json had peak_torque_fraction [null, null] though two_link.urdf says effort=100."""
    from twolink_pin import TWO_LINK_URDF
    from twolink_pin.cli.paper_outputs import write_paper_outputs
    from twolink_pin.studies.paper import reproduce_table1, reproduce_table2

    limits_nm = _effort_limits(TWO_LINK_URDF.read_text())
    assert limits_nm == [100.0, 100.0]
    from twolink_pin.studies.paper import section5_comparison
    from twolink_pin.studies.paper_outputs import section5_minimum_time

    table1, table2 = reproduce_table1(), reproduce_table2()
    write_paper_outputs(tmp_path, table1, table2, section5_comparison(), section5_minimum_time())
    doc = json.loads((tmp_path / "metrics.json").read_text())
    runs = {r["label"]: r for r in doc["section5"]["runs"]}
    for key, row in (("MPC", table1[2]), ("LQ", table2[2])):
        peak = np.max(np.abs(row.trajectory.tau), axis=0) / np.array(limits_nm)
        np.testing.assert_allclose(runs[key]["metrics"]["peak_torque_fraction"], peak, rtol=1e-12)
    # MPC w0 = 3.5: the peak is tau1 at t = 0, 96.97 N m of 100 (the 0.970 simulate prints).
    assert runs["MPC"]["metrics"]["peak_torque_fraction"][0] == pytest.approx(0.9697, abs=1e-4)
