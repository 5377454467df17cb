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


@pytest.mark.parametrize("fast", [True, False], ids=["fast_paths", "plain"])
@pytest.mark.parametrize("name", ["double_pendulum_continuous", "panda", "two_link"])
def test_batch_difference_and_integrate_equal_pinocchio(name, fast):
    """The vectorized forms (atan2 / rotation for continuous joints) against pin's own,
    and the plain forms (one pin call per row) with the fast paths disabled."""
    import contextlib

    import pinocchio as pin

    from twolink_pin import fast_paths, load_robot

    robot = load_robot(name)
    switch = contextlib.nullcontext() if fast else fast_paths.disabled()
    rng = np.random.default_rng(7)
    dq0, dq1 = rng.uniform(-4, 4, size=(2, 30, robot.nv))
    q0 = np.array([pin.integrate(robot.model, robot.neutral(), d) for d in dq0])
    q1 = np.array([pin.integrate(robot.model, robot.neutral(), d) for d in dq1])
    expected = np.array([pin.difference(robot.model, a, b) for a, b in zip(q0, q1)])
    moved = np.array([pin.integrate(robot.model, a, d) for a, d in zip(q0, dq1)])
    with switch:
        np.testing.assert_allclose(robot.difference_batch(q0, q1), expected, atol=1e-12)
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
    assert robot.batch.layout is None
    q0 = np.array([pin.randomConfiguration(model) for _ in range(5)])
    q1 = np.array([pin.randomConfiguration(model) for _ in range(5)])
    expected = np.array([pin.difference(model, a, b) for a, b in zip(q0, q1)])
    np.testing.assert_allclose(robot.difference_batch(q0, q1), expected, atol=1e-12)


# ------------------------------------------------- checks at the public boundary
PUBLIC_CALLS = {
    "mass_matrix": lambda r, q, v: r.mass_matrix(q),
    "nonlinear_effects": lambda r, q, v: r.nonlinear_effects(q, v),
    "gravity_torque": lambda r, q, v: r.gravity_torque(q),
    "coriolis": lambda r, q, v: r.coriolis(q, v),
    "inverse_dynamics": lambda r, q, v: r.inverse_dynamics(q, v, v),
    "forward_dynamics": lambda r, q, v: r.forward_dynamics(q, v, v),
    "difference": lambda r, q, v: r.difference(q, q),
    "integrate": lambda r, q, v: r.integrate(q, v),
    "ee_position": lambda r, q, v: r.ee_position(q),
    "frame_position": lambda r, q, v: r.frame_position(q, "ee"),
    "joint_values": lambda r, q, v: r.joint_values(q),
}


@pytest.mark.parametrize("method", sorted(PUBLIC_CALLS))
def test_public_methods_accept_lists_and_give_the_array_result(paper_arm, method):
    call = PUBLIC_CALLS[method]
    q, v = [0.3, -0.7], [0.5, 1.5]
    np.testing.assert_array_equal(call(paper_arm, q, v), call(paper_arm, np.array(q), np.array(v)))


#: The methods of PUBLIC_CALLS that take a velocity-sized argument.
VELOCITY_CALLS = (
    "nonlinear_effects",
    "coriolis",
    "inverse_dynamics",
    "forward_dynamics",
    "integrate",
)


@pytest.mark.parametrize("method", sorted(PUBLIC_CALLS))
@pytest.mark.parametrize(
    "bad", [[0.1], [0.1, 0.2, 0.3], 0.5, "ab", [[0.1, 0.2], [0.3, 0.4]]], ids=repr
)
def test_public_methods_name_a_wrong_size(paper_arm, method, bad):
    call = PUBLIC_CALLS[method]
    with pytest.raises(ParameterError, match=r"2 numbers, one per joint \(joint1, joint2\)") as e:
        call(paper_arm, bad, [0.0, 0.0])
    assert e.value.name in ("q", "q0", "q1")
    if method in VELOCITY_CALLS:
        with pytest.raises(ParameterError, match=r"2 numbers, one per joint") as e:
            call(paper_arm, [0.0, 0.0], bad)
        assert e.value.name in ("v", "dq", "a", "tau")


