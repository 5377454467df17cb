"""The Meshcat replay: scene contents, animation timing, camera, files, live serving.

The scene is checked by decoding the Meshcat commands embedded in the static
HTML (msgpack, base64), independently of the code that wrote them.
"""

from __future__ import annotations

import _thread
import base64
import io
import json
import math
import os
import re
import threading
import time
import urllib.request

import numpy as np
import pytest
import umsgpack
from _browser import QD, listening_sockets, synthetic_run
from _signals import ctrl_c_raises

from twolink_pin.exceptions import OutputPathError, ParameterError, TrajectoryFileError
from twolink_pin.models.assets import load_two_link
from twolink_pin.simulation.trajectory import Trajectory
from twolink_pin.visualization.meshcat_server import MeshcatServer
from twolink_pin.visualization.replay import (
    CAMERA_FOV_DEG,
    LiveReplay,
    build_replay_scene,
    replay_html,
    serve_live,
)

FLOAT32_ATOL = 1e-6  # [m] positions travel as float32 in geometry buffers
POSE_ATOL = 1e-9  # [m] animation key values travel as float64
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


def _commands(page: str) -> list[dict]:
    blobs = re.findall(r"data:application/octet-binary;base64,([^\"]+)\"", page)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


@pytest.fixture(scope="module")
def built(runs, robot):
    """(scene, decoded commands) of the replay of both runs."""
    with MeshcatServer(port=0) as server:
        vis = server.visualizer()
        scene = build_replay_scene(vis, runs, robot)
        page = vis.static_html()
    return scene, _commands(page)


def _objects(commands: list[dict]) -> dict[str, dict]:
    return {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}


