"""The visual geometry of a robot: what a replay draws of it.

:func:`visual_model` builds the URDF's VISUAL geometry for a
:class:`~twolink_pin.models.robot_model.RobotModel` from what the robot was
loaded from (:class:`~twolink_pin.models.model_loading.UrdfOrigin`: the file,
its mesh folders, the model before locking), reduced consistently with the
locked joints (``pin.buildReducedModel`` on the model and the geometry
together); :func:`split_geometry` separates what is fixed to the world (drawn
once) from what moves with the joints (drawn for every robot copy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pinocchio as pin

from ..exceptions import UrdfError

if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot_model import RobotModel

__all__ = ["split_geometry", "visual_model"]


def visual_model(robot: RobotModel) -> pin.GeometryModel:
    """VISUAL geometry of ``robot``'s URDF, reduced consistently with its locked joints.

    Meshes are looked up in ``robot.package_dirs``, else in the URDF's folder.

    Raises:
        UrdfError: the robot was built in memory (no URDF file), or Pinocchio
            cannot load the geometry (a mesh that does not resolve, for instance).
    """
    origin = robot.origin
    if origin.path is None:
        raise UrdfError("<in memory>", "no URDF file to read visual geometry from")
    dirs = [str(p) for p in origin.package_dirs] or [str(origin.path.parent)]
    full = origin.full_model
    try:
        geom = pin.buildGeomFromUrdf(
            full, str(origin.path), pin.GeometryType.VISUAL, package_dirs=dirs
        )
    except (RuntimeError, ValueError) as error:
        raise UrdfError(origin.path, f"cannot load its visual geometry ({error})") from error
    if origin.locked_joints:
        ids = [full.getJointId(name) for name in origin.locked_joints]
        _, geom = pin.buildReducedModel(full, geom, ids, origin.lock_configuration)
    return geom


def split_geometry(geom: pin.GeometryModel) -> tuple[pin.GeometryModel, pin.GeometryModel]:
    """``(world-fixed geometry, moving geometry)`` of ``geom`` (by parent joint 0 or not)."""
    fixed, moving = pin.GeometryModel(), pin.GeometryModel()
    for obj in geom.geometryObjects:
        (fixed if obj.parentJoint == 0 else moving).addGeometryObject(obj)
    return fixed, moving
