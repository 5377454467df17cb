"""The Meshcat scene of a replay: robots, growing traces, references, camera, animation.

The scene (built by :func:`build_replay_scene`) holds, for each trajectory, one
node named after it (``replay/<slug>``) with two children:

- ``robot``: a copy of the robot, its VISUAL geometry **overlaid** on the
  others at the same base (the paper's comparison is MPC against LQ on the
  same arm, so the poses are easiest to compare on top of each other), every
  shape of it in the trajectory's colour (:data:`PALETTE`, the legend's and the
  figures' colour: blue, vermillion, reddish purple, ...); the first copy is opaque, the others
  translucent. Meshes are sent as binary triangles (:mod:`.mesh_geometry`),
  shared by every copy in a static page. Geometry fixed to the world (the
  base) is drawn once, in its URDF colour;
- ``trace``: its end-effector path as a tube (:mod:`.trace_tube`) that grows
  with time up to the arm's current position: the first trajectory's solid
  and :data:`TRACE_WIDTH` of the view's height across, the others dashed and
  thinner, each set the first's radius nearer the camera than the one before,
  so that where the paths coincide each shows as a coloured core on the one
  behind it; the dashes take turns (with n trajectories, one dash in n is each
  dashed trace's), so coinciding paths read blue, vermillion, reddish purple,
  ... along the way.

plus, under ``replay/targets``, a yellow sphere (the figures' target colour) at
each distinct target: the end-effector position of the final reference configuration, or, where the
reference moves, a sphere moving with the reference's end-effector position
and a faint yellow ghost of the robot at the reference configuration
(``targets/ghost<k>``).

The camera looks at the centre of the motion's bounding box
(:func:`.scene_geometry.camera_placement`); Meshcat's orbit controls always look
at the viewer's origin, so the whole scene (with Meshcat's grid and axes) is
shifted by minus that centre (``ReplayScene.camera_target``).

The animation (:class:`.replay_animation.ReplayAnimation`) moves every copy,
ghost and moving target and grows the traces: key frames at ``fps`` per second
of *animation* time, the configuration at each key sampled from the trajectory
by time (``pin.interpolate`` between samples). Animation time runs ``speed``
times slower than trajectory time, so with ``speed = 1`` the motion lasts
exactly as long as the (longest) trajectory; the last key sits exactly at its
end and is held :data:`HOLD_S` more. Sizes are bounded before anything is
made (:mod:`.replay_limits`).

Scene paths (see :class:`ReplayScene`)::

    /meshcat/replay/base/visuals/<geometry>       world-fixed geometry
    /meshcat/replay/<slug>/robot/visuals/<geometry>
    /meshcat/replay/<slug>/trace
    /meshcat/replay/targets/target<k>
    /meshcat/replay/targets/ghost<k>/visuals/<geometry>   moving references only

where ``<slug>`` is the trajectory's label before any parenthesis, in lower
case ("mpc" for "MPC (w0 = 3.5, ζ = 0.9)", "lq"; "mpc_2" for a second MPC).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..simulation.trajectory import Trajectory
from . import figure_layout
from .mesh_geometry import shape_geometries
from .replay_animation import AnimationCommand, ReplayAnimation
from .replay_inputs import check_replay_inputs, configuration_at, ee_points, frame_numbers, slugs
from .replay_limits import animation_fps
from .robot_visuals import split_geometry, visual_model
from .scene_geometry import CAMERA_FOV_DEG, camera_placement
from .trace_tube import trace_tube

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

#: Colours (0xRRGGBB) of the 1st, 2nd, ... trajectory: the figures' colour-blind-safe
#: palette (:data:`.figure_layout.COLORS`), without its yellow, which marks the target.
PALETTE: tuple[int, ...] = tuple(
    int(color[1:], 16) for color in figure_layout.COLORS if color != figure_layout.TARGET_COLOR
)
#: Colour, opacity and radius (fraction of the motion's extent) of the target markers;
#: slightly larger than the two-link arm's tip mass, so it shows around it at the end.
TARGET_COLOR: int = int(figure_layout.TARGET_COLOR[1:], 16)
TARGET_OPACITY: float = 0.6
TARGET_RADIUS: float = 0.045
#: Opacity of the ghost robot drawn at a moving reference.
GHOST_OPACITY: float = 0.22
#: Opacity of the first robot copy and of the others.
OPACITY_FIRST: float = 1.0
OPACITY_OTHERS: float = 0.55
#: Diameter of the first trace, as a fraction of the view's height at the default camera
#: (about 5 px of a 480-px view); each later trace is 0.68 times the one before, down to
#: :data:`TRACE_MIN_RATIO` of the first.
TRACE_WIDTH: float = 0.011
TRACE_RATIO: float = 0.68
TRACE_MIN_RATIO: float = 0.45
#: Dash (and gap) length of the dashed traces, as a fraction of the motion's extent.
DASH_FRACTION: float = 0.025
#: Seconds the final pose is held before a looping replay starts again.
HOLD_S: float = 1.0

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
        target_paths: scene paths of the target spheres (one per distinct reference).
        targets: final target positions [m], shape ``(n_targets, 3)``.
        moving: for each target, whether its reference moves (then the sphere
            moves and a ghost robot follows the reference).
        ghost_paths: scene paths of the ghost robots of the moving references.
        duration: length of the motion [s] (longest trajectory duration / speed).
        hold: seconds the final pose is held after it (the animation lasts
            ``duration + hold``).
        fps: key frames per second of animation time (fewer than asked for a
            replay longer than ``MAX_ANIMATION_FRAMES`` frames).
        speed: trajectory seconds per animation second.
        n_frames: number of key frames of the motion.
        trace_radii: tube radius of each trace [m].
        camera_target: point the camera looks at (robot world frame) [m]; the
            scene is shown shifted by minus this point.
        camera_position: camera position (robot world frame) [m].
        animation: the animation (re-sent by :meth:`LiveReplay.play`).
    """

    labels: tuple[str, ...]
    slugs: tuple[str, ...]
    colors: tuple[int, ...]
    robot_paths: tuple[str, ...]
    link_paths: tuple[tuple[str, ...], ...]
    trace_paths: tuple[str, ...]
    target_paths: tuple[str, ...]
    targets: Array
    moving: tuple[bool, ...]
    ghost_paths: tuple[str, ...]
    duration: float
    hold: float
    fps: float
    speed: float
    n_frames: int
    trace_radii: tuple[float, ...]
    camera_target: Array
    camera_position: Array
    animation: ReplayAnimation


