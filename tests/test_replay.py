"""The Meshcat replay: its files, its inputs, live serving and what it may cost.

The scene itself is tested in ``test_replay_scene.py``; pages are read back by
decoding the Meshcat commands they embed (``_meshcat_commands``).
"""

from __future__ import annotations

import _thread
import io
import math
import os
import re
import threading
import time
import urllib.request

import _meshcat_commands as mc
import numpy as np
import pytest
from _browser import listening_sockets, synthetic_run
from _signals import ctrl_c_raises

from twolink_pin.exceptions import OutputPathError, ParameterError, TrajectoryFileError
from twolink_pin.models.assets import load_two_link
from twolink_pin.simulation.trajectory import Trajectory
from twolink_pin.visualization.replay import (
    LiveReplay,
    replay_html,
    serve_live,
)

HTTP_TIMEOUT_S = 5.0
THREAD_TIMEOUT_S = 10.0


@pytest.fixture(scope="module")
def robot():
    return load_two_link(10.0)


@pytest.fixture(scope="module")
def runs(robot):
    return [
        synthetic_run(0.9, label="MPC", robot=robot),
        synthetic_run(math.sqrt(0.5), label="LQ", robot=robot),
    ]


_commands, _objects, _animation = mc.commands, mc.objects, mc.animation


# -------------------------------------------------------------------- files
def test_replay_html_is_one_self_contained_file(tmp_path, runs, robot):
    path = replay_html(runs, tmp_path / "replay.html", robot)
    assert path == tmp_path / "replay.html"
    page = path.read_text(encoding="utf-8")
    assert page.lstrip().startswith("<!DOCTYPE html>")
    assert "var viewer = new MeshCat.Viewer" in page
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", page), "external resource"
    assert "twolink-legend" in page and ">MPC<" in page and ">LQ<" in page
    commands = _commands(page)
    assert any(c["type"] == "set_animation" for c in commands)
    assert sorted(os.listdir(tmp_path)) == ["replay.html"]


def test_single_trajectory_and_default_robot(tmp_path, runs):
    path = replay_html(runs[0], tmp_path / "one.html")
    objects = _objects(_commands(path.read_text()))
    assert "/meshcat/replay/mpc/trace" in objects
    assert not any(p.startswith("/meshcat/replay/lq") for p in objects)


def test_joint_count_mismatch_names_label_counts_and_joints(tmp_path, runs, robot):
    run = runs[0]
    bad = Trajectory(
        t=run.t,
        q=np.column_stack([run.q, run.q[:, :1]]),
        v=np.column_stack([run.v, run.v[:, :1]]),
        tau=np.column_stack([run.tau, run.tau[:, :1]]),
        v_cmd=np.column_stack([run.v_cmd, run.v_cmd[:, :1]]),
        q_ref=np.column_stack([run.q_ref, run.q_ref[:, :1]]),
        ee=run.ee,
        joint_names=("a", "b", "c"),
        label="three_joints",
    )
    with pytest.raises(TrajectoryFileError) as info:
        replay_html([runs[0], bad], tmp_path / "x.html", robot)
    message = str(info.value)
    for part in ("three_joints", "3 joint", "nq = 2", "joint1", "joint2", "a, b, c"):
        assert part in message
    assert os.listdir(tmp_path) == []


def test_output_path_errors_leave_nothing(tmp_path, runs):
    with pytest.raises(OutputPathError, match="does not exist"):
        replay_html(runs, tmp_path / "missing" / "replay.html")
    with pytest.raises(OutputPathError, match="folder"):
        replay_html(runs, tmp_path)
    assert os.listdir(tmp_path) == []


def test_unwritable_folder_is_an_output_path_error(runs):
    """/proc takes no new files, even from root (CI runs as root: chmod would not do)."""
    with pytest.raises(OutputPathError, match="/proc/replay.html"):
        replay_html(runs, "/proc/replay.html")


def test_failure_while_writing_keeps_the_old_file(tmp_path, runs, monkeypatch):
    path = tmp_path / "replay.html"
    path.write_text("old")

    def broken(self, **kwargs):
        raise RuntimeError("export failed")

    monkeypatch.setattr("twolink_pin.visualization.static_scene.SceneRecorder.page", broken)
    with pytest.raises(RuntimeError, match="export failed"):
        replay_html(runs, path)
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["replay.html"]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"speed": 0}, "speed"), ({"speed": float("nan")}, "speed"), ({"fps": 0}, "fps")],
)
def test_bad_rates_are_parameter_errors(tmp_path, runs, kwargs, name):
    with pytest.raises(ParameterError, match=name):
        replay_html(runs, tmp_path / "x.html", **kwargs)


