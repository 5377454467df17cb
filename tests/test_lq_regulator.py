"""LQ regulator: CARE against the closed form (36)-(37), and LQ optimality."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from twolink_pin.controllers import (
    InvalidParameterError,
    LQRegulator,
    closed_form_solution,
    riccati_solution,
)
from twolink_pin.controllers.lq_regulator import A, B

from twolink_pin.studies.paper import SECTION5_LQ_GAINS, TABLE2

RICCATI_RTOL = 1e-9
# The paper's gains for R = 1/150: k1 = 12.247, k2 = 4.949 (3 decimals).
GAIN_ATOL = 5e-4


@pytest.mark.parametrize("R", [row.R for row in TABLE2] + [3.7, 1e-4])
def test_care_equals_closed_form_36(R):
    np.testing.assert_allclose(riccati_solution(R), closed_form_solution(R), rtol=RICCATI_RTOL)


@pytest.mark.parametrize("R", [1.0, 1 / 150, 0.02])
def test_closed_form_solves_eq35(R):
    P = closed_form_solution(R)
    residual = P @ A + A.T @ P - P @ B @ B.T @ P / R + np.diag([1.0, 0.0])
    np.testing.assert_allclose(residual, 0.0, atol=1e-12)


def test_gains_for_r_1_150():
    lq = LQRegulator(1 / 150)
    np.testing.assert_allclose([lq.k1, lq.k2], [12.247, 4.949], atol=GAIN_ATOL)
    # Section 5 prints 12.24 and 4.94: truncated, not rounded.
    np.testing.assert_allclose([lq.k1, lq.k2], SECTION5_LQ_GAINS, atol=1e-2)
    np.testing.assert_allclose(LQRegulator.closed_form_gains(1 / 150), [lq.k1, lq.k2], rtol=1e-9)


@pytest.mark.parametrize("R", [1.0, 1 / 100, 1 / 200])
def test_damping_is_sqrt2_over_2_whatever_r(R):
    np.testing.assert_allclose(LQRegulator(R).damping, np.sqrt(2) / 2, rtol=1e-9)


def test_general_q_uses_care_and_is_optimal():
    """With Q = [[4, 1], [1, 2]], R = 0.5 the cost of the LQ gain beats perturbed gains,
    and equals z0^T P z0."""
    Q, R = np.array([[4.0, 1.0], [1.0, 2.0]]), 0.5
    lq = LQRegulator(R, Q)
    K = np.array([float(lq.k1), float(lq.k2)])
    z0 = np.array([1.0, -0.3])

    def cost(k):
        def rhs(t, y):
            z = y[:2]
            u = -k @ z  # v* = -K z
            return [z[1], u, z @ Q @ z + R * u * u]

        return solve_ivp(rhs, (0, 60), [*z0, 0.0], rtol=1e-10, atol=1e-12).y[2, -1]

    best = cost(K)
    np.testing.assert_allclose(best, z0 @ lq.P[0] @ z0, rtol=1e-6)
    for dk in ([0.2, 0.0], [0.0, 0.2], [-0.2, 0.1]):
        assert cost(K + np.array(dk)) > best


def test_per_joint_weights():
    lq = LQRegulator([1.0, 1 / 100])
    k1, k2 = lq.gains(2)
    np.testing.assert_allclose(k1, [1.0, 10.0], rtol=1e-9)
    np.testing.assert_allclose(k2, [np.sqrt(2), np.sqrt(2) * 10**0.5], rtol=1e-9)


@pytest.mark.parametrize("R", [0.0, -1.0, float("nan")])
def test_bad_r(R):
    with pytest.raises(InvalidParameterError, match="R"):
        LQRegulator(R)


@pytest.mark.parametrize(
    "Q", [np.diag([0.0, 1.0]), np.diag([1.0, -1.0]), [[1.0, 2.0], [0.0, 1.0]], np.eye(3)]
)
def test_bad_q(Q):
    with pytest.raises(InvalidParameterError, match="Q"):
        LQRegulator(1.0, Q)


# Over the whole accepted range of R, the scaled CARE solve meets Eq. (36) to rounding.
SCALED_CARE_RTOL = 1e-12


@pytest.mark.parametrize("R", [1e-16, 1e-12, 1e-8, 1e8, 1e12, 1e16])
def test_care_is_accurate_over_the_whole_range_of_r(R):
    """Unscaled, scipy's solver returns P = 0 at R = 1e-16 and is 8 % off at 1e16."""
    np.testing.assert_allclose(riccati_solution(R), closed_form_solution(R), rtol=SCALED_CARE_RTOL)
    lq = LQRegulator(R)
    np.testing.assert_allclose([lq.k1, lq.k2], LQRegulator.closed_form_gains(R), rtol=1e-12)


@pytest.mark.parametrize("R", [1e-300, 1e-17, 1e17, 1e300])
def test_r_outside_its_range_is_named_without_warnings(R):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidParameterError, match=r"^R = .*\[1e-16, 1e\+16\] \[s\^4\]"):
            LQRegulator(R)


def test_a_general_q_whose_gains_leave_the_range_names_r_and_q():
    """k1 = sqrt(Q[0, 0] / R) for Q = diag(q, 0): 3.2e8, above the largest gain 1e8."""
    with pytest.raises(InvalidParameterError, match=r"^R, Q = .*k1 = 3.162e\+08"):
        LQRegulator(1e-15, np.diag([100.0, 0.0]))


@pytest.mark.parametrize(
    ("R", "label"),
    [(1 / 150, "LQ (R = 1/150)"), (1.0, "LQ (R = 1)"), (0.3, "LQ (R = 0.3)"),
     ([1.0, 1 / 100], "LQ (R = [1, 1/100])")],
)  # fmt: skip
def test_label_names_the_weight(R, label):
    assert LQRegulator(R).label == label
