"""A replay's animation as Meshcat's ``set_animation`` command, its keys in binary arrays.

Meshcat's own :class:`meshcat.animation.Animation` packs every key as a
msgpack map in pure Python (about 0.4 ms a key transform). three.js also
reads a key-frame track as two flat arrays (``times``, ``values``), which is
what :class:`ReplayAnimation` sends: one float64 array of frame numbers per
clip and one of values per track, built with numpy.

Tracks (one clip per scene path, times in frames at ``fps``):

- ``position`` (vector3) and ``quaternion`` (x, y, z, w) of a node, from
  homogeneous transforms (:meth:`ReplayAnimation.add_transforms`);
- ``twolinkDrawCount`` (number): how many triangle indices of the node's
  meshes are drawn, which makes a trace grow (:meth:`ReplayAnimation.add_number`).

The last key of every track is repeated ``hold`` seconds later, so that a
looping replay rests on its final pose before it starts again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .mesh_geometry import packed_array

__all__ = ["LOOP_REPEAT", "ReplayAnimation", "quaternions_xyzw"]

Array = NDArray[np.float64]

#: three.js ``THREE.LoopRepeat``.
LOOP_REPEAT: int = 2201


def quaternions_xyzw(rotations: Array) -> Array:
    """Unit quaternions ``(n, 4)`` as ``(x, y, z, w)`` of rotation matrices ``(n, 3, 3)``."""
    import pinocchio as pin

    out = np.empty((len(rotations), 4))
    for i, rotation in enumerate(rotations):
        out[i] = pin.Quaternion(np.ascontiguousarray(rotation)).coeffs()  # (x, y, z, w)
    # Keep consecutive keys in the same hemisphere (no long-way interpolation).
    for i in range(1, len(out)):
        if np.dot(out[i], out[i - 1]) < 0:
            out[i] = -out[i]
    return out


@dataclass
class ReplayAnimation:
    """Key-frame tracks of a replay, lowered to one Meshcat ``set_animation`` command.

    Args:
        frames: key-frame numbers (animation time x ``fps``), shared by every track.
        fps: key frames per second of animation time.
        hold: seconds the final pose is held (the last key repeated).
    """

    frames: Array
    fps: float
    hold: float = 0.0
    clips: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Animation length [s], the hold included."""
        return float(self.frames[-1]) / self.fps + self.hold

    @property
    def n_keys(self) -> int:
        """Key values of every track together (a transform counts once)."""
        tracks = sum(1 for clip in self.clips.values() for t in clip if t["type"] != "vector3")
        return tracks * len(self.frames)

    def _times(self) -> Array:
        if self.hold > 0:
            return np.append(self.frames, self.frames[-1] + self.hold * self.fps)
        return np.asarray(self.frames, dtype=float)

    def _values(self, values: Array) -> Array:
        return np.vstack([values, values[-1:]]) if self.hold > 0 else values

    def add_transforms(self, path: str, transforms: Array) -> None:
        """Key the node at ``path`` (``/meshcat/...``) at transforms ``(n_frames, 4, 4)``."""
        transforms = np.asarray(transforms, dtype=float)
        positions = self._values(transforms[:, :3, 3])
        rotations = self._values(quaternions_xyzw(transforms[:, :3, :3]))
        times = self._times()
        self.clips.setdefault(path, []).extend(
            [
                {"name": ".position", "type": "vector3", "times": times, "values": positions},
                {"name": ".quaternion", "type": "quaternion", "times": times, "values": rotations},
            ]
        )

    def add_number(self, path: str, name: str, values: Array) -> None:
        """Key the number property ``name`` of the node at ``path`` (``values``: one a frame)."""
        values = self._values(np.asarray(values, dtype=float).reshape(-1, 1))
        self.clips.setdefault(path, []).append(
            {"name": f".{name}", "type": "number", "times": self._times(), "values": values}
        )

    def lower(self, play: bool = True, loop: bool = False) -> dict[str, Any]:
        """The ``set_animation`` command: play at once or not, once or looping forever."""
        animations = []
        for path, tracks in self.clips.items():
            lowered = [
                {
                    "name": t["name"],
                    "type": t["type"],
                    "times": packed_array(np.asarray(t["times"], dtype=np.float64), 1)["array"],
                    "values": packed_array(np.asarray(t["values"], dtype=np.float64), 1)["array"],
                }
                for t in tracks
            ]
            animations.append(
                {"path": path, "clip": {"fps": self.fps, "name": "default", "tracks": lowered}}
            )
        options: dict[str, Any] = {"play": bool(play), "clampWhenFinished": True}
        if loop:
            options.update({"loopMode": LOOP_REPEAT, "repetitions": float("inf")})
        else:
            options["repetitions"] = 1
        return {"type": "set_animation", "path": "", "animations": animations, "options": options}


class AnimationCommand:
    """A :class:`ReplayAnimation` as a command a Meshcat window can send."""

    def __init__(self, animation: ReplayAnimation, play: bool, loop: bool) -> None:
        self.animation, self.play, self.loop = animation, play, loop

    def lower(self) -> dict[str, Any]:
        return self.animation.lower(play=self.play, loop=self.loop)