def _animation(commands: list[dict]) -> dict[str, dict]:
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def _track(clip: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(times [frames], values (n, k)) of one track; both travel as float64 arrays."""
    (track,) = [t for t in clip["tracks"] if t["name"] == f".{name}"]
    times = np.frombuffer(track["times"].data, dtype=np.float64)
    values = np.frombuffer(track["values"].data, dtype=np.float64).reshape(len(times), -1)
    return times, values


def _buffer(attribute: dict) -> np.ndarray:
    dtype = {"Float32Array": np.float32, "Uint16Array": np.uint16, "Uint32Array": np.uint32}
    return np.frombuffer(attribute["array"].data, dtype=dtype[attribute["type"]])


def _page_copies(page: str) -> list[dict]:
    (copies,) = re.findall(r"const copies = (\[.*?\]);\n", page)
    return json.loads(copies)


# ------------------------------------------------------------------- scene
def test_scene_holds_both_robots_traces_and_the_target(built):
    scene, commands = built
    objects = _objects(commands)
    assert scene.slugs == ("mpc", "lq")
    assert scene.robot_paths == ("/meshcat/replay/mpc/robot", "/meshcat/replay/lq/robot")
    for links in scene.link_paths:
        assert len(links) == 4  # two link cylinders and two tip masses
        assert all(path in objects for path in links)
    assert all(path in objects for path in scene.trace_paths)
    assert "/meshcat/replay/base/visuals/base_link_0" in objects  # drawn once
    (target_path,) = scene.target_paths
    (transform,) = [
        c["matrix"] for c in commands if c["type"] == "set_transform" and c["path"] == target_path
    ]
    # Closed form: q_d = (pi/2, -pi/2) puts the tip at x = 1, z = 1.
    np.testing.assert_allclose(
        np.reshape(transform, (4, 4), order="F")[:3, 3], [1, 0, 1], atol=1e-12
    )


def test_traces_are_tubes_around_the_end_effector_paths_solid_then_dashed(built, runs):
    """Each trace is a tube of its radius around the recorded path, in its colour: the first
    solid, the later ones thinner, dashed, and each nearer the camera than the one before."""
    from twolink_pin.visualization.trace_tube import TUBE_SIDES

    scene, commands = built
    objects = _objects(commands)
    toward = scene.camera_position - scene.camera_target
    toward /= np.linalg.norm(toward)
    n_faces = []
    for i, (path, run) in enumerate(zip(scene.trace_paths, runs, strict=True)):
        obj = objects[path]
        assert obj["object"]["type"] == "Mesh"
        assert obj["materials"][0]["color"] == scene.colors[i]
        data = obj["geometries"][0]["data"]
        vertices = _buffer(data["attributes"]["position"]).reshape(-1, TUBE_SIDES, 3)
        centres = vertices.mean(axis=1)
        # The ring centres are points of the path; every vertex sits one radius from its centre.
        gap = np.linalg.norm(centres[:, None, :] - run.ee[None, :, :], axis=2).min(axis=1)
        assert gap.max() < 1e-5
        distance = np.linalg.norm(vertices - centres[:, None, :], axis=2)
        np.testing.assert_allclose(distance, scene.trace_radii[i], rtol=1e-4)
        n_faces.append(len(_buffer(data["index"])) // 3)
        n_rings = len(vertices)
        (shift,) = [
            c["matrix"] for c in commands if c["type"] == "set_transform" and c["path"] == path
        ]
        offset = np.reshape(shift, (4, 4), order="F")[:3, 3]
        np.testing.assert_allclose(offset, i * scene.trace_radii[0] * toward, atol=1e-12)
        if i == 0:
            assert n_faces[0] == 2 * TUBE_SIDES * (n_rings - 1)  # solid
        else:
            assert n_faces[i] < 0.7 * 2 * TUBE_SIDES * (n_rings - 1)  # dashed
    assert scene.trace_radii[1] < scene.trace_radii[0]
    assert scene.colors[0] != scene.colors[1]


def test_traces_grow_with_the_arm(built, runs):
    """The drawn index count starts at 0, never decreases, and ends at the whole tube."""
    scene, commands = built
    objects, clips = _objects(commands), _animation(commands)
    for path in scene.trace_paths:
        total = len(_buffer(objects[path]["geometries"][0]["data"]["index"]))
        times, counts = _track(clips[path], "twolinkDrawCount")
        counts = counts[:, 0]
        assert counts[0] == 0 and counts[-1] == total
        assert np.all(np.diff(counts) >= 0)
        # Halfway through the motion the trace is partly drawn.
        middle = counts[int(np.searchsorted(times, times[-1] / 2))]
        assert 0 < middle < total


def test_animation_lasts_the_trajectory_at_real_time(built, runs):
    scene, commands = built
    clips = _animation(commands)
    links = {p for links in scene.link_paths for p in links}
    assert set(clips) == links | set(scene.trace_paths)
    duration = runs[0].duration
    assert scene.duration == pytest.approx(duration)
    for path in links:
        times, _ = _track(clips[path], "position")
        clip = clips[path]
        # The motion's last key is at its end; it is held scene.hold seconds more.
        assert times[-2] / clip["fps"] == pytest.approx(duration)
        assert times[-1] / clip["fps"] == pytest.approx(duration + scene.hold)
        assert len(times) == scene.n_frames + 1 == math.ceil(duration * 30) + 2


def test_animation_poses_follow_the_trajectory(built, runs):
    """At key k (time k/30 s, a sample every 3 keys) the tip mass sits at the recorded ee."""
    scene, commands = built
    clips = _animation(commands)
    for links, run in zip(scene.link_paths, runs, strict=True):
        tip = [p for p in links if p.endswith("link2_1")][0]
        _, positions = _track(clips[tip], "position")
        for k in range(0, scene.n_frames, 3):
            sample = int(round(k / 30 / (run.t[1] - run.t[0])))
            np.testing.assert_allclose(positions[k], run.ee[sample], atol=POSE_ATOL)


@pytest.mark.parametrize("speed", [0.5, 2.0])
def test_speed_scales_the_animation(runs, robot, speed):
    with MeshcatServer(port=0) as server:
        scene = build_replay_scene(server.visualizer(), runs, robot, speed=speed, fps=10)
    assert scene.duration == pytest.approx(runs[0].duration / speed)
    assert scene.n_frames == math.ceil(runs[0].duration / speed * 10) + 1


def test_camera_faces_the_xz_plane_and_sees_the_whole_motion(built, runs):
    scene, commands = built
    target, position = scene.camera_target, scene.camera_position
    offset = position - target
    assert offset[1] < 0 and abs(offset[0]) < 1e-12 and abs(offset[2]) < 1e-12
    (prop,) = [c for c in commands if c["path"] == "/Cameras/default/rotated/<object>"]
    np.testing.assert_allclose(prop["value"], [offset[0], offset[2], -offset[1]])
    # The scene is shifted so that the camera's look-at point (viewer origin) is `target`.
    (shift,) = [c["matrix"] for c in commands if c["path"] == "/meshcat/replay"]
    np.testing.assert_allclose(np.reshape(shift, (4, 4), order="F")[:3, 3], -target)
    half_fov = math.radians(CAMERA_FOV_DEG) / 2
    for run in runs:
        rel = run.ee - position
        depth = rel[:, 1]
        assert np.all(depth > 0)
        assert np.all(np.abs(rel[:, 0]) / depth < math.tan(half_fov))
        assert np.all(np.abs(rel[:, 2]) / depth < math.tan(half_fov))
    base = -position
    assert abs(base[2]) / base[1] < math.tan(half_fov)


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


def test_target_of_each_distinct_reference(robot):
    """Two runs to different goals give two target spheres."""
    runs = [synthetic_run(0.9, robot=robot, label="a")]
    other = runs[0]
    q_ref = np.tile(-QD, (other.n_samples, 1))
    runs.append(
        Trajectory(
            t=other.t, q=other.q, v=other.v, tau=other.tau, v_cmd=other.v_cmd,
            q_ref=q_ref, ee=other.ee, label="b",
        )
    )  # fmt: skip
    with MeshcatServer(port=0) as server:
        scene = build_replay_scene(server.visualizer(), runs, robot)
    np.testing.assert_allclose(scene.targets, [[1, 0, 1], [-1, 0, 1]], atol=1e-12)


def test_a_moving_reference_moves_its_target_and_a_ghost_arm(robot):
    """A sine reference: the target sphere follows its end-effector position, a ghost
    robot its configuration; a fixed reference keeps a fixed sphere."""
    base = synthetic_run(0.9, robot=robot, label="track", duration=2.0, n=201)
    q_ref = QD + 0.3 * np.outer(np.sin(2 * np.pi * base.t), [1.0, -1.0])
    moving = Trajectory(
        t=base.t, q=base.q, v=base.v, tau=base.tau, v_cmd=base.v_cmd,
        q_ref=q_ref, ee=base.ee, label="track",
    )  # fmt: skip
    with MeshcatServer(port=0) as server:
        vis = server.visualizer()
        scene = build_replay_scene(vis, [moving], robot, fps=10)
        commands = _commands(vis.static_html())
    assert scene.moving == (True,)
    assert scene.ghost_paths == ("/meshcat/replay/targets/ghost0",)
    clips = _animation(commands)
    _, positions = _track(clips[scene.target_paths[0]], "position")
    for k in range(scene.n_frames):
        sample = int(round(k / 10 / (base.t[1] - base.t[0])))
        np.testing.assert_allclose(positions[k], robot.ee_position(q_ref[sample]), atol=1e-9)
    ghost_tip = [p for p in clips if p.startswith(scene.ghost_paths[0]) and p.endswith("link2_1")]
    (tip,) = ghost_tip
    _, tips = _track(clips[tip], "position")
    np.testing.assert_allclose(tips[: scene.n_frames], positions[: scene.n_frames], atol=1e-9)
    objects = _objects(commands)
    ghost = [o for p, o in objects.items() if p.startswith(scene.ghost_paths[0])]
    assert ghost and all(o["materials"][0]["opacity"] < 0.5 for o in ghost)

    with MeshcatServer(port=0) as server:
        fixed = build_replay_scene(server.visualizer(), [base], robot, fps=10)
    assert fixed.moving == (False,) and fixed.ghost_paths == ()


def test_replay_of_a_robot_with_meshes_tints_each_arm_and_embeds_each_mesh_once():
    """UR5, three arms: each mesh travels once as binary triangles, the other arms are
    copies of it; every arm's material is its own palette colour; the page is small."""
    from twolink_pin.controllers import PD, ComputedTorque

    from twolink_pin import SimulationOptions, load_robot, simulate
    from twolink_pin.visualization.replay import replay_page
    from twolink_pin.visualization.replay_scene import PALETTE
    from twolink_pin.visualization.robot_visuals import split_geometry, visual_model

    ur5 = load_robot("ur5")
    _, moving = split_geometry(visual_model(ur5))
    n_moving = sum(1 for g in moving.geometryObjects if g.meshPath)
    assert n_moving >= 6
    q0 = ur5.neutral()
    runs = [
        simulate(ur5, ComputedTorque(ur5, PD(w * w, 2 * w)), q0 + 0.3, q0,
                 options=SimulationOptions(duration=0.3, output_dt=0.01)).with_label(label)
        for w, label in ((5.0, "A"), (4.0, "B"), (3.0, "C"))
    ]  # fmt: skip
    page = replay_page(runs, robot=ur5)
    assert len(page.encode()) < 4_000_000  # the page's 27.8 MB were three copies of Collada
    objects = _objects(_commands(page))
    arm = {p: o for p, o in objects.items() if p.startswith("/meshcat/replay/a/robot/")}
    assert len(arm) == n_moving
    for obj in arm.values():
        assert obj["geometries"][0]["type"] == "BufferGeometry"  # binary, not a mesh file
        assert obj["materials"][0]["color"] == PALETTE[0]
    assert not any(p.startswith("/meshcat/replay/b/robot/") for p in objects)
    copies = _page_copies(page)
    for slug, color in (("b", PALETTE[1]), ("c", PALETTE[2])):
        mine = [c for c in copies if c["path"].startswith(f"/meshcat/replay/{slug}/robot/")]
        assert len(mine) == n_moving
        assert all(c["material"]["color"] == color and c["source"] in arm for c in mine)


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