def _references(items: Sequence[Trajectory], tol: float) -> list[tuple[Trajectory, bool]]:
    """One trajectory per distinct reference, and whether that reference moves.

    Fixed references are the same when they end at the same configuration;
    moving ones when they are the same samples at the same times.
    """
    out: list[tuple[Trajectory, bool]] = []
    for traj in items:
        moving = traj.n_samples > 1 and bool(np.ptp(traj.q_ref, axis=0).max() > tol)
        for other, other_moving in out:
            if other_moving != moving or not np.allclose(other.q_ref[-1], traj.q_ref[-1], atol=tol):
                continue
            if not moving or (
                other.q_ref.shape == traj.q_ref.shape
                and np.allclose(other.t, traj.t, atol=tol)
                and np.allclose(other.q_ref, traj.q_ref, atol=tol)
            ):
                break
        else:
            out.append((traj, moving))
    return out


def _material(color: int, opacity: float, **extra: object) -> meshcat.geometry.Material:
    import meshcat.geometry as mg

    return mg.MeshPhongMaterial(color=color, opacity=opacity, transparent=opacity < 1, **extra)


def _placements(model, data, geom, geom_data, configurations) -> Array:
    """World placements ``(n_frames, n_geoms, 4, 4)`` of ``geom`` at each configuration."""
    out = np.empty((len(configurations), geom.ngeoms, 4, 4))
    for k, q in enumerate(configurations):
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, geom_data)
        for g in range(geom.ngeoms):
            out[k, g] = geom_data.oMg[g].homogeneous
    return out


