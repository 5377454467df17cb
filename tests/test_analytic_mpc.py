"""Analytic MPC: gains (Eq. 16), tuning (Eqs. 22-26) and the cost it minimizes (Eq. 14)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from twolink_pin.controllers import (
    MIN_DAMPING,
    AnalyticMPC,
    InvalidParameterError,
    mpc_gains,
    mpc_tuning,
)

from twolink_pin.studies.paper import SECTION5_MPC_GAINS, TABLE1

# Table 1 prints h and rho to 4 decimals.
TABLE_ATOL = 5e-5
# Section 5 prints k1, k2 to 2 decimals.
GAIN_ATOL = 5e-3


@pytest.mark.parametrize("row", TABLE1, ids=lambda r: f"w0={r.w0:g}")
def test_tuning_reproduces_table1(row):
    h, rho = mpc_tuning(zeta=0.9, w0=row.w0)
    np.testing.assert_allclose(h, row.h, atol=TABLE_ATOL)
    np.testing.assert_allclose(rho, row.rho, atol=TABLE_ATOL)


def test_section5_gains():
    mpc = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    np.testing.assert_allclose([mpc.k1, mpc.k2], SECTION5_MPC_GAINS, atol=GAIN_ATOL)
    np.testing.assert_allclose(mpc.h, 0.1961, atol=TABLE_ATOL)
    np.testing.assert_allclose(mpc.rho, 0.0312, atol=TABLE_ATOL)


@pytest.mark.parametrize("zeta,w0", [(0.75, 1.0), (0.9, 3.5), (1.3, 7.0), (2.0, 0.2)])
def test_tuned_gains_give_the_requested_poles(zeta, w0):
    """Eqs. (19)-(21): k1 = w0^2 and k2 = 2 zeta w0."""
    mpc = AnalyticMPC.from_damping(zeta=zeta, w0=w0)
    np.testing.assert_allclose(mpc.k1, w0**2, rtol=1e-12)
    np.testing.assert_allclose(mpc.k2, 2 * zeta * w0, rtol=1e-12)
    np.testing.assert_allclose(mpc.damping, zeta, rtol=1e-12)


@pytest.mark.parametrize("h,rho", [(0.2, 0.03), (0.7, 0.4), (0.05, 1.0)])
def test_gains_minimize_the_one_step_cost(h, rho):
    """v = k1 e - k2 qd minimizes J(v) = e(t+h)^2 + rho qd(t+h)^2 with the model of Eq. (13)."""
    k1, k2 = mpc_gains(h, rho)
    for q, qd, qref in [(0.3, -1.2, 1.0), (-2.0, 0.4, 0.5)]:

        def cost(v, q=q, qd=qd, qref=qref):
            qd_h = qd + v * h
            q_h = q + qd * h + 0.5 * v * h**2
            return (qref - q_h) ** 2 + rho * qd_h**2

        best = minimize_scalar(cost, bracket=(-100, 100), tol=1e-12).x
        np.testing.assert_allclose(k1 * (qref - q) - k2 * qd, best, rtol=1e-6, atol=1e-8)


def test_per_joint_tuning():
    mpc = AnalyticMPC.from_damping(zeta=[0.9, 1.2], w0=[3.5, 2.0])
    k1, k2 = mpc.gains(2)
    np.testing.assert_allclose(k1, [12.25, 4.0], rtol=1e-12)
    np.testing.assert_allclose(k2, [6.3, 4.8], rtol=1e-12)


def test_law_is_eq15():
    mpc = AnalyticMPC(0.1961, 0.0312)
    e, qd = np.array([0.5, -0.25]), np.array([1.0, 2.0])
    v = mpc.synthetic_control(e, -qd, np.zeros(2))
    np.testing.assert_allclose(v, mpc.k1 * e - mpc.k2 * qd, rtol=1e-15)


@pytest.mark.parametrize("zeta", [0.5, MIN_DAMPING, 0.0, -1.0])
def test_damping_too_small_is_rejected(zeta):
    with pytest.raises(InvalidParameterError, match="zeta"):
        AnalyticMPC.from_damping(zeta=zeta, w0=3.5)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"h": 0.0, "rho": 0.1}, "h"),
        ({"h": -0.1, "rho": 0.1}, "h"),
        ({"h": 0.1, "rho": 0.0}, "rho"),
        ({"h": 0.1, "rho": float("nan")}, "rho"),
    ],
)
def test_bad_horizon_or_weight(kwargs, name):
    with pytest.raises(InvalidParameterError, match=name):
        AnalyticMPC(**kwargs)


@pytest.mark.parametrize("w0", [0.0, -3.5, float("inf")])
def test_bad_natural_frequency(w0):
    with pytest.raises(InvalidParameterError, match="w0"):
        AnalyticMPC.from_damping(zeta=0.9, w0=w0)


@pytest.mark.parametrize("zeta", [0.75, 0.9, 3.0, 1e2, 1e4])
def test_tuning_root_and_gains_stay_exact_for_large_damping(zeta):
    """lambda = w0 h solves lambda^2 - 4 zeta lambda + 2 = 0 (Eqs. 24-26) to rounding,
    and the MPC gains are w0^2 and 2 zeta w0 (Eq. 21), also where the textbook form
    2 zeta - sqrt(4 zeta^2 - 2) loses every digit to cancellation."""
    w0 = 1.0
    h, rho = mpc_tuning(zeta=zeta, w0=w0)
    lam = float(h * w0)
    np.testing.assert_allclose(lam**2 - 4 * zeta * lam + 2.0, 0.0, atol=1e-12 * 4 * zeta * lam)
    mpc = AnalyticMPC.from_damping(zeta=zeta, w0=w0)
    np.testing.assert_allclose([mpc.k1, mpc.k2], [w0**2, 2 * zeta * w0], rtol=1e-10)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"zeta": 0.9, "w0": 1e300}, "w0"),
        ({"zeta": 0.9, "w0": 1e-300}, "w0"),
        ({"zeta": 1e200, "w0": 3.5}, "zeta"),
        ({"zeta": 100.0, "w0": 1e3}, "zeta, w0"),
    ],
)
def test_out_of_range_tunings_are_named_without_warnings(kwargs, name):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidParameterError) as caught:
            AnalyticMPC.from_damping(**kwargs)
    assert caught.value.name == name


@pytest.mark.parametrize(
    ("h", "rho", "name"),
    [(1e200, 1e200, "h"), (0.1, 1e200, "rho"), (1e-300, 1e-300, "h"), (1e-5, 1e-12, "h, rho")],
)
def test_out_of_range_horizons_are_named_without_warnings(h, rho, name):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidParameterError) as caught:
            AnalyticMPC(h, rho)
    assert caught.value.name == name


def test_labels_name_the_tuning():
    assert AnalyticMPC.from_damping(zeta=0.9, w0=3.5).label == "MPC (w0 = 3.5, \u03b6 = 0.9)"
    assert AnalyticMPC(0.1961, 0.0312).label == "MPC (h = 0.1961, \u03c1 = 0.0312)"
    assert (
        AnalyticMPC.from_damping(zeta=0.9, w0=[3.5, 2.0]).label
        == "MPC (w0 = [3.5, 2], \u03b6 = 0.9)"
    )
