"""Meshcat replays of trajectories: one self-contained HTML file, or a live viewer.

The scene itself (robots overlaid, end-effector traces, targets, camera, the
animation) is built by :func:`twolink_pin.visualization.replay_scene.build_replay_scene`;
this module writes it as a self-contained page (:func:`replay_html`) or serves
it on a loopback-only Meshcat server (:class:`LiveReplay`, :func:`serve_live`).
"""

from __future__ import annotations

import html
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, TextIO

from ..outputs import check_output_path, write_outputs
from ..simulation.trajectory import Trajectory
from .meshcat_server import DEFAULT_WEB_PORT, MeshcatServer
from .replay_animation import AnimationCommand
from .replay_scene import (
    CAMERA_FOV_DEG,
    PALETTE,
    TARGET_COLOR,
    ReplayScene,
    build_replay_scene,
    check_replay_inputs,
)
from .static_scene import RUNTIME_JS, SceneRecorder

if TYPE_CHECKING:
    from ..models.robot_model import RobotModel

__all__ = [
    "CAMERA_FOV_DEG",
    "PALETTE",
    "LiveReplay",
    "ReplayScene",
    "build_replay_scene",
    "replay_html",
    "replay_page",
    "serve_live",
]

#: Pause between two plays in :func:`serve_live` [s].
LOOP_PAUSE_S: float = 1.0


# ------------------------------------------------------------------ HTML file
#: Meshcat's controls (animations open, scene tree closed) shown where the page is wide
#: enough (at least :data:`CONTROLS_MIN_WIDTH_PX`): on a narrow page they would cover
#: the motion, and the replay plays without them.
CONTROLS_MIN_WIDTH_PX: int = 1000
_CONTROLS_SCRIPT: str = (
    "<script>viewer.gui.__folders.Scene.close();"
    f"if (window.innerWidth >= {CONTROLS_MIN_WIDTH_PX}) {{ viewer.gui.open(); }} "
    "else { viewer.gui.close(); }</script>"
)


def _legend(scene: ReplayScene) -> str:
    rows = []
    for i, (label, color) in enumerate(zip(scene.labels, scene.colors, strict=True)):
        style = "solid" if i == 0 else "dashed"
        rows.append(
            f'<div><span style="display:inline-block;width:28px;border-top:4px {style} '
            f'#{color:06x};margin-right:6px;vertical-align:middle"></span>'
            f"{html.escape(label or f'trajectory {i + 1}')}</div>"
        )
    moving = any(scene.moving)
    rows.append(
        f'<div><span style="display:inline-block;width:10px;height:10px;border-radius:5px;'
        f'background:#{TARGET_COLOR:06x};margin:0 9px;vertical-align:middle"></span>'
        f"{'reference (moving, with its ghost arm)' if moving else 'target'}</div>"
    )
    rows.append(
        f"<div style='opacity:0.7'>{scene.duration:.3g} s at speed {scene.speed:g}, "
        f"held {scene.hold:g} s, looping; "
        "Open Controls &rarr; Animations: pause, time</div>"
    )
    return (
        '<div id="twolink-legend" style="position:absolute;left:10px;top:10px;padding:6px 10px;'
        "background:rgba(255,255,255,0.85);border-radius:4px;font:13px sans-serif;"
        f'pointer-events:none">{"".join(rows)}</div>'
    )


def replay_html(
    trajectories: Trajectory | Sequence[Trajectory],
    path: str | Path,
    robot: RobotModel | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
) -> Path:
    """Write the replay as one self-contained HTML file (no server, no network needed).

    The file holds Meshcat's viewer, the scene of :func:`build_replay_scene`, its
    animation (which starts from t = 0 once the scene is drawn, and loops) and
    a small legend. It is
    written atomically: on any error no file, not even a partial one, is left.

    Args:
        trajectories: one trajectory or several.
        path: the ``.html`` file to write; its folder must exist.
        robot: the robot of the trajectories; default the bundled two-link arm.
        speed: trajectory seconds per animation second (1 = real time).
        fps: key frames per second of animation time.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OutputPathError: the folder does not exist, ``path`` is a folder, or
            the file cannot be written.
        TrajectoryFileError: a trajectory does not fit the robot.
        ParameterError: a bad ``speed``/``fps`` or no trajectory.
    """
    path = check_output_path(path, suffixes=(), what="path")
    data = replay_page(trajectories, robot, speed=speed, fps=fps).encode("utf-8")
    return write_outputs({path: data})[0]


