"""The one output writer (twolink_pin.outputs): all files or none, nothing lost.

Failures are injected (a rename or a write that fails on the second file, a
full tmpfs, signals sent while a process is held inside its write phase); in
every case each file that existed before is compared byte for byte and mode
for mode, and the folder is searched for temporaries.
"""

from __future__ import annotations

import os
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from _signals import STOP_SIGNAL_DEFAULTS

from twolink_pin import outputs
from twolink_pin.exceptions import OutputPathError
from twolink_pin.outputs import (
    Interrupted,
    check_output_path,
    prepare_output_dir,
    remove_stale_temporaries,
    write_outputs,
)

REPO = Path(__file__).resolve().parents[1]


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """``{name: (bytes, mode)}`` of the regular files in ``folder`` (not our temporaries)."""
    out = {}
    for p in sorted(folder.iterdir()):
        if p.is_file() and not p.is_symlink() and outputs.TEMP_MARK not in p.name:
            out[p.name] = (p.read_bytes(), stat.S_IMODE(p.stat().st_mode))
    return out


def temporaries(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if outputs.TEMP_MARK in p.name]


@pytest.fixture
def existing(tmp_path):
    """Two files that exist before the run (modes 0600 and 0640) and the folder's snapshot."""
    (tmp_path / "a.npz").write_bytes(b"old a")
    (tmp_path / "b.html").write_bytes(b"old b")
    os.chmod(tmp_path / "a.npz", 0o600)
    os.chmod(tmp_path / "b.html", 0o640)
    return tmp_path, snapshot(tmp_path)


# ---------------------------------------------------------------- success
def test_writes_every_file_and_keeps_modes(existing):
    folder, _ = existing
    paths = write_outputs(
        {folder / "a.npz": b"new a", folder / "b.html": b"new b", folder / "c": b""}
    )
    assert paths == [folder / "a.npz", folder / "b.html", folder / "c"]
    after = snapshot(folder)
    assert after["a.npz"] == (b"new a", 0o600)
    assert after["b.html"] == (b"new b", 0o640)
    umask = os.umask(0)
    os.umask(umask)
    assert after["c"] == (b"", 0o666 & ~umask)
    assert temporaries(folder) == []


def test_symlink_is_written_through(tmp_path):
    real = tmp_path / "real.csv"
    real.write_bytes(b"old")
    os.chmod(real, 0o604)
    link = tmp_path / "link.csv"
    link.symlink_to(real.name)
    write_outputs({link: b"new"})
    assert link.is_symlink() and os.readlink(link) == real.name
    assert real.read_bytes() == b"new"
    assert stat.S_IMODE(real.stat().st_mode) == 0o604


def test_large_file_is_written_whole(tmp_path):
    data = os.urandom(3 * (1 << 20) + 17)  # several write chunks
    write_outputs({tmp_path / "big.bin": data})
    assert (tmp_path / "big.bin").read_bytes() == data


# ---------------------------------------------------------------- failures
@pytest.mark.parametrize("failing", ["replace", "write", "link"])
def test_failure_on_second_file_restores_everything(existing, monkeypatch, failing):
    folder, before = existing
    real = getattr(os, failing)
    calls = []

    def flaky(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(os, failing, flaky)
    files = {folder / "a.npz": b"new a" * 1000, folder / "b.html": b"new b", folder / "c": b"c"}
    with pytest.raises(OutputPathError, match="No space left on device"):
        write_outputs(files)
    monkeypatch.undo()
    assert len(calls) >= 2
    assert snapshot(folder) == before
    assert temporaries(folder) == []


def test_interrupt_during_rename_restores_everything(existing, monkeypatch):
    folder, before = existing
    real = os.replace
    calls = []

    def interrupted(*args):
        calls.append(args)
        real(*args)
        if len(calls) == 1:  # after the first rename: the old a.npz is gone from its name
            raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_outputs({folder / "a.npz": b"new a", folder / "b.html": b"new b"})
    monkeypatch.undo()
    assert snapshot(folder) == before
    assert temporaries(folder) == []


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a small tmpfs needs root")
def test_full_disk_keeps_the_old_files(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)])
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        (mount / "x.npz").write_bytes(b"earlier run")
        os.chmod(mount / "x.npz", 0o600)
        before = snapshot(mount)
        big = {mount / "x.npz": b"n" * 16_000, mount / "x.html": b"h" * 200_000}
        with pytest.raises(OutputPathError, match="x.html: No space left"):
            write_outputs(big)
        assert snapshot(mount) == before
        assert temporaries(mount) == []
    finally:
        subprocess.run(["umount", str(mount)], check=True)


# ---------------------------------------------------------------- refusals
def test_non_regular_targets_are_refused(tmp_path):
    fifo = tmp_path / "pipe.html"
    os.mkfifo(fifo)
    sock_path = tmp_path / "s.html"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(sock_path))
        for target, kind in [
            (fifo, "named pipe"),
            (Path("/dev/null"), "character device"),
            (sock_path, "socket"),
            (tmp_path, "folder"),
        ]:
            with pytest.raises(OutputPathError, match=kind):
                write_outputs({target: b"x"})
            with pytest.raises(OutputPathError, match=f"--html is an? {kind}"):
                check_output_path(target, suffixes=(), what="--html")
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    assert temporaries(tmp_path) == []


