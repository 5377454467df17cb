"""The vectorized RNEA against Pinocchio's own, state by state."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import ParameterError, fast_paths, load_robot, measured_costs
from twolink_pin.models.batch_dynamics import BatchInverseDynamics

# The same recursion with products in another order: rounding only, relative to
# the size of the torques (up to a few hundred N m on the arms below). The
# default assertion of every comparison with Pinocchio; bit equality, where it
# holds, is a separate named test (a Pinocchio built with FMA contraction may
# differ in the last bits without any regression here).
RNEA_RTOL = 1e-12
SAMPLES = 300


def random_states(model, n, seed=0):
    rng = np.random.default_rng(seed)
    q = np.array(
        [
            pin.integrate(model, pin.neutral(model), 3 * rng.standard_normal(model.nv))
            for _ in range(n)
        ]
    )
    return q, 2 * rng.standard_normal((n, model.nv)), 5 * rng.standard_normal((n, model.nv))


def pinocchio_torques(model, q, v, a):
    data = model.createData()
    return np.array([pin.rnea(model, data, *x) for x in zip(q, v, a)])


def assert_matches_pinocchio(model, seed=0):
    q, v, a = random_states(model, SAMPLES, seed)
    want = pinocchio_torques(model, q, v, a)
    got = BatchInverseDynamics(model)(q, v, a)
    assert got.shape == want.shape == (SAMPLES, model.nv)
    np.testing.assert_allclose(got, want, rtol=0, atol=RNEA_RTOL * np.abs(want).max())


@pytest.mark.parametrize(
    "name", ["two_link", "ur5", "panda", "z1", "double_pendulum", "double_pendulum_continuous"]
)
def test_registry_robots_match_pinocchio(name):
    assert_matches_pinocchio(load_robot(name).model)


def test_traced_rnea_bit_identical_to_pinocchio_on_the_paper_arm():
    """Same operations in the same order on the paper's arm: identical bits (with
    Pinocchio 4.1.0 from PyPI; the tolerance test above is the default check)."""
    model = load_robot("two_link").model
    q, v, a = random_states(model, SAMPLES, seed=3)
    np.testing.assert_array_equal(
        BatchInverseDynamics(model)(q, v, a), pinocchio_torques(model, q, v, a)
    )


def test_a_tree_of_unaligned_prismatic_and_continuous_joints_with_armature():
    """Random placements, inertias, gravity with an angular part, branches, armature."""
    model = pin.Model()
    rng = np.random.default_rng(4)
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    joints = [
        (0, pin.JointModelRevoluteUnaligned(axis)),
        (1, pin.JointModelPrismaticUnaligned(np.array([0.0, 0.6, 0.8]))),
        (2, pin.JointModelRUBY()),
        (1, pin.JointModelPZ()),  # a second branch on joint 1
        (4, pin.JointModelRX()),
        (3, pin.JointModelRUBZ()),
    ]
    for k, (parent, joint) in enumerate(joints):
        j = model.addJoint(parent, joint, pin.SE3.Random(), f"j{k}")
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    model.gravity = pin.Motion(rng.standard_normal(6))
    model.armature = rng.random(model.nv)
    assert_matches_pinocchio(model, seed=5)


def test_zero_velocity_and_acceleration_give_gravity():
    robot = load_robot("ur5")
    q = random_states(robot.model, 20)[0]
    zeros = np.zeros((20, robot.nv))
    want = np.array([robot.gravity_torque(qi) for qi in q])
    got = BatchInverseDynamics(robot.model)(q, zeros, zeros)
    np.testing.assert_allclose(got, want, rtol=0, atol=RNEA_RTOL * np.abs(want).max())


def test_other_joints_are_not_supported():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Random(), "ball")
    assert not BatchInverseDynamics.supports(model)
    with pytest.raises(ParameterError, match="JointModelSpherical") as caught:
        BatchInverseDynamics(model)
    assert "revolute, continuous or prismatic" in caught.value.expected
    assert not BatchInverseDynamics.supports(pin.Model())  # no joint at all


#: Frame positions by two implementations: rounding only [m].
FK_ATOL = 1e-12


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "double_pendulum_continuous"])
def test_torques_and_frame_positions_in_one_pass(name):
    """The same torques as the plain pass and every frame where Pinocchio puts it."""
    model = load_robot(name).model
    q, v, a = random_states(model, 50, seed=7)
    batch = BatchInverseDynamics(model)
    data = model.createData()
    for frame_id in range(model.nframes):  # world-fixed frames (joint 0) included
        tau, position = batch.torques_and_position(q, v, a, frame_id)
        np.testing.assert_array_equal(tau, batch(q, v, a))
        want = []
        for qi in q:
            pin.forwardKinematics(model, data, qi)
            want.append(pin.updateFramePlacement(model, data, frame_id).translation.copy())
        np.testing.assert_allclose(position, want, rtol=0, atol=FK_ATOL, err_msg=str(frame_id))
    with pytest.raises(ParameterError, match="frame_id"):
        batch.torques_and_position(q, v, a, model.nframes)


# ------------------------------------------------------ the robot's batch forms
#: Robots of one-DOF joints (fast paths apply) and one that needs many states to pay off.
BATCH_ROBOTS = ["two_link", "ur5", "double_pendulum_continuous"]
#: A batch large enough for the traced RNEA to pay off on the paper's arm.
LARGE_BATCH = 5001


def _pinocchio_per_state(robot, q, v, a):
    return pinocchio_torques(robot.model, q, v, a)


@pytest.mark.parametrize("name", BATCH_ROBOTS)
def test_with_fast_paths_disabled_batch_torques_equal_pin_rnea_per_state(name):
    robot = load_robot(name)
    q, v, a = random_states(robot.model, LARGE_BATCH, seed=11)
    want = _pinocchio_per_state(robot, q, v, a)
    atol = RNEA_RTOL * np.abs(want).max()
    with fast_paths.disabled():
        assert robot.batch.traced_rnea(LARGE_BATCH) is None
        assert robot.batch.traced_torques_and_ee(q, v, a) is None
        plain = robot.inverse_dynamics_batch(q, v, a)
        tau, ee = robot.batch.torques_and_ee(q, v, a)
    np.testing.assert_allclose(plain, want, rtol=0, atol=atol)
    np.testing.assert_allclose(tau, want, rtol=0, atol=atol)
    np.testing.assert_allclose(ee, [robot.ee_position(qi) for qi in q], rtol=0, atol=FK_ATOL)
    # Fast paths on: the same numbers, to the same tolerance.
    np.testing.assert_allclose(robot.inverse_dynamics_batch(q, v, a), want, rtol=0, atol=atol)


def test_the_environment_variable_turns_the_traced_rnea_off(monkeypatch):
    robot = load_robot("two_link")
    assert robot.batch.traced_rnea(LARGE_BATCH) is not None
    monkeypatch.setenv(fast_paths.ENVIRONMENT_VARIABLE, "0")
    assert robot.batch.traced_rnea(LARGE_BATCH) is None


def test_the_cost_model_chooses_the_traced_rnea_only_where_it_pays_off():
    """measured_costs' constants: the paper's arm from 84 states, never the Panda."""
    arm = load_robot("two_link")
    assert arm.batch.traced_rnea(measured_costs.MIN_TRACED_STATES - 1) is None
    assert arm.batch.traced_rnea(83) is None and arm.batch.traced_rnea(84) is not None
    assert load_robot("panda").batch.traced_rnea(10**6) is None


@pytest.mark.parametrize("name", BATCH_ROBOTS)
def test_traced_torques_and_ee_equal_the_separate_forms(name):
    robot = load_robot(name)
    q, v, a = random_states(robot.model, LARGE_BATCH, seed=12)
    tau, ee = robot.batch.torques_and_ee(q, v, a)
    with fast_paths.disabled():
        want_tau = robot.inverse_dynamics_batch(q, v, a)
        want_ee = robot.ee_positions(q)
    np.testing.assert_allclose(tau, want_tau, rtol=0, atol=RNEA_RTOL * np.abs(want_tau).max())
    np.testing.assert_allclose(ee, want_ee, rtol=0, atol=FK_ATOL)


def test_invalidate_rebuilds_the_forms_from_the_edited_model():
    """Forms are built from the model's numbers on first use and kept until invalidate()."""
    robot = load_robot("two_link")
    q, v, a = random_states(robot.model, LARGE_BATCH, seed=13)
    before = robot.inverse_dynamics_batch(q, v, a)  # builds the traced RNEA and the pool
    body = robot.model.inertias[2]
    robot.model.inertias[2] = pin.Inertia(2.0 * body.mass, body.lever, body.inertia)
    np.testing.assert_array_equal(robot.inverse_dynamics_batch(q, v, a), before)  # kept
    robot.batch.invalidate()
    want = _pinocchio_per_state(robot, q, v, a)
    got = robot.inverse_dynamics_batch(q, v, a)
    np.testing.assert_allclose(got, want, rtol=0, atol=RNEA_RTOL * np.abs(want).max())
    assert np.abs(got - before).max() > 1.0
