"""The ``reproduce --out`` and ``replay`` commands, through the real command line.

- ``reproduce --out DIR`` runs once per module (about 5 s): its files are
  checked for existence, format and mutual consistency (the metrics in
  ``metrics.json`` are recomputed from the CSVs).
- ``replay ... --html``, ``reproduce`` and bad input run in-process through
  :func:`twolink_pin.cli.main`; the animation's length is decoded from the
  Meshcat commands embedded in the page (msgpack, base64). Bad input is read
  as a user sees it: file descriptors 1 and 2 captured (C libraries write
  there) and every warning Python would print appended to stderr.
- ``replay --live`` runs as a subprocess (``python -m twolink_pin.cli``), so
  that Ctrl-C, the exit status and the listening sockets are those a user sees.
"""

from __future__ import annotations

import base64
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from _browser import launch_chromium, listening_sockets, require_chromium
from _cli import run_as_user, run_quietly
from _shared_runs import REPRODUCE_GROUP, shared_runs
from _signals import STOP_SIGNAL_DEFAULTS

from twolink_pin.cli import main
from twolink_pin.cli.paper_outputs import write_paper_outputs
from twolink_pin.exceptions import ParameterError
from twolink_pin.simulation.trajectory import Trajectory
from twolink_pin.visualization.replay_scene import HOLD_S

#: Every test here reads the files of one ``reproduce --out`` (a module fixture) or runs
#: ``replay``: one group with the other tests of ``reproduce``'s runs (``_shared_runs``).
pytestmark = REPRODUCE_GROUP
CLI = (sys.executable, "-m", "twolink_pin.cli")
LOOPBACK = "127.0.0.1"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURES = (
    "fig3_end_effector.png",
    "fig4_joint_angles.png",
    "fig5_torques.png",
    "fig6_synthetic_controls.png",
    "fig7_errors.png",
)
EXPECTED_FILES = (
    *FIGURES,
    "mpc.csv",
    "lq.csv",
    "cmpc.csv",
    "pid.csv",
    "metrics.json",
    "replay.html",
)
#: Section 5's runs in metrics.json and their trajectory files.
SECTION5_FILES = {
    "MPC": "mpc.csv",
    "LQ": "lq.csv",
    "CMPC (N = 30, |tau| <= 100)": "cmpc.csv",
    "PID": "pid.csv",
}
CSV_HEADER = "t,q1,q2,v1,v2,tau1,tau2,qref1,qref2,ee_x,ee_y,ee_z"
#: Duration of the paper's simulated maneuver [s].
PAPER_DURATION = 10.0
#: Seconds allowed for a live server to print its URL / to stop.
URL_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 10.0
HTTP_TIMEOUT_S = 5.0
BROWSER_TIMEOUT_MS = 30_000
URL_LINE = re.compile(r"Meshcat replay at (http://127\.0\.0\.1:(\d+)/\S*) \(Ctrl-C to stop\)")


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONUNBUFFERED": "1"}


def _listing(folder: Path) -> list[str]:
    """Every name in ``folder``, hidden ones (temporary files) included."""
    return sorted(os.listdir(folder))