def test_inputs_are_refused_through_symlinks_and_hard_links(tmp_path):
    traj = tmp_path / "traj.csv"
    traj.write_bytes(b"t,q1\n")
    (tmp_path / "alias.csv").symlink_to(traj)
    os.link(traj, tmp_path / "hard.csv")
    for target in (
        traj,
        tmp_path / "alias.csv",
        tmp_path / "hard.csv",
        Path(f"{tmp_path}/./traj.csv"),
    ):
        with pytest.raises(OutputPathError, match="also an input"):
            check_output_path(target, suffixes=(), inputs=[traj], what="--html")
        with pytest.raises(OutputPathError, match="also an input"):
            write_outputs({target: b"<html>"}, inputs=[traj])
    assert traj.read_bytes() == b"t,q1\n"


def test_suffix_missing_folder_and_twice_the_same_file(tmp_path):
    with pytest.raises(
        OutputPathError, match=r"--html must end in \.html \(its suffix is '\.csv'\)"
    ):
        check_output_path(tmp_path / "x.csv", suffixes=(".html",), what="--html")
    with pytest.raises(
        OutputPathError, match=r"--save must end in .csv or .npz \(it has no suffix\)"
    ):
        check_output_path(tmp_path / "x", suffixes=(".csv", ".npz"), what="--save")
    assert check_output_path(tmp_path / "X.HTML", suffixes=(".html",)) == tmp_path / "X.HTML"
    with pytest.raises(OutputPathError, match="folder .*nowhere does not exist"):
        check_output_path(tmp_path / "nowhere" / "x.html", suffixes=())
    (tmp_path / "l").symlink_to("x")
    with pytest.raises(OutputPathError, match="written twice"):
        write_outputs({tmp_path / "x": b"1", tmp_path / "l": b"2"})
    assert not (tmp_path / "x").exists()


def test_unwritable_folder_is_caught_early():
    # /proc refuses new files, also for root.
    with pytest.raises(OutputPathError, match="--out: folder /proc is not writable"):
        check_output_path("/proc/x.csv", suffixes=(".csv",))
    with pytest.raises(OutputPathError, match="--out"):
        prepare_output_dir("/proc/newdir")


def test_prepare_output_dir(tmp_path):
    out = prepare_output_dir(tmp_path / "a" / "b")
    assert out.is_dir() and list(out.iterdir()) == []
    (tmp_path / "file").write_bytes(b"")
    with pytest.raises(OutputPathError, match="--dir exists and is not a folder"):
        prepare_output_dir(tmp_path / "file", what="--dir")


# -------------------------------------------------------- stale temporaries
def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    dead = _dead_pid()
    stale = [
        tmp_path / f".x.npz.twolink-pin-{dead}-0a1b.tmp",
        tmp_path / f".y.twolink-pin-{dead}-ff.bak",
    ]
    alive = tmp_path / f".x.npz.twolink-pin-{os.getppid()}-0a1b.tmp"  # a live process
    other = tmp_path / ".x.npz.tmp"  # not our pattern
    for p in (*stale, alive, other):
        p.write_bytes(b"")
    write_outputs({tmp_path / "x.npz": b"new"})
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([alive.name, other.name, "x.npz"])
    assert remove_stale_temporaries(tmp_path) == []


# ----------------------------------------------------------------- signals
HOLD = """
import os, sys, time
from pathlib import Path
_fsync = os.fsync
def held_fsync(fd):  # the first fsync of a temporary: tell the test, then wait
    if not os.environ.get("HELD"):
        os.environ["HELD"] = "1"
        Path(sys.argv[2]).write_text("in write phase")
        for _ in range(12):
            time.sleep(0.05)
    return _fsync(fd)
os.fsync = held_fsync
"""


def hold_env(tmp_path: Path) -> dict[str, str]:
    """Environment whose sitecustomize holds a process inside its first temporary's fsync."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(HOLD)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(REPO)])
    return env


def send_when_held(proc: subprocess.Popen, marker: Path, signum: int) -> None:
    deadline = time.monotonic() + 60
    while not marker.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "never reached the write phase"
        time.sleep(0.01)
    proc.send_signal(signum)


WRITER = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    from twolink_pin.outputs import Interrupted, write_outputs
    folder = Path(sys.argv[1])
    try:
        write_outputs({folder / "a.npz": b"new a", folder / "b.html": b"new b", folder / "c": b"c"})
    except Interrupted as error:
        print(error.signum, file=sys.stderr)
        sys.exit(error.exit_status)
    """
)


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_signal_during_write_restores_everything(existing, signame):
    folder, before = existing
    work = folder.parent / f"{folder.name}-work"
    work.mkdir()
    marker = work / "held"
    signum = getattr(signal, signame)
    env = hold_env(work)
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(folder), str(marker)],
        env=env,
        preexec_fn=STOP_SIGNAL_DEFAULTS,
        stderr=subprocess.PIPE,
        text=True,
    )
    send_when_held(proc, marker, signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum, err
    assert err.strip() == str(int(signum))
    assert snapshot(folder) == before
    assert temporaries(folder) == []


def test_sigkill_leaves_temporaries_that_the_next_write_removes(existing):
    folder, before = existing
    work = folder.parent / f"{folder.name}-work"
    work.mkdir()
    marker = work / "held"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(folder), str(marker)], env=hold_env(work)
    )
    send_when_held(proc, marker, signal.SIGKILL)
    proc.wait(timeout=60)
    assert snapshot(folder) == before  # the old files are untouched ...
    assert len(temporaries(folder)) == 1  # ... but a temporary is left
    write_outputs({folder / "d": b"d"})
    assert temporaries(folder) == []
    assert snapshot(folder)["a.npz"] == before["a.npz"]


def test_interrupted_exit_status():
    assert Interrupted(signal.SIGINT).exit_status == 130
    assert Interrupted(signal.SIGTERM).exit_status == 143
    assert isinstance(Interrupted(signal.SIGHUP), KeyboardInterrupt)
