"""Compact Meshcat geometry of a robot's visual shapes: binary triangles, one colour each.

Meshcat draws a URDF mesh file (Collada, STL, OBJ) by embedding the file and
letting three.js parse it in the browser, with the file's own materials: a
UR5's seven Collada files are 6.5 MB of XML (8.7 MB once base64-encoded) in
every copy of the arm, and every copy keeps the file's grey and blue whatever
colour is asked for. :func:`shape_geometries` instead sends the triangles
Pinocchio already loaded (the ``coal`` BVH of the geometry object, its mesh
scale applied) as one indexed ``BufferGeometry``: float32 vertex positions and
uint16 (uint32 above 65535 vertices) triangle indices, drawn in the one
material the caller gives (the viewer computes the vertex normals). Meshes of
more than :data:`SIMPLIFY_ABOVE` triangles are first simplified
(:func:`simplified`): the UR5's 95672 triangles become 20561, 0.2 MB.
Primitive shapes (cylinders, spheres, boxes, capsules) are Meshcat's own
primitives, as Pinocchio's Meshcat visualizer makes them.

A geometry object made here is meant to be reused for every copy of a robot:
the static page (:mod:`.static_scene`) embeds a geometry once and draws the
other copies from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

__all__ = ["BufferGeometry", "ShapeGeometry", "packed_array", "shape_geometries", "simplified"]

#: Meshes of more triangles than this are simplified (:func:`simplified`) ...
SIMPLIFY_ABOVE: int = 2000
#: ... with cells of this fraction of the largest side of the robot's largest mesh.
CELL_FRACTION: float = 1.0 / 100.0

#: msgpack extension codes of meshcat's viewer for typed arrays.
_EXT_CODES: dict[str, tuple[str, int]] = {
    "uint8": ("Uint8Array", 0x12),
    "uint16": ("Uint16Array", 0x14),
    "uint32": ("Uint32Array", 0x16),
    "float32": ("Float32Array", 0x17),
    "float64": ("Float64Array", 0x18),
}


def packed_array(array: NDArray[Any], item_size: int) -> dict[str, Any]:
    """A three.js buffer attribute (``itemSize``, typed-array name, binary data) of ``array``.

    The data travel as a msgpack extension that meshcat's viewer turns into the
    typed array of the same name (uint8, uint16, uint32, float32, float64).
    """
    import umsgpack

    flat = np.ascontiguousarray(array).reshape(-1)
    name, code = _EXT_CODES[flat.dtype.name]
    return {
        "itemSize": int(item_size),
        "type": name,
        "array": umsgpack.Ext(code, flat.tobytes()),
        "normalized": False,
    }


def _meshcat_geometry_base() -> type:
    import meshcat.geometry as mg

    return mg.Geometry


class BufferGeometry(_meshcat_geometry_base()):  # type: ignore[misc]
    """An indexed triangle mesh for Meshcat, in compact binary form.

    Args:
        vertices: vertex positions ``(n, 3)`` [m] (sent as float32).
        faces: triangles ``(m, 3)`` of vertex indices (sent as uint16 when
            ``n <= 65536``, else uint32).
    """

    def __init__(self, vertices: NDArray[Any], faces: NDArray[Any]) -> None:
        super().__init__()
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float32).reshape(-1, 3)
        index_type = np.uint16 if len(self.vertices) <= 65536 else np.uint32
        self.faces = np.ascontiguousarray(faces, dtype=index_type).reshape(-1, 3)

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {
                "attributes": {"position": packed_array(self.vertices, 3)},
                "index": packed_array(self.faces, 1),
            },
        }


@dataclass(frozen=True)
class ShapeGeometry:
    """The Meshcat geometry of one visual shape and the scale its node carries.

    Attributes:
        geometry: the Meshcat geometry (a :class:`BufferGeometry` for meshes).
        scale: ``(3,)`` scale applied by the node's transform (ones for
            meshes, whose vertices are already scaled; the URDF's mesh scale
            for primitives).
    """

    geometry: Any
    scale: NDArray[np.float64]

    def node_transform(self, placement: NDArray[np.float64]) -> NDArray[np.float64]:
        """The node transform ``placement @ diag(scale, 1)`` of a shape placed at ``placement``."""
        return placement @ np.diag([*self.scale, 1.0])


def simplified(
    vertices: NDArray[Any], faces: NDArray[Any], cell: float
) -> tuple[NDArray[Any], NDArray[Any]]:
    """The mesh with its vertices merged by cells of ``cell`` [m] (vertex clustering).

    Vertices in one cube of the grid become their mean; triangles that lose a
    corner, and repeated triangles, are dropped. A CAD mesh keeps its look at a
    cell of :data:`CELL_FRACTION` of its size with a fraction of the triangles
    (a UR5: 95672 triangles become 20561), which the browser draws several
    times faster.
    """
    key = np.floor(vertices / cell).astype(np.int64)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    merged = np.zeros((counts.size, 3))
    np.add.at(merged, inverse, vertices)
    merged /= counts[:, None]
    tri = inverse[faces]
    whole = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
    tri = tri[whole]
    _, first = np.unique(np.sort(tri, axis=1), axis=0, return_index=True)
    return merged, tri[np.sort(first)]


def _triangles(shape: Any) -> tuple[NDArray[Any], NDArray[Any]] | None:
    """``(vertices, faces)`` of a coal BVH mesh or convex hull, else ``None``."""
    import coal

    if isinstance(shape, coal.BVHModelBase):
        if shape.num_tris == 0:
            return None
        vertices = np.asarray(shape.vertices(), dtype=float)
        tri = shape.tri_indices
        faces = np.array([[t[0], t[1], t[2]] for t in map(tri, range(shape.num_tris))])
        return vertices, faces
    if isinstance(shape, coal.Convex):
        vertices = np.asarray(shape.points(), dtype=float)
        poly = shape.polygons
        faces = np.array([[t[0], t[1], t[2]] for t in map(poly, range(shape.num_polygons))])
        return vertices, faces
    return None


def _capsule(radius: float, length: float, sides: int = 24, rings: int = 8) -> BufferGeometry:
    """A capsule along z: a cylinder of ``length`` [m] capped by half spheres of ``radius``."""
    polar = np.concatenate(
        [np.linspace(0.0, np.pi / 2, rings), np.linspace(np.pi / 2, np.pi, rings)]
    )
    lift = np.where(np.arange(2 * rings) < rings, 0.5 * length, -0.5 * length)
    azimuth = 2.0 * np.pi * np.arange(sides) / sides
    ring_r = radius * np.sin(polar)[:, None] * np.ones((1, sides))
    vertices = np.stack(
        [
            ring_r * np.cos(azimuth)[None, :],
            ring_r * np.sin(azimuth)[None, :],
            (radius * np.cos(polar) + lift)[:, None] * np.ones((1, sides)),
        ],
        axis=-1,
    ).reshape(-1, 3)
    k = np.arange(2 * rings - 1)[:, None]
    j = np.arange(sides)[None, :]
    a, b = k * sides + j, k * sides + (j + 1) % sides
    faces = np.stack([a, a + sides, b, b, a + sides, b + sides], axis=-1).reshape(-1, 3)
    return BufferGeometry(vertices, faces)


#: Meshcat's cylinders lie along y, coal's along z.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


def _primitive(shape: Any) -> Any:
    """Meshcat's primitive for a coal shape, or ``None``."""
    import coal
    import meshcat.geometry as mg

    class _ZCylinder(mg.Cylinder):
        def intrinsic_transform(self) -> NDArray[np.float64]:
            return _Y_TO_Z

    if isinstance(shape, coal.Capsule):
        return _capsule(float(shape.radius), 2.0 * float(shape.halfLength))
    if isinstance(shape, coal.Cylinder):
        return _ZCylinder(2.0 * float(shape.halfLength), float(shape.radius))
    if isinstance(shape, coal.Cone):
        return _ZCylinder(2.0 * float(shape.halfLength), 0.0, float(shape.radius), 0.0)
    if isinstance(shape, coal.Box):
        return mg.Box([float(x) for x in 2.0 * np.asarray(shape.halfSide)])
    if isinstance(shape, coal.Sphere):
        return mg.Sphere(float(shape.radius))
    if isinstance(shape, coal.Ellipsoid):
        return mg.Ellipsoid([float(x) for x in shape.radii])
    return None


