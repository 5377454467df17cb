"""twolink_pin.models.robots: the registry, and the paper's controllers on other robots."""

from __future__ import annotations

from pathlib import Path

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
from example_robot_data import robots_loader
from example_robot_data.robots_loader import ROBOTS as LOADERS
from twolink_pin.controllers import AnalyticMPC, ComputedTorque, LQRegulator

from twolink_pin import IntegratorSettings, ParameterError, SimulationOptions, UrdfError, simulate
from twolink_pin.models.robots import (
    EXAMPLE_ROBOT_DATA,
    ROBOTS,
    default_q0,
    default_qref,
    load_robot,
    robot_files,
    robot_names,
    robot_spec,
)
from twolink_pin.models.urdf_builder import validate_urdf
from twolink_pin.visualization.robot_visuals import visual_model

#: Closed loop against the closed-form error response [rad] (integrator at 1e-10).
RESPONSE_TOL = 1e-6
#: Tight integrator tolerances for the response tests.
TIGHT = SimulationOptions(duration=3.0, integrator=IntegratorSettings(rtol=1e-10, atol=1e-10))
#: Frame positions compared between two models of the same robot [m].
FRAME_TOL = 1e-12
#: Final tangent-space error of the continuous pendulum after 5 s [rad].
SETTLED_TOL = 1e-4


def second_order_error(t, e0, de0, k1, k2):
    """Closed-form solution of ``e'' + k2 e' + k1 e = 0`` with ``e(0) = e0``, ``e'(0) = de0``.

    Under-, critically and over-damped cases; one column per joint.
    """
    t = np.asarray(t, dtype=float)[:, None]
    e0, de0, k1, k2 = (
        np.broadcast_to(np.asarray(x, dtype=float), np.shape(e0)) for x in (e0, de0, k1, k2)
    )
    out = np.empty((t.shape[0], e0.size))
    for j in range(e0.size):
        a = k2[j] / 2.0
        disc = a * a - k1[j]
        tj = t[:, 0]
        if disc < -1e-12:
            wd = np.sqrt(-disc)
            out[:, j] = np.exp(-a * tj) * (
                e0[j] * np.cos(wd * tj) + (de0[j] + a * e0[j]) / wd * np.sin(wd * tj)
            )
        elif disc > 1e-12:
            r = np.sqrt(disc)
            s1, s2 = -a + r, -a - r
            c1 = (de0[j] - s2 * e0[j]) / (s1 - s2)
            out[:, j] = c1 * np.exp(s1 * tj) + (e0[j] - c1) * np.exp(s2 * tj)
        else:
            out[:, j] = (e0[j] + (de0[j] + a * e0[j]) * tj) * np.exp(-a * tj)
    return out


def test_second_order_helper_solves_the_ode():
    t = np.linspace(0.0, 2.0, 2001)
    for k1, k2 in ((12.25, 6.3), (4.0, 4.0), (1.0, 5.0)):
        e = second_order_error(t, [0.4], [-1.0], k1, k2)[:, 0]
        de, dde = np.gradient(e, t), np.gradient(np.gradient(e, t), t)
        np.testing.assert_allclose((dde + k2 * de + k1 * e)[5:-5], 0.0, atol=2e-3)
        assert e[0] == pytest.approx(0.4)


# ------------------------------------------------------------------ registry
def test_registry_has_the_documented_robots():
    for name in ("ur5", "panda", "double_pendulum", "double_pendulum_continuous"):
        assert name in robot_names()


def test_unknown_robot_lists_the_known_ones():
    with pytest.raises(ParameterError) as info:
        robot_spec("ur6")
    for name in robot_names():
        assert name in str(info.value)
    with pytest.raises(ParameterError, match="ur6"):
        load_robot("ur6")


