"""Shared helpers of the replay tests: a headless Chromium, socket listing, test runs.

- :func:`require_chromium` finds Debian's ``chromium`` (and Playwright for
  Python); without them the calling test is skipped with the reason, unless
  ``TWOLINK_REQUIRE_BROWSER=1`` is set (CI), in which case it fails.
- :func:`launch_chromium` starts it through Playwright with
  ``executable_path`` (no downloaded browser) and the flags known to work
  headless with SwiftShader WebGL; Playwright gives it a fresh profile.
- :func:`listening_sockets` lists the TCP sockets this process listens on, read
  from ``/proc`` (no psutil needed).
- :func:`synthetic_run` builds a two-link trajectory from the closed-form
  second-order response, so that the data drawn or replayed is known exactly.
"""

from __future__ import annotations

import os
import shutil
import socket
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.models.robot_model import RobotModel
from twolink_pin.simulation.trajectory import Trajectory

#: Flags of a headless Chromium without network side traffic (see shared NOTES).
CHROMIUM_ARGS: tuple[str, ...] = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
REQUIRE_ENV = "TWOLINK_REQUIRE_BROWSER"

#: Paper's start and goal configurations [rad].
Q0 = np.array([-np.pi / 2, np.pi / 2])
QD = np.array([np.pi / 2, -np.pi / 2])


def find_chromium() -> str | None:
    """Path of Debian's Chromium, or ``None``."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _unavailable(reason: str) -> None:
    if os.environ.get(REQUIRE_ENV) == "1":
        pytest.fail(f"{reason} (and {REQUIRE_ENV}=1 requires the browser tests to run)")
    pytest.skip(reason)


def require_chromium() -> str:
    """Chromium's path; skip (or fail under ``TWOLINK_REQUIRE_BROWSER=1``) without it."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        _unavailable("Playwright for Python is not installed (pip install playwright)")
    path = find_chromium()
    if path is None:
        _unavailable("no Chromium on PATH (apt-get install chromium)")
    return path  # type: ignore[return-value]


@contextmanager
def launch_chromium() -> Iterator[object]:
    """A headless Chromium (Playwright ``Browser``), always closed on exit."""
    executable = require_chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=executable, args=list(CHROMIUM_ARGS), headless=True
        )
        try:
            yield browser
        finally:
            browser.close()


# ----------------------------------------------------------------- sockets
_TCP_LISTEN = "0A"


def _socket_inodes(pid: int) -> set[str]:
    inodes = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return inodes


def _decode_address(hex_address: str, ipv6: bool) -> tuple[str, int]:
    host, port = hex_address.split(":")
    raw = bytes.fromhex(host)
    if ipv6:
        words = struct.unpack("<4I", raw)
        ip = socket.inet_ntop(socket.AF_INET6, struct.pack(">4I", *words))
    else:
        ip = socket.inet_ntop(socket.AF_INET, struct.pack("<I", struct.unpack(">I", raw)[0]))
    return ip, int(port, 16)


def listening_sockets(pid: int | None = None) -> set[tuple[str, int]]:
    """``(ip, port)`` of every TCP socket process ``pid`` (default: this one) listens on."""
    pid = os.getpid() if pid is None else pid
    inodes = _socket_inodes(pid)
    found = set()
    for name, ipv6 in (("tcp", False), ("tcp6", True)):
        table = Path(f"/proc/{pid}/net/{name}")
        if not table.exists():
            continue
        for line in table.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == _TCP_LISTEN and fields[9] in inodes:
                found.add(_decode_address(fields[1], ipv6))
    return found


def open_tcp_sockets(pid: int | None = None) -> int:
    """Number of TCP sockets (any state) owned by process ``pid`` (default: this one)."""
    pid = os.getpid() if pid is None else pid
    inodes = _socket_inodes(pid)
    count = 0
    for name in ("tcp", "tcp6"):
        table = Path(f"/proc/{pid}/net/{name}")
        if table.exists():
            count += sum(
                1 for line in table.read_text().splitlines()[1:] if line.split()[9] in inodes
            )
    return count


# -------------------------------------------------------------------- data
def synthetic_run(
    zeta: float,
    w0: float = 3.5,
    label: str = "MPC",
    duration: float = 3.0,
    n: int = 301,
    robot: RobotModel | None = None,
) -> Trajectory:
    """The two-link move of the paper under an ideal second-order closed loop.

    ``e(t) = e(0) exp(-zeta w0 t) (cos(wd t) + zeta w0 / wd sin(wd t))`` with
    ``wd = w0 sqrt(1 - zeta^2)``: what computed torque with the PD outer loop
    ``v = w0^2 e - 2 zeta w0 qd`` gives exactly. The torque column holds a
    made-up but distinct signal (``2 v``) so tests can tell the columns apart.
    """
    from twolink_pin.models.assets import load_two_link

    robot = load_two_link(10.0) if robot is None else robot
    t = np.linspace(0.0, duration, n)
    wd = w0 * np.sqrt(1.0 - zeta**2)
    decay = np.exp(-zeta * w0 * t)
    shape = decay * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))
    rate = -decay * (w0**2 / wd) * np.sin(wd * t)
    e0 = QD - Q0
    q = QD - np.outer(shape, e0)
    v = -np.outer(rate, e0)
    v_cmd = w0**2 * (QD - q) - 2.0 * zeta * w0 * v
    return Trajectory(
        t=t,
        q=q,
        v=v,
        tau=2.0 * v_cmd,
        v_cmd=v_cmd,
        q_ref=np.tile(QD, (n, 1)),
        ee=robot.ee_positions(q),
        joint_names=robot.joint_names,
        label=label,
    )
