"""A Dask scheduler given by address: checked before a client exists, one line on failure.

A server that accepts a connection and never answers is refused within the
connect timeout (Dask's handshake alone would wait for ever); an address of
another scheme is refused before any client exists (no ``Client.__del__``
report afterwards); Ctrl-C while waiting for the handshake ends the wait at once.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from _cli import assert_user_error, deadline

from twolink_pin import cli
from twolink_pin.studies import sweep_executors
from twolink_pin.studies.sweep_dask import SchedulerError, check_scheme, probe_scheduler


@pytest.fixture(scope="module", autouse=True)
def _needs_distributed():
    """Skip without Dask's ``distributed``, imported when these tests run (not while every
    worker collects the suite)."""
    pytest.importorskip("distributed")


#: The connect timeout the tests run with [s].
TIMEOUT = 1.0
#: Longest a refusal may take beyond the timeout (imports, the grid) [s].
SLACK = 30.0


class SilentServer:
    """A socket on 127.0.0.1 (a free port) that accepts connections and never answers."""

    def __init__(self) -> None:
        self.socket = socket.socket()
        self.socket.bind(("127.0.0.1", 0))
        self.socket.listen(8)
        self.socket.settimeout(0.1)
        self.address = f"tcp://127.0.0.1:{self.socket.getsockname()[1]}"
        self.accepted = threading.Event()
        self._stop = threading.Event()
        self._held: list[socket.socket] = []
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self.socket.accept()
            except (TimeoutError, OSError):
                continue
            self._held.append(conn)
            self.accepted.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        for conn in self._held:
            conn.close()
        self.socket.close()


@pytest.fixture
def silent():
    server = SilentServer()
    yield server
    server.close()


@pytest.fixture
def short_timeout(monkeypatch):
    monkeypatch.setattr(sweep_executors, "CONNECT_TIMEOUT", TIMEOUT)


def scenario_file(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(
        '[robot]\nname = "two_link"\ngravity = 10.0\n[simulation]\nduration = 0.2\n'
        '[[controllers]]\nlabel = "MPC"\nkind = "mpc"\nw0 = 3.5\nzeta = 0.9\n'
    )
    return path


def sweep_cli(capsys, *argv) -> tuple[int, str, str]:
    status = cli.main(["sweep", *map(str, argv)])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("address", ["http://127.0.0.1:8786", "udp://127.0.0.1:8786", "8786"])
def test_an_address_of_another_scheme_is_refused_before_any_client(address):
    with pytest.raises(SchedulerError, match="expected a Dask scheduler address tcp://"):
        check_scheme(address)


@pytest.mark.parametrize("address", ["tcp://h:1", "TLS://h:1", "ws://h:1", "wss://h:1"])
def test_the_schemes_of_dask_over_a_network_are_accepted(address):
    check_scheme(address)


def test_a_server_that_never_answers_is_refused_within_the_timeout(silent):
    start = time.monotonic()
    with deadline(TIMEOUT + SLACK), pytest.raises(SchedulerError, match="no Dask handshake"):
        probe_scheduler(silent.address, TIMEOUT)
    assert silent.accepted.is_set()  # it did connect: the handshake is what was bounded
    assert time.monotonic() - start < TIMEOUT + 5.0


def test_nothing_listening_is_refused_within_the_timeout():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"  # bound, not listening: refused
        with deadline(TIMEOUT + SLACK), pytest.raises(SchedulerError, match="cannot reach"):
            probe_scheduler(address, TIMEOUT)


def test_sweep_cli_to_a_silent_server_is_one_line_and_writes_nothing(
    capsys, tmp_path, silent, short_timeout
):
    out = tmp_path / "never"
    with deadline(TIMEOUT + SLACK):
        status, _, err = sweep_cli(capsys, scenario_file(tmp_path), "--param",
                                   "controllers.MPC.w0=2,3", "--out", out,
                                   "--scheduler", silent.address)  # fmt: skip
    assert_user_error(status, err, "--scheduler", silent.address, "no Dask handshake")
    assert not out.exists()


@pytest.mark.parametrize("scheme", ["http", "udp"])
def test_sweep_cli_to_another_scheme_is_one_line(capsys, tmp_path, scheme):
    address = f"{scheme}://127.0.0.1:8786"
    status, _, err = sweep_cli(capsys, scenario_file(tmp_path), "--param",
                               "controllers.MPC.w0=2", "--out", tmp_path / "o",
                               "--scheduler", address)  # fmt: skip
    assert_user_error(status, err, "--scheduler", address, f"scheme '{scheme}'")


@pytest.fixture
def ctrl_c_raises():
    """Python's own SIGINT handler for the test, also where this process ignores SIGINT
    (a job started in the background, nohup): Ctrl-C raises KeyboardInterrupt."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def test_ctrl_c_during_the_handshake_ends_the_wait_at_once(silent, ctrl_c_raises):
    main = threading.main_thread().ident

    def interrupt_once_connected() -> None:
        if silent.accepted.wait(30):
            # A real signal to the main thread: it interrupts the wait in select(),
            # as Ctrl-C does (_thread.interrupt_main only sets a flag).
            signal.pthread_kill(main, signal.SIGINT)

    threading.Thread(target=interrupt_once_connected, daemon=True).start()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        probe_scheduler(silent.address, 60.0)
    assert time.monotonic() - start < 30.0  # the interrupt, not the 60-s timeout


def _cli_process(*argv: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", "twolink_pin.cli", *argv],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        # The child handles SIGINT even where this process ignores it (nohup, CI).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip


def test_the_command_refuses_another_scheme_without_a_client_report(tmp_path):
    """A process of its own: ``Client.__del__`` would report at exit, after the error line."""
    proc = _cli_process("sweep", str(scenario_file(tmp_path)), "--param",
                        "controllers.MPC.w0=2", "--out", str(tmp_path / "o"),
                        "--scheduler", "http://127.0.0.1:8786")  # fmt: skip
    _, err = proc.communicate(timeout=120)
    assert_user_error(proc.returncode, err, "--scheduler", "scheme 'http'")
    assert "Exception ignored" not in err


def test_the_command_interrupted_while_waiting_for_a_silent_server(tmp_path, silent):
    """Ctrl-C while the handshake waits: one line, status 130, at once."""
    proc = _cli_process("sweep", str(scenario_file(tmp_path)), "--param",
                        "controllers.MPC.w0=2", "--out", str(tmp_path / "o"),
                        "--scheduler", silent.address)  # fmt: skip
    try:
        assert silent.accepted.wait(120), "the command never connected"
        proc.send_signal(signal.SIGINT)
        start = time.monotonic()
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    # Before the connect timeout would have ended the wait (with status 2).
    assert time.monotonic() - start < sweep_executors.CONNECT_TIMEOUT
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["twolink-pin: interrupted"], err
    assert not (tmp_path / "o").exists()