def build_replay_scene(
    vis: meshcat.Visualizer,
    trajectories: Trajectory | Sequence[Trajectory],
    robot: RobotModel | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
    play: bool = True,
    loop: bool = False,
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
        loop: whether it plays again and again (else once).

    Returns:
        A :class:`ReplayScene` describing the paths, the animation length [s]
        and the camera.

    Raises:
        TrajectoryFileError: a trajectory's joint count does not match the robot.
        ParameterError: no trajectory, or a bad ``speed``/``fps``.
    """
    import meshcat.geometry as mg

    items, robot, speed, fps = check_replay_inputs(trajectories, robot, speed, fps)
    model = robot.model
    data = model.createData()
    fixed_geom, moving_geom = split_geometry(visual_model(robot))
    moving_data = moving_geom.createData()
    names = [obj.name for obj in moving_geom.geometryObjects]
    all_shapes = shape_geometries([*fixed_geom.geometryObjects, *moving_geom.geometryObjects])
    fixed_shapes, shapes = all_shapes[: fixed_geom.ngeoms], all_shapes[fixed_geom.ngeoms :]
    drawn = [g for g, shape in enumerate(shapes) if shape is not None]
    slug_list = slugs(items)
    colors = tuple(PALETTE[i % len(PALETTE)] for i in range(len(items)))
    scene_root = vis[ROOT]
    scene_root.delete()

    paths = [ee_points(traj, robot) for traj in items]
    extent = max(float(np.ptp(np.vstack([p for _, p in paths]), axis=0).max()), 0.2)
    references = _references(items, 1e-9)
    n_moving = sum(moving for _, moving in references)
    duration = max(traj.duration for traj in items) / speed
    keys = len(drawn) * (len(items) + n_moving) + len(items) + n_moving
    fps = animation_fps(duration, fps, keys)  # long: decimated
    frames = frame_numbers(duration, fps)
    frame_times = frames / fps * speed  # trajectory time since each one's start [s]

    def placements_of(times: Array, q: Array, t0: float) -> Array:
        configurations = [configuration_at(model, times, q, t0 + t) for t in frame_times]
        return _placements(model, data, moving_geom, moving_data, configurations)

    poses = [placements_of(traj.t, traj.q, traj.t[0]) for traj in items]
    ghosts = [placements_of(tr.t, tr.q_ref, tr.t[0]) for tr, moving in references if moving]
    targets = np.array([robot.ee_position(tr.q_ref[-1]) for tr, _ in references])
    moving_targets = [
        np.array([robot.ee_position(configuration_at(model, tr.t, tr.q_ref, tr.t[0] + t))
                  for t in frame_times])
        for tr, moving in references if moving
    ]  # fmt: skip

    bbox = [np.zeros((1, 3)), targets, *(p for _, p in paths), *moving_targets]
    bbox += [pose[:, drawn, :3, 3].reshape(-1, 3) for pose in poses]
    camera_target, camera_position = camera_placement(np.vstack(bbox))
    toward_camera = camera_position - camera_target
    view_distance = float(np.linalg.norm(toward_camera))
    toward_camera /= view_distance
    view_height = 2.0 * view_distance * math.tan(math.radians(CAMERA_FOV_DEG) / 2.0)
    radius0 = 0.5 * TRACE_WIDTH * view_height

    # World-fixed geometry, once, in its URDF colours.
    for obj, shape in zip(fixed_geom.geometryObjects, fixed_shapes, strict=True):
        if shape is None:
            continue
        node = scene_root[f"base/visuals/{obj.name}"]
        rgba = np.asarray(obj.meshColor, dtype=float)
        node.set_object(shape.geometry, _material(_hex(rgba), float(rgba[3])))
        node.set_transform(shape.node_transform(obj.placement.homogeneous))

    animation = ReplayAnimation(frames=frames, fps=fps, hold=HOLD_S)

    def add_robot(prefix: str, pose: Array, material: mg.Material) -> tuple[str, ...]:
        link_paths = []
        for g in drawn:
            node = scene_root[f"{prefix}/visuals/{names[g]}"]
            node.set_object(shapes[g].geometry, material)
            node.set_transform(shapes[g].node_transform(pose[0, g]))  # pose before playing
            animation.add_transforms(node.path.lower(), pose[:, g])
            link_paths.append(node.path.lower())
        return tuple(link_paths)

    robot_paths, link_paths, trace_paths, radii = [], [], [], []
    for i, (traj, slug, color) in enumerate(zip(items, slug_list, colors, strict=True)):
        opacity = OPACITY_FIRST if i == 0 else OPACITY_OTHERS
        link_paths.append(add_robot(f"{slug}/robot", poses[i], _material(color, opacity)))
        robot_paths.append(f"/meshcat/{ROOT}/{slug}/robot")

        radius = radius0 * max(TRACE_MIN_RATIO, TRACE_RATIO**i)
        times, points = paths[i]
        # The dashed traces take turns: where paths coincide, dash k of the pattern is
        # trace k's, and the solid first trace shows in the last slot.
        dash = DASH_FRACTION * extent
        period, phase = len(items) * dash, (i - 1) * dash
        tube = trace_tube(
            points, times - traj.t[0], radius, dash if i else None, period=period, phase=phase
        )
        node = scene_root[f"{slug}/trace"]
        node.set_object(tube.geometry, _material(color, 1.0, emissive=_dim(color, 0.35)))
        shift = np.eye(4)
        shift[:3, 3] = i * radius0 * toward_camera  # each trace in front of the one before
        node.set_transform(shift)
        animation.add_number(node.path.lower(), "twolinkDrawCount", tube.count_at(frame_times))
        trace_paths.append(node.path.lower())
        radii.append(radius)

    target_paths, ghost_paths = [], []
    moving_index = 0
    for k, ((_, moving), p) in enumerate(zip(references, targets, strict=True)):
        node = scene_root[f"targets/target{k}"]
        node.set_object(mg.Sphere(TARGET_RADIUS * extent), _material(TARGET_COLOR, TARGET_OPACITY))
        if moving:
            track = np.tile(np.eye(4), (len(frames), 1, 1))
            track[:, :3, 3] = moving_targets[moving_index]
            animation.add_transforms(node.path.lower(), track)
            ghost = _material(TARGET_COLOR, GHOST_OPACITY, depthWrite=False)
            add_robot(f"targets/ghost{k}", ghosts[moving_index], ghost)
            ghost_paths.append(f"/meshcat/{ROOT}/targets/ghost{k}")
            p = moving_targets[moving_index][0]
            moving_index += 1
        T = np.eye(4)
        T[:3, 3] = p
        node.set_transform(T)
        target_paths.append(node.path.lower())

    # Meshcat's orbit controls always look at the viewer's origin (a transform on
    # /Cameras/default moves the camera, not the point it looks at), so the scene,
    # grid and axes are shifted to put the centre of the motion at that origin.
    shift = np.eye(4)
    shift[:3, 3] = -camera_target
    for node in (scene_root, vis["/Grid"], vis["/Axes"]):
        node.set_transform(shift)
    vis["/Cameras/default"].set_transform(np.eye(4))
    offset = camera_position - camera_target  # in the camera's "rotated" frame: (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )
    vis.window.send(AnimationCommand(animation, play=play, loop=loop))

    return ReplayScene(
        labels=tuple(traj.label for traj in items),
        slugs=tuple(slug_list),
        colors=colors,
        robot_paths=tuple(robot_paths),
        link_paths=tuple(link_paths),
        trace_paths=tuple(trace_paths),
        target_paths=tuple(target_paths),
        targets=targets,
        moving=tuple(moving for _, moving in references),
        ghost_paths=tuple(ghost_paths),
        duration=float(duration),
        hold=HOLD_S,
        fps=fps,
        speed=speed,
        n_frames=len(frames),
        trace_radii=tuple(radii),
        camera_target=camera_target,
        camera_position=camera_position,
        animation=animation,
    )


def _hex(rgba: Array) -> int:
    """0xRRGGBB of an ``[r, g, b, ...]`` colour in ``[0, 1]``."""
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _dim(color: int, factor: float) -> int:
    """``color`` (0xRRGGBB) with every channel times ``factor``."""
    channels = [(color >> s) & 255 for s in (16, 8, 0)]
    r, g, b = (int(c * factor) for c in channels)
    return (r << 16) | (g << 8) | b
