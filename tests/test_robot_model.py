"""Pinocchio's dynamics of the bundled arm against the paper's closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import TWO_LINK_URDF, RobotModel, UrdfError, UrdfNotFoundError, load_two_link
from twolink_pin.exceptions import ParameterError
from twolink_pin.models import closed_form as cf

# The point masses carry a rotational inertia of 1e-9 kg m^2 (see the URDF),
# so M differs from the closed form by a few 1e-9.
MODEL_ATOL = 1e-8
# Central finite differences of the closed-form M, step 1e-6.
FD_ATOL = 1e-6
N_STATES = 25


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(42)
    q = rng.uniform(-np.pi, np.pi, size=(N_STATES, 2))
    qd = rng.uniform(-3.0, 3.0, size=(N_STATES, 2))
    return q, qd


def test_mass_matrix_matches_eq6(paper_arm, states):
    for q in states[0]:
        np.testing.assert_allclose(paper_arm.mass_matrix(q), cf.mass_matrix(q), atol=MODEL_ATOL)


def test_gravity_matches_eq6(paper_arm, states):
    for q in states[0]:
        np.testing.assert_allclose(paper_arm.gravity_torque(q), cf.gravity(q), atol=MODEL_ATOL)


def test_coriolis_matches_kinetic_energy(paper_arm, states):
    for q, qd in zip(*states):
        np.testing.assert_allclose(paper_arm.coriolis(q, qd), cf.coriolis(q, qd), atol=MODEL_ATOL)


def test_coriolis_closed_form_equals_christoffel_of_mass_matrix(states):
    """C_i = sum_jk (dM_ij/dq_k - dM_jk/dq_i / 2) qd_j qd_k, with dM by finite differences."""
    eps = 1e-6
    for q, qd in zip(*states):
        dM = np.empty((2, 2, 2))  # dM[:, :, k] = dM/dq_k
        for k in range(2):
            dq = np.zeros(2)
            dq[k] = eps
            dM[:, :, k] = (cf.mass_matrix(q + dq) - cf.mass_matrix(q - dq)) / (2 * eps)
        c = np.einsum("ijk,j,k->i", dM, qd, qd) - 0.5 * np.einsum("jki,j,k->i", dM, qd, qd)
        np.testing.assert_allclose(cf.coriolis(q, qd), c, atol=FD_ATOL)


def test_printed_coriolis_is_wrong_off_the_antisymmetric_line(paper_arm):
    q = np.array([0.3, 1.1])
    # On qd2 = -qd1 (the paper's maneuver) the printed vector is right...
    qd = np.array([1.5, -1.5])
    np.testing.assert_allclose(
        cf.coriolis_as_printed(q, qd), paper_arm.coriolis(q, qd), atol=MODEL_ATOL
    )
    # ...anywhere else it is not: here by more than 1 N m on both joints.
    qd = np.array([1.5, 0.5])
    difference = np.abs(cf.coriolis_as_printed(q, qd) - paper_arm.coriolis(q, qd))
    assert np.all(difference > 1.0), difference


def test_inverse_and_forward_dynamics_are_inverse(paper_arm, states):
    rng = np.random.default_rng(1)
    for q, qd in zip(*states):
        a = rng.normal(size=2)
        tau = paper_arm.inverse_dynamics(q, qd, a)
        expected = cf.mass_matrix(q) @ a + cf.coriolis(q, qd) + cf.gravity(q)
        np.testing.assert_allclose(tau, expected, atol=1e-7)
        np.testing.assert_allclose(paper_arm.forward_dynamics(q, qd, tau), a, atol=1e-7)


def test_batch_inverse_dynamics_equals_single_calls(paper_arm, states):
    q, qd = states
    a = np.cos(q)
    batch = paper_arm.inverse_dynamics_batch(q, qd, a)
    single = np.array([paper_arm.inverse_dynamics(*x) for x in zip(q, qd, a)])
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-12)


def test_end_effector_matches_eq1(paper_arm, states):
    for q in states[0]:
        p = paper_arm.ee_position(q)
        np.testing.assert_allclose([p[0], p[2]], cf.tip_position(q), atol=1e-12)
        assert abs(p[1]) < 1e-12  # the arm moves in the x-z plane
    np.testing.assert_allclose(
        paper_arm.ee_positions(states[0])[:, [0, 2]],
        [cf.tip_position(q) for q in states[0]],
        atol=1e-12,
    )


def test_paper_configurations_put_the_tip_where_the_paper_says(paper_arm):
    np.testing.assert_allclose(
        paper_arm.ee_position(np.array([-np.pi / 2, np.pi / 2])), [-1, 0, 1], atol=1e-12
    )
    np.testing.assert_allclose(
        paper_arm.ee_position(np.array([np.pi / 2, -np.pi / 2])), [1, 0, 1], atol=1e-12
    )


def test_gravity_is_configurable():
    q = np.array([0.4, 0.2])
    np.testing.assert_allclose(load_two_link(gravity=0.0).gravity_torque(q), 0.0, atol=1e-15)
    g981 = load_two_link().gravity_torque(q)
    np.testing.assert_allclose(g981, cf.gravity(q, cf.PointMassParameters(g=9.81)), atol=MODEL_ATOL)


def test_urdf_metadata(paper_arm):
    assert paper_arm.joint_names == ("joint1", "joint2")
    assert paper_arm.ee_frame == "ee"
    np.testing.assert_array_equal(paper_arm.torque_limits, [100.0, 100.0])
    assert paper_arm.nq == paper_arm.nv == 2


def test_missing_urdf(tmp_path):
    with pytest.raises(UrdfNotFoundError, match="no such file"):
        RobotModel.from_urdf(tmp_path / "nope.urdf")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(UrdfError) as info:
        RobotModel.from_urdf(bad)
    assert str(bad) in str(info.value)


def test_unknown_ee_frame():
    with pytest.raises(ParameterError, match="link2"):
        RobotModel.from_urdf(TWO_LINK_URDF, ee_frame="hand")


@pytest.mark.parametrize("g", [-1.0, float("nan"), float("inf")])
def test_bad_gravity(g):
    with pytest.raises(ParameterError, match="gravity"):
        load_two_link(gravity=g)


def test_one_joint_model_batch_shapes():
    """A locked joint leaves a 1-DOF model: batch results keep the (N, 1) shape."""
    arm = RobotModel.from_urdf(TWO_LINK_URDF, locked_joints=["joint1"], validate=False)
    assert arm.nq == arm.nv == 1 and arm.joint_names == ("joint2",)
    q = np.linspace(-1, 1, 7).reshape(-1, 1)
    batch = arm.inverse_dynamics_batch(q, np.ones_like(q), np.zeros_like(q))
    assert batch.shape == (7, 1)
    single = [arm.inverse_dynamics(qi, np.ones(1), np.zeros(1)) for qi in q]
    np.testing.assert_allclose(batch, single, atol=1e-12)


@pytest.mark.parametrize("name", ["double_pendulum_continuous", "panda", "two_link"])
def test_batch_difference_and_integrate_equal_pinocchio(name):
    """The vectorized forms (atan2 / rotation for continuous joints) against pin's own."""
    import pinocchio as pin

    from twolink_pin import load_robot

    robot = load_robot(name)
    rng = np.random.default_rng(7)
    dq0, dq1 = rng.uniform(-4, 4, size=(2, 30, robot.nv))
    q0 = np.array([pin.integrate(robot.model, robot.neutral(), d) for d in dq0])
    q1 = np.array([pin.integrate(robot.model, robot.neutral(), d) for d in dq1])
    expected = np.array([pin.difference(robot.model, a, b) for a, b in zip(q0, q1)])
    np.testing.assert_allclose(robot.difference_batch(q0, q1), expected, atol=1e-12)
    moved = np.array([pin.integrate(robot.model, a, d) for a, d in zip(q0, dq1)])
    np.testing.assert_allclose(robot.integrate_batch(q0, dq1), moved, atol=1e-12)


def test_batch_forms_fall_back_for_multi_dof_joints():
    """A spherical joint is not in the vectorized layout: one Pinocchio call per row."""
    import pinocchio as pin

    model = pin.Model()
    model.appendBodyToJoint(
        model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball"),
        pin.Inertia.FromSphere(1.0, 0.1),
        pin.SE3.Identity(),
    )
    model.addFrame(pin.Frame("ee", 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    robot = RobotModel(model, ee_frame="ee")
    assert robot._unbounded_joints is None
    q0 = np.array([pin.randomConfiguration(model) for _ in range(5)])
    q1 = np.array([pin.randomConfiguration(model) for _ in range(5)])
    expected = np.array([pin.difference(model, a, b) for a, b in zip(q0, q1)])
    np.testing.assert_allclose(robot.difference_batch(q0, q1), expected, atol=1e-12)
