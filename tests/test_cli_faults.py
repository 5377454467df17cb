"""The command line under faults (full disk, signals, closed pipes): no lost file, no traceback.

Each case runs the real command (in a subprocess where a signal, a full disk
during ``simulate``, an unwritable stdout or the process's exit is involved;
in-process through :func:`twolink_pin.cli.main` otherwise, and for ``reproduce``
on a full disk, whose simulations are shared with the other tests of the process)
and checks the exit status, that stderr is one line naming the flag or file,
that no traceback is printed, and for every output case that the files that
existed before are byte for byte and mode for mode what they were, with no
temporary left.
"""

from __future__ import annotations

import asyncio
import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _cli import assert_user_error, run, run_as_user, run_quietly
from _shared_runs import REPRODUCE_GROUP
from _signals import STOP_SIGNAL_DEFAULTS

from twolink_pin import outputs
from twolink_pin.models.assets import TWO_LINK_URDF

REPO = Path(__file__).resolve().parents[1]
CLI = (sys.executable, "-m", "twolink_pin.cli")
TIMEOUT_S = 120.0
INTERRUPTED = "twolink-pin: interrupted"

#: A sitecustomize that holds the process at one point (env HOLD_AT):
#: "fsync" (inside the write phase) or "import:NAME" (while NAME is imported);
#: it writes HOLD_MARKER when it gets there and waits HOLD_SECONDS.
HOLD = """
import os, sys, time
from pathlib import Path
_at, _marker = os.environ.get("HOLD_AT", ""), os.environ.get("HOLD_MARKER", "")
_seconds = float(os.environ.get("HOLD_SECONDS", "1.5"))
def _hold():
    Path(_marker).write_text("held")
    end = time.monotonic() + _seconds
    while time.monotonic() < end:
        time.sleep(0.02)
if _at == "fsync":
    _fsync, _done = os.fsync, []
    def _held_fsync(fd):
        if not _done:
            _done.append(1)
            _hold()
        return _fsync(fd)
    os.fsync = _held_fsync
elif _at.startswith("import:"):
    _name = _at.split(":", 1)[1]
    class _HoldFinder:
        done = False
        @classmethod
        def find_spec(cls, name, path=None, target=None):
            if name == _name and not cls.done:
                cls.done = True
                _hold()
            return None
    sys.meta_path.insert(0, _HoldFinder)
"""


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """``{name: (bytes, mode)}`` of the regular files in ``folder``."""
    return {
        p.name: (p.read_bytes(), stat.S_IMODE(p.stat().st_mode))
        for p in sorted(folder.iterdir())
        if p.is_file() and not p.is_symlink() and outputs.TEMP_MARK not in p.name
    }


def temporaries(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if outputs.TEMP_MARK in p.name]


def env_with_hold(tmp_path: Path, at: str = "", seconds: float = 0.5) -> dict[str, str]:
    site = tmp_path / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(HOLD)
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(site), str(REPO)]),
        "PYTHONUNBUFFERED": "1",
        "HOLD_AT": at,
        "HOLD_MARKER": str(tmp_path / "held"),
        "HOLD_SECONDS": str(seconds),
    }


def cli(*args, cwd: Path, **kwargs) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, *map(str, args)],
        cwd=cwd,
        capture_output=kwargs.pop("capture_output", True),
        text=True,
        timeout=TIMEOUT_S,
        check=False,
        **kwargs,
    )


