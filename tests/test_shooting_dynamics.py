"""The minimum-time problem's dynamics as CasADi expressions: Pinocchio's RNEA and ABA to 1e-12,
and the shooting step's exact Jacobian against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin.exceptions import ParameterError
from twolink_pin.models import robots
from twolink_pin.studies.shooting_dynamics import (
    forward_dynamics_function,
    inverse_dynamics_function,
    shooting_step,
    supports,
)

#: The symbolic dynamics against Pinocchio, relative to the largest value of each state.
PINOCCHIO_RTOL = 1e-12
#: Central finite differences of the shooting step: step and tolerance.
FD_STEP, FD_ATOL = 1e-6, 1e-7


@pytest.mark.parametrize(
    ("name", "gravity"), [("two_link", 10.0), ("two_link", 9.81), ("ur5", 9.81)]
)
def test_inverse_and_forward_dynamics_equal_pinocchio(name, gravity):
    import pinocchio as pin

    robot = robots.load_robot(name, gravity=gravity)
    model, data = robot.model, robot.model.createData()
    inverse = inverse_dynamics_function(model)
    forward = forward_dynamics_function(model)
    rng = np.random.default_rng(3)
    n = robot.nv
    for _ in range(25):
        q, v, a = rng.uniform(-3, 3, n), rng.normal(0, 3, n), rng.normal(0, 20, n)
        tau = pin.rnea(model, data, q, v, a)
        got = np.array(inverse(q, v, a)).ravel()
        assert np.max(np.abs(got - tau)) <= PINOCCHIO_RTOL * max(1.0, np.max(np.abs(tau)))
        u = rng.normal(0, 50, n)
        qdd = pin.aba(model, data, q, v, u)
        xdot = np.array(forward(np.concatenate([q, v]), u)).ravel()
        np.testing.assert_array_equal(xdot[:n], v)
        assert np.max(np.abs(xdot[n:] - qdd)) <= PINOCCHIO_RTOL * max(1.0, np.max(np.abs(qdd)))


def test_shooting_step_jacobian_matches_finite_differences():
    import casadi as ca

    robot = robots.load_robot("two_link", gravity=10.0)
    step = shooting_step(robot.model, 3)
    x, tau, h = ca.SX.sym("x", 4), ca.SX.sym("tau", 2), ca.SX.sym("h")
    z = ca.vertcat(x, tau, h)
    jacobian = ca.Function("J", [z], [ca.jacobian(step(x, tau, h), z)])
    rng = np.random.default_rng(7)
    z0 = np.concatenate([rng.normal(size=4), 50.0 * rng.normal(size=2), [0.013]])

    def f(z):
        return np.array(step(z[:4], z[4:6], z[6])).ravel()

    fd = np.array([(f(z0 + FD_STEP * e) - f(z0 - FD_STEP * e)) / (2 * FD_STEP) for e in np.eye(7)])
    np.testing.assert_allclose(np.array(jacobian(z0)), fd.T, rtol=1e-6, atol=FD_ATOL)


def test_continuous_joints_are_refused():
    robot = robots.load_robot("double_pendulum_continuous")
    assert not supports(robot.model)
    with pytest.raises(ParameterError, match="configuration that is a vector"):
        inverse_dynamics_function(robot.model)
