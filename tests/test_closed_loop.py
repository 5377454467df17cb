"""The fused closed-loop acceleration against the layered calls it replaces."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from twolink_pin.controllers import (
    PD,
    AnalyticMPC,
    ComputedTorque,
    ConstantReference,
    LinearOuterLoop,
    LQRegulator,
    OuterLoop,
    SineReference,
)

from twolink_pin import SimulationOptions, load_robot, load_two_link, native, simulate
from twolink_pin.simulation.closed_loop import _fused_computed_torque, closed_loop_acceleration
from twolink_pin.simulation.plant import Friction, Plant

#: Forward kinematics by two implementations (products in another order): rounding only.
FK_ATOL = 1e-12
#: The fused law and the layered calls evaluate the same expression with the same
#: arithmetic; by default they are compared to rounding (a Pinocchio built with FMA
#: contraction may round them differently), and bit for bit in the tests named so.
LAW_RTOL, LAW_ATOL = 1e-12, 1e-12
#: Whole runs through either path: rounding differences grow through the integration.
RUN_ATOL = 1e-9


def assert_same(actual, desired, exact, err_msg="", atol=LAW_ATOL):
    if exact:
        np.testing.assert_array_equal(actual, desired, err_msg=err_msg)
    else:
        np.testing.assert_allclose(actual, desired, rtol=LAW_RTOL, atol=atol, err_msg=err_msg)


class LayeredComputedTorque(ComputedTorque):
    """The same law through its own ``torque`` (so the simulator cannot fuse it)."""

    def torque(self, t, q, v, ref):
        return super().torque(t, q, v, ref)


class Doubled(LinearOuterLoop):
    """A linear outer loop whose synthetic control is not Eq. (11)'s."""

    def synthetic_control(self, e, de, a_ref):
        return 2.0 * super().synthetic_control(e, de, a_ref)


class Zero(OuterLoop):
    def synthetic_control(self, e, de, a_ref):
        return np.zeros_like(e)


def layered(plant, forward, controller, reference, limits):
    """What the simulator evaluated before: reference, law, clipping, forward dynamics."""

    def accel(t, q, v):
        tau = controller.torque(t, q, v, reference.sample(t))
        if limits is not None:
            tau = np.clip(tau, -limits, limits)
        return forward(q, v, tau)

    return accel


