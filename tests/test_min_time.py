"""The minimum-time maneuver: at rest at the target, within the limits, consistent with scipy."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from twolink_pin.exceptions import ParameterError
from twolink_pin.studies.min_time import _RK4Shooting, minimum_time
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

#: Final state of the optimal torques integrated by scipy (DOP853 at 1e-11)
#: against the target: the RK4 discretization (4 steps per interval) is the residue.
FINAL_Q_ATOL = 1e-4  # rad
FINAL_V_ATOL = 1e-3  # rad/s
#: Finite-difference step and tolerance for the shooting map's Jacobian.
FD_STEP, FD_ATOL = 1e-6, 1e-7


@pytest.fixture(scope="module")
def robot():
    return paper_robot()


@pytest.fixture(scope="module")
def paper_bound(robot):
    return minimum_time(robot, Q0, Q_REF, 100.0, nodes=30, substeps=4)


def test_shooting_jacobian_matches_finite_differences(robot):
    shooting = _RK4Shooting(robot, substeps=3)
    rng = np.random.default_rng(7)
    x, tau, h = rng.normal(size=4), 50.0 * rng.normal(size=2), 0.013
    _, jac = shooting.step(x, tau, h, jacobian=True)
    z = np.concatenate([x, tau, [h]])

    def f(z):
        return shooting.step(z[:4], z[4:6], z[6], jacobian=False)[0]

    fd = np.array([(f(z + FD_STEP * e) - f(z - FD_STEP * e)) / (2 * FD_STEP) for e in np.eye(7)])
    np.testing.assert_allclose(jac, fd.T, rtol=1e-6, atol=FD_ATOL)


def test_paper_maneuver_minimum_time(paper_bound, robot):
    res = paper_bound
    assert res.success, res.status
    # Multiple shooting gives about 0.44 s; this discretization gives 0.4363 s.
    assert 0.42 <= res.time <= 0.45
    np.testing.assert_allclose(res.q[0], Q0, atol=1e-9)
    np.testing.assert_allclose(res.q[-1], Q_REF, atol=1e-8)
    np.testing.assert_allclose(res.v[-1], 0.0, atol=1e-8)
    assert np.abs(res.tau).max() <= 100.0 + 1e-9
    # Time-optimal: some joint is at its limit on (nearly) every interval (bang-bang).
    assert res.saturation >= 0.9
    # Cross-check on the Pinocchio model: integrate the held torques with scipy.
    x = np.concatenate([Q0, np.zeros(2)])
    h = res.time / res.nodes
    for tau in res.tau:
        sol = scipy.integrate.solve_ivp(
            lambda t, x, tau=tau: np.concatenate(
                [x[2:], robot.forward_dynamics(x[:2], x[2:], tau)]
            ),
            (0.0, h),
            x,
            method="DOP853",
            rtol=1e-11,
            atol=1e-12,
        )
        x = sol.y[:, -1]
    np.testing.assert_allclose(x[:2], Q_REF, atol=FINAL_Q_ATOL)
    np.testing.assert_allclose(x[2:], 0.0, atol=FINAL_V_ATOL)


def test_a_smaller_budget_takes_longer(robot, paper_bound):
    slow = minimum_time(robot, Q0, Q_REF, 50.0, nodes=20, substeps=2)
    assert slow.success
    # With gravity the scaling is not exactly sqrt(2), but it must be slower.
    assert slow.time > paper_bound.time * 1.2


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tau_max": 0.0}, "tau_max"),
        ({"tau_max": [100.0, 100.0, 100.0]}, "tau_max"),
        ({"q0": [0.0]}, "q0"),
        ({"q_target": [0.0, np.nan]}, "q_target"),
        ({"nodes": 1}, "nodes"),
        ({"substeps": 0}, "substeps"),
        ({"initial_time": -1.0}, "initial_time"),
    ],
)
def test_bad_input_names_the_parameter(robot, kwargs, name):
    args = {"q0": Q0, "q_target": Q_REF, "tau_max": 100.0, **kwargs}
    with pytest.raises(ParameterError) as info:
        minimum_time(robot, args.pop("q0"), args.pop("q_target"), args.pop("tau_max"), **args)
    assert info.value.name == name
