"""Every entry of Tables 1 and 2 against the paper, and against closed forms.

Our runs are accurate (rtol = atol = 1e-6; a second integrator agrees to 1e-5,
see test_simulator.py), so the tolerances below measure the *paper's*
deviations. Each is the smallest round number that every entry of its column
meets, and the reason is written beside it.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from twolink_pin.paper import TABLE1, TABLE2, reproduce_table1, reproduce_table2

# max tau1 is the torque at t = 0, 2 pi k1 + 20 N m (Table 1: 26.28 = 2 pi + 20).
# Three rows agree to 0.01; w0 = 4 prints 120.49 against the exact 120.53.
TAU1_MAX_ATOL = 0.05
# min tau1 is reached during the motion; the paper's values are up to 0.8 %
# smaller in magnitude (R = 1/200: -49.19 against -49.59), likely its integration.
TAU1_MIN_RTOL = 0.01
# tau2: the paper's extremes deviate by up to 3.7 % (R = 1/150: max 21.48
# against 22.27, which DOP853, RK4 at 1 kHz and our integrator all give to 0.01).
TAU2_RTOL = 0.04
# Settling times: within 0.015 s (w0 = 3.5 is printed "1.4" for 1.3855 s).
SETTLING_ATOL = 0.015
# Overshoot [rad] = D / 100. MPC rows print "0.5" for 0.0048 (rounding: 0.0005);
# LQ rows print 13.56 for pi e^-pi = 0.13576 (the paper is 1.6e-4 low).
OVERSHOOT_ATOL = 3e-4


@pytest.fixture(scope="module")
def rows():
    return reproduce_table1() + reproduce_table2()


def _ids():
    return [f"MPC w0={r.w0:g}" for r in TABLE1] + [f"LQ R={r.R_label}" for r in TABLE2]


@pytest.mark.parametrize("i", range(8), ids=_ids())
def test_torque_maxima(rows, i):
    ours, paper = rows[i].metrics, rows[i].paper
    np.testing.assert_allclose(ours.tau_max[0], paper.tau_max[0], atol=TAU1_MAX_ATOL)
    np.testing.assert_allclose(ours.tau_max[1], paper.tau_max[1], rtol=TAU2_RTOL)


@pytest.mark.parametrize("i", range(8), ids=_ids())
def test_torque_minima(rows, i):
    ours, paper = rows[i].metrics, rows[i].paper
    np.testing.assert_allclose(ours.tau_min[0], paper.tau_min[0], rtol=TAU1_MIN_RTOL)
    np.testing.assert_allclose(ours.tau_min[1], paper.tau_min[1], rtol=TAU2_RTOL)


@pytest.mark.parametrize("i", range(8), ids=_ids())
def test_settling_times(rows, i):
    np.testing.assert_allclose(
        rows[i].metrics.settling_time, rows[i].paper.settling_time, atol=SETTLING_ATOL
    )


@pytest.mark.parametrize("i", range(8), ids=_ids())
def test_overshoots(rows, i):
    np.testing.assert_allclose(
        rows[i].metrics.overshoot, rows[i].paper.overshoot, atol=OVERSHOOT_ATOL
    )


# ------------------------------------------------------ against closed forms
# Our integration tolerance (rtol = atol = 1e-6) bounds these differences.
@pytest.mark.parametrize("i", range(8), ids=_ids())
def test_peak_torque_is_the_closed_form_torque_at_t0(rows, i):
    """At t = 0: tau1 = M11 v1 + M12 v2 + G1 = 3 k1 pi - k1 pi + 20 = 2 pi k1 + 20."""
    k1 = rows[i].parameters["k1"]
    np.testing.assert_allclose(rows[i].metrics.tau_max[0], 2 * np.pi * k1 + 20.0, atol=1e-9)


@pytest.mark.parametrize("i", range(8), ids=_ids())
def test_overshoot_and_settling_follow_the_second_order_error(rows, i):
    """e'' + k2 e' + k1 e = 0, e(0) = pi: overshoot pi exp(-pi zeta/sqrt(1-zeta^2)), and the
    last crossing of |e| = 0.05 found by root finding."""
    k1, k2 = rows[i].parameters["k1"], rows[i].parameters["k2"]
    zeta, w = k2 / (2 * np.sqrt(k1)), np.sqrt(k1)
    wd = w * np.sqrt(1 - zeta**2)

    def e(t):
        return (
            np.pi
            * np.exp(-zeta * w * t)
            * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
        )

    np.testing.assert_allclose(
        rows[i].metrics.overshoot, np.pi * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2)), atol=1e-6
    )
    t = np.linspace(0, 10, 100001)
    outside = np.nonzero(np.abs(e(t)) > 0.05)[0][-1]
    crossing = brentq(lambda s: abs(e(s)) - 0.05, t[outside], t[outside + 1])
    np.testing.assert_allclose(rows[i].metrics.settling_time, crossing, atol=1e-5)


def test_gains_are_printed_in_the_table_json(rows):
    doc = rows[2].as_dict()
    assert doc["w0"] == 3.5 and doc["paper"]["h"] == 0.1961
    np.testing.assert_allclose([doc["k1"], doc["k2"]], [12.25, 6.3], rtol=1e-12)
    assert set(doc) >= {
        "w0",
        "h",
        "rho",
        "k1",
        "k2",
        "tau_min",
        "tau_max",
        "settling_time",
        "overshoot",
        "paper",
    }
    lq = rows[6].as_dict()
    assert set(lq) >= {"R", "k1", "k2", "tau_min", "tau_max", "settling_time", "overshoot", "paper"}
