"""LQ with integral action: gains against scipy's CARE and the closed forms, the paper's LQ
at a zero integral weight, the third-order response and the heavier plant."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from twolink_pin.controllers import (
    LQI,
    IntegralComputedTorque,
    InvalidParameterError,
    LQRegulator,
    lqi_gains,
)
from twolink_pin.controllers.lqi import A_AUG, B_AUG, augmented_weight, lqi_riccati_solution

from twolink_pin.models.payload import add_payload
from twolink_pin.simulation.integrator import IntegratorSettings
from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

#: Scaled against unscaled CARE where the unscaled one is well conditioned.
CARE_RTOL = 1e-9
#: The zero-weight case is the paper's LQ computed the same way (closed form, Eq. 36-37).
LQ_RTOL = 1e-12
#: The sampled law against the continuous third-order response (see test_pid.ZOH_ATOL:
#: measured 6.2e-3 rad at 1 kHz).
ZOH_ATOL = 1e-2
OFFSET_ATOL = 1e-4
TIGHT = IntegratorSettings(rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("R", [1e-4, 1.0 / 150.0, 1.0, 1e4])
@pytest.mark.parametrize("qi", [1e-3, 1.0, 12.25, 1e3])
def test_gains_match_scipy_on_the_augmented_system(R, qi):
    P = scipy.linalg.solve_continuous_are(A_AUG, B_AUG, augmented_weight(qi), np.array([[R]]))
    expected = (B_AUG.T @ P)[0] / R
    np.testing.assert_allclose(lqi_gains(R, qi), expected, rtol=CARE_RTOL)
    np.testing.assert_allclose(lqi_riccati_solution(R, qi), P, rtol=CARE_RTOL, atol=1e-14)


@pytest.mark.parametrize(("R", "qi"), [(1e-16, 1.0), (1.0 / 150.0, 12.25), (1e16, 1e-3)])
def test_riccati_residual_vanishes_over_the_whole_range(R, qi):
    P = lqi_riccati_solution(R, qi)
    Q = augmented_weight(qi)
    residual = P @ A_AUG + A_AUG.T @ P - P @ B_AUG @ B_AUG.T @ P / R + Q
    scale = max(np.abs(Q).max(), np.abs(P @ B_AUG @ B_AUG.T @ P / R).max())
    assert np.abs(residual).max() <= 1e-12 * scale
    assert np.all(np.real(np.linalg.eigvals(A_AUG - B_AUG @ B_AUG.T @ P / R)) < 0)


@pytest.mark.parametrize(("R", "qi"), [(1.0 / 150.0, 12.25), (1.0, 1.0), (2.0, 0.3)])
def test_integral_gain_is_the_square_root_of_the_weight_ratio(R, qi):
    """The (1, 1) entry of the CARE gives (P B)_1^2 / R = qi, so k_i = sqrt(qi / R)."""
    ki, _, _ = lqi_gains(R, qi)
    assert ki == pytest.approx(np.sqrt(qi / R), rel=1e-12)


@pytest.mark.parametrize("R", [1.0, 1.0 / 100.0, 1.0 / 150.0, 1.0 / 200.0])
def test_zero_integral_weight_is_the_papers_lq(R):
    lqi = LQI(R, qi=0.0)
    k1, k2 = LQRegulator.closed_form_gains(R)
    np.testing.assert_allclose([lqi.kp, lqi.kd], [k1, k2], rtol=LQ_RTOL)
    assert lqi.ki == 0.0
    assert lqi.label == LQRegulator(R).label.replace("LQ (", "LQI (").replace(")", ", qi = 0)")


def test_gains_tend_to_the_papers_lq_as_the_integral_weight_vanishes():
    k1, k2 = LQRegulator.closed_form_gains(1.0 / 150.0)
    previous = np.inf
    for qi in (1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
        ki, kp, kd = lqi_gains(1.0 / 150.0, qi)
        distance = abs(kp - k1) / k1 + abs(kd - k2) / k2 + ki
        assert distance < previous
        previous = distance
    assert previous < 1e-4  # k_i = sqrt(qi / R) = 1.2e-5 at qi = 1e-12


def test_the_care_has_no_stabilizing_solution_without_an_integral_weight():
    with pytest.raises(InvalidParameterError, match="qi"):
        lqi_riccati_solution(1.0, 0.0)


def test_default_integral_weight_scales_the_poles_with_the_lq_frequency():
    """qi = R^-1/2: the poles at R are R^-1/4 times those at R = 1 (the module docstring)."""

    def poles(lqi: LQI) -> np.ndarray:
        return np.sort_complex(np.roots([1.0, lqi.kd, lqi.kp, lqi.ki]))

    w = (1.0 / 150.0) ** -0.25
    np.testing.assert_allclose(poles(LQI(1.0 / 150.0)), w * poles(LQI(1.0)), rtol=1e-9)
    np.testing.assert_allclose(
        poles(LQI(1.0)), np.sort_complex([-0.826, -0.659 + 0.881j, -0.659 - 0.881j]), atol=1e-3
    )
    assert LQI(1.0 / 150.0).label == "LQI (R = 1/150)"


def test_per_joint_weights():
    lqi = LQI((1.0, 1.0 / 150.0), qi=(1.0, 0.0))
    np.testing.assert_allclose(lqi.ki, [1.0, 0.0], rtol=1e-12)
    np.testing.assert_allclose(lqi.kp[1], 150.0**0.5, rtol=LQ_RTOL)


@pytest.mark.parametrize(("R", "qi"), [(0.0, 1.0), (1.0, -1.0), (1e17, 1.0), (1.0, np.nan)])
def test_invalid_weights_are_refused(R, qi):
    with pytest.raises(InvalidParameterError):
        LQI(R, qi)


# ------------------------------------------------------------------ the closed loop
@pytest.fixture(scope="module")
def arm():
    return paper_robot()


def test_step_response_matches_the_third_order_analytic_response(arm):
    lqi = LQI(1.0 / 150.0)
    options = SimulationOptions(
        duration=3.0, control_rate=1000.0, record_ee=False, integrator=TIGHT
    )
    traj = simulate(arm, IntegralComputedTorque(arm, lqi), Q_REF, Q0, options=options)
    kp, ki, kd = float(lqi.kp), float(lqi.ki), float(lqi.kd)
    _, y = scipy.signal.step(([kp, ki], [1.0, kd, kp, ki]), T=traj.t)
    expected = Q0[None, :] + (Q_REF - Q0)[None, :] * y[:, None]
    np.testing.assert_allclose(traj.q, expected, rtol=0, atol=ZOH_ATOL)


def test_heavier_plant_reaches_the_target(arm):
    heavy = add_payload(arm, 0.5)
    options = SimulationOptions(duration=10.0, control_rate=1000.0, record_ee=False)
    target = np.array([np.pi / 4, -np.pi / 4])
    controller = IntegralComputedTorque(arm, LQI(1.0 / 150.0))
    traj = simulate(heavy, controller, target, Q0, options=options)
    np.testing.assert_allclose(traj.error[-1], 0.0, atol=OFFSET_ATOL)
