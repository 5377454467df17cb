"""The minimum-time maneuver: at rest at the target, within the limits, consistent with scipy;
several starts, the best local optimum kept with the spread; no start converging reported."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from twolink_pin.exceptions import ParameterError
from twolink_pin.studies.min_time import MAX_ITER, SEARCH_NODES, minimum_time
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

#: Final state of the optimal torques integrated by scipy (DOP853 at 1e-11)
#: against the target: the RK4 discretization (4 steps per interval) is the residue.
FINAL_Q_ATOL = 1e-4  # rad
FINAL_V_ATOL = 1e-3  # rad/s
#: A maneuver with two local optima (40 x 4 from the quintic guess over T0: 0.51713 s;
#: over 0.7 T0: 0.51577 s): q0, q_target [rad], limits [N m], gravity 10.
TWO_OPTIMA = ((1.18946, 0.70502), (-0.43556, -0.66874), (72.73, 81.68))


@pytest.fixture(scope="module")
def robot():
    return paper_robot()


@pytest.fixture(scope="module")
def paper_bound(robot):
    return minimum_time(robot, Q0, Q_REF, 100.0, nodes=30, substeps=4, cache=False)


def replay_with_scipy(robot, res, q0):
    """The held torques integrated by scipy (DOP853 at 1e-11) on the Pinocchio model."""
    x = np.concatenate([q0, np.zeros(2)])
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
    return x


def test_paper_maneuver_on_the_default_grid(robot):
    """200 x 1 (refined from the best of the starts on 40 x 1): 0.435845 s, within 1.2e-5 s
    of 400 x 1 and 800 x 1 (0.435834 s); 40 x 4 gave 0.436253 s."""
    res = minimum_time(robot, Q0, Q_REF, 100.0, cache=False)
    assert res.success and (res.nodes, res.substeps) == (200, 1)
    assert res.time == pytest.approx(0.435845, abs=2e-6)
    search = res.search
    assert len(search) == 4 and all(s.success and s.nodes == SEARCH_NODES for s in search)
    assert res.starts[-1].label.startswith("refined from")
    assert res.spread is not None and 0.0 <= res.spread < 1e-4
    assert res.time <= min(s.time for s in search)  # the finer grid can only do better here
    x = replay_with_scipy(robot, res, Q0)
    np.testing.assert_allclose(x[:2], Q_REF, atol=1e-5)
    np.testing.assert_allclose(x[2:], 0.0, atol=1e-4)


def test_the_best_of_several_starts_is_kept_with_the_spread(robot):
    """One start reaches 0.5171 s; others a shorter maneuver, refined to 0.51545 s."""
    q0, q1, limits = TWO_OPTIMA
    res = minimum_time(robot, q0, q1, limits, cache=False)
    assert res.success
    times = sorted(s.time for s in res.search if s.success)
    assert times[0] == pytest.approx(0.51578, abs=1e-4)
    assert times[-1] == pytest.approx(0.51713, abs=1e-4)
    assert res.spread == pytest.approx(times[-1] - times[0])
    assert res.time == pytest.approx(0.515448, abs=2e-6)
    x = replay_with_scipy(robot, res, np.asarray(q0))
    np.testing.assert_allclose(x[:2], q1, atol=1e-5)
    np.testing.assert_allclose(x[2:], 0.0, atol=1e-4)
    assert np.all(np.abs(res.tau) <= np.asarray(limits) + 1e-9)


def test_no_start_converging_is_reported_not_raised(robot):
    """1 N m cannot hold the arm against gravity: every start fails within the iteration cap."""
    res = minimum_time(robot, Q0, Q_REF, 1.0, nodes=10, cache=False)
    assert not res.success
    assert len(res.starts) == 4 and not any(s.success for s in res.starts)
    assert all(s.iterations <= MAX_ITER for s in res.starts)
    assert res.spread is None


def test_paper_maneuver_minimum_time(paper_bound, robot):
    res = paper_bound
    assert res.success, res.status
    # Multiple shooting gives about 0.44 s; this coarse discretization gives 0.4364 s.
    assert 0.42 <= res.time <= 0.45
    np.testing.assert_allclose(res.q[0], Q0, atol=1e-9)
    np.testing.assert_allclose(res.q[-1], Q_REF, atol=1e-8)
    np.testing.assert_allclose(res.v[-1], 0.0, atol=1e-8)
    assert np.abs(res.tau).max() <= 100.0 + 1e-9
    # Time-optimal: some joint is at its limit on (nearly) every interval (bang-bang).
    assert res.saturation >= 0.9
    # Cross-check on the Pinocchio model: integrate the held torques with scipy.
    x = replay_with_scipy(robot, res, Q0)
    np.testing.assert_allclose(x[:2], Q_REF, atol=FINAL_Q_ATOL)
    np.testing.assert_allclose(x[2:], 0.0, atol=FINAL_V_ATOL)


def test_a_smaller_budget_takes_longer(robot, paper_bound):
    slow = minimum_time(robot, Q0, Q_REF, 50.0, nodes=20, substeps=2, cache=False)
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
        ({"max_iter": 0}, "max_iter"),
    ],
)
def test_bad_input_names_the_parameter(robot, kwargs, name):
    args = {"q0": Q0, "q_target": Q_REF, "tau_max": 100.0, **kwargs}
    with pytest.raises(ParameterError) as info:
        minimum_time(robot, args.pop("q0"), args.pop("q_target"), args.pop("tau_max"), **args)
    assert info.value.name == name
