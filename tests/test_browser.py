"""The replay in a real browser (Debian's Chromium driven by Playwright).

Run for the self-contained ``replay.html`` opened from disk (``file://``), for
the two-link arm and for a robot drawn from meshes (UR5), and for the live
server's URL. Skipped without Chromium, unless ``TWOLINK_REQUIRE_BROWSER=1``
(then it fails). One browser serves the whole module; screenshots are small
(SwiftShader renders on the CPU).

What is checked, as a person would see it:

- each controller's arm is drawn in its own colour (its materials, and the
  pixels it adds to the picture);
- the traces are tubes several pixels wide, not 1-px lines, and grow with time;
- one second after the page has loaded, the animation is playing and not over.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from _browser import launch_chromium, listening_sockets, synthetic_run

from twolink_pin.models.assets import load_two_link
from twolink_pin.simulation.trajectory import Trajectory
from twolink_pin.visualization.replay import LiveReplay, replay_html

pytestmark = pytest.mark.browser

FPS = 30.0
LOAD_TIMEOUT_MS = 60_000
VIEWPORT = {"width": 800, "height": 600}
#: Smaller for a mesh robot: SwiftShader draws its triangles on the CPU.
MESH_VIEWPORT = {"width": 480, "height": 360}
#: A visible change between two screenshots: channel difference and pixel count.
PIXEL_DELTA = 24
MIN_CHANGED_PIXELS = 2_000
#: The tip mass moves by much more than this between the start and the middle [m].
MIN_TIP_MOTION = 0.5
#: A trace is "not a 1-px line": its mean width on screen is at least this [px].
MIN_TRACE_WIDTH_PX = 2.0

# `find()` creates missing nodes, so existence is tested by walking `children`.
JS_NODE = """
function node(path) {
    let n = viewer.scene_tree;
    for (const part of path.split("/").filter(p => p.length > 0)) {
        if (!(part in n.children)) { return null; }
        n = n.children[part];
    }
    return n;
}
"""
JS_READY = (
    "(paths) => {"
    + JS_NODE
    + """
    if (typeof viewer === "undefined" || !(viewer.animator.duration > 0)) { return false; }
    return paths.every(p => { const n = node(p); return n !== null && "<object>" in n.children; });
}"""
)
JS_OBJECT_TYPES = (
    "(paths) => {"
    + JS_NODE
    + """
    return paths.map(p => node(p).children["<object>"].object.type);
}"""
)
JS_COLORS = (
    "(path) => {"
    + JS_NODE
    + """
    const colors = new Set();
    node(path).object.traverse(o => { if (o.isMesh) { colors.add(o.material.color.getHex()); } });
    return Array.from(colors);
}"""
)
JS_SEEK = """(t) => {
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.scene.updateMatrixWorld(true);
}"""
JS_WORLD_POSITION = (
    "(path) => {"
    + JS_NODE
    + """
    const e = node(path).object.matrixWorld.elements;
    return [e[12], e[13], e[14]];
}"""
)
JS_DRAW_COUNT = "(path) => {" + JS_NODE + "return node(path).object.twolinkDrawCount; }"
# Only the given paths are shown among `all`; resolves once the picture is redrawn.
JS_SHOW_ONLY = (
    "([all, shown]) => {"
    + JS_NODE
    + """
    for (const p of all) { node(p).object.visible = shown.includes(p); }
    viewer.set_dirty();
    return new Promise(resolve => requestAnimationFrame(() => requestAnimationFrame(resolve)));
}"""
)
# Length on screen [px] of the drawn part of a trace: the segments (ring k to ring k + 1)
# that have triangles among the first drawRange.count indices (dashes leave gaps).
JS_TRACE_SCREEN_LENGTH = (
    "([path, sides]) => {"
    + JS_NODE
    + """
    const mesh = node(path).children["<object>"].object;
    const pos = mesh.geometry.attributes.position;
    const index = mesh.geometry.index.array;
    const count = Math.min(index.length, mesh.geometry.drawRange.count);
    const size = viewer.renderer.getSize(new MeshCat.THREE.Vector2());
    const THREE = MeshCat.THREE;
    function centre(k) {
        const c = new THREE.Vector3();
        for (let j = 0; j < sides; j++) {
            c.add(new THREE.Vector3().fromBufferAttribute(pos, k * sides + j));
        }
        c.divideScalar(sides).applyMatrix4(mesh.matrixWorld).project(viewer.camera);
        return [(c.x + 1) * size.x / 2, (1 - c.y) * size.y / 2];
    }
    const segments = new Set();
    for (let i = 0; i < count; i += 3) {
        segments.add(Math.floor(Math.min(index[i], index[i + 1], index[i + 2]) / sides));
    }
    let length = 0;
    for (const k of segments) {
        const a = centre(k), b = centre(k + 1);
        length += Math.hypot(b[0] - a[0], b[1] - a[1]);
    }
    return length;
}"""
)
JS_PLAYBACK = """() => [
    viewer.animator.playing,
    viewer.animator.actions.every(a => a.isRunning() && a.time < a.getClip().duration),
    viewer.animator.duration,
]"""


@pytest.fixture(scope="module")
def robot():
    return load_two_link(10.0)


@pytest.fixture(scope="module")
def runs(robot):
    return [
        synthetic_run(0.9, label="MPC", duration=2.0, n=201, robot=robot),
        synthetic_run(math.sqrt(0.5), label="LQ", duration=2.0, n=201, robot=robot),
        synthetic_run(0.4, label="PID", duration=2.0, n=201, robot=robot),
    ]


def _arm_run(robot, rate: float, label: str, duration: float = 2.0) -> Trajectory:
    """A mesh robot moving from its neutral pose by 0.8 rad a joint, at ``rate`` [1/s]."""
    t = np.linspace(0.0, duration, 101)
    q0 = robot.neutral()
    q = q0 + 0.8 * (1.0 - np.exp(-rate * t))[:, None] * np.ones(robot.nq)
    v = np.gradient(q, t, axis=0)
    return Trajectory(
        t=t, q=q, v=v, tau=np.zeros_like(q), v_cmd=np.zeros_like(q),
        q_ref=np.tile(q0 + 0.8, (len(t), 1)), ee=robot.ee_positions(q),
        joint_names=robot.joint_names, label=label,
    )  # fmt: skip


@pytest.fixture(scope="module")
def browser():
    with launch_chromium() as launched:
        yield launched


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport=VIEWPORT)
    try:
        yield context.new_page()
    finally:
        context.close()


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b).max(axis=2) > PIXEL_DELTA


def _open(page, path, scene) -> list[str]:
    """Open a replay page; return its page errors (a list that keeps filling)."""
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(path.as_uri())  # returns at the load event
    return errors


def _check_playing_one_second_after_load(page) -> None:
    page.wait_for_timeout(1000)
    playing, running, duration = page.evaluate(JS_PLAYBACK)
    assert duration > 0
    assert playing and running, "1 s after load the animation is not playing, or over"


def _check_scene(page, scene, duration: float) -> None:
    """The scene, the animation's length, the motion."""
    links = [p for paths in scene.link_paths for p in paths]
    everything = links + list(scene.trace_paths) + list(scene.target_paths)
    page.wait_for_function(JS_READY, arg=everything, timeout=LOAD_TIMEOUT_MS)
    assert set(page.evaluate(JS_OBJECT_TYPES, links)) == {"Mesh"}
    assert set(page.evaluate(JS_OBJECT_TYPES, list(scene.trace_paths))) == {"Mesh"}  # tubes
    # The animation lasts the trajectory and the hold (within one frame).
    animated = page.evaluate("viewer.animator.duration")
    assert abs(animated - (duration + scene.hold)) <= 1.0 / FPS
    # Seeking to the middle moves the arm: the last link's world position changes.
    tips = [paths[-1] for paths in scene.link_paths]
    page.evaluate(JS_SEEK, 0.0)
    start = np.array([page.evaluate(JS_WORLD_POSITION, tip) for tip in tips])
    page.evaluate(JS_SEEK, duration / 2)
    middle = np.array([page.evaluate(JS_WORLD_POSITION, tip) for tip in tips])
    assert np.all(np.linalg.norm(middle - start, axis=1) > 0.05 * MIN_TIP_MOTION)


