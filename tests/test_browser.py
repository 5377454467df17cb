"""The replay in a real browser (Debian's Chromium driven by Playwright).

Run for both the self-contained ``replay.html`` opened from disk (``file://``)
and the live server's URL. Skipped without Chromium, unless
``TWOLINK_REQUIRE_BROWSER=1`` (then it fails).
"""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from _browser import launch_chromium, listening_sockets, synthetic_run

from twolink_pin.models.assets import load_two_link
from twolink_pin.visualization.replay import LiveReplay, replay_html

pytestmark = pytest.mark.browser

FPS = 30.0
LOAD_TIMEOUT_MS = 30_000
VIEWPORT = {"width": 640, "height": 480}
#: A visible change between two screenshots: channel difference and pixel count.
PIXEL_DELTA = 24
MIN_CHANGED_PIXELS = 2_000
#: The tip mass moves by much more than this between the start and the middle [m].
MIN_TIP_MOTION = 0.5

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
JS_WORLD_POSITION = (
    "([path, t]) => {"
    + JS_NODE
    + """
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.scene.updateMatrixWorld(true);
    const e = node(path).object.matrixWorld.elements;
    return [e[12], e[13], e[14]];
}"""
)
JS_SET_VISIBLE = (
    "([paths, visible]) => {"
    + JS_NODE
    + """
    for (const p of paths) { node(p).object.visible = visible; }
    viewer.set_dirty();
    return new Promise(resolve => requestAnimationFrame(() => requestAnimationFrame(resolve)));
}"""
)
JS_SETTLE = "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"


@pytest.fixture(scope="module")
def robot():
    return load_two_link(10.0)


@pytest.fixture(scope="module")
def runs(robot):
    return [
        synthetic_run(0.9, label="MPC", duration=2.0, n=201, robot=robot),
        synthetic_run(math.sqrt(0.5), label="LQ", duration=2.0, n=201, robot=robot),
    ]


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


def _check_replay_page(page, scene, duration: float) -> None:
    """The scene, the animation's length, the motion and a non-blank picture."""
    links = [p for paths in scene.link_paths for p in paths]
    everything = links + list(scene.trace_paths) + list(scene.target_paths)
    page.wait_for_function(JS_READY, arg=everything, timeout=LOAD_TIMEOUT_MS)

    # Both robots (all their moving parts) and both traces are in the scene tree.
    assert len(scene.robot_paths) == 2 and len(scene.trace_paths) == 2
    assert set(page.evaluate(JS_OBJECT_TYPES, links)) == {"Mesh"}
    assert page.evaluate(JS_OBJECT_TYPES, list(scene.trace_paths)) == ["Line", "Line"]

    # The animation lasts the trajectory (within one frame).
    animated = page.evaluate("viewer.animator.duration")
    assert abs(animated - duration) <= 1.0 / FPS

    # Seeking to the middle moves the arm: the tip mass's world position changes.
    tips = [p for p in links if p.endswith("link2_1")]
    for tip in tips:
        start = np.array(page.evaluate(JS_WORLD_POSITION, [tip, 0.0]))
        middle = np.array(page.evaluate(JS_WORLD_POSITION, [tip, animated / 2]))
        assert np.linalg.norm(middle - start) > MIN_TIP_MOTION

    # The picture is not blank: hiding the robots changes thousands of pixels.
    page.evaluate(JS_SETTLE)
    shown = _pixels(page.screenshot())
    page.evaluate(JS_SET_VISIBLE, [list(scene.robot_paths), False])
    hidden = _pixels(page.screenshot())
    page.evaluate(JS_SET_VISIBLE, [list(scene.robot_paths), True])
    changed = int(np.count_nonzero(np.abs(shown - hidden).max(axis=2) > PIXEL_DELTA))
    assert changed > MIN_CHANGED_PIXELS, f"only {changed} pixels show the robots"


def test_static_html_from_disk(tmp_path, page, runs, robot):
    from twolink_pin.visualization.meshcat_server import MeshcatServer
    from twolink_pin.visualization.replay import build_replay_scene

    path = replay_html(runs, tmp_path / "replay.html", robot, fps=FPS)
    with MeshcatServer(port=0) as server:  # the same scene description, for the paths
        scene = build_replay_scene(server.visualizer(), runs, robot, fps=FPS)
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(path.as_uri())
    _check_replay_page(page, scene, runs[0].duration)
    assert errors == []


def test_live_server_url(page, runs, robot):
    before = listening_sockets()
    with LiveReplay(runs, robot, fps=FPS, port=0) as live:
        page.goto(live.url)
        _check_replay_page(page, live.scene, runs[0].duration)
    assert listening_sockets() == before
