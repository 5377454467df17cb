"""What a replay may cost: its speed, its length and the size of its animation.

A Meshcat replay (:mod:`.replay_scene`) is one animation whose key frames
(one transform per moving geometry node of each robot copy, one draw count per
trace, at every frame) are sampled with one forward kinematics per frame and
copy and sent as float64 arrays (:mod:`.replay_animation`): 40000 keys of a
two-link replay took 2.8 s here with the machine loaded (load 11 on 2 cores),
and 4.3 MB of page. The bounds below are checked before any server starts or any geometry
is loaded, and named as the caller's argument (``speed`` in the library,
``--speed`` from the command line):

- the speed lies in :data:`SPEED_RANGE` (:func:`check_speed`);
- the animation lasts at most :data:`MAX_REPLAY_SECONDS`
  (:func:`check_replay_duration`);
- a long animation gets fewer key frames per second, so that it has at most
  :data:`MAX_ANIMATION_FRAMES` frames and :data:`MAX_ANIMATION_KEYS` key
  transforms (:func:`animation_fps`; Meshcat interpolates between the keys);
- the frame rate asked for lies in ``(0, MAX_FPS]`` (:func:`check_rates`).
"""

from __future__ import annotations

import math

from ..exceptions import ParameterError, TrajectoryFileError

__all__ = [
    "MAX_ANIMATION_FRAMES",
    "MAX_ANIMATION_KEYS",
    "MAX_FPS",
    "MAX_REPLAY_SECONDS",
    "SPEED_RANGE",
    "animation_fps",
    "check_rates",
    "check_replay_duration",
    "check_speed",
]

#: Accepted replay speeds (trajectory seconds per animation second).
SPEED_RANGE: tuple[float, float] = (1e-3, 1e3)
#: Longest animation of a replay [s] (one day).
MAX_REPLAY_SECONDS: float = 86_400.0
#: Most key frames of one replay animation; a longer replay gets fewer frames per
#: second (Meshcat interpolates between them). 9000 frames are 5 minutes at 30 frames/s.
MAX_ANIMATION_FRAMES: int = 9000
#: Most keys (frames x (moving geometry nodes x robot copies + traces)) of one
#: animation: 40000 keys bound the making of a replay to a few seconds and its page
#: to a few MB (a two-link replay of 40000 keys: 2.8 s on a loaded machine, 4.3 MB).
MAX_ANIMATION_KEYS: int = 40_000
#: Highest accepted frame rate [frames/s].
MAX_FPS: float = 240.0


def check_speed(speed: float, name: str = "speed") -> float:
    """A replay speed in :data:`SPEED_RANGE`, or :class:`ParameterError` naming ``name``."""
    lo, hi = SPEED_RANGE
    ok = isinstance(speed, (int, float)) and not isinstance(speed, bool)
    if not (ok and math.isfinite(speed) and lo <= speed <= hi):
        raise ParameterError(
            name, speed, f"a number in [{lo:g}, {hi:g}] (trajectory seconds per replay second)"
        )
    return float(speed)


def check_rates(speed: float, fps: float) -> tuple[float, float]:
    """``(speed, fps)`` checked: :func:`check_speed`, and ``fps`` in ``(0, MAX_FPS]`` [frames/s].

    Raises:
        ParameterError: naming ``speed`` or ``fps``.
    """
    speed = check_speed(speed)
    expected = f"a number in (0, {MAX_FPS:g}] [frames/s]"
    if isinstance(fps, bool) or not isinstance(fps, (int, float)):
        raise ParameterError("fps", fps, expected)
    if not (math.isfinite(fps) and 0.0 < fps <= MAX_FPS):
        raise ParameterError("fps", fps, expected)
    return speed, float(fps)


def check_replay_duration(
    span: float, speed: float, source: object, *, speed_name: str = "speed"
) -> float:
    """The animation length ``span / speed`` [s], at most :data:`MAX_REPLAY_SECONDS`.

    Args:
        span: time covered by the longest trajectory [s].
        speed: the (checked) replay speed.
        source: the trajectory (file) named in the error.
        speed_name: how the speed is named in the error.

    Raises:
        TrajectoryFileError: the replay would last longer, saying the speed that fits.
    """
    seconds = span / speed
    if math.isfinite(seconds) and seconds <= MAX_REPLAY_SECONDS:
        return seconds
    fits = span / MAX_REPLAY_SECONDS
    advice = (
        f"raise {speed_name} to at least {fits:.3g}"
        if fits <= SPEED_RANGE[1]
        else f"it is too long for any {speed_name} (at most {SPEED_RANGE[1]:g}): cut it"
    )
    raise TrajectoryFileError(
        source,
        f"it spans {span:.4g} s; at {speed_name} {speed:g} the replay would last "
        f"{seconds:.3g} s, more than {MAX_REPLAY_SECONDS:g} s: {advice}",
    )


def animation_fps(seconds: float, fps: float, keys_per_frame: int = 1) -> float:
    """Key frames per second for an animation of ``seconds``: ``fps``, or fewer so that
    it has at most :data:`MAX_ANIMATION_FRAMES` frames and :data:`MAX_ANIMATION_KEYS`
    key transforms (``keys_per_frame`` each): a long replay is decimated."""
    frames = min(MAX_ANIMATION_FRAMES, MAX_ANIMATION_KEYS // max(1, keys_per_frame))
    if seconds * fps <= frames - 1:
        return fps
    return (frames - 1) / seconds
