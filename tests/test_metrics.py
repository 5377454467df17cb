"""Step-response metrics on signals whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import ParameterError, Trajectory, settling_time, step_metrics
from twolink_pin.simulation.metrics import overshoot

# Linear interpolation of a smooth error sampled every 1 ms: crossing time to ~1e-7 s.
CROSSING_ATOL = 1e-6


def trajectory(t, q, q_ref, tau=None, v=None):
    n = len(t)
    q = np.atleast_2d(np.asarray(q, dtype=float).T).T
    nv = q.shape[1]
    return Trajectory(
        t=t, q=q, v=np.zeros((n, nv)) if v is None else v,
        tau=np.zeros((n, nv)) if tau is None else tau, v_cmd=np.zeros((n, nv)),
        q_ref=np.tile(q_ref, (n, 1)), ee=np.zeros((n, 3)),
    )  # fmt: skip


def test_settling_time_of_a_decaying_exponential():
    """e(t) = e^-t leaves the 0.05 band for the last time at t = ln 20."""
    t = np.arange(0, 10.0005, 1e-3)
    assert settling_time(t, np.exp(-t), 0.05) == pytest.approx(np.log(20.0), abs=CROSSING_ATOL)


def test_settling_time_of_a_damped_oscillation_is_the_last_exit():
    """e(t) = e^-0.5t cos(5t): the last |e| = 0.05 crossing, found by bisection."""
    t = np.arange(0, 12.0005, 1e-3)
    e = np.exp(-0.5 * t) * np.cos(5 * t)
    got = settling_time(t, e, 0.05)
    # Independent: brute force on a 1e-7 grid around the answer.
    fine = np.arange(got - 0.01, got + 0.01, 1e-7)
    outside = fine[np.abs(np.exp(-0.5 * fine) * np.cos(5 * fine)) > 0.05]
    assert got == pytest.approx(outside.max(), abs=1e-5)


def test_settling_edge_cases():
    t = np.linspace(0, 1, 11)
    assert settling_time(t, np.full(11, 0.01), 0.05) == 0.0  # never outside
    assert settling_time(t, np.full(11, 0.5), 0.05) is None  # never settles


def test_overshoot_of_second_order_step_matches_formula():
    """e'' + 2 zeta w e' + w^2 e = 0, e(0) = pi: overshoot pi exp(-pi zeta / sqrt(1 - zeta^2))."""
    zeta, w = np.sqrt(2) / 2, 3.0
    t = np.arange(0, 8, 1e-4)
    wd = w * np.sqrt(1 - zeta**2)
    e = (
        np.pi
        * np.exp(-zeta * w * t)
        * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    )
    assert overshoot(e) == pytest.approx(np.pi * np.exp(-np.pi), rel=1e-6)
    assert overshoot(-e) == pytest.approx(np.pi * np.exp(-np.pi), rel=1e-6)  # negative step
    assert overshoot(np.pi * np.exp(-t)) == 0.0  # monotone: none


def test_step_metrics_integrals_and_direction():
    t = np.linspace(0, 2, 2001)
    q = np.column_stack([1 - np.exp(-t), -2 + 2 * np.exp(-t)])  # steps +1 and -2
    tau = np.column_stack([np.ones_like(t), -3 * np.ones_like(t)])
    v = np.column_stack([np.exp(-t), -2 * np.exp(-t)])
    m = step_metrics(trajectory(t, q, [1.0, -2.0], tau=tau, v=v), torque_limits=[2.0, np.inf])
    np.testing.assert_allclose(m.tau_min, [1.0, -3.0])
    np.testing.assert_allclose(m.tau_max, [1.0, -3.0])
    np.testing.assert_allclose(m.iae, [1 - np.exp(-2), 2 * (1 - np.exp(-2))], rtol=1e-6)
    np.testing.assert_allclose(m.ise, [(1 - np.exp(-4)) / 2, 2 * (1 - np.exp(-4))], rtol=1e-6)
    np.testing.assert_allclose(m.effort, [2.0, 18.0], rtol=1e-9)
    np.testing.assert_allclose(m.max_error, [1.0, 2.0], rtol=1e-12)  # e(0)
    rms = np.sqrt((1 - np.exp(-4)) / 4)  # sqrt(mean(e^-2t)) over [0, 2]
    np.testing.assert_allclose(m.rms_error, [rms, 2 * rms], rtol=2e-3)
    np.testing.assert_allclose(m.work, [1 - np.exp(-2), 6 * (1 - np.exp(-2))], rtol=1e-6)
    assert m.overshoot == [0.0, 0.0]
    np.testing.assert_allclose(m.overshoot_pct_of_step, [0.0, 0.0])
    assert m.peak_torque_fraction == [0.5, None]


def test_zero_step_has_no_overshoot_percentage():
    t = np.linspace(0, 1, 11)
    m = step_metrics(trajectory(t, np.zeros(11), [0.0]))
    assert m.overshoot == [0.0] and m.overshoot_pct_of_step == [None]


@pytest.mark.parametrize("band", [0.0, -0.1, float("nan")])
def test_bad_band(band):
    t = np.linspace(0, 1, 11)
    with pytest.raises(ParameterError, match="settling_band"):
        step_metrics(trajectory(t, np.zeros(11), [0.0]), band=band)
