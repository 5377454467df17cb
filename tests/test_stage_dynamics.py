"""models/stage_dynamics.py: the constrained MPC's stage dynamics with Pinocchio called directly
are the plain per-stage model calls to the bit, and the controller's steps with either are
identical; with the fast paths off the direct form is the plain one."""

from __future__ import annotations

import numpy as np
import pytest
from twolink_pin.controllers import ConstrainedMPC, ConstrainedMPCSettings
from twolink_pin.controllers.constrained_mpc_prediction import ModelStageDynamics, StageDynamics
from twolink_pin.controllers.reference import ConstantReference

from twolink_pin import fast_paths
from twolink_pin.models import robots
from twolink_pin.models.stage_dynamics import PinocchioStageDynamics, stage_dynamics_for
from twolink_pin.studies.cmpc_spec import CMPCSpec

ROBOTS = ("two_link", "ur5", "panda", "double_pendulum_continuous")


def _stages(robot, count=29, seed=0):
    rng = np.random.default_rng(seed)
    q = robot.configuration(rng.uniform(-1.0, 1.0, robot.nv))
    return q, rng.normal(0.0, 0.2, (count, robot.nv)), rng.normal(0.0, 1.0, (count, robot.nv))


@pytest.mark.parametrize("name", ROBOTS)
def test_direct_stage_dynamics_are_the_plain_ones_to_the_bit(name):
    robot = robots.load_robot(name, gravity=10.0)
    q, dq, v = _stages(robot)
    direct = PinocchioStageDynamics(robot)
    assert isinstance(direct, StageDynamics)
    Ms, bs = direct.stage_dynamics(q, dq, v)
    Mp, bp = ModelStageDynamics(robot).stage_dynamics(q, dq, v)
    np.testing.assert_array_equal(Ms, Mp)
    np.testing.assert_array_equal(bs, bp)
    assert Ms.shape == (len(dq), robot.nv, robot.nv) and bs.shape == (len(dq), robot.nv)


def test_with_fast_paths_off_the_direct_form_calls_the_model(monkeypatch):
    robot = robots.load_robot("two_link", gravity=10.0)
    q, dq, v = _stages(robot, count=3)
    calls = []
    mass_matrix = robot.mass_matrix
    monkeypatch.setattr(robot, "mass_matrix", lambda qk: calls.append(1) or mass_matrix(qk))
    direct = PinocchioStageDynamics(robot)
    direct.stage_dynamics(q, dq, v)
    assert calls == []
    with fast_paths.disabled():
        direct.stage_dynamics(q, dq, v)
    assert len(calls) == 3


@pytest.mark.parametrize("name", ("two_link", "ur5"))
def test_controller_steps_are_identical_with_either_form(name):
    """The same measured states through two controllers: identical torques and QPs."""
    robot = robots.load_robot(name, gravity=10.0)
    settings = ConstrainedMPCSettings(horizon=20, dt=0.01, tau_max=tuple(robot.torque_limits)
                                      if robot.torque_limits is not None else 100.0)  # fmt: skip
    plain = ConstrainedMPC(robot, settings)
    direct = ConstrainedMPC(robot, settings, stage_dynamics_for(robot))
    rng = np.random.default_rng(1)
    reference = ConstantReference(robot.configuration(np.full(robot.nv, 0.5)), robot.nv)
    q, v = robot.configuration(np.zeros(robot.nv)), np.zeros(robot.nv)
    for step in range(20):
        t = 0.01 * step
        ref = reference.sample(t)
        a, b = plain.compute(t, q, v, ref), direct.compute(t, q, v, ref)
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(plain.last_step.problem.C, direct.last_step.problem.C)
        q = robot.integrate(q, 0.01 * v)
        v = v + rng.normal(0.0, 0.1, robot.nv)


def test_the_scenario_builds_the_direct_form_for_a_robot_model():
    robot = robots.load_robot("two_link", gravity=10.0)
    controller = CMPCSpec(label="C", tau_max=100.0).build(robot)
    assert isinstance(controller._stages, PinocchioStageDynamics)
    assert stage_dynamics_for(object()) is None