def one_error_line(err: str, *fragments: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("twolink-pin: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def signal_when_held(proc: subprocess.Popen, marker: Path, signum: int) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    while not marker.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "never reached the held point"
        time.sleep(0.01)
    proc.send_signal(signum)


@pytest.fixture(scope="module")
def traj_csv(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("traj") / "traj.csv"
    status, _, err = run_quietly("simulate", "--duration", "0.5", "--save", path)
    assert status == 0, err
    return path


# -------------------------------------------------- 1. outputs: all or nothing
@pytest.fixture
def small_disk(tmp_path):
    """A 256 KiB tmpfs (root only): room for a short trajectory, not for an HTML replay."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mount = tmp_path / "disk"
    mount.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mount)]).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_simulate_full_disk_keeps_the_earlier_file(small_disk):
    (small_disk / "x.npz").write_bytes(b"the user's earlier run")
    os.chmod(small_disk / "x.npz", 0o600)
    before = snapshot(small_disk)
    done = cli(
        "simulate", "--duration", "0.5", "--save", "x.npz", "--html", "x.html", cwd=small_disk
    )
    assert done.returncode == 2
    one_error_line(done.stderr, "No space left on device")
    assert done.stdout == ""
    assert snapshot(small_disk) == before and temporaries(small_disk) == []


@REPRODUCE_GROUP
@pytest.mark.usefixtures("one_run_per_scenario")
def test_reproduce_full_disk_leaves_nothing_and_prints_nothing(small_disk, capfd):
    """In this process (what fills is the disk, not the process): file descriptors 1 and 2
    captured, every warning Python would print appended to stderr."""
    out = small_disk / "out"
    out.mkdir()
    (out / "mpc.csv").write_bytes(b"an earlier mpc.csv")
    before = snapshot(out)
    status, stdout, stderr = run_as_user(capfd, "reproduce", "--out", out)
    assert status == 2
    one_error_line(stderr, "No space left on device")
    assert stdout == ""  # no table printed before the files were written
    assert snapshot(out) == before and temporaries(out) == []


def test_replay_html_over_its_input_is_refused(capsys, traj_csv, tmp_path):
    before = traj_csv.read_bytes()
    alias = tmp_path / "alias.html"
    alias.symlink_to(traj_csv)
    hard = tmp_path / "hard.html"
    os.link(traj_csv, hard)
    status, out, err = run(capsys, "replay", str(traj_csv), "--html", str(traj_csv))
    assert_user_error(status, err, "--html must end in .html", str(traj_csv))
    for target in (alias, hard):  # the right suffix, but the same file
        status, out, err = run(capsys, "replay", str(traj_csv), "--html", str(target))
        assert_user_error(status, err, "--html is also an input", str(traj_csv))
        assert out == ""
    assert traj_csv.read_bytes() == before


@pytest.mark.parametrize("name", ["x.csv", "x", "x.html.txt"])
def test_replay_html_suffix(capsys, traj_csv, tmp_path, name):
    status, _, err = run(capsys, "replay", str(traj_csv), "--html", str(tmp_path / name))
    assert_user_error(status, err, "--html must end in .html")
    assert list(tmp_path.iterdir()) == []


def test_existing_file_keeps_its_mode_and_symlink_is_followed(capsys, tmp_path):
    save = tmp_path / "run.csv"
    save.write_bytes(b"old")
    os.chmod(save, 0o600)
    link = tmp_path / "link.csv"
    link.symlink_to(save.name)
    status, _, err = run(capsys, "simulate", "--duration", "0.2", "--save", str(link))
    assert status == 0, err
    assert err.strip() == f"twolink-pin: wrote {link}"
    assert link.is_symlink() and save.read_text().startswith("t,q1,q2")
    assert stat.S_IMODE(save.stat().st_mode) == 0o600
    assert temporaries(tmp_path) == []


def test_special_files_are_refused(capsys, tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    status, _, err = run(capsys, "simulate", "--save", str(fifo))
    assert_user_error(status, err, "--save", "named pipe")
    device = tmp_path / "null.urdf"
    device.symlink_to("/dev/null")  # a character device behind a symlink
    status, out, err = run(capsys, "urdf", "--out", str(device))
    assert_user_error(status, err, "--out", "character device")
    assert out == ""
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode) and stat.S_ISFIFO(fifo.stat().st_mode)
    status, _, err = run(capsys, "urdf", "--out", str(tmp_path / "arm.txt"))
    assert_user_error(status, err, "--out must end in .urdf or .xml")


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_signal_in_the_write_phase_restores_everything(tmp_path, signame):
    work = tmp_path / "work"
    work.mkdir()
    (work / "x.npz").write_bytes(b"earlier npz")
    (work / "x.html").write_bytes(b"earlier html")
    os.chmod(work / "x.npz", 0o600)
    before = snapshot(work)
    signum = getattr(signal, signame)
    proc = subprocess.Popen(
        [*CLI, "simulate", "--duration", "0.5", "--save", "x.npz", "--html", "x.html"],
        cwd=work,
        env=env_with_hold(tmp_path, "fsync"),
        preexec_fn=STOP_SIGNAL_DEFAULTS,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    signal_when_held(proc, tmp_path / "held", signum)
    out, err = proc.communicate(timeout=TIMEOUT_S)
    assert proc.returncode == 128 + signum, err
    assert err.strip() == INTERRUPTED and out == ""
    assert snapshot(work) == before and temporaries(work) == []


# ------------------------------------------------ 3. inputs that reached tracebacks
@pytest.mark.parametrize(
    "content",
    [os.urandom(300), b"t,q1\xff\xfe\n1,2\n", b"\x00\x01\x02" * 50],
    ids=["random", "latin-1", "nul"],
)
def test_replay_of_a_binary_file(capsys, tmp_path, content):
    path = tmp_path / "junk.csv"
    path.write_bytes(content)
    status, _, err = run(capsys, "replay", str(path), "--html", str(tmp_path / "r.html"))
    assert_user_error(status, err, str(path))
    npz = tmp_path / "junk.npz"
    npz.write_bytes(content)
    status, _, err = run(capsys, "replay", str(npz), "--html", str(tmp_path / "r.html"))
    assert_user_error(status, err, str(npz), "not a valid .npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.csv", "junk.npz"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("argv", [["simulate", "--duration", "0.2"], ["--help"], ["--version"]])
def test_full_stdout_is_one_line_and_exit_1(tmp_path, argv):
    with open("/dev/full", "w") as full:
        done = cli(*argv, cwd=tmp_path, stdout=full, stderr=subprocess.PIPE, capture_output=False)
    assert done.returncode == 1
    one_error_line(done.stderr, "standard output", "No space left on device")


@pytest.mark.slow
def test_closed_pipe_is_quiet(tmp_path):
    proc = subprocess.Popen(
        [*CLI, "reproduce"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.readline()
    proc.stdout.close()  # like `| head -1`
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=TIMEOUT_S) == 0 and err == ""


@pytest.mark.parametrize(
    "hold",
    ["import:scipy.linalg", "import:pinocchio", "import:meshcat"],
    ids=["importing-scipy", "importing-pinocchio", "importing-meshcat-at-run-time"],
)
def test_ctrl_c_at_any_moment(tmp_path, hold):
    # The LQ law imports scipy.linalg (its Riccati equation) when it is built.
    proc = subprocess.Popen(
        [*CLI, "simulate", "--controller", "lq", "--duration", "0.5", "--html", "x.html"],
        cwd=tmp_path,
        env=env_with_hold(tmp_path, hold),
        preexec_fn=STOP_SIGNAL_DEFAULTS,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    signal_when_held(proc, tmp_path / "held", signal.SIGINT)
    out, err = proc.communicate(timeout=TIMEOUT_S)
    assert proc.returncode == 130 and err.strip() == INTERRUPTED and out == "", err
    assert [p.name for p in tmp_path.iterdir() if p.suffix == ".html"] == []


def live_url(proc: subprocess.Popen) -> str:
    line = proc.stdout.readline()
    match = re.search(r"Meshcat replay at (http://127\.0\.0\.1:(\d+)/\S*)", line)
    assert match, line + proc.stderr.read()
    return f"ws://127.0.0.1:{match.group(2)}/"


def test_ctrl_c_while_a_library_swallows_it(tmp_path, traj_csv):
    # trimesh (imported by yourdfpy, which checks a user's URDF) wraps `from
    # scipy.spatial import cKDTree` in `except BaseException`: a Ctrl-C there was
    # lost, and the live server ran on. Hold the process inside that import and
    # press Ctrl-C. (The bundled arm's file is not checked: a copy of it is.)
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(TWO_LINK_URDF.read_bytes())
    proc = subprocess.Popen(
        [*CLI, "replay", str(traj_csv), "--urdf", str(urdf), "--live", "--port", "0"],
        cwd=tmp_path,
        env=env_with_hold(tmp_path, "import:scipy.spatial"),
        preexec_fn=STOP_SIGNAL_DEFAULTS,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        signal_when_held(proc, tmp_path / "held", signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130 and err.strip() == INTERRUPTED, err
    assert "Meshcat replay at" not in out  # stopped before serving


JUNK = [
    "hello",
    b"\xff\xfe\x00binary",
    "[1, 2, 3]",
    '{"data": 5}',
    '{"data": "data:image/png;base64,!!notbase64"}',
    '{"data": "data:image/png;base64,iVBORw0KGgo="}',  # valid, but nobody asked
    "[" * 100_000,
]


async def _send_junk_then_connect(url: str) -> bytes:
    from tornado.websocket import websocket_connect

    junk_client = await websocket_connect(url)
    for message in JUNK:
        await junk_client.write_message(message, binary=isinstance(message, bytes))
    await asyncio.sleep(0.5)
    junk_client.close()
    fresh = await websocket_connect(url)  # the server goes on: a new viewer gets the scene
    first = await asyncio.wait_for(fresh.read_message(), 10)
    fresh.close()
    return first


def test_live_server_logs_junk_websocket_messages_and_goes_on(tmp_path, traj_csv):
    proc = subprocess.Popen(
        [*CLI, "replay", str(traj_csv), "--live", "--port", "0"],
        cwd=tmp_path,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        preexec_fn=STOP_SIGNAL_DEFAULTS,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        scene = asyncio.run(_send_junk_then_connect(live_url(proc)))
        assert scene  # a scene command reached the new viewer
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    lines = err.strip().splitlines()
    assert "Traceback" not in err, err
    assert lines[-1] == INTERRUPTED
    ignored = [ln for ln in lines if ln.startswith("Meshcat server: ignored a websocket message")]
    assert len(ignored) == len(JUNK) == len(lines) - 1, err
    assert proc.returncode == 130


# --------------------------------------------------------- 5. first-use edges
def test_version_and_help(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exit_:
        run(capsys, "--version")
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"twolink-pin {version('twolink-pin')}"
    with pytest.raises(SystemExit):
        run(capsys, "reproduce", "--help")
    text = capsys.readouterr().out
    assert "D (%) = 100 x" in text and "%%" not in text


@pytest.mark.parametrize(
    "argv",
    [["simulate", "--w0", "x"], ["simulate", "--nope"], ["reproduce", "--format", "xml"], []],
)
def test_one_error_prefix(capsys, argv):
    status, _, err = run(capsys, *argv)
    assert_user_error(status, err)
    assert err.startswith("twolink-pin: error: ") and "twolink-pin simulate:" not in err


def test_simulate_says_what_it_wrote(capsys, tmp_path):
    save, page = tmp_path / "run.npz", tmp_path / "run.html"
    status, out, err = run(
        capsys, "simulate", "--duration", "0.2", "--save", str(save), "--html", str(page)
    )
    assert status == 0 and out.startswith("robot: ")  # the results on stdout, the notes on stderr
    assert err.strip().splitlines() == [f"twolink-pin: wrote {save}", f"twolink-pin: wrote {page}"]


def test_server_ignores_junk_but_forwards_an_image_it_asked_for(caplog):
    import base64
    import threading

    import zmq

    from twolink_pin.visualization.meshcat_server import MeshcatServer

    png = b"\x89PNG\r\n\x1a\n-the-image-"
    got: list[bytes] = []

    def ignored() -> list[str]:
        messages = [r.getMessage() for r in caplog.records]
        return [m for m in messages if "ignored a websocket message" in m]

    def ask_for_an_image(zmq_url: str) -> None:
        context = zmq.Context()
        req = context.socket(zmq.REQ)
        req.setsockopt(zmq.RCVTIMEO, 10_000)
        req.setsockopt(zmq.LINGER, 0)
        try:
            req.connect(zmq_url)
            req.send_multipart([b"capture_image", b"", b"capture-command"])
            got.append(req.recv())
        finally:
            req.close()
            context.term()

    async def viewer(url: str, zmq_url: str) -> None:
        from tornado.websocket import websocket_connect

        ws = await websocket_connect(url)
        await ws.write_message("not json")  # junk: logged and ignored
        await ws.write_message('{"data": "data:image/png;base64,AAAA"}')  # not asked for
        for _ in range(500):  # both are handled before an image is asked for
            if len(ignored()) == 2:
                break
            await asyncio.sleep(0.01)
        asker = threading.Thread(target=ask_for_an_image, args=(zmq_url,))
        asker.start()
        while await asyncio.wait_for(ws.read_message(), 10) != b"capture-command":
            pass  # scene commands sent on connection
        reply = base64.b64encode(png).decode()
        await ws.write_message(f'{{"data": "data:image/png;base64,{reply}"}}')
        await asyncio.get_running_loop().run_in_executor(None, asker.join, 15)
        ws.close()

    with caplog.at_level("WARNING"), MeshcatServer(port=0) as server:
        asyncio.run(viewer(f"ws://127.0.0.1:{server.port}/", server.zmq_url))
        assert server.running
    assert got == [png]
    assert ignored() == [
        "Meshcat server: ignored a websocket message: not JSON (8 str)",
        "Meshcat server: ignored a websocket message: an image that was not asked for",
    ]