def _check_colours(page, scene, shot) -> None:
    """Each arm's materials are its colour, and so is the hue of the pixels it adds."""
    robots = list(scene.robot_paths)
    for path, color in zip(robots, scene.colors, strict=True):
        assert page.evaluate(JS_COLORS, path) == [color]
    page.evaluate(JS_SHOW_ONLY, [robots, []])
    empty = shot()
    palette = np.array([[(c >> 16) & 255, (c >> 8) & 255, c & 255] for c in scene.colors], float)
    palette_dirs = palette / np.linalg.norm(palette, axis=1, keepdims=True)
    for i, path in enumerate(robots):
        page.evaluate(JS_SHOW_ONLY, [robots, [path]])
        alone = shot()
        mask = _changed(alone, empty)
        assert mask.sum() > 200, f"arm {i} adds only {mask.sum()} pixels"
        mean = alone[mask].astype(float).mean(axis=0)
        # The arm's mean pixel colour points nearest its own colour (shading only scales it,
        # translucency mixes in the background).
        closest = int(np.argmax(palette_dirs @ (mean / np.linalg.norm(mean))))
        assert closest == i, f"arm {i} looks like colour {closest}: mean pixel {mean.round()}"
    page.evaluate(JS_SHOW_ONLY, [robots, robots])