def test_no_trajectory_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="trajectories"):
        replay_html([], tmp_path / "x.html")


# --------------------------------------------------------------------- live
def test_live_replay_serves_and_stops(runs, robot):
    before = listening_sockets()
    with LiveReplay(runs, robot, port=0) as live:
        assert live.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(live.url, timeout=HTTP_TIMEOUT_S) as reply:
            assert reply.status == 200
        live.play()
        assert live.scene.duration == pytest.approx(runs[0].duration)
        assert all(ip == "127.0.0.1" for ip, _ in listening_sockets() - before)
    assert listening_sockets() == before


def _wait_for_url(out: io.StringIO) -> str:
    deadline = time.monotonic() + THREAD_TIMEOUT_S
    while time.monotonic() < deadline:
        found = re.search(r"http://127\.0\.0\.1:\d+/static/", out.getvalue())
        if found:
            return found.group(0)
        time.sleep(0.02)
    raise AssertionError(f"no URL printed: {out.getvalue()!r}")


def test_serve_live_stops_on_event_from_a_thread(runs, robot):
    before = listening_sockets()
    out, stop = io.StringIO(), threading.Event()
    worker = threading.Thread(
        target=serve_live,
        args=(runs, robot),
        kwargs={"speed": 4.0, "stop_event": stop, "out": out, "port": 0},
    )
    worker.start()
    try:
        url = _wait_for_url(out)
        with urllib.request.urlopen(url, timeout=HTTP_TIMEOUT_S) as reply:
            assert reply.status == 200
    finally:
        stop.set()
        worker.join(THREAD_TIMEOUT_S)
    assert not worker.is_alive()
    assert "stopped" in out.getvalue()
    assert listening_sockets() == before


def test_serve_live_stops_on_keyboard_interrupt(runs, robot):
    """Ctrl-C (``KeyboardInterrupt`` in the main thread) ends ``serve_live``, sockets closed.

    SIGINT raises ``KeyboardInterrupt`` for the test even where the test runner
    ignores it (``nohup``); the stop event ends the server, and fails the test,
    if the interrupt never arrives.
    """
    before = listening_sockets()
    out = io.StringIO()
    backstop, returned = threading.Event(), threading.Event()

    def interrupt_when_serving():
        try:
            _wait_for_url(out)
            time.sleep(0.2)
            _thread.interrupt_main()
            if returned.wait(THREAD_TIMEOUT_S):
                return
        except AssertionError:
            pass
        backstop.set()  # still serving: no URL was printed, or the interrupt was lost

    trigger = threading.Thread(target=interrupt_when_serving)
    with ctrl_c_raises():
        trigger.start()
        try:
            serve_live(runs, robot, stop_event=backstop, out=out, port=0)  # returns on Ctrl-C
        finally:
            returned.set()
            trigger.join(THREAD_TIMEOUT_S)
    assert not backstop.is_set(), "serve_live did not stop on KeyboardInterrupt"
    assert "stopped" in out.getvalue()
    assert listening_sockets() == before


# ------------------------------------------------------- what a replay may cost
@pytest.mark.parametrize("speed", [1e-6, 0.0, -1.0, 1e4, float("nan"), True])
def test_replay_speed_outside_its_range_is_refused_by_name(speed):
    from twolink_pin.visualization import replay_limits

    with pytest.raises(ParameterError, match=r"\[0.001, 1000\]") as caught:
        replay_limits.check_speed(speed, "--speed")
    assert caught.value.name == "--speed"


def test_replay_frame_rate_is_kept_short_and_decimated_long():
    """A long replay gets fewer key frames per second: the key budget, to rounding."""
    from twolink_pin.visualization import replay_limits

    assert replay_limits.animation_fps(10.0, 30.0, keys_per_frame=8) == 30.0
    fps = replay_limits.animation_fps(1e4, 30.0, keys_per_frame=8)
    assert (1e4 * fps + 1) * 8 == pytest.approx(replay_limits.MAX_ANIMATION_KEYS, rel=1e-9)
    fps = replay_limits.animation_fps(1e4, 30.0, keys_per_frame=1)
    assert 1e4 * fps + 1 == pytest.approx(replay_limits.MAX_ANIMATION_FRAMES, rel=1e-9)


def test_a_replay_longer_than_a_day_names_the_speed_that_fits():
    from twolink_pin.visualization import replay_limits

    assert replay_limits.check_replay_duration(10.0, 0.5, "run.csv") == 20.0
    with pytest.raises(TrajectoryFileError, match="raise --speed to at least 2") as caught:
        replay_limits.check_replay_duration(172_800.0, 1.0, "run.csv", speed_name="--speed")
    assert "86400 s" in str(caught.value)
