"""``M`` and the bias along a constrained-MPC prediction, Pinocchio called directly.

:class:`~twolink_pin.controllers.ConstrainedMPC` needs, at every control step,
``M(q_k)`` and ``C(q_k, qd_k) + G(q_k)`` at the ``N - 1`` predicted stages
(:class:`~twolink_pin.controllers.constrained_mpc_prediction.StageDynamics`). The
plain form calls :meth:`RobotModel.integrate`, :meth:`RobotModel.mass_matrix` and
:meth:`RobotModel.nonlinear_effects` once per stage, each checking its arguments
and copying its result; :class:`PinocchioStageDynamics` makes the same Pinocchio
calls (``pin.crba``, ``pin.nonLinearEffects``, ``pin.integrate`` where the
configuration is not a vector) on the controller's arrays, whose shapes are
right by construction, with a data buffer of its own. The numbers are the plain
form's to the bit (the same functions on the same inputs); with the fast paths
off (:mod:`twolink_pin.fast_paths`) it is the plain form.

It also gives the offset-free controller's disturbance observer the same three
functions, ``M(q)``, ``C(q, v) + G(q)`` and ``q (+) dq``, as direct Pinocchio calls
(:class:`~twolink_pin.controllers.disturbance_observer.DynamicsFunctions`), for the
RK4 prediction over each control period (40 evaluations a period at dt = 10 ms).
"""

from __future__ import annotations

import operator
from functools import partial

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from twolink_pin.controllers.constrained_mpc_prediction import ModelStageDynamics

from .. import fast_paths
from .robot_model import RobotModel

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


class PinocchioStageDynamics:
    """:class:`~twolink_pin.controllers.constrained_mpc_prediction.StageDynamics` of a
    :class:`RobotModel`: one ``pin.crba`` and one ``pin.nonLinearEffects`` per stage.

    Args:
        robot: the controller's model (its Pinocchio model is read, never changed).
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._model = robot.model
        self._data = self._model.createData()
        self._plain = ModelStageDynamics(robot)
        model = self._model
        # Data of their own: the observer reads M and the bias after the other's call.
        self._functions = (
            partial(pin.crba, model, model.createData()),
            partial(pin.nonLinearEffects, model, model.createData()),
            operator.add if robot.is_euclidean else partial(pin.integrate, model),
        )

    def dynamics_functions(self):
        """``(M(q), C(q, v) + G(q), q (+) dq)`` as direct Pinocchio calls (results in this
        object's buffers, read before the next call), ``None`` with the fast paths off
        (:class:`~twolink_pin.controllers.disturbance_observer.DynamicsFunctions`)."""
        return self._functions if fast_paths.enabled() else None

    def stage_dynamics(self, q: Vector, dq: Matrix, v: Matrix) -> tuple[Matrix, Matrix]:
        """``M`` (shape ``(K, nv, nv)``) and ``C + G`` (``(K, nv)``) at ``q (+) dq_k``, ``v_k``."""
        if not fast_paths.enabled():
            return self._plain.stage_dynamics(q, dq, v)
        model, data = self._model, self._data
        count, n = len(dq), model.nv
        if self.robot.is_euclidean:
            qs = q + dq
        else:
            qs = np.array([pin.integrate(model, q, step) for step in dq])
        Ms = np.empty((count, n, n))
        bs = np.empty((count, n))
        crba, bias = pin.crba, pin.nonLinearEffects
        for k in range(count):
            qk = qs[k]
            Ms[k] = crba(model, data, qk)
            bs[k] = bias(model, data, qk, v[k])
        return Ms, bs


def stage_dynamics_for(model) -> PinocchioStageDynamics | None:
    """The direct form for a :class:`RobotModel`, ``None`` for any other model (the
    controller then calls the model once per stage)."""
    return PinocchioStageDynamics(model) if isinstance(model, RobotModel) else None


__all__ = ["PinocchioStageDynamics", "stage_dynamics_for"]