def replay_page(
    trajectories: Trajectory | Sequence[Trajectory],
    robot: RobotModel | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
) -> str:
    """The self-contained HTML page of :func:`replay_html`, as a string (nothing is written).

    The scene is recorded, not served (:class:`.static_scene.SceneRecorder`:
    no socket is opened); each robot geometry is embedded once and shared by
    every copy. The animation loops, and starts from t = 0 once the scene has
    been drawn.
    """
    from meshcat import Visualizer

    items, robot, speed, fps = check_replay_inputs(trajectories, robot, speed, fps)
    recorder = SceneRecorder()
    vis = Visualizer(window=recorder)
    scene = build_replay_scene(vis, items, robot, speed=speed, fps=fps, play=False, loop=True)
    extra = _legend(scene) + _CONTROLS_SCRIPT
    return recorder.page(extra_html=extra, title="twolink-pin replay")


# ------------------------------------------------------------------ live view
class LiveReplay:
    """The replay on a live Meshcat server (127.0.0.1 only), as a context manager.

    Args:
        trajectories: one trajectory or several.
        robot: the robot of the trajectories; default the bundled two-link arm.
        speed: trajectory seconds per animation second (1 = real time).
        fps: key frames per second of animation time.
        port: web port tried first; the next free one is taken when it is busy
            (:attr:`port_note` says so); 0 for any free port.

    Attributes:
        server: the :class:`MeshcatServer`.
        scene: the :class:`ReplayScene` shown.

    Example::

        with LiveReplay([mpc, lq]) as live:
            print(live.url)   # open it in a browser
            live.play()
    """

    def __init__(
        self,
        trajectories: Trajectory | Sequence[Trajectory],
        robot: RobotModel | None = None,
        speed: float = 1.0,
        fps: float = 30.0,
        port: int = DEFAULT_WEB_PORT,
    ) -> None:
        items, robot, speed, fps = check_replay_inputs(trajectories, robot, speed, fps)
        self.server = MeshcatServer(port=port, page_script=RUNTIME_JS)
        try:
            self._vis = self.server.visualizer()
            self.scene = build_replay_scene(self._vis, items, robot, speed=speed, fps=fps)
        except BaseException:
            self.server.close()
            raise

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        return self.server.web_url

    @property
    def port_note(self) -> str:
        """``""``, or which busy port was skipped."""
        return self.server.port_note

    def play(self) -> None:
        """(Re)start the animation from its beginning in every connected browser."""
        self._vis.window.send(AnimationCommand(self.scene.animation, play=True, loop=False))

    def close(self) -> None:
        """Stop the server (idempotent)."""
        self.server.close()

    def __enter__(self) -> LiveReplay:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def serve_live(
    trajectories: Trajectory | Sequence[Trajectory],
    robot: RobotModel | None = None,
    speed: float = 1.0,
    stop_event: threading.Event | None = None,
    out: TextIO | None = None,
    *,
    fps: float = 30.0,
    port: int = DEFAULT_WEB_PORT,
) -> None:
    """Serve the replay live, print its URL and loop the animation until stopped.

    Stops on Ctrl-C (``KeyboardInterrupt``, which is not re-raised) or when
    ``stop_event`` is set; the server always shuts down, leaving no socket open.

    Args:
        trajectories: one trajectory or several.
        robot: the robot of the trajectories; default the bundled two-link arm.
        speed: trajectory seconds per animation second (1 = real time).
        stop_event: set it (from another thread) to stop; ``None``: Ctrl-C only.
        out: where the URL and notes are printed (default ``sys.stdout``).
        fps: key frames per second of animation time.
        port: web port tried first (the next free one is taken when busy).
    """
    out = sys.stdout if out is None else out
    stop = threading.Event() if stop_event is None else stop_event
    try:
        with LiveReplay(trajectories, robot, speed=speed, fps=fps, port=port) as live:
            if live.port_note:
                print(f"note: {live.port_note}", file=out, flush=True)
            print(f"Meshcat replay at {live.url} (Ctrl-C to stop)", file=out, flush=True)
            while not stop.is_set():
                live.play()
                deadline = time.monotonic() + live.scene.duration + live.scene.hold + LOOP_PAUSE_S
                while not stop.is_set() and time.monotonic() < deadline:
                    stop.wait(min(0.2, max(0.0, deadline - time.monotonic())))
    except KeyboardInterrupt:
        pass  # Ctrl-C is the normal way to stop; the server is closed by now
    print("Meshcat replay stopped.", file=out, flush=True)
