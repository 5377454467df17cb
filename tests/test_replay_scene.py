"""The Meshcat scene of a replay: arms, growing tube traces, references, animation, camera.

The scene is checked by decoding the Meshcat commands (msgpack, base64) the live server
holds, or a static page embeds, independently of the code that wrote them.
"""

from __future__ import annotations

import math

import _meshcat_commands as mc
import numpy as np
import pytest
from _browser import QD, synthetic_run

from twolink_pin.models.assets import load_two_link
from twolink_pin.simulation.trajectory import Trajectory
from twolink_pin.visualization.meshcat_server import MeshcatServer
from twolink_pin.visualization.replay import CAMERA_FOV_DEG, build_replay_scene

POSE_ATOL = 1e-9  # [m] animation key values travel as float64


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
_track, _buffer, _page_copies = mc.track, mc.buffer, mc.page_copies


@pytest.fixture(scope="module")
def built(runs, robot):
    """(scene, decoded commands) of the replay of both runs, as the live server holds them."""
    with MeshcatServer(port=0) as server:
        vis = server.visualizer()
        scene = build_replay_scene(vis, runs, robot)
        page = vis.static_html()
    return scene, _commands(page)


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
