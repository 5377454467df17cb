"""The adaptive Dormand-Prince integrator against analytic solutions and scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from twolink_pin import SimulationDiverged
from twolink_pin.simulation.integrator import (
    IntegrationCounters,
    IntegratorSettings,
    integrate_interval,
)

TIGHT = IntegratorSettings(rtol=1e-11, atol=1e-12)
# Error of a tightly integrated harmonic oscillator over 10 s (100 samples).
TIGHT_ATOL = 1e-9


def add(q, dq):
    return q + dq


def test_harmonic_oscillator_matches_cosine_including_dense_output():
    w = 3.0
    t_out = np.linspace(0.0, 10.0, 1001)
    _, _, Q, V, _ = integrate_interval(
        lambda t, q, v: -(w**2) * q,
        add,
        0.0,
        np.array([1.0]),
        np.array([0.0]),
        10.0,
        t_out,
        TIGHT,
        euclidean=True,
    )
    np.testing.assert_allclose(Q[:, 0], np.cos(w * t_out), atol=TIGHT_ATOL)
    np.testing.assert_allclose(V[:, 0], -w * np.sin(w * t_out), atol=w * TIGHT_ATOL)


def test_error_follows_the_tolerance():
    w = 2.0
    t_out = np.linspace(0.0, 5.0, 501)
    errors = []
    for rtol in (1e-4, 1e-6, 1e-8):
        settings = IntegratorSettings(rtol=rtol, atol=rtol)
        _, _, Q, _, _ = integrate_interval(
            lambda t, q, v: -(w**2) * q,
            add,
            0.0,
            np.array([1.0]),
            np.array([0.0]),
            5.0,
            t_out,
            settings,
            euclidean=True,
        )
        errors.append(np.abs(Q[:, 0] - np.cos(w * t_out)).max())
    # Each 100x tighter tolerance gives at least 30x smaller error, and errors stay
    # within 100x the tolerance.
    assert errors[0] > 30 * errors[1] > 900 * errors[2], errors
    assert errors[1] < 100 * 1e-6


def test_nonlinear_pendulum_matches_scipy_dop853():
    def accel(t, q, v):
        return -9.81 * np.sin(q) - 0.3 * v + np.cos(2 * t)

    t_out = np.linspace(0.0, 8.0, 801)
    _, _, Q, V, _ = integrate_interval(
        accel, add, 0.0, np.array([2.5]), np.array([0.0]), 8.0, t_out, TIGHT, euclidean=True
    )
    ref = solve_ivp(
        lambda t, y: [y[1], accel(t, y[0], y[1])],
        (0, 8),
        [2.5, 0.0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=t_out,
    )
    np.testing.assert_allclose(Q[:, 0], ref.y[0], atol=1e-8)
    np.testing.assert_allclose(V[:, 0], ref.y[1], atol=1e-8)


def test_manifold_integration_equals_angle_integration():
    """A continuous joint stored as (cos, sin) integrates like its angle."""

    def rotate(q, dq):
        c, s = np.cos(dq[0]), np.sin(dq[0])
        return np.array([q[0] * c - q[1] * s, q[0] * s + q[1] * c])

    def accel_angle(t, q, v):
        return -4.0 * np.sin(q) - 0.2 * v

    def accel_circle(t, q, v):
        return -4.0 * np.array([q[1]]) - 0.2 * v  # sin(theta) = q[1]

    t_out = np.linspace(0.0, 6.0, 61)
    theta0 = 2.9  # close to the top: large motion, wraps around
    _, _, Qa, Va, _ = integrate_interval(
        accel_angle,
        add,
        0.0,
        np.array([theta0]),
        np.array([1.5]),
        6.0,
        t_out,
        TIGHT,
        euclidean=True,
    )
    _, _, Qc, Vc, _ = integrate_interval(
        accel_circle,
        rotate,
        0.0,
        np.array([np.cos(theta0), np.sin(theta0)]),
        np.array([1.5]),
        6.0,
        t_out,
        TIGHT,
        euclidean=False,
    )
    np.testing.assert_allclose(Qc, np.column_stack([np.cos(Qa[:, 0]), np.sin(Qa[:, 0])]), atol=1e-8)
    np.testing.assert_allclose(Vc, Va, atol=1e-8)
    np.testing.assert_allclose(np.hypot(Qc[:, 0], Qc[:, 1]), 1.0, atol=1e-12)


def test_unstable_system_is_reported():
    with pytest.raises(SimulationDiverged, match="exceeds"):
        integrate_interval(
            lambda t, q, v: 400.0 * q,
            add,
            0.0,
            np.array([1.0]),
            np.array([0.0]),
            5.0,
            np.array([5.0]),
            IntegratorSettings(bound=1e4),
            euclidean=True,
        )


def test_counters_and_fsal():
    counters = IntegrationCounters()
    integrate_interval(
        lambda t, q, v: -q,
        add,
        0.0,
        np.array([1.0]),
        np.array([0.0]),
        1.0,
        np.array([1.0]),
        IntegratorSettings(),
        counters,
        euclidean=True,
    )
    assert counters.steps > 0
    assert counters.evaluations == 1 + 6 * (counters.steps + counters.rejected)