def shape_geometries(objects: Sequence[pin.GeometryObject]) -> list[ShapeGeometry | None]:
    """The Meshcat geometry of each of a robot's ``objects`` (``None``: not drawable).

    Meshes (a coal BVH or convex hull) become a :class:`BufferGeometry` of
    the triangles Pinocchio loaded (mesh scale already applied); those of more
    than :data:`SIMPLIFY_ABOVE` triangles are simplified with cells of
    :data:`CELL_FRACTION` of the robot's largest mesh. Primitives become
    Meshcat's primitives (scaled by the node, as in Pinocchio's own Meshcat
    visualizer, which is not imported: it pulls in trimesh and viser).
    """
    meshes = [_triangles(obj.geometry) for obj in objects]
    sizes = [float(np.ptp(m[0], axis=0).max()) for m in meshes if m is not None and len(m[0])]
    cell = CELL_FRACTION * max(sizes, default=0.0)
    out: list[ShapeGeometry | None] = []
    for obj, mesh in zip(objects, meshes, strict=True):
        if mesh is not None:
            vertices, faces = mesh
            if len(faces) > SIMPLIFY_ABOVE and cell > 0:
                vertices, faces = simplified(vertices, faces, cell)
            out.append(ShapeGeometry(BufferGeometry(vertices, faces), np.ones(3)))
            continue
        geometry = _primitive(obj.geometry)
        scale = np.asarray(obj.meshScale, dtype=float)
        out.append(None if geometry is None else ShapeGeometry(geometry, scale))
    return out