@pytest.mark.parametrize("name", [n for n, s in ROBOTS.items() if s.source == EXAMPLE_ROBOT_DATA])
def test_paths_agree_with_the_example_robot_data_loaders(name):
    # example-robot-data 6.0.0 maps "ur3" to UR5Loader; its UR3Loader names ur3_robot.urdf.
    loader = robots_loader.UR3Loader if name == "ur3" else LOADERS[name]
    assert ROBOTS[name].urdf == f"{loader.path}/{loader.urdf_subpath}/{loader.urdf_filename}"
    files = robot_files(name)
    assert files.urdf.is_file()
    # Meshes are package://example-robot-data/robots/...: they resolve from share/.
    assert (files.package_dirs[0] / "example-robot-data" / "robots").is_dir()
    assert (
        Path(example_robot_data.getModelPath(ROBOTS[name].urdf)).resolve()
        == files.urdf.parents[len(Path(ROBOTS[name].urdf).parts) - 1]
    )


@pytest.mark.parametrize("name", list(ROBOTS))
def test_every_robot_loads_with_its_defaults(name):
    spec = robot_spec(name)
    robot = load_robot(name)
    assert robot.joint_names == spec.joints
    assert robot.ee_frame == spec.ee_frame
    assert not set(spec.locked_joints) & set(robot.joint_names)
    validate_urdf(robot.urdf_path, locked_joints=spec.locked_joints)
    q0 = default_q0(spec, robot)
    q_ref = default_qref(spec, robot, q0)
    np.testing.assert_allclose(robot.difference(q0, q_ref), spec.step, atol=1e-12)
    assert np.linalg.eigvalsh(robot.mass_matrix(q0)).min() > 0.0
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    if robot.is_euclidean and np.all(lower < upper):  # zero limits mean "none"
        for q in (q0, q_ref):
            assert np.all((lower <= q) & (q <= upper)), (name, q, lower, upper)


def test_panda_is_a_seven_dof_arm_with_its_fingers_locked():
    robot = load_robot("panda")
    assert (robot.nq, robot.nv) == (7, 7)
    assert robot.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    np.testing.assert_allclose(robot.torque_limits, [87.0] * 4 + [12.0] * 3)
    assert load_robot("panda", locked_joints=()).nv == 9


def test_extra_locks_hold_the_joint_at_its_default_posture():
    spec = robot_spec("panda")
    full = load_robot("panda")
    reduced = load_robot("panda", locked_joints=(*spec.locked_joints, "panda_joint4"))
    assert reduced.nv == 6 and "panda_joint4" not in reduced.joint_names
    q_full = default_q0(spec, full)
    q_red = default_q0(spec, reduced)
    np.testing.assert_allclose(reduced.ee_position(q_red), full.ee_position(q_full), atol=FRAME_TOL)


def test_unknown_lock_or_frame_lists_candidates():
    with pytest.raises(UrdfError) as info:
        load_robot("ur5", locked_joints=["wrist_9_joint"])
    assert "wrist_9_joint" in str(info.value) and "wrist_3_joint" in str(info.value)
    with pytest.raises(ParameterError) as info:
        load_robot("ur5", ee_frame="flange")
    assert "flange" in str(info.value) and "tool0" in str(info.value)


def test_ur5_facts():
    robot = load_robot("ur5")
    assert (robot.nq, robot.nv, robot.ee_frame) == (6, 6, "tool0")
    np.testing.assert_allclose(robot.torque_limits, [150, 150, 150, 28, 28, 28])
    geom = visual_model(robot)  # meshes resolve offline
    assert geom.ngeoms == 7
    assert all(Path(g.meshPath).is_file() for g in geom.geometryObjects)


def test_double_pendulums_have_no_torque_limits_and_a_tip_frame():
    for name, nq in (("double_pendulum", 2), ("double_pendulum_continuous", 4)):
        robot = load_robot(name)
        assert (robot.nq, robot.nv) == (nq, 2)
        assert robot.torque_limits is None  # all zero in the URDF: no limit
        q = robot.neutral()
        elbow = robot.frame_position(q, "link2")
        np.testing.assert_allclose(robot.ee_position(q) - elbow, [0, 0, 0.22], atol=FRAME_TOL)


