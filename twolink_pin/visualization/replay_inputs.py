"""What a replay is made from: its trajectories checked against the robot, and sampled.

- :func:`check_replay_inputs` checks the trajectories, the robot (default:
  the bundled two-link arm), the speed and the frame rate before any scene
  or server exists;
- :func:`slugs` names each trajectory's scene node after its label;
- :func:`configuration_at` samples a configuration path by time
  (``pin.interpolate`` between samples, held at the ends) and
  :func:`frame_numbers` gives the key frames of an animation;
- :func:`ee_points` gives a trajectory's end-effector path (recomputed when
  not recorded), thinned to :data:`MAX_TRACE_POINTS`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError, TrajectoryFileError
from ..simulation.trajectory import Trajectory
from .replay_limits import check_rates, check_replay_duration

if TYPE_CHECKING:
    from ..models.robot_model import RobotModel

__all__ = [
    "MAX_TRACE_POINTS",
    "check_replay_inputs",
    "configuration_at",
    "ee_points",
    "frame_numbers",
    "slugs",
]

Array = NDArray[np.float64]

#: At most this many points per end-effector trace (longer traces are thinned).
MAX_TRACE_POINTS: int = 4000
#: Scene names a trajectory may not take (they hold the base and the targets).
RESERVED: tuple[str, ...] = ("base", "targets")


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


def slugs(trajectories: Sequence[Trajectory]) -> list[str]:
    out: list[str] = []
    for i, traj in enumerate(trajectories):
        head = traj.label.split("(")[0]
        base = re.sub(r"[^a-z0-9]+", "_", head.lower()).strip("_") or f"traj{i + 1}"
        if base in RESERVED:
            base = f"{base}_traj"
        slug, k = base, 2
        while slug in out:
            slug, k = f"{base}_{k}", k + 1
        out.append(slug)
    return out


# ------------------------------------------------------------------- sampling
def configuration_at(model: pin.Model, times: Array, q: Array, t: float) -> Array:
    """Configuration of the path ``q`` ``(n, nq)`` sampled at ``times`` [s], at time ``t``
    (``pin.interpolate`` between samples, held at the ends)."""
    if len(times) == 1 or t <= times[0]:
        return q[0]
    if t >= times[-1]:
        return q[-1]
    i = int(np.searchsorted(times, t, side="right")) - 1
    i = min(max(i, 0), len(times) - 2)
    alpha = (t - times[i]) / (times[i + 1] - times[i])
    return pin.interpolate(model, q[i], q[i + 1], float(np.clip(alpha, 0.0, 1.0)))


def frame_numbers(duration: float, fps: float) -> Array:
    """Key-frame numbers 0, 1, ..., the last one exactly at ``duration * fps``."""
    last = duration * fps
    whole = int(math.ceil(last - 1e-9))
    frames = np.arange(whole + 1, dtype=float)
    if whole > 0:
        frames[-1] = last
    return frames


def ee_points(traj: Trajectory, robot: RobotModel) -> tuple[Array, Array]:
    """``(times [s], end-effector positions [m])`` of ``traj``, recomputed when not recorded."""
    ee = traj.ee
    if ee.shape[1] != 3 or not np.all(np.isfinite(ee)):
        ee = robot.ee_positions(traj.q)
    times = traj.t
    if len(ee) > MAX_TRACE_POINTS:
        keep = np.unique(np.linspace(0, len(ee) - 1, MAX_TRACE_POINTS).round().astype(int))
        ee, times = ee[keep], times[keep]
    return np.asarray(times, dtype=float), np.asarray(ee, dtype=float)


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
