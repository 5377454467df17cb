"""The Meshcat scene of a replay: robots, end-effector traces, targets, camera, animation.

The scene (built by :func:`build_replay_scene`) holds, for each trajectory:

- a copy of the robot, its VISUAL geometry from Pinocchio, **overlaid** on the
  others at the same base (the paper's comparison is MPC against LQ on the same
  arm, so the two poses are easiest to compare on top of each other). Each copy
  has its own colour (:data:`PALETTE`: blue, red, ...); the first is opaque, the
  others are translucent. Geometry fixed to the world (the base) is drawn once,
  in its URDF colours;
- its end-effector trace as a polyline: the first trajectory's solid, the
  others' dashed (``LineDashedMaterial`` with per-vertex line distances), in the
  robot's colour;

plus a small green sphere at each distinct target (the end-effector position of
the final reference configuration), and the camera aimed at the centre of the
motion's bounding box. Meshcat's orbit controls always look at the viewer's
origin, so the whole scene (with Meshcat's grid and axes) is shifted by minus
that centre: in the viewer, world coordinates are offset by
``-ReplayScene.camera_target``. The camera looks horizontally along the world axis (y or x) in
which the motion is thinnest, from far enough for the whole box to be in view:
for the two-link arm, which moves in the x-z plane, it faces that plane with x
to the right and z up (Meshcat's default view is distant and from above).

A :class:`meshcat.animation.Animation` moves every copy: key frames at ``fps``
per second of *animation* time, the configuration at each key sampled from the
trajectory by time (``pin.interpolate`` between samples). Animation time runs
``speed`` times slower than trajectory time, so with ``speed = 1`` the replay
lasts exactly as long as the (longest) trajectory; the last key sits exactly at
the end, not at the next whole frame. Sizes are bounded before anything is made
(:mod:`.replay_limits`): the speed lies in ``SPEED_RANGE``, the animation
lasts at most ``MAX_REPLAY_SECONDS``, and a long animation gets fewer key frames
per second so that it has at most ``MAX_ANIMATION_FRAMES`` frames and
``MAX_ANIMATION_KEYS`` key transforms (``ReplayScene.fps`` says how many it got).

Scene paths (see :class:`ReplayScene`)::

    /meshcat/replay/base/visuals/<geometry>       world-fixed geometry
    /meshcat/replay/<slug>/robot/visuals/<geometry>
    /meshcat/replay/<slug>/trace
    /meshcat/replay/targets/target<k>

where ``<slug>`` is the trajectory's label before any parenthesis, in lower
case ("mpc" for "MPC (w0 = 3.5, ζ = 0.9)", "lq"; "mpc_2" for a second MPC).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError, TrajectoryFileError
from ..simulation.trajectory import Trajectory
from .replay_limits import animation_fps, check_rates, check_replay_duration
from .robot_visuals import rgba, split_geometry, visual_model
from .scene_geometry import CAMERA_FOV_DEG, camera_placement, trace_object

if TYPE_CHECKING:
    import meshcat

    from ..models.robot_model import RobotModel

__all__ = [
    "CAMERA_FOV_DEG",
    "PALETTE",
    "ReplayScene",
    "build_replay_scene",
    "check_replay_inputs",
]

Array = NDArray[np.float64]

#: Colours (0xRRGGBB) of the 1st, 2nd, ... trajectory; the same as in :mod:`.plots`.
PALETTE: tuple[int, ...] = (0x1F77B4, 0xD62728, 0x9467BD, 0x8C564B, 0xE377C2, 0x17BECF)
#: Colour, opacity and radius (fraction of the motion's extent) of the target markers;
#: slightly larger than the two-link arm's tip mass, so it shows around it at the end.
TARGET_COLOR: int = 0x2CA02C
TARGET_OPACITY: float = 0.6
TARGET_RADIUS: float = 0.045
#: Opacity of the first robot copy and of the others.
OPACITY_FIRST: float = 1.0
OPACITY_OTHERS: float = 0.55
#: At most this many points per end-effector trace (longer traces are thinned).
MAX_TRACE_POINTS: int = 4000

ROOT = "replay"


@dataclass(frozen=True)
class ReplayScene:
    """What :func:`build_replay_scene` put in the Meshcat scene.

    Attributes:
        labels: trajectory labels, in order.
        slugs: their scene-path names.
        colors: their colours, 0xRRGGBB.
        robot_paths: scene path of each robot copy (``/meshcat/replay/<slug>/robot``).
        link_paths: for each copy, the scene paths of its moving geometry nodes.
        trace_paths: scene path of each end-effector trace.
        target_paths: scene paths of the target spheres (one per distinct target).
        targets: target positions [m], shape ``(n_targets, 3)``.
        duration: animation length [s] (longest trajectory duration / speed).
        fps: key frames per second of animation time (fewer than asked for a
            replay longer than ``MAX_ANIMATION_FRAMES`` frames).
        speed: trajectory seconds per animation second.
        n_frames: number of key frames.
        camera_target: point the camera looks at (robot world frame) [m]; the
            scene is shown shifted by minus this point.
        camera_position: camera position (robot world frame) [m].
        animation: the Meshcat animation (re-sent by :meth:`LiveReplay.play`).
    """

    labels: tuple[str, ...]
    slugs: tuple[str, ...]
    colors: tuple[int, ...]
    robot_paths: tuple[str, ...]
    link_paths: tuple[tuple[str, ...], ...]
    trace_paths: tuple[str, ...]
    target_paths: tuple[str, ...]
    targets: Array
    duration: float
    fps: float
    speed: float
    n_frames: int
    camera_target: Array
    camera_position: Array
    animation: meshcat.animation.Animation


# ------------------------------------------------------------------ validation
def _as_list(trajectories: Trajectory | Sequence[Trajectory]) -> list[Trajectory]:
    items = [trajectories] if isinstance(trajectories, Trajectory) else list(trajectories)
    if not items:
        raise ParameterError("trajectories", [], "at least one Trajectory")
    for i, item in enumerate(items):
        if not isinstance(item, Trajectory):
            raise ParameterError(f"trajectories[{i}]", type(item).__name__, "a Trajectory")
    return items


def _default_robot(robot: RobotModel | None) -> RobotModel:
    if robot is not None:
        return robot
    from ..models.assets import load_two_link

    return load_two_link()


def _check_against_robot(traj: Trajectory, index: int, robot: RobotModel) -> None:
    """Raise :class:`TrajectoryFileError` when ``traj`` does not fit ``robot``."""
    name = traj.label or f"trajectory {index + 1}"
    if traj.nq != robot.nq:
        raise TrajectoryFileError(
            name,
            f"it has {traj.nq} joint coordinate(s) (joints {', '.join(traj.joint_names)}) "
            f"but robot '{robot.name}' has nq = {robot.nq} "
            f"(joints {', '.join(robot.joint_names)})",
        )
    if traj.n_samples == 0:
        raise TrajectoryFileError(name, "it has no samples")
    if not np.all(np.isfinite(traj.q)) or not np.all(np.isfinite(traj.t)):
        raise TrajectoryFileError(name, "its times or joint positions hold NaN or infinite values")


def _slugs(trajectories: Sequence[Trajectory]) -> list[str]:
    out: list[str] = []
    for i, traj in enumerate(trajectories):
        head = traj.label.split("(")[0]
        base = re.sub(r"[^a-z0-9]+", "_", head.lower()).strip("_") or f"traj{i + 1}"
        if base in ("base", "targets"):
            base = f"{base}_traj"
        slug, k = base, 2
        while slug in out:
            slug, k = f"{base}_{k}", k + 1
        out.append(slug)
    return out


# ------------------------------------------------------------------- sampling
def _configuration_at(model: pin.Model, traj: Trajectory, t: float) -> Array:
    """Configuration at trajectory time ``t`` [s] (held at the ends)."""
    times = traj.t
    if traj.n_samples == 1 or t <= times[0]:
        return traj.q[0]
    if t >= times[-1]:
        return traj.q[-1]
    i = int(np.searchsorted(times, t, side="right")) - 1
    i = min(max(i, 0), traj.n_samples - 2)
    alpha = (t - times[i]) / (times[i + 1] - times[i])
    return pin.interpolate(model, traj.q[i], traj.q[i + 1], float(np.clip(alpha, 0.0, 1.0)))


def _frame_numbers(duration: float, fps: float) -> Array:
    """Key-frame numbers 0, 1, ..., the last one exactly at ``duration * fps``."""
    last = duration * fps
    whole = int(math.ceil(last - 1e-9))
    frames = np.arange(whole + 1, dtype=float)
    if whole > 0:
        frames[-1] = last
    return frames


def _ee_points(traj: Trajectory, robot: RobotModel) -> Array:
    """End-effector positions of ``traj`` [m], recomputed when not recorded."""
    ee = traj.ee
    if ee.shape[1] != 3 or not np.all(np.isfinite(ee)):
        ee = robot.ee_positions(traj.q)
    if len(ee) > MAX_TRACE_POINTS:
        keep = np.unique(np.linspace(0, len(ee) - 1, MAX_TRACE_POINTS).round().astype(int))
        ee = ee[keep]
    return np.asarray(ee, dtype=float)


def check_replay_inputs(
    trajectories: Trajectory | Sequence[Trajectory],
    robot: RobotModel | None,
    speed: float,
    fps: float,
) -> tuple[list[Trajectory], RobotModel, float, float]:
    """Validate a replay's inputs before any server starts.

    Returns the trajectories as a list, the robot (default: the bundled arm),
    and the checked ``speed`` and ``fps``.

    Raises:
        ParameterError: no trajectory, or a bad ``speed``/``fps``.
        TrajectoryFileError: a trajectory does not fit the robot, or the
            replay would last longer than ``MAX_REPLAY_SECONDS``.
    """
    items = _as_list(trajectories)
    speed, fps = check_rates(speed, fps)
    longest = max(range(len(items)), key=lambda i: items[i].duration)
    check_replay_duration(
        items[longest].duration, speed, items[longest].label or f"trajectory {longest + 1}"
    )
    robot = _default_robot(robot)
    for i, traj in enumerate(items):
        _check_against_robot(traj, i, robot)
    return items, robot, speed, fps


# ---------------------------------------------------------------------- scene
def build_replay_scene(
    vis: meshcat.Visualizer,
    trajectories: Trajectory | Sequence[Trajectory],
    robot: RobotModel | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
    play: bool = True,
) -> ReplayScene:
    """Fill a Meshcat scene with the replay of ``trajectories`` (see the module doc).

    Args:
        vis: a visualizer (e.g. from :meth:`MeshcatServer.visualizer`).
        trajectories: one trajectory or several; each must have ``nq`` equal to
            the robot's.
        robot: the robot they were computed for; default the bundled two-link arm.
        speed: trajectory seconds per animation second (1 = real time, 0.5 =
            half speed: the replay lasts twice as long).
        fps: key frames per second of animation time [frames/s].
        play: whether viewers start the animation as soon as it arrives.

    Returns:
        A :class:`ReplayScene` describing the paths, the animation length [s]
        and the camera.

    Raises:
        TrajectoryFileError: a trajectory's joint count does not match the robot.
        ParameterError: no trajectory, or a bad ``speed``/``fps``.
    """
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer

    items, robot, speed, fps = check_replay_inputs(trajectories, robot, speed, fps)

    model = robot.model
    data = model.createData()
    fixed_geom, moving_geom = split_geometry(visual_model(robot))
    moving_data = moving_geom.createData()
    slugs = _slugs(items)
    colors = tuple(PALETTE[i % len(PALETTE)] for i in range(len(items)))
    scene_root = vis[ROOT]
    scene_root.delete()

    # World-fixed geometry, once, in its own colours.
    if fixed_geom.ngeoms:
        base = MeshcatVisualizer(model, None, fixed_geom)
        base.initViewer(viewer=scene_root)
        base.loadViewerModel(rootNodeName="base")
        for obj in fixed_geom.geometryObjects:
            T = obj.placement.homogeneous @ np.diag([*obj.meshScale, 1.0])
            scene_root[f"base/visuals/{obj.name}"].set_transform(T)

    duration = max(traj.duration for traj in items) / speed
    fps = animation_fps(duration, fps, moving_geom.ngeoms * len(items))  # long: decimated
    frames = _frame_numbers(duration, fps)
    animation = Animation(default_framerate=fps)
    robot_paths, link_paths, trace_paths = [], [], []
    bbox_points = [np.zeros((1, 3))]
    extent = max(float(np.ptp(np.vstack([_ee_points(t, robot) for t in items]), axis=0).max()), 0.2)

    for i, (traj, slug, color) in enumerate(zip(items, slugs, colors, strict=True)):
        opacity = OPACITY_FIRST if i == 0 else OPACITY_OTHERS
        copy = MeshcatVisualizer(model, None, moving_geom, data=data, visual_data=moving_data)
        copy.initViewer(viewer=scene_root)
        copy.loadViewerModel(rootNodeName=f"{slug}/robot", visual_color=rgba(color, opacity))
        names = [obj.name for obj in moving_geom.geometryObjects]
        nodes = [scene_root[f"{slug}/robot/visuals/{name}"] for name in names]
        scales = [np.diag([*obj.meshScale, 1.0]) for obj in moving_geom.geometryObjects]
        robot_paths.append(f"/meshcat/{ROOT}/{slug}/robot")
        link_paths.append(tuple(f"/meshcat/{ROOT}/{slug}/robot/visuals/{n}" for n in names))

        for k, frame in enumerate(frames):
            q = _configuration_at(model, traj, traj.t[0] + frame / fps * speed)
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, moving_geom, moving_data)
            placements = [moving_data.oMg[g].homogeneous.copy() for g in range(len(nodes))]
            bbox_points.append(np.array([T[:3, 3] for T in placements]))
            if k == 0:  # the pose shown before the animation plays (scale kept)
                for node, T, S in zip(nodes, placements, scales, strict=True):
                    node.set_transform(T @ S)
            with animation.at_frame(scene_root, frame) as anim_frame:
                for name, T in zip(names, placements, strict=True):
                    anim_frame[f"{slug}/robot/visuals/{name}"].set_transform(T)

        points = _ee_points(traj, robot)
        bbox_points.append(points)
        scene_root[f"{slug}/trace"].set_object(
            trace_object(points, color, dashed=i > 0, dash=0.02 * extent)
        )
        trace_paths.append(f"/meshcat/{ROOT}/{slug}/trace")

    # Targets: one sphere per distinct final-reference end-effector position.
    targets: list[Array] = []
    for traj in items:
        p = robot.ee_position(traj.q_ref[-1])
        if all(np.linalg.norm(p - other) > 1e-6 * extent for other in targets):
            targets.append(p)
    target_paths = []
    for k, p in enumerate(targets):
        node = scene_root[f"targets/target{k}"]
        node.set_object(
            mg.Sphere(TARGET_RADIUS * extent),
            mg.MeshPhongMaterial(color=TARGET_COLOR, opacity=TARGET_OPACITY),
        )
        T = np.eye(4)
        T[:3, 3] = p
        node.set_transform(T)
        target_paths.append(f"/meshcat/{ROOT}/targets/target{k}")
    bbox_points.append(np.array(targets))

    # Meshcat's orbit controls always look at the viewer's origin (a transform on
    # /Cameras/default moves the camera, not the point it looks at), so the scene,
    # grid and axes are shifted to put the centre of the motion at that origin.
    target, position = camera_placement(np.vstack(bbox_points))
    shift = np.eye(4)
    shift[:3, 3] = -target
    for node in (scene_root, vis["/Grid"], vis["/Axes"]):
        node.set_transform(shift)
    vis["/Cameras/default"].set_transform(np.eye(4))
    offset = position - target  # in the camera's "rotated" frame: (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )
    vis.set_animation(animation, play=play)

    return ReplayScene(
        labels=tuple(traj.label for traj in items),
        slugs=tuple(slugs),
        colors=colors,
        robot_paths=tuple(robot_paths),
        link_paths=tuple(link_paths),
        trace_paths=tuple(trace_paths),
        target_paths=tuple(target_paths),
        targets=np.array(targets),
        duration=float(duration),
        fps=fps,
        speed=speed,
        n_frames=len(frames),
        camera_target=target,
        camera_position=position,
        animation=animation,
    )
