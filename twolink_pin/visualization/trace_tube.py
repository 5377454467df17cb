"""End-effector traces as tubes that grow with time.

Browsers draw WebGL lines one pixel wide whatever their ``linewidth``, so a
trace that must be seen is geometry: :func:`trace_tube` sweeps a circle of
``radius`` [m] (``sides`` vertices, rotation-minimising frames so that the
tube does not twist) along the end-effector path and, for a dashed trace,
keeps the triangles of one stretch of ``dash`` [m] every ``period`` [m] from
``phase`` on.

The triangles are ordered along the path, so drawing the first ``n`` indices
draws the trace up to a point: :attr:`TraceTube.index_counts` gives that
number at each path point and :meth:`TraceTube.count_at` at any time, which
the replay animates (the property ``twolinkDrawCount`` of
:mod:`.static_scene`'s runtime) so the trace grows up to the arm's current
position.

Points closer than :data:`MIN_STEP_FRACTION` of the path's extent to the
previous kept point are dropped (an arm at rest adds nothing to its trace),
then the path is resampled uniformly in arc length to at most
:data:`MAX_TUBE_POINTS` points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .mesh_geometry import BufferGeometry

__all__ = ["MAX_TUBE_POINTS", "MIN_STEP_FRACTION", "TUBE_SIDES", "TraceTube", "trace_tube"]

Array = NDArray[np.float64]

#: Most path points of one tube.
MAX_TUBE_POINTS: int = 800
#: Vertices around the tube.
TUBE_SIDES: int = 6
#: Smallest step kept between two path points, as a fraction of the path's extent.
MIN_STEP_FRACTION: float = 1e-4


@dataclass(frozen=True)
class TraceTube:
    """A trace's tube and how much of it to draw over time.

    Attributes:
        geometry: the triangles (solid, or with a gap every other dash).
        points: the path points the tube passes through ``(n, 3)`` [m].
        times: the time [s] at which the end effector reaches each point.
        index_counts: triangle indices to draw for the trace to reach each point.
    """

    geometry: BufferGeometry
    points: Array
    times: Array
    index_counts: Array

    def count_at(self, t: Array) -> Array:
        """Indices to draw at times ``t`` [s] (the trace up to the arm's position then)."""
        return np.interp(t, self.times, self.index_counts)


def _kept_points(points: Array, times: Array) -> tuple[Array, Array]:
    """Drop the points that do not move, then resample uniformly in arc length."""
    extent = max(float(np.ptp(points, axis=0).max()), 1e-9)
    keep = [0]
    for k in range(1, len(points)):  # at most a few thousand points
        if np.linalg.norm(points[k] - points[keep[-1]]) > MIN_STEP_FRACTION * extent:
            keep.append(k)
    points, times = points[keep], times[keep]
    if len(points) > MAX_TUBE_POINTS:
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        wanted = np.linspace(0.0, arc[-1], MAX_TUBE_POINTS)
        idx = np.unique(np.clip(np.searchsorted(arc, wanted), 0, len(points) - 1))
        points, times = points[idx], times[idx]
    return points, times


def _frames(points: Array) -> tuple[Array, Array]:
    """Rotation-minimising normals and binormals ``(n, 3)`` along the path."""
    n = len(points)
    tangents = np.zeros((n, 3))
    if n > 1:
        tangents[1:-1] = points[2:] - points[:-2]
        tangents[0] = points[1] - points[0]
        tangents[-1] = points[-1] - points[-2]
    norms = np.linalg.norm(tangents, axis=1)
    tangents[norms > 0] /= norms[norms > 0, None]
    tangents[norms == 0] = (1.0, 0.0, 0.0)
    # Start from the axis least aligned with the first tangent, then transport it.
    seed = np.eye(3)[int(np.argmin(np.abs(tangents[0])))]
    normals = np.empty((n, 3))
    normal = np.cross(tangents[0], seed)
    normal /= np.linalg.norm(normal)
    for k in range(n):
        normal = normal - np.dot(normal, tangents[k]) * tangents[k]
        length = np.linalg.norm(normal)
        if length < 1e-9:  # the path turned back on itself: pick a new normal
            normal = np.cross(tangents[k], np.eye(3)[int(np.argmin(np.abs(tangents[k])))])
            length = np.linalg.norm(normal)
        normal = normal / length
        normals[k] = normal
    binormals = np.cross(tangents, normals)
    return normals, binormals


def trace_tube(
    points: Array,
    times: Array,
    radius: float,
    dash: float | None = None,
    sides: int = TUBE_SIDES,
    *,
    period: float | None = None,
    phase: float = 0.0,
) -> TraceTube:
    """The tube of ``radius`` [m] along ``points`` ``(N, 3)`` [m] reached at ``times`` [s].

    Args:
        points: the end-effector path.
        times: when each point is reached (non-decreasing).
        radius: the tube's radius [m].
        dash: ``None`` for a solid tube; else the length [m] of each dash.
        sides: vertices around the tube.
        period: the length [m] from one dash to the next (default ``2 dash``:
            gaps as long as the dashes).
        phase: where along the path [m] the first dash begins.
    """
    points, times = _kept_points(np.asarray(points, float), np.asarray(times, float))
    if len(points) == 1:  # a trace that never moves: one short stub
        points = np.vstack([points, points + [radius * 1e-3, 0.0, 0.0]])
        times = np.array([times[0], times[0]])
    normals, binormals = _frames(points)
    angles = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.cos(angles)[None, :, None] * normals[:, None, :]
    ring = ring + np.sin(angles)[None, :, None] * binormals[:, None, :]
    vertices = (points[:, None, :] + radius * ring).reshape(-1, 3)

    n_segments = len(points) - 1
    k = np.arange(n_segments)[:, None]
    j = np.arange(sides)[None, :]
    a, b = k * sides + j, k * sides + (j + 1) % sides
    c, d = a + sides, b + sides
    quads = np.stack([a, c, b, b, c, d], axis=-1).reshape(n_segments, -1)  # 2 triangles a side
    if dash is not None and dash > 0:
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        middle = np.cumsum(steps) - 0.5 * steps
        period = 2.0 * dash if period is None else period
        on = np.mod(middle - phase, period) < dash
    else:
        on = np.ones(n_segments, dtype=bool)
    faces = quads[on].reshape(-1, 3)
    per_segment = np.where(on, quads.shape[1], 0)
    index_counts = np.concatenate([[0], np.cumsum(per_segment)]).astype(float)
    return TraceTube(BufferGeometry(vertices, faces), points, times, index_counts)