def test_continuous_joints_are_checked_on_the_manifold_path():
    from twolink_pin import load_robot

    robot = load_robot("double_pendulum_continuous")  # nq = 4, nv = 2
    q = robot.configuration([0.3, -0.2])
    with pytest.raises(ParameterError, match="4 configuration numbers"):
        robot.difference(q, q[:2])
    with pytest.raises(ParameterError, match="2 numbers, one per joint"):
        robot.integrate(q, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(robot.integrate(list(q), [0.1, 0.2]), robot.integrate(q, [0.1, 0.2]))


@pytest.mark.parametrize(
    ("method", "args"),
    [
        ("inverse_dynamics_batch", (np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((4, 2)))),
        ("inverse_dynamics_batch", (np.zeros((5, 3)), np.zeros((5, 2)), np.zeros((5, 2)))),
        ("difference_batch", (np.zeros((5, 2)), np.zeros(2))),
        ("integrate_batch", (np.zeros((5, 2)), np.zeros((5, 1)))),
    ],
)
def test_batch_forms_check_their_shapes(paper_arm, method, args):
    with pytest.raises(ParameterError, match=r"shape \("):
        getattr(paper_arm, method)(*args)


# ----------------------------------------------------------- what cannot be driven
def _arm_urdf(tmp_path, *, root="", mass="1", inertia="1e-9"):
    body = (
        '<inertial><origin xyz="0 0 1"/><mass value="{m}"/><inertia ixx="{i}" iyy="{i}" '
        'izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    text = (
        f'<robot name="r">{root}<link name="base"/>'
        f'<link name="l1">{body.format(m=mass, i=inertia)}</link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 1 0"/><limit effort="10" velocity="1" lower="-3" upper="3"/></joint>'
        "</robot>"
    )
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("kind", "dof"), [("floating", 6), ("planar", 3)])
def test_a_root_joint_of_several_dof_is_named(tmp_path, kind, dof):
    root = (
        f'<link name="world"/><joint name="root" type="{kind}"><parent link="world"/>'
        '<child link="base"/><axis xyz="0 0 1"/></joint>'
    )
    with pytest.raises(UrdfError, match=f"joint 'root' is a {kind} joint \\({dof} degrees"):
        RobotModel.from_urdf(_arm_urdf(tmp_path, root=root))


@pytest.mark.parametrize(
    ("mass", "inertia", "message"),
    [
        ("1e300", "1e-9", "has mass 1e\\+300 kg"),
        ("2e6", "1e-9", "has mass 2e\\+06 kg"),
        ("1", "1e9", "has inertia 1e\\+09 kg m\\^2"),
    ],
)
def test_absurd_masses_and_inertias_are_named(tmp_path, mass, inertia, message):
    with pytest.raises(UrdfError, match=f"link 'l1' .*{message}"):
        RobotModel.from_urdf(_arm_urdf(tmp_path, mass=mass, inertia=inertia))


def test_a_heavy_but_plausible_link_loads(tmp_path):
    """1000 kg at 1 m: M = 1000 kg m^2 (plus the 1e-9 rotational inertia)."""
    robot = RobotModel.from_urdf(_arm_urdf(tmp_path, mass="1000"))
    np.testing.assert_allclose(robot.mass_matrix([0.3]), [[1000.0]], rtol=1e-9)


@pytest.mark.parametrize("gravity", [-1.0, 1e300, 1001.0, float("nan"), True])
def test_gravity_outside_its_range_is_refused(gravity):
    with pytest.raises(ParameterError, match=r"\[0, 1000\] \[m/s\^2\]"):
        load_two_link(gravity=gravity)


# ------------------------------------------------------------- the caller's model
def test_the_constructor_never_changes_the_callers_model():
    """RobotModel keeps a copy: the caller's pin.Model keeps its gravity and its numbers."""
    import pinocchio as pin

    theirs = pin.buildModelFromUrdf(str(TWO_LINK_URDF))
    gravity = theirs.gravity.linear.copy()
    mass = theirs.inertias[2].mass
    robot = RobotModel(theirs, gravity=10.0)
    np.testing.assert_array_equal(theirs.gravity.linear, gravity)  # (0, 0, -9.81)
    np.testing.assert_array_equal(robot.model.gravity.linear, [0.0, 0.0, -10.0])
    assert robot.model is not theirs
    robot.model.inertias[2] = pin.Inertia(5.0 * mass, np.zeros(3), np.eye(3))
    assert theirs.inertias[2].mass == mass
    # with_model copies too: the payload's model is not the robot's.
    heavier = robot.model.copy()
    other = robot.with_model(heavier)
    assert other.model is not heavier and other.gravity == 10.0


def test_the_model_is_fixed_for_the_life_of_the_robot(paper_arm):
    with pytest.raises(AttributeError):
        paper_arm.model = paper_arm.model.copy()


def test_visual_geometry_needs_a_urdf_file():
    import pinocchio as pin

    from twolink_pin.visualization.robot_visuals import visual_model

    robot = RobotModel(pin.buildModelFromUrdf(str(TWO_LINK_URDF)))
    assert robot.urdf_path is None and robot.ee_frame == "ee"
    with pytest.raises(UrdfError, match="no URDF file"):
        visual_model(robot)
    assert visual_model(load_two_link()).ngeoms > 0
