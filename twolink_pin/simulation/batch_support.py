"""Which variants can share one lock-step batch, and their gains as arrays.

:func:`~twolink_pin.simulation.batch.simulate_batch` runs variants that share
one plant model and one controller model, under computed torque (Guechi et al.,
Eq. 8) around the linear outer loop ``v = a_d + k1 e + k2 de`` (Eq. 11: MPC,
LQ, PD), with the control law evaluated continuously. :func:`batch_key` gives
variants that can share a batch equal keys (the two models' fingerprints), and
``None`` to those that cannot (sampled control, a stateful or nonlinear outer
loop, Coulomb friction, measurement noise, or every variant while
:func:`twolink_pin.fast_paths.enabled` is false): those run through
:func:`~twolink_pin.simulation.simulator.simulate`, one at a time or in a pool.
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from twolink_pin.controllers import Controller
from twolink_pin.controllers.computed_torque import LinearComputedTorque

from .. import fast_paths
from ..exceptions import ParameterError
from ..models.robot_model import RobotModel
from .plant import Plant
from .simulator import SimulationOptions

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def model_signature(robot: RobotModel) -> str:
    """A fingerprint of the Pinocchio model (joints, inertias, placements, gravity)."""
    return hashlib.sha1(pickle.dumps(robot.model)).hexdigest()


def batch_gains(controller: Controller, nv: int) -> tuple[Vector, Vector] | None:
    """``(k1, k2)`` of a computed-torque controller around a linear outer loop, else ``None``.

    Only a controller that declares itself a linear computed-torque law
    (:class:`~twolink_pin.controllers.computed_torque.LinearComputedTorque`, e.g.
    :class:`~twolink_pin.controllers.ComputedTorque` around MPC, LQ or PD) and
    whose :meth:`~LinearComputedTorque.linear_gains` are known can be batched.
    """
    if not isinstance(controller, LinearComputedTorque):
        return None
    return controller.linear_gains(nv)


def batch_key(
    plant: RobotModel | Plant, controller: Controller, options: SimulationOptions
) -> tuple[str, str] | None:
    """Variants with equal keys can share one :func:`simulate_batch` call; ``None``: none can.

    The key is the pair of model fingerprints (plant, controller's model).
    ``None`` for sampled control, a controller that is not computed torque
    around a linear outer loop, or a plant with Coulomb friction or noise.
    """
    if batch_incompatibility(plant, controller, options) is not None:
        return None
    return model_signature(Plant.of(plant).model), model_signature(controller.model)


def can_batch(
    plants: Sequence[RobotModel | Plant],
    controllers: Sequence[Controller],
    options: SimulationOptions,
) -> bool:
    """True when these variants (``plants[i]`` under ``controllers[i]``) fit one batch.

    Every variant must be batchable and all must share the same two models
    (equal :func:`batch_key`); otherwise group them by key, and run the rows
    whose key is ``None`` with :func:`~twolink_pin.simulation.simulator.simulate`.
    """
    if len(plants) != len(controllers) or not plants:
        return False
    keys = {batch_key(p, c, options) for p, c in zip(plants, controllers)}
    return len(keys) == 1 and None not in keys


def batch_incompatibility(
    plant: RobotModel | Plant, controller: Controller, options: SimulationOptions
) -> str | None:
    """Why this variant cannot be batched (one line), or ``None`` if it can."""
    if not fast_paths.enabled():
        return "fast paths are turned off: one variant at a time"
    if options.control_rate is not None:
        return "sampled control (control_rate) runs one variant at a time"
    plant = Plant.of(plant)
    if plant.noise is not None:
        return "measurement noise runs one variant at a time"
    if plant.friction is not None and any(plant.friction.coulomb):
        return "Coulomb (stick-slip) friction runs one variant at a time"
    if batch_gains(controller, plant.nv) is None:
        return f"{type(controller).__name__} is not computed torque around a linear outer loop"
    if type(controller.model) is not RobotModel:  # type: ignore[attr-defined]
        return "the controller's model is not a RobotModel"
    return None


def stack_gains(controllers: Sequence[Controller], nv: int) -> tuple[Matrix, Matrix]:
    """The gains of batchable controllers as ``(k1, k2)`` arrays of shape ``(B, nv)``.

    Raises:
        ParameterError: a controller is not batchable (see :func:`batch_gains`).
    """
    k1, k2 = [], []
    for i, c in enumerate(controllers):
        gains = batch_gains(c, nv)
        if gains is None:
            raise ParameterError(
                f"controllers[{i}]", type(c).__name__, "ComputedTorque around a LinearOuterLoop"
            )
        k1.append(gains[0])
        k2.append(gains[1])
    return np.array(k1, dtype=float).reshape(-1, nv), np.array(k2, dtype=float).reshape(-1, nv)
