"""The closed-loop acceleration that the integrator evaluates at every stage.

In continuous mode the simulator integrates

.. math::

    \\ddot q = \\mathrm{FD}_{plant}\\big(q, \\dot q,
        \\mathrm{sat}(\\tau(t, q, \\dot q))\\big),

with ``tau`` the controller's law at the reference sampled at ``t`` and
``sat`` the optional clipping to ``[-limit, limit]`` [N m]. About 250
evaluations make a 5-s run of the paper's maneuver, and for a two-joint arm a
Pinocchio call costs about as much as a numpy call on a 2-vector, so the layers
between the integrator and Pinocchio (reference sample, outer loop, argument
checks) cost more than the dynamics.

For a controller that declares itself a linear computed-torque law
(:class:`~twolink_pin.controllers.computed_torque.LinearComputedTorque`:
:class:`twolink_pin.controllers.ComputedTorque` around MPC, LQ or PD,
``v = a_d + k1 e + k2 de``, Guechi et al., Eqs. 8 and 11) on a
:class:`~twolink_pin.models.robot_model.RobotModel`, and while
:func:`twolink_pin.fast_paths.enabled`, :func:`closed_loop_acceleration`
returns one function that calls ``pin.rnea`` (the controller's model) and
``pin.aba`` (the plant) directly around the one law kernel
(:func:`~twolink_pin.controllers.outer_loop.linear_law`), with the arithmetic of
the layered calls:

- constant reference ``q_d``: ``v = k1 (q_d - q) - k2 qd`` (what
  ``0 + k1 e + k2 (0 - qd)`` is in floating point, up to the sign of a zero);
- moving reference: ``v = a_d + k1 (q_d (-) q) + k2 (qd_d - qd)``;
- ``tau = RNEA(q, qd, v)``, then ``qdd = ABA(q, qd, tau)``, or the plant's own
  forward dynamics when it has friction.

Any other controller is evaluated through its :meth:`~twolink_pin.controllers.Controller.torque`.
At the output samples, :func:`law_at_samples` evaluates the same law on all
samples at once.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from twolink_pin.controllers import ConstantReference, Controller, Reference
from twolink_pin.controllers.computed_torque import LinearComputedTorque
from twolink_pin.controllers.outer_loop import (
    MAX_FLOAT_LAW_JOINTS,
    constant_law_in_floats,
    linear_law,
)

from .. import fast_paths
from ..models.robot_model import RobotModel
from .plant import Plant

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Accel = Callable[[float, Vector, Vector], Vector]
Forward = Callable[[Vector, Vector, Vector], Vector]
HeldLaw = Callable[[float, Vector, Vector], tuple[Vector, Vector]]


def closed_loop_acceleration(
    plant: Plant,
    controller: Controller,
    reference: Reference,
    limits: Vector | None,
) -> Accel:
    """``a(t, q, v)`` [rad/s^2] of the plant under the controller's continuous law.

    Args:
        plant: the simulated plant (its forward dynamics: ABA, or the friction model's).
        controller: a stateless controller.
        reference: the reference, sampled at ``t``.
        limits: actuator limits [N m] per joint, or ``None``.
    """
    forward = plant.forward_dynamics_function()
    fused = _fused_computed_torque(plant, forward, controller, reference, limits)
    if fused is not None:
        return fused
    sample_ref = reference.sample
    compute = controller.torque

    def accel(t: float, q: Vector, v: Vector) -> Vector:
        tau = compute(t, q, v, sample_ref(t))
        if limits is not None:
            tau = np.clip(tau, -limits, limits)
        return forward(q, v, tau)

    return accel


def measured_acceleration(
    plant: Plant,
    controller: Controller,
    reference: Reference,
    limits: Vector | None,
    noise_q: Vector,
    noise_v: Vector,
    forward: Callable[[Vector, Vector, Vector], Vector] | None = None,
) -> Accel:
    """``a(t, q, v)`` [rad/s^2] with the law evaluated on the measured state
    ``(q (+) noise_q, v + noise_v)`` (noise held over the interval being integrated).

    ``forward``: the plant's ``forward_dynamics_function()``, made once by a caller that
    builds one of these per noise interval (with friction it allocates Pinocchio data).
    """
    if forward is None:
        forward = plant.forward_dynamics_function()
    sample_ref = reference.sample
    compute = controller.torque
    measure = plant.model.integrate

    def accel(t: float, q: Vector, v: Vector) -> Vector:
        tau = compute(t, measure(q, noise_q), v + noise_v, sample_ref(t))
        if limits is not None:
            tau = np.clip(tau, -limits, limits)
        return forward(q, v, tau)

    return accel


def law_at_samples(
    plant: Plant,
    controller: Controller,
    t: Vector,
    q: Matrix,
    v: Matrix,
    q_ref: Matrix,
    v_ref: Matrix,
    a_ref: Matrix,
    record_ee: bool,
) -> tuple[Matrix, Matrix, Matrix | None, Matrix | None]:
    """The law at the output samples: ``(tau, v_cmd, ee, error)``.

    ``controller.compute_batch`` in general (``ee`` and ``error`` are then
    ``None``: the caller computes them). For the fused law of the module
    docstring on the plant's own model, with ordinary joints, the same
    numbers in fewer passes: ``e = q_ref - q`` (the tracking error, also the
    trajectory's ``error``), ``v = a_d + k1 e + k2 (qd_d - qd)``, and the
    torques with the end-effector positions from one vectorized RNEA pass
    (:meth:`Plant.torques_and_ee`) when ``record_ee``.
    """
    model = plant.model
    if (
        record_ee
        and fast_paths.enabled()
        and isinstance(controller, LinearComputedTorque)
        and controller.model is model
        and type(model) is RobotModel
        and model.is_euclidean
    ):
        gains = controller.linear_gains(model.nv)
        if gains is not None:
            error = q_ref - q
            v_cmd = linear_law(gains[0], gains[1], error, v_ref - v, a_ref)
            both = plant.torques_and_ee(q, v, v_cmd)
            if both is not None:
                return both[0], v_cmd, both[1], error
    tau, v_cmd = controller.compute_batch(t, q, v, q_ref, v_ref, a_ref)
    return tau, v_cmd, None, None


def held_forward(plant: Plant) -> Forward:
    """``FD(q, qd, tau)`` [rad/s^2] of the plant for a held torque: ``pin.aba`` on the
    plant's model and data without the argument checks of
    :meth:`RobotModel.forward_dynamics` (the integrator's states have the right
    sizes), or the plant's own forward dynamics (friction, a subclass)."""
    if plant.has_pinocchio_dynamics:
        return partial(pin.aba, plant.model.model, plant.model.data)
    return plant.forward_dynamics_function()


def held_law(controller: Controller, reference: Reference) -> HeldLaw:
    """``(t, q, qd) -> (tau [N m], v_cmd [rad/s^2])``: the law evaluated once a
    control period, on the reference sampled at ``t``.

    The controller's :meth:`~twolink_pin.controllers.Controller.compute` in general
    (it may keep state). For a stateless law declared linear computed torque on a
    :class:`RobotModel`, the same arithmetic as ``ComputedTorque.compute`` without
    its layers: ``e = q_d (-) q``, ``v = linear_law(k1, k2, e, qd_d - qd, a_d)``,
    ``tau = RNEA(q, qd, v)`` (for a constant reference ``v = k1 e - k2 qd``, the same
    number up to the sign of a zero). ``tau`` is a vector.
    """
    sample_ref = reference.sample
    model = getattr(controller, "model", None)
    gains = None
    if isinstance(controller, LinearComputedTorque) and type(model) is RobotModel:
        gains = controller.linear_gains(model.nv)
    if gains is None:
        compute = controller.compute

        def law(t: float, q: Vector, v: Vector) -> tuple[Vector, Vector]:
            out = compute(t, q, v, sample_ref(t))
            return np.asarray(out.tau, dtype=float).reshape(-1), out.v_cmd

        return law
    k1, k2 = gains
    rnea, cm, cd, linear = pin.rnea, model.model, model.data, linear_law
    if type(reference) is ConstantReference and model.is_euclidean:
        q_ref = reference.q  # v = k1 e - k2 qd: see linear_law (up to the sign of a zero)

        def law(t: float, q: Vector, v: Vector) -> tuple[Vector, Vector]:
            v_cmd = linear(k1, k2, q_ref - q, None, None, v)
            return rnea(cm, cd, q, v, v_cmd), v_cmd

        return law
    if model.is_euclidean:

        def law(t: float, q: Vector, v: Vector) -> tuple[Vector, Vector]:
            ref = sample_ref(t)
            v_cmd = linear(k1, k2, ref.q - q, ref.v - v, ref.a)
            return rnea(cm, cd, q, v, v_cmd), v_cmd

        return law
    difference = pin.difference

    def law(t: float, q: Vector, v: Vector) -> tuple[Vector, Vector]:
        ref = sample_ref(t)
        v_cmd = linear(k1, k2, difference(cm, q, ref.q), ref.v - v, ref.a)
        return rnea(cm, cd, q, v, v_cmd), v_cmd

    return law


def _fused_computed_torque(
    plant: Plant,
    forward: Forward,
    controller: Controller,
    reference: Reference,
    limits: Vector | None,
) -> Accel | None:
    """The fused law of the module docstring, or ``None`` when it does not apply."""
    if not (fast_paths.enabled() and isinstance(controller, LinearComputedTorque)):
        return None
    model = controller.model
    if type(model) is not RobotModel:  # a subclass may change the dynamics
        return None
    gains = controller.linear_gains(model.nv)
    if gains is None:
        return None
    k1, k2 = gains
    rnea, aba, law = pin.rnea, pin.aba, linear_law  # called by position: see linear_law
    cm, cd = model.model, model.data
    pm, pd = plant.model.model, plant.model.data
    plant_aba = plant.has_pinocchio_dynamics
    constant = type(reference) is ConstantReference and model.is_euclidean

    if constant and limits is None and plant_aba:
        q_ref = reference.q
        if model.nv <= MAX_FLOAT_LAW_JOINTS:
            floats = constant_law_in_floats(k1, k2, q_ref)  # the same numbers, to the bit

            def accel(t: float, q: Vector, v: Vector) -> Vector:
                return aba(pm, pd, q, v, rnea(cm, cd, q, v, floats(q, v)))

            return accel

        def accel(t: float, q: Vector, v: Vector) -> Vector:
            return aba(pm, pd, q, v, rnea(cm, cd, q, v, law(k1, k2, q_ref - q, None, None, v)))

        return accel

    torque = _law(model, reference, k1, k2, constant)
    if limits is not None:
        low, high = -limits, limits
    if plant_aba and limits is None:

        def accel(t: float, q: Vector, v: Vector) -> Vector:
            return aba(pm, pd, q, v, torque(t, q, v))

    elif plant_aba:

        def accel(t: float, q: Vector, v: Vector) -> Vector:
            # np.clip(tau, low, high), which is this for floats (NaN included).
            return aba(pm, pd, q, v, np.minimum(np.maximum(torque(t, q, v), low), high))

    elif limits is None:

        def accel(t: float, q: Vector, v: Vector) -> Vector:
            return forward(q, v, torque(t, q, v))

    else:

        def accel(t: float, q: Vector, v: Vector) -> Vector:
            return forward(q, v, np.minimum(np.maximum(torque(t, q, v), low), high))

    return accel


def _law(
    model: RobotModel, reference: Reference, k1: Vector, k2: Vector, constant: bool
) -> Callable[[float, Vector, Vector], Vector]:
    """``tau(t, q, qd)`` [N m] of computed torque around ``v = a_d + k1 e + k2 de``."""
    rnea, cm, cd, law = pin.rnea, model.model, model.data, linear_law
    if constant:
        q_ref = reference.q  # type: ignore[attr-defined]
        if model.nv <= MAX_FLOAT_LAW_JOINTS:
            floats = constant_law_in_floats(k1, k2, q_ref)  # the same numbers, to the bit

            def torque(t: float, q: Vector, v: Vector) -> Vector:
                return rnea(cm, cd, q, v, floats(q, v))

            return torque

        def torque(t: float, q: Vector, v: Vector) -> Vector:
            return rnea(cm, cd, q, v, law(k1, k2, q_ref - q, None, None, v))

        return torque
    sample_ref = reference.sample
    if model.is_euclidean:

        def torque(t: float, q: Vector, v: Vector) -> Vector:
            ref = sample_ref(t)
            return rnea(cm, cd, q, v, law(k1, k2, ref.q - q, ref.v - v, ref.a))

        return torque
    difference = pin.difference

    def torque(t: float, q: Vector, v: Vector) -> Vector:
        ref = sample_ref(t)
        return rnea(cm, cd, q, v, law(k1, k2, difference(cm, q, ref.q), ref.v - v, ref.a))

    return torque