def _check_traces(page, scene, shot, duration: float) -> None:
    """The first (widest) and last (thinnest) traces are several pixels wide; the first
    one grows with time (its drawn index count and its pixels)."""
    from twolink_pin.visualization.trace_tube import TUBE_SIDES

    hide = list(scene.robot_paths) + list(scene.trace_paths) + list(scene.target_paths)
    first, last = scene.trace_paths[0], scene.trace_paths[-1]
    page.evaluate(JS_SEEK, 0.05 * duration)
    page.evaluate(JS_SHOW_ONLY, [hide, []])
    empty = shot()
    page.evaluate(JS_SHOW_ONLY, [hide, [first]])
    early = (page.evaluate(JS_DRAW_COUNT, first), _changed(shot(), empty).sum())
    page.evaluate(JS_SEEK, duration)
    for path in (first, last):
        page.evaluate(JS_SHOW_ONLY, [hide, [path]])
        area = _changed(shot(), empty).sum()
        length = page.evaluate(JS_TRACE_SCREEN_LENGTH, [path, TUBE_SIDES])
        assert length > 50, f"{path} is {length:.0f} px long"
        assert area / length >= MIN_TRACE_WIDTH_PX, f"{path}: {area / length:.1f} px wide"
        if path == first:
            late = (page.evaluate(JS_DRAW_COUNT, first), area)
    assert early[0] < late[0] and early[1] < late[1], (early, late)
    page.evaluate(JS_SHOW_ONLY, [hide, hide])


@pytest.mark.slow
def test_two_link_page_from_disk(tmp_path, page, runs, robot):
    path = replay_html(runs, tmp_path / "replay.html", robot, fps=FPS)
    from meshcat import Visualizer

    from twolink_pin.visualization.replay_scene import build_replay_scene
    from twolink_pin.visualization.static_scene import SceneRecorder

    scene = build_replay_scene(Visualizer(window=SceneRecorder()), runs, robot, fps=FPS)
    errors = _open(page, path, scene)
    _check_playing_one_second_after_load(page)
    _check_scene(page, scene, runs[0].duration)
    shot = lambda: _pixels(page.screenshot())  # noqa: E731
    _check_colours(page, scene, shot)
    _check_traces(page, scene, shot, runs[0].duration)
    # The picture is not blank: hiding the robots changes thousands of pixels.
    shown = shot()
    page.evaluate(JS_SHOW_ONLY, [list(scene.robot_paths), []])
    changed = int(_changed(shown, shot()).sum())
    assert changed > MIN_CHANGED_PIXELS, f"only {changed} pixels show the robots"
    assert errors == []


@pytest.mark.slow
def test_mesh_robot_page_from_disk(tmp_path, browser):
    """UR5 (meshes): every arm in its own colour, tubes, playing after load."""
    from meshcat import Visualizer

    from twolink_pin import load_robot
    from twolink_pin.visualization.replay_scene import build_replay_scene
    from twolink_pin.visualization.static_scene import SceneRecorder

    ur5 = load_robot("ur5")
    runs = [_arm_run(ur5, rate, label) for rate, label in ((6.0, "A"), (2.5, "B"), (1.0, "C"))]
    path = replay_html(runs, tmp_path / "ur5.html", ur5, fps=10.0)
    scene = build_replay_scene(Visualizer(window=SceneRecorder()), runs, ur5, fps=10.0)
    context = browser.new_context(viewport=MESH_VIEWPORT)
    try:
        page = context.new_page()
        _check_mesh_page(page, path, scene, runs[0].duration)
    finally:
        context.close()


def _check_mesh_page(page, path, scene, duration: float) -> None:
    errors = _open(page, path, scene)
    _check_playing_one_second_after_load(page)
    _check_scene(page, scene, duration)
    page.evaluate(JS_SEEK, 0.3)  # the arms apart
    shot = lambda: _pixels(page.screenshot())  # noqa: E731
    _check_colours(page, scene, shot)
    assert errors == []


def test_live_server_url(page, runs, robot):
    before = listening_sockets()
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    with LiveReplay(runs, robot, fps=FPS, port=0) as live:
        page.goto(live.url)
        _check_scene(page, live.scene, runs[0].duration)
        # Sent again (as serve_live does each loop), it plays from the start.
        live.play()
        page.wait_for_timeout(500)
        assert page.evaluate(JS_PLAYBACK)[:2] == [True, True]
        # The live page runs the replay's runtime too: the traces can grow.
        assert page.evaluate(JS_DRAW_COUNT, live.scene.trace_paths[0]) is not None
    assert listening_sockets() == before
    assert errors == []