# --------------------------------------------------- the controllers on them
@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("law", ["mpc", "lq"])
def test_exact_computed_torque_gives_every_joint_the_analytic_response(name, law):
    robot = load_robot(name)
    n = robot.nv
    if law == "mpc":  # a different tuning per joint: no coupling may show
        outer = AnalyticMPC.from_damping(zeta=0.9, w0=np.linspace(2.0, 4.0, n))
    else:
        outer = LQRegulator(np.linspace(1 / 50, 1 / 200, n))
    k1, k2 = outer.gains(n)
    spec = robot_spec(name)
    q0 = default_q0(spec, robot)
    step = np.linspace(0.4, -0.3, n)  # other initial errors on every joint
    q_ref = robot.integrate(q0, step)
    traj = simulate(robot, ComputedTorque(robot, outer), q_ref, q0, options=TIGHT)
    expected = second_order_error(traj.t, step, np.zeros(n), k1, k2)
    np.testing.assert_allclose(traj.error, expected, atol=RESPONSE_TOL)


def test_continuous_pendulum_reaches_its_reference_the_short_way_round():
    robot = load_robot("double_pendulum_continuous")
    q0 = robot.configuration([2.8, 0.5])
    q_ref = robot.configuration([-2.8, -0.5])  # 0.683 rad from q0 through +-pi
    outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    options = SimulationOptions(duration=5.0, integrator=TIGHT.integrator)
    traj = simulate(robot, ComputedTorque(robot, outer), q_ref, q0, options=options)
    final = pin.difference(robot.model, traj.q[-1], q_ref)
    np.testing.assert_allclose(final, 0.0, atol=SETTLED_TOL)
    np.testing.assert_allclose(traj.error[-1], final, atol=1e-15)  # the trajectory's error is it
    e0 = pin.difference(robot.model, q0, q_ref)
    np.testing.assert_allclose(e0, [2 * np.pi - 5.6, -1.0], atol=1e-12)
    k1, k2 = outer.gains(2)
    np.testing.assert_allclose(
        traj.error, second_order_error(traj.t, e0, [0, 0], k1, k2), atol=RESPONSE_TOL
    )
    travelled = np.sum(0.5 * (traj.v[1:] + traj.v[:-1]) * np.diff(traj.t)[:, None], axis=0)
    np.testing.assert_allclose(travelled, e0, atol=1e-3)  # not -5.6 rad the long way
    norms = np.hypot(traj.q[:, 0::2], traj.q[:, 1::2])
    np.testing.assert_allclose(norms, 1.0, atol=1e-9)  # stays on the circle


def test_a_urdf_outside_the_registry_steps_from_neutral_by_the_unregistered_step(tmp_path):
    from twolink_pin.models.robot_model import RobotModel
    from twolink_pin.models.robots import UNREGISTERED_STEP
    from twolink_pin.models.urdf_builder import TwoLinkParameters, write_two_link
    from twolink_pin.studies.runner import default_step
    from twolink_pin.studies.scenario import RobotSection

    urdf = write_two_link(tmp_path / "other.urdf", TwoLinkParameters(m1=2.0))
    robot = RobotModel.from_urdf(urdf)
    q0 = default_q0(None, robot)
    np.testing.assert_array_equal(q0, robot.neutral())
    q_ref = default_qref(None, robot, q0)
    np.testing.assert_allclose(robot.difference(q0, q_ref), [UNREGISTERED_STEP] * 2, atol=1e-15)
    assert UNREGISTERED_STEP == 0.5
    # the runner's default step is the registry's, for registered robots and others alike
    start, target = default_step(RobotSection(urdf=urdf), robot)
    np.testing.assert_array_equal(start, q0)
    np.testing.assert_array_equal(target, q_ref)
    given = np.array([0.1, -0.2])
    start, target = default_step(RobotSection(urdf=urdf), robot, given)
    np.testing.assert_array_equal(target, default_qref(None, robot, given))
    two_link = load_robot("two_link")
    spec = robot_spec("two_link")
    start, target = default_step(RobotSection(), two_link)
    np.testing.assert_array_equal(start, default_q0(spec, two_link))
    np.testing.assert_array_equal(target, default_qref(spec, two_link, start))
