"""The pieces of a replay scene besides the robots: end-effector traces and the camera.

- :func:`trace_object`: an end-effector trace as a Meshcat polyline, solid
  (``LineBasicMaterial``) or dashed (``LineDashedMaterial`` with per-vertex
  line distances, which three.js needs for dashes);
- :func:`camera_placement`: where the camera stands and what it looks at so
  that every point of the motion is in view. It looks horizontally along the
  world axis (y or x) in which the motion is thinnest, from far enough for the
  bounding box plus a margin of :data:`VIEW_MARGIN` to fit the vertical field of
  view :data:`CAMERA_FOV_DEG`; a motion that is not planar is seen from
  :data:`ELEVATION_3D_DEG` above.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    import meshcat

__all__ = ["CAMERA_FOV_DEG", "ELEVATION_3D_DEG", "VIEW_MARGIN", "camera_placement", "trace_object"]

Array = NDArray[np.float64]

#: Vertical field of view of Meshcat's default camera [deg].
CAMERA_FOV_DEG: float = 75.0
#: Margin around the motion's bounding box, as a fraction of its largest side.
VIEW_MARGIN: float = 0.15
#: Camera elevation [deg] when the motion is not planar (0 when it is).
ELEVATION_3D_DEG: float = 20.0


def trace_object(points: Array, color: int, dashed: bool, dash: float) -> meshcat.geometry.Line:
    """The polyline through ``points`` ``(N, 3)`` [m] in ``color`` (0xRRGGBB); dashed
    with dashes of ``dash`` [m] (gaps of 0.7 dash) when ``dashed``."""
    import meshcat.geometry as mg

    class _TraceGeometry(mg.PointsGeometry):
        """A polyline's vertices plus the ``lineDistance`` attribute dashes need."""

        def __init__(self, position: NDArray[np.float32], distance: NDArray[np.float32]):
            super().__init__(position)
            self.distance = distance

        def lower(self, object_data: dict) -> dict:
            data = super().lower(object_data)
            data["data"]["attributes"]["lineDistance"] = mg.pack_numpy_array(self.distance)
            return data

    class _LineDashedMaterial(mg.GenericMaterial):
        _type = "LineDashedMaterial"

    position = np.ascontiguousarray(points.T, dtype=np.float32)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    distance = np.concatenate([[0.0], np.cumsum(steps)]).astype(np.float32)
    if dashed:
        material = _LineDashedMaterial(
            color=color, linewidth=2.0, dashSize=dash, gapSize=0.7 * dash, scale=1.0
        )
    else:
        material = mg.LineBasicMaterial(color=color, linewidth=2.0)
    return mg.Line(_TraceGeometry(position, distance), material)


def camera_placement(points: Array) -> tuple[Array, Array]:
    """(target, position) of a camera that sees every point of ``points`` (world) [m]."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    size = hi - lo
    largest = max(float(size.max()), 0.2)
    half = 0.5 * size + VIEW_MARGIN * largest
    # Look along the horizontal axis in which the motion is thinnest.
    axis = 1 if size[1] <= size[0] else 0
    planar = size[axis] <= 0.01 * largest
    across = 0 if axis == 1 else 1
    tan_half = math.tan(math.radians(CAMERA_FOV_DEG) / 2.0)
    distance = max(half[across], half[2]) / tan_half + half[axis]
    elevation = 0.0 if planar else math.radians(ELEVATION_3D_DEG)
    direction = np.zeros(3)
    # Looking along +y from -y puts +x to the right; along -x from +x puts +y to the right.
    direction[axis] = -math.cos(elevation) if axis == 1 else math.cos(elevation)
    direction[2] = math.sin(elevation)
    return center, center + distance * direction
