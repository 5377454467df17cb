"""A payload: a point mass carried by a frame of a robot (the end effector by default).

:func:`add_payload` returns a new :class:`~twolink_pin.models.robot_model.RobotModel`
whose body at the frame carries ``mass`` kg more, as a point at the frame's
origin: the joint's spatial inertia becomes ``I_joint + I_point`` with
``I_point = Inertia(mass, c = frame placement translation, I_c = 0)``
(Pinocchio combines the two: total mass, common centre of mass, parallel-axis
rotational inertia). Everything else (joints, frames, gravity, locked joints,
visual geometry) is the original robot's; the original is not modified.

For the paper's arm, whose second mass is a point at the tip frame ``ee``, a
payload of ``m`` kg gives the same robot as ``twolink-pin urdf --m2 (1 + m)``
(the same M(q), G(q) and trajectories; ``tests/test_payload.py``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..exceptions import ParameterError
from ..limits import MAX_PAYLOAD
from .robot_model import RobotModel


def add_payload(model: RobotModel, mass: float, frame: str | None = None) -> RobotModel:
    """``model`` with a point mass of ``mass`` kg at ``frame`` (default: the end effector).

    Args:
        model: the robot (not modified).
        mass: the payload [kg], in ``[0, MAX_PAYLOAD]`` (0 gives an equal copy).
        frame: the frame that carries it; default ``model.ee_frame``.

    Returns:
        A new RobotModel with its own Pinocchio model and data.

    Raises:
        ParameterError: ``mass`` is negative, above :data:`~twolink_pin.limits.MAX_PAYLOAD` or not
            finite, or ``frame`` does
            not exist (the message lists the frames).
    """
    if isinstance(mass, bool) or not (
        isinstance(mass, (int, float, np.floating))
        and math.isfinite(mass)
        and 0.0 <= mass <= MAX_PAYLOAD
    ):
        raise ParameterError("payload", mass, f"a finite mass in [0, {MAX_PAYLOAD:g}] [kg]")
    frame_id = model.frame_id(model.ee_frame if frame is None else frame)
    pin_model = model.model.copy()
    placement = pin_model.frames[frame_id].placement
    joint = pin_model.frames[frame_id].parentJoint
    if joint == 0:
        raise ParameterError(
            "payload frame",
            pin_model.frames[frame_id].name,
            "a frame moved by a joint (this one is fixed to the world)",
        )
    point = pin.Inertia(float(mass), placement.translation.copy(), np.zeros((3, 3)))
    pin_model.inertias[joint] = pin_model.inertias[joint] + point
    return model.with_model(pin_model)


def scale_masses(model: RobotModel, scale: float) -> RobotModel:
    """``model`` with every body's mass and rotational inertia times ``scale`` (> 0).

    The centres of mass stay where they are; the original is not modified.
    """
    pin_model = model.model.copy()
    for i in range(1, pin_model.njoints):
        inertia = pin_model.inertias[i]
        pin_model.inertias[i] = pin.Inertia(
            inertia.mass * scale, inertia.lever, inertia.inertia * scale
        )
    return model.with_model(pin_model)
