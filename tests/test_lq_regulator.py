"""LQ regulator: CARE against the closed form (36)-(37), and LQ optimality."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers import InvalidParameterError, LQRegulator, closed_form_solution, riccati_solution
from controllers.lq_regulator import A, B
from twolink_pin.studies.paper import SECTION5_LQ_GAINS, TABLE2

RICCATI_RTOL = 1e-9
# The issue quotes k1 = 12.247, k2 = 4.949 (3 decimals).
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
