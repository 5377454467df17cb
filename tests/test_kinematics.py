"""Vectorized forward kinematics against Pinocchio's forwardKinematics, sample by sample."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import ParameterError, load_robot
from twolink_pin.models.kinematics import FrameKinematics, frame_positions

# Same products in another order: rounding only, well within 1e-12 m.
FK_ATOL = 1e-12
SAMPLES = 200


def pinocchio_placements(model, frame_id, q):
    data = model.createData()
    R, p = [], []
    for qi in q:
        pin.forwardKinematics(model, data, qi)
        oMf = pin.updateFramePlacement(model, data, frame_id)
        R.append(oMf.rotation.copy())
        p.append(oMf.translation.copy())
    return np.array(R), np.array(p)


def random_configurations(model, n, seed=0):
    rng = np.random.default_rng(seed)
    return np.array(
        [
            pin.integrate(model, pin.neutral(model), 3 * rng.standard_normal(model.nv))
            for _ in range(n)
        ]
    )


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "double_pendulum_continuous"])
def test_registry_robots_match_pinocchio(name):
    robot = load_robot(name)
    q = random_configurations(robot.model, SAMPLES)
    R_want, p_want = pinocchio_placements(robot.model, robot.ee_frame_id, q)
    kin = FrameKinematics(robot.model, robot.ee_frame_id)
    R, p = kin.placements(q)
    np.testing.assert_allclose(p, p_want, rtol=0, atol=FK_ATOL)
    np.testing.assert_allclose(R, R_want, rtol=0, atol=FK_ATOL)
    np.testing.assert_allclose(kin.positions(q), p_want, rtol=0, atol=FK_ATOL)
    # RobotModel.ee_positions uses it.
    np.testing.assert_allclose(robot.ee_positions(q), p_want, rtol=0, atol=FK_ATOL)
    # Every frame of the chain, not only the end effector.
    for fid in range(robot.model.nframes):
        got = frame_positions(robot.model, fid, q[:5])
        want = pinocchio_placements(robot.model, fid, q[:5])[1]
        np.testing.assert_allclose(got, want, rtol=0, atol=FK_ATOL, err_msg=f"frame {fid}")


def test_unaligned_prismatic_and_continuous_joints_match_pinocchio():
    model = pin.Model()
    rng = np.random.default_rng(4)
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    joints = [
        pin.JointModelRevoluteUnaligned(axis),
        pin.JointModelPrismaticUnaligned(np.array([0.0, 0.6, 0.8])),
        pin.JointModelRUBY(),
        pin.JointModelPZ(),
        pin.JointModelRX(),
    ]
    parent = 0
    for k, joint in enumerate(joints):
        parent = model.addJoint(parent, joint, pin.SE3.Random(), f"j{k}")
    fid = model.addFrame(pin.Frame("tip", parent, 0, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    q = random_configurations(model, SAMPLES, seed=1)
    R_want, p_want = pinocchio_placements(model, fid, q)
    kin = FrameKinematics(model, fid)
    R, p = kin.placements(q)
    np.testing.assert_allclose(p, p_want, rtol=0, atol=FK_ATOL)
    np.testing.assert_allclose(R, R_want, rtol=0, atol=FK_ATOL)
    np.testing.assert_allclose(kin.positions(q), p_want, rtol=0, atol=FK_ATOL)


def test_unsupported_joint_is_reported():
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Random(), "ball")
    fid = model.addFrame(pin.Frame("tip", j, 0, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    assert not FrameKinematics.supports(model, fid)
    with pytest.raises(ParameterError, match="ball"):
        FrameKinematics(model, fid)


def test_bad_shape_is_refused():
    robot = load_robot("two_link")
    with pytest.raises(ParameterError, match="q"):
        FrameKinematics(robot.model, robot.ee_frame_id).positions(np.zeros((3, 5)))
