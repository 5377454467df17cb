"""Where a replay's camera stands (the traces are :mod:`.trace_tube`).

- :func:`camera_placement`: where the camera stands and what it looks at so
  that every point of the motion is in view. It looks horizontally along the
  world axis (y or x) in which the motion is thinnest, from far enough for the
  bounding box plus a margin of :data:`VIEW_MARGIN` to fit the vertical field of
  view :data:`CAMERA_FOV_DEG`; a motion that is not planar is seen from
  :data:`ELEVATION_3D_DEG` above.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["CAMERA_FOV_DEG", "ELEVATION_3D_DEG", "VIEW_MARGIN", "camera_placement"]

Array = NDArray[np.float64]

#: Vertical field of view of Meshcat's default camera [deg].
CAMERA_FOV_DEG: float = 75.0
#: Margin around the motion's bounding box, as a fraction of its largest side.
VIEW_MARGIN: float = 0.15
#: Camera elevation [deg] when the motion is not planar (0 when it is).
ELEVATION_3D_DEG: float = 20.0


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