def _commands(page: str) -> list[dict]:
    """The Meshcat commands embedded in a static HTML page."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([^\"]+)\"", page)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def _animation_duration(commands: list[dict]) -> float:
    """Length [s] of the (only) animation's motion: its last key over the clip's frame
    rate, less the hold of the final pose (key times travel as float64 arrays)."""
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    ends = [
        np.frombuffer(track["times"].data, dtype=np.float64)[-1] / a["clip"]["fps"]
        for a in anim["animations"]
        for track in a["clip"]["tracks"]
    ]
    assert ends
    return max(ends) - HOLD_S


def _assert_self_contained(page: str) -> None:
    assert page.lstrip().startswith("<!DOCTYPE html>")
    assert "new MeshCat.Viewer" in page, "the viewer is not in the page"
    assert not re.search(r"<script\b[^>]*\bsrc\s*=", page, re.I), "external script"
    assert not re.search(r"<link\b[^>]*\bhref\s*=", page, re.I), "external stylesheet"
    assert not re.search(r"\b(src|href)\s*=\s*[\"']?(https?:)?//", page, re.I), "remote resource"


# ------------------------------------------------------------ reproduce --out
@pytest.fixture(scope="module")
def reproduced(tmp_path_factory) -> Path:
    """``twolink-pin reproduce --out DIR``, once; the folder it wrote (the paper's runs
    made once per test process: these tests read the files, not the simulations)."""
    root = tmp_path_factory.mktemp("reproduce")
    out = root / "out"  # created by the command
    with shared_runs():
        status, stdout, stderr = run_quietly("reproduce", "--out", out)
    assert status == 0, stderr
    assert "Traceback" not in stderr
    assert f"wrote {len(EXPECTED_FILES)} files to" in stderr
    assert "Table 1" in stdout and "Table 2" in stdout
    return out


def test_reproduce_writes_every_file_and_nothing_else(reproduced):
    # Exactly the expected files: no temporary (hidden) file is left behind.
    assert _listing(reproduced) == sorted(EXPECTED_FILES)
    for name in EXPECTED_FILES:
        assert (reproduced / name).stat().st_size > 0, name
    for name in FIGURES:
        with (reproduced / name).open("rb") as f:
            assert f.read(8) == PNG_SIGNATURE, name


def test_reproduce_csvs_load_with_the_trajectory_header(reproduced):
    for name in SECTION5_FILES.values():
        with (reproduced / name).open() as f:
            assert f.readline().rstrip("\r\n") == CSV_HEADER
        traj = Trajectory.load(reproduced / name)
        assert traj.nq == traj.nv == 2
        assert traj.duration == pytest.approx(PAPER_DURATION)
        np.testing.assert_allclose(traj.q[0], [-np.pi / 2, np.pi / 2], atol=1e-12)
        np.testing.assert_allclose(traj.q_ref[-1], [np.pi / 2, -np.pi / 2], atol=1e-12)
        # The tip goes from (-1, 1) to near (1, 1) in the x-z plane.
        np.testing.assert_allclose(traj.ee[0], [-1.0, 0.0, 1.0], atol=1e-9)
        np.testing.assert_allclose(traj.ee[-1], [1.0, 0.0, 1.0], atol=0.05)


def _settling_bracket(t: np.ndarray, error: np.ndarray, band: float) -> tuple[float, float]:
    """The last sample outside the band and the next one: the settling time lies between."""
    outside = np.nonzero(np.abs(error) > band)[0]
    k = int(outside[-1])
    assert k < len(t) - 1, "never settles"
    return float(t[k]), float(t[k + 1])


def test_reproduce_metrics_agree_with_the_csvs(reproduced):
    doc = json.loads((reproduced / "metrics.json").read_text())
    scenario = doc["scenario"]
    assert scenario["robot"]["gravity"] == 10.0
    assert scenario["simulation"]["duration"] == pytest.approx(PAPER_DURATION)
    band = scenario["simulation"]["settling_band"]
    assert band == 0.05
    runs = {r["label"]: r for r in doc["section5"]["runs"]}
    assert list(runs) == list(SECTION5_FILES)
    assert runs["MPC"]["controller"]["k1"] == pytest.approx(12.25)
    assert runs["LQ"]["controller"]["R"] == pytest.approx(1 / 150)
    t_min = doc["section5"]["minimum_time"]["time"]
    assert 0.40 < t_min < 0.48  # the paper's maneuver under 100 N m (about 0.44 s)

    for label, name in SECTION5_FILES.items():
        m = runs[label]["metrics"]
        table = np.loadtxt(reproduced / name, delimiter=",", skiprows=1)
        t, q, v = table[:, 0], table[:, 1:3], table[:, 3:5]
        tau, q_ref = table[:, 5:7], table[:, 7:9]
        e = q_ref - q
        np.testing.assert_allclose(m["tau_max"], tau.max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(m["tau_min"], tau.min(axis=0), rtol=1e-12)
        step = np.sign(e[0])
        np.testing.assert_allclose(
            m["overshoot"], np.maximum(0.0, (-step * e).max(axis=0)), rtol=1e-9, atol=1e-15
        )
        for j in range(2):
            lo, hi = _settling_bracket(t, e[:, j], band)
            assert lo <= m["settling_time"][j] <= hi, (label, j)
        assert runs[label]["settling_over_minimum_time"] == pytest.approx(
            max(m["settling_time"]) / t_min, rel=1e-12
        )
        for metric, integrand in (
            ("iae", np.abs(e)),
            ("ise", e**2),
            ("effort", tau**2),
            ("work", np.abs(tau * v)),
        ):
            dt = np.diff(t)[:, None]
            integral = (0.5 * (integrand[1:] + integrand[:-1]) * dt).sum(axis=0)
            np.testing.assert_allclose(m[metric], integral, rtol=1e-9, err_msg=f"{label} {metric}")
    # The constrained MPC stays within 100 N m and settles within 0.6 s, on its saved trajectory.
    cmpc = np.loadtxt(reproduced / "cmpc.csv", delimiter=",", skiprows=1)
    assert np.max(np.abs(cmpc[:, 5:7])) <= 100.0 + 1e-9
    assert max(runs["CMPC (N = 30, |tau| <= 100)"]["metrics"]["settling_time"]) <= 0.6

    # Section 5's rows are those of the tables (w0 = 3.5 in Table 1, R = 1/150 in Table 2).
    (mpc_row,) = [r for r in doc["table1"] if r["w0"] == 3.5]
    (lq_row,) = [r for r in doc["table2"] if r["R"] == pytest.approx(1 / 150)]
    for row, key in ((mpc_row, "MPC"), (lq_row, "LQ")):
        for metric in ("tau_min", "tau_max", "settling_time", "overshoot"):
            assert row[metric] == runs[key]["metrics"][metric], (key, metric)


def test_reproduce_replay_html_is_self_contained(reproduced):
    page = (reproduced / "replay.html").read_text(encoding="utf-8")
    _assert_self_contained(page)
    commands = _commands(page)
    paths = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {"/meshcat/replay/mpc/trace", "/meshcat/replay/lq/trace"} <= paths
    assert _animation_duration(commands) == pytest.approx(PAPER_DURATION)


# ------------------------------------------------------------- replay --html
def test_replay_two_trajectories_to_html_and_speed(reproduced, tmp_path, capsys):
    mpc, lq = str(reproduced / "mpc.csv"), str(reproduced / "lq.csv")
    real = tmp_path / "real.html"
    fast = tmp_path / "fast.html"
    assert main(["replay", mpc, lq, "--html", str(real)]) == 0
    assert main(["replay", mpc, lq, "--html", str(fast), "--speed", "2"]) == 0
    err = capsys.readouterr().err
    assert f"wrote {real}" in err and f"wrote {fast}" in err
    assert _listing(tmp_path) == ["fast.html", "real.html"]

    page = real.read_text(encoding="utf-8")
    _assert_self_contained(page)
    commands = _commands(page)
    # Objects sent, and those drawn as copies of a geometry sent once (the other arms).
    (copies,) = re.findall(r"const copies = (\[.*?\]);\n", page)
    paths = {c["path"] for c in commands if c["type"] == "set_object"}
    paths |= {c["path"] for c in json.loads(copies)}
    for slug in ("mpc", "lq"):
        assert f"/meshcat/replay/{slug}/trace" in paths
        assert any(p.startswith(f"/meshcat/replay/{slug}/robot/visuals/") for p in paths)
    duration = _animation_duration(commands)
    assert duration == pytest.approx(PAPER_DURATION)
    fast_duration = _animation_duration(_commands(fast.read_text(encoding="utf-8")))
    assert fast_duration == pytest.approx(duration / 2)


# ----------------------------------------------------------------- bad input
def _three_joint_csv(path: Path) -> Path:
    header = (
        ["t"]
        + [f"{p}{i}" for p in ("q", "v", "tau", "qref") for i in (1, 2, 3)]
        + ["ee_x", "ee_y", "ee_z"]
    )
    rows = [[0.1 * k] + [0.0] * (len(header) - 1) for k in range(5)]
    lines = [",".join(header)] + [",".join(map(repr, row)) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    Trajectory.load(path)  # a valid trajectory file, only for a 3-joint robot
    return path


def _bad_columns_csv(path: Path) -> Path:
    path.write_text("time,angle1,angle2\n0,0,0\n0.1,0,0\n")
    return path


#: Bad command lines: (words the error line must hold, the arguments built from
#: the work folder ``w`` and a good trajectory CSV ``g``).
BAD_INPUT = {
    "csv-without-expected-columns": ("unexpected columns", lambda w, g: [
        "replay", _bad_columns_csv(w / "bad.csv"), "--html", w / "out.html",
    ]),
    "joint-count-mismatch": ("has 2 (joint1, joint2)", lambda w, g: [
        "replay", _three_joint_csv(w / "three.csv"), "--html", w / "out.html",
    ]),
    "missing-trajectory": ("no such file", lambda w, g: [
        "replay", w / "nope.csv", "--html", w / "out.html",
    ]),
    "output-folder-missing": ("does not exist", lambda w, g: [
        "replay", g, "--html", w / "missing" / "out.html",
    ]),
    "output-is-a-folder": ("folder", lambda w, g: ["replay", g, "--html", w / "folder"]),
    "reproduce-out-is-a-file": ("not a folder", lambda w, g: [
        "reproduce", "--out", w / "file.txt",
    ]),
    "neither-html-nor-live": ("--html", lambda w, g: ["replay", g]),
    "both-html-and-live": ("not allowed", lambda w, g: [
        "replay", g, "--html", w / "out.html", "--live",
    ]),
    "speed-not-positive": ("--speed", lambda w, g: [
        "replay", g, "--html", w / "out.html", "--speed", "0",
    ]),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD_INPUT))
def test_bad_input_is_one_line_status_2_and_no_file(case, reproduced, tmp_path, capfd, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    (work / "folder").mkdir()
    (work / "file.txt").write_text("keep me\n")
    expected, build = BAD_INPUT[case]
    args = build(work, reproduced / "mpc.csv")
    before = _listing(work)
    monkeypatch.chdir(work)

    status, stdout, stderr = run_as_user(capfd, *args)

    assert status == 2, (status, stderr)
    assert "Traceback" not in stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("twolink-pin"), lines[0]
    assert "error" in lines[0] and expected in lines[0], lines[0]
    assert stdout == ""
    # No output file, no temporary file, nothing in the folders, the file untouched.
    assert _listing(work) == before
    assert _listing(work / "folder") == []
    assert (work / "file.txt").read_text() == "keep me\n"
    assert _listing(reproduced) == sorted(EXPECTED_FILES)


@pytest.mark.parametrize("speed", [0.0, -1.0, float("nan")])
def test_reproduce_bad_speed_writes_nothing(tmp_path, speed):
    """``reproduce --out DIR --speed 0`` used to write the figures and CSVs, then fail
    on replay.html; the speed is now checked before any file is written. (Checked on
    write_paper_outputs directly: through the CLI it costs the 5 s simulation.)"""
    with pytest.raises(ParameterError, match="speed"):
        write_paper_outputs(tmp_path, [], [], None, None, speed=speed)
    assert _listing(tmp_path) == []


# ------------------------------------------------------------------ --live
def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((LOOPBACK, 0))
        return probe.getsockname()[1]


def _system_listeners(port: int) -> list[str]:
    """Local addresses of every TCP socket of this machine listening on ``port``."""
    found = []
    for name, ipv6 in (("tcp", False), ("tcp6", True)):
        table = Path(f"/proc/net/{name}")
        if not table.exists():
            continue
        for line in table.read_text().splitlines()[1:]:
            fields = line.split()
            host, hex_port = fields[1].split(":")
            if fields[3] == "0A" and int(hex_port, 16) == port:
                found.append(f"{'tcp6' if ipv6 else 'tcp'} {host}")
    return found


@dataclass
class Live:
    """A ``replay --live`` subprocess, its output files and the URL it printed."""

    proc: subprocess.Popen
    stdout: Path
    stderr: Path
    url: str = ""
    port: int = 0

    def out(self) -> str:
        return self.stdout.read_text()

    def err(self) -> str:
        return self.stderr.read_text()

    def wait_for_url(self, timeout: float = URL_TIMEOUT_S) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            match = URL_LINE.search(self.out())
            if match:
                self.url, self.port = match.group(1), int(match.group(2))
                return
            if self.proc.poll() is not None:
                pytest.fail(
                    f"replay --live exited with {self.proc.returncode} before printing its URL:\n"
                    f"{self.out()}{self.err()}"
                )
            time.sleep(0.05)
        pytest.fail(f"no URL line within {timeout} s:\n{self.out()}{self.err()}")

    def interrupt(self) -> int:
        """Ctrl-C; the exit status."""
        self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f"replay --live still running {STOP_TIMEOUT_S} s after SIGINT")


@pytest.fixture
def start_live(tmp_path):
    """Start ``replay TRAJ --live --port P`` subprocesses; all are killed at teardown."""
    started: list[Live] = []

    def start(trajectory: Path, port: int) -> Live:
        k = len(started)
        stdout, stderr = tmp_path / f"live{k}.out", tmp_path / f"live{k}.err"
        with stdout.open("w") as out, stderr.open("w") as err:
            proc = subprocess.Popen(
                [*CLI, "replay", str(trajectory), "--live", "--port", str(port)],
                cwd=tmp_path,
                env=_env(),
                preexec_fn=STOP_SIGNAL_DEFAULTS,
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=err,
            )
        live = Live(proc, stdout, stderr)
        started.append(live)
        live.wait_for_url()
        return live

    try:
        yield start
    finally:
        for live in started:
            if live.proc.poll() is None:
                live.proc.kill()
                live.proc.wait(timeout=STOP_TIMEOUT_S)


def _assert_stopped_cleanly(live: Live, status: int, ports: set[int]) -> None:
    assert status in (0, 130), (status, live.err())
    assert "Traceback" not in live.err() + live.out()
    assert "Meshcat replay stopped." in live.out()
    for port in ports:
        assert _system_listeners(port) == [], f"port {port} still listened on"
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection((LOOPBACK, live.port), timeout=HTTP_TIMEOUT_S).close()


def test_live_serves_on_loopback_only_and_stops_on_ctrl_c(reproduced, start_live):
    port = _free_port()
    live = start_live(reproduced / "mpc.csv", port)
    assert live.port == port
    assert live.url == f"http://127.0.0.1:{port}/static/"
    assert "busy" not in live.out()

    with urllib.request.urlopen(live.url, timeout=HTTP_TIMEOUT_S) as reply:
        assert reply.status == 200
        assert b"MeshCat.Viewer" in reply.read()

    sockets = listening_sockets(live.proc.pid)
    assert (LOOPBACK, port) in sockets
    assert {ip for ip, _ in sockets} == {LOOPBACK}, sockets
    assert live.proc.poll() is None, "the server stopped by itself"

    status = live.interrupt()
    _assert_stopped_cleanly(live, status, {p for _, p in sockets})


def test_live_busy_port_takes_the_next_one_and_says_so(reproduced, start_live):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as blocker:
        blocker.bind((LOOPBACK, 0))
        blocker.listen(1)
        busy = blocker.getsockname()[1]
        live = start_live(reproduced / "mpc.csv", busy)
        assert live.port > busy
        notes = [line for line in (live.out() + live.err()).splitlines() if "busy" in line]
        assert notes, live.out() + live.err()
        assert any(str(busy) in n and str(live.port) in n for n in notes), notes
        sockets = listening_sockets(live.proc.pid)
        assert (LOOPBACK, live.port) in sockets
        assert {ip for ip, _ in sockets} == {LOOPBACK}, sockets
        status = live.interrupt()
    _assert_stopped_cleanly(live, status, {p for _, p in sockets})


# `find()` creates missing nodes, so existence is tested by walking `children`.
JS_ROBOT_SHOWN = """
() => {
    if (typeof viewer === "undefined") { return null; }
    let n = viewer.scene_tree;
    for (const part of ["meshcat", "replay", "mpc"]) {
        if (!(part in n.children)) { return null; }
        n = n.children[part];
    }
    const visuals = n.children.robot && n.children.robot.children.visuals;
    const trace = n.children.trace && n.children.trace.children["<object>"];
    if (!visuals || !trace) { return null; }
    const links = Object.values(visuals.children)
        .filter(c => "<object>" in c.children)
        .map(c => c.children["<object>"].object.type);
    if (links.length === 0 || !(viewer.animator.duration > 0)) { return null; }
    return {links: links, trace: trace.object.type, duration: viewer.animator.duration};
}
"""


@pytest.fixture(scope="module")
def chromium() -> str:
    """Chromium's path; skips (or fails under TWOLINK_REQUIRE_BROWSER=1) before any work."""
    return require_chromium()


@pytest.mark.browser
@pytest.mark.slow
def test_live_url_shows_the_robot_in_chromium(chromium, reproduced, start_live):
    live = start_live(reproduced / "mpc.csv", _free_port())
    with launch_chromium() as browser:
        page = browser.new_page(viewport={"width": 640, "height": 480})
        page.goto(live.url)
        handle = page.wait_for_function(JS_ROBOT_SHOWN, timeout=BROWSER_TIMEOUT_MS)
        shown = handle.json_value()
        page.close()
    assert len(shown["links"]) == 4  # two link cylinders and two tip masses
    assert set(shown["links"]) == {"Mesh"}
    assert shown["trace"] == "Mesh"  # a tube, not a 1-px line
    # The motion, then its final pose held (HOLD_S) before a replay starts again.
    assert shown["duration"] == pytest.approx(PAPER_DURATION + HOLD_S, abs=1 / 30)
    status = live.interrupt()
    _assert_stopped_cleanly(live, status, {live.port})