def states(robot, n=50, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = robot.integrate(robot.neutral(), 2.0 * rng.standard_normal(robot.nv))
        yield float(rng.uniform(0, 5)), q, 3.0 * rng.standard_normal(robot.nv)


def law_cases(test):
    """The cases of the fused law: outer loops, moving reference, limits, friction."""
    outers = [
        AnalyticMPC.from_damping(0.9, 3.5),
        LQRegulator(1 / 150),
        PD([20.0, 30.0], [5.0, 9.0]),
    ]
    marks = (
        pytest.mark.parametrize("outer", outers),
        pytest.mark.parametrize("moving", [False, True]),
        pytest.mark.parametrize("limits", [None, np.array([15.0, 40.0])]),
        pytest.mark.parametrize("friction", [False, True]),
    )
    for mark in marks:
        test = mark(test)
    return test


@law_cases
def test_fused_law_equals_the_layered_calls(outer, moving, limits, friction):
    check_fused_law(outer, moving, limits, friction, exact=False)


@law_cases
def test_fused_law_is_bit_identical_to_layered_calls(outer, moving, limits, friction):
    check_fused_law(outer, moving, limits, friction, exact=True)


def check_fused_law(outer, moving, limits, friction, exact):
    robot = load_two_link(gravity=10.0)
    model = load_two_link(gravity=9.0)  # the controller's model differs from the plant
    controller = ComputedTorque(model, outer)
    q_ref = np.array([np.pi / 2, -np.pi / 2])
    reference = (
        SineReference(q_ref, amplitude=0.3, frequency=0.5) if moving else ConstantReference(q_ref)
    )
    plant = Plant(robot, friction=Friction(viscous=0.2)) if friction else Plant(robot)
    forward = plant.forward_dynamics_function()
    fused = _fused_computed_torque(plant, forward, controller, reference, limits)
    assert fused is not None
    want = layered(robot, forward, controller, reference, limits)
    for t, q, v in states(robot):
        assert_same(fused(t, q, v), want(t, q, v), exact)


def test_continuous_joints_use_the_tangent_error():
    check_continuous_joints(exact=False)


def test_continuous_joints_fused_law_is_bit_identical_to_layered_calls():
    check_continuous_joints(exact=True)


def check_continuous_joints(exact):
    robot = load_robot("double_pendulum_continuous")
    controller = ComputedTorque(robot, AnalyticMPC.from_damping(0.9, 3.5))
    reference = ConstantReference(robot.configuration([2.0, -1.0]), nv=robot.nv)
    fused = _fused_computed_torque(
        Plant(robot), robot.forward_dynamics, controller, reference, None
    )
    assert fused is not None
    want = layered(robot, robot.forward_dynamics, controller, reference, None)
    for t, q, v in states(robot):
        assert_same(fused(t, q, v), want(t, q, v), exact)


@pytest.mark.parametrize(
    "controller",
    [
        LayeredComputedTorque(load_two_link(), AnalyticMPC.from_damping(0.9, 3.5)),
        ComputedTorque(load_two_link(), Doubled(4.0, 3.0)),
        ComputedTorque(load_two_link(), Zero()),
    ],
    ids=["own torque", "other synthetic control", "not linear"],
)
def test_other_laws_are_not_fused_but_evaluated_through_torque(controller):
    robot = load_two_link()
    reference = ConstantReference(np.array([1.0, 0.5]))
    assert controller.pd_gains(2) is None
    plant = Plant(robot)
    assert (
        _fused_computed_torque(plant, robot.forward_dynamics, controller, reference, None) is None
    )
    accel = closed_loop_acceleration(plant, controller, reference, None)
    want = layered(robot, robot.forward_dynamics, controller, reference, None)
    for t, q, v in states(robot, 10):
        np.testing.assert_array_equal(accel(t, q, v), want(t, q, v))


def test_pd_gains_are_the_outer_loops_per_joint():
    outer = PD([20.0, 30.0], [5.0, 9.0])
    k1, k2 = ComputedTorque(load_two_link(), outer).pd_gains(2)
    np.testing.assert_array_equal(k1, [20.0, 30.0])
    np.testing.assert_array_equal(k2, [5.0, 9.0])


def test_a_fused_simulation_equals_the_layered_one():
    check_fused_run(exact=False)


def test_fused_run_is_bit_identical_to_the_layered_run(monkeypatch):
    """The fused loop in Python (the compiled loop, which agrees to rounding, is
    tests/test_loop_kernel.py's)."""
    monkeypatch.setenv(native.ENVIRONMENT_VARIABLE, "0")
    check_fused_run(exact=True)


def check_fused_run(exact):
    """The whole run (steps, samples, torques) is the same as through the layered calls
    (bit for bit when ``exact``); the end effector, from the samples' RNEA pass, is
    Pinocchio's to rounding."""
    robot = load_two_link(gravity=10.0)
    outer = AnalyticMPC.from_damping(0.9, 3.5)
    q0, q_ref = [-np.pi / 2, np.pi / 2], [np.pi / 2, -np.pi / 2]
    options = SimulationOptions(duration=2.0)
    fused = simulate(robot, ComputedTorque(robot, outer), q_ref, q0, options=options)
    plain = simulate(robot, LayeredComputedTorque(robot, outer), q_ref, q0, options=options)
    for name in ("q", "v", "tau", "v_cmd", "error"):
        assert_same(getattr(fused, name), getattr(plain, name), exact, name, RUN_ATOL)
    data = robot.model.createData()
    pinocchio_ee = []
    for q in fused.q:
        pin.forwardKinematics(robot.model, data, q)
        pinocchio_ee.append(
            pin.updateFramePlacement(robot.model, data, robot.ee_frame_id).translation
        )
    np.testing.assert_allclose(fused.ee, pinocchio_ee, rtol=0, atol=FK_ATOL)
    np.testing.assert_allclose(fused.ee, plain.ee, rtol=0, atol=FK_ATOL)


@pytest.mark.parametrize("record_ee", [True, False])
def test_a_mismatched_model_and_no_end_effector_take_the_general_samples(record_ee):
    check_general_samples(record_ee, exact=False)


@pytest.mark.parametrize("record_ee", [True, False])
def test_general_samples_are_bit_identical_to_the_layered_run(record_ee, monkeypatch):
    monkeypatch.setenv(native.ENVIRONMENT_VARIABLE, "0")  # the fused loop in Python
    check_general_samples(record_ee, exact=True)


def check_general_samples(record_ee, exact):
    """The controller's model is another arm, or no end effector is recorded: the law at
    the samples is compute_batch's, and the run still equals the layered one."""
    robot, model = load_two_link(gravity=10.0), load_two_link(gravity=9.0)
    outer = AnalyticMPC.from_damping(0.9, 3.5)
    q0, q_ref = [-np.pi / 2, np.pi / 2], [np.pi / 2, -np.pi / 2]
    options = SimulationOptions(duration=1.0, record_ee=record_ee)
    fused = simulate(robot, ComputedTorque(model, outer), q_ref, q0, options=options)
    plain = simulate(robot, LayeredComputedTorque(model, outer), q_ref, q0, options=options)
    for name in ("q", "v", "tau", "v_cmd", "ee", "error"):
        assert_same(getattr(fused, name), getattr(plain, name), exact, name, RUN_ATOL)
    assert np.all(np.isnan(fused.ee)) != record_ee
