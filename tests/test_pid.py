"""The PID outer loop under computed torque: tuning, the third-order response, anti-windup,
the steady-state error of a heavier plant, and the checks of its parameters."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
from twolink_pin.controllers import (
    PID,
    ComputedTorque,
    IntegralActionSettings,
    IntegralComputedTorque,
    InvalidParameterError,
    ReferenceSample,
)
from twolink_pin.controllers.pid import pid_gains

from twolink_pin.exceptions import ParameterError
from twolink_pin.models.payload import add_payload
from twolink_pin.simulation.integrator import IntegratorSettings
from twolink_pin.simulation.metrics import step_metrics
from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

#: The sampled law (1 kHz, zero-order hold, forward-Euler integral) against the
#: continuous third-order response: the held torque lags the continuous law by half a
#: period and M(q), C(q, qd) change inside it, an error proportional to the period
#: (measured 6.1e-3 rad at 1 kHz and 3.0e-3 rad at 2 kHz on the paper's maneuver).
ZOH_ATOL = 1e-2
#: Halving the period must about halve that error (first order: measured ratio 0.50).
ZOH_RATIO = 0.6
#: The steady-state error that integral action must reach on a 50 % heavier second link.
OFFSET_ATOL = 1e-4
#: A tight plant integration, so that only the sampling separates the two responses.
TIGHT = IntegratorSettings(rtol=1e-9, atol=1e-9)
#: The mismatch scenario's target (examples/scenarios/mismatch.toml).
MISMATCH_TARGET = np.array([np.pi / 4, -np.pi / 4])


@pytest.fixture(scope="module")
def arm():
    return paper_robot()


def analytic_step(kp: float, ki: float, kd: float, t: np.ndarray) -> np.ndarray:
    """``q(t)`` of ``qdd = v`` under the continuous PID from rest at Q0 towards Q_REF.

    With a constant reference ``de = -qd``, so ``Q(s) / Q_ref(s) = (kp s + ki) /
    (s^3 + kd s^2 + kp s + ki)``: the step response of that transfer function.
    """
    _, y = scipy.signal.step(([kp, ki], [1.0, kd, kp, ki]), T=t)
    return Q0[None, :] + (Q_REF - Q0)[None, :] * y[:, None]


def run(plant, controller, target=Q_REF, duration=3.0, rate=1000.0, **options):
    options = SimulationOptions(duration=duration, control_rate=rate, record_ee=False, **options)
    return simulate(plant, controller, target, Q0, options=options)


# ------------------------------------------------------------------ tuning
@pytest.mark.parametrize(("w0", "zeta", "a"), [(3.5, 1.0, 1.0), (2.0, 0.7, 0.3), (10.0, 1.2, 4.0)])
def test_gains_place_the_poles_of_the_third_order_polynomial(w0, zeta, a):
    kp, ki, kd = pid_gains(w0, zeta, a)
    wd = w0 * np.sqrt(complex(1.0 - zeta**2))
    roots = [-a * w0, -zeta * w0 + 1j * wd, -zeta * w0 - 1j * wd]
    np.testing.assert_allclose([1.0, kd, kp, ki], np.poly(roots).real, rtol=1e-12)


def test_default_tuning_is_a_triple_pole_at_w0():
    pid = PID.from_natural_frequency(3.5)
    np.testing.assert_allclose(np.roots([1.0, pid.kd, pid.kp, pid.ki]), [-3.5] * 3, rtol=1e-4)
    assert pid.label == "PID (w0 = 3.5, ζ = 1, a = 1)"
    assert PID(12.0, 3.0, 7.0).label == "PID (kp = 12, ki = 3, kd = 7)"


# ------------------------------------------------------------------ the closed loop
def test_step_response_matches_the_third_order_analytic_response(arm):
    pid = PID.from_natural_frequency(3.5)
    kp, ki, kd = (float(g[0]) for g in pid.gains(2))
    deviation = {}
    for rate in (1000.0, 2000.0):
        traj = run(arm, IntegralComputedTorque(arm, pid), rate=rate, integrator=TIGHT)
        expected = analytic_step(kp, ki, kd, traj.t)
        deviation[rate] = np.abs(traj.q - expected).max()
    np.testing.assert_allclose(traj.q, expected, rtol=0, atol=ZOH_ATOL / 2)
    assert deviation[1000.0] <= ZOH_ATOL
    assert deviation[2000.0] <= ZOH_RATIO * deviation[1000.0]


def test_the_integral_is_the_forward_euler_sum_of_the_sampled_errors(arm):
    controller = IntegralComputedTorque(arm, PID.from_natural_frequency(3.5))
    traj = run(arm, controller, duration=0.5)
    # Samples at the control instants 0, 1, ..., 500 ms; the last period is not integrated yet.
    expected = 1e-3 * traj.error[:-2].sum(axis=0)
    np.testing.assert_allclose(controller.integral, expected, rtol=1e-12, atol=1e-15)


def test_a_second_run_starts_from_a_zero_integral(arm):
    controller = IntegralComputedTorque(arm, PID.from_natural_frequency(3.5))
    first = run(arm, controller, duration=0.3)
    second = run(arm, controller, duration=0.3)
    np.testing.assert_array_equal(first.q, second.q)


def test_heavier_plant_reaches_the_target(arm):
    """The second link 50 % heavier (README: PD-type laws stop (-0.2010, +0.3453) rad short)."""
    heavy = add_payload(arm, 0.5)
    controller = IntegralComputedTorque(arm, PID.from_natural_frequency(3.5))
    traj = run(heavy, controller, target=MISMATCH_TARGET, duration=10.0)
    np.testing.assert_allclose(traj.error[-1], 0.0, atol=OFFSET_ATOL)
    pd = ComputedTorque(arm, PID(12.25, 0.0, 7.0))  # the integral never advances: a PD law
    short = run(heavy, pd, target=MISMATCH_TARGET, duration=10.0, rate=200.0)
    assert np.abs(short.error[-1]).min() > 0.1


# ------------------------------------------------------------------ anti-windup
def _overshoot(arm, settings, limits):
    controller = IntegralComputedTorque(arm, PID.from_natural_frequency(3.5), settings)
    traj = run(arm, controller, duration=3.0, torque_limits=limits)
    return max(step_metrics(traj).overshoot), controller.stats


def test_anti_windup_removes_the_overshoot_of_a_saturated_integral(arm):
    """Paper maneuver under 100 N m: the integral must not charge while the torque is clipped."""
    free, _ = _overshoot(arm, IntegralActionSettings(), None)
    windup, stats_none = _overshoot(arm, IntegralActionSettings(100.0, "none"), 100.0)
    clamped, stats = _overshoot(arm, IntegralActionSettings(100.0, "clamping"), 100.0)
    assert stats_none.clipped > 100 and stats_none.held == 0
    assert stats.held == stats.clipped > 100
    # measured: 1.10 rad without anti-windup, 0.50 with it, 0.78 unsaturated
    assert windup > free + 0.2
    assert clamped < free


def test_integral_band_integrates_only_near_the_target(arm):
    """With no disturbance the integral ends at 0, so ``int e dt = 0``: a step from rest
    overshoots (0.78 rad here); integrating only within 0.1 rad removes most of it."""
    free, _ = _overshoot(arm, IntegralActionSettings(), None)
    banded, _ = _overshoot(arm, IntegralActionSettings(integral_band=0.1), None)
    assert free > 0.5
    assert banded < 0.05


def test_clipped_step_reports_the_acceleration_of_the_clipped_torque(arm):
    controller = IntegralComputedTorque(
        arm, PID.from_natural_frequency(3.5), IntegralActionSettings(tau_max=100.0)
    )
    out = controller.compute(0.0, Q0, np.zeros(2), ReferenceSample(Q_REF, np.zeros(2), np.zeros(2)))
    assert np.abs(out.tau).max() == 100.0
    np.testing.assert_allclose(arm.inverse_dynamics(Q0, np.zeros(2), out.v_cmd), out.tau, atol=1e-9)


# ------------------------------------------------------------------ checks
def test_a_law_with_state_cannot_run_continuously(arm):
    controller = IntegralComputedTorque(arm, PID.from_natural_frequency(3.5))
    assert not controller.stateless
    with pytest.raises(ParameterError, match="control rate"):
        simulate(arm, controller, Q_REF, Q0, options=SimulationOptions(duration=0.1))


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: PID(-1.0, 1.0, 1.0), "kp"),
        (lambda: PID(1.0, -1.0, 1.0), "ki"),
        (lambda: PID(1.0, 1.0, 0.0), "kd"),
        (lambda: PID.from_natural_frequency(3.5, 1.0, 0.0), "a"),
        (lambda: PID.from_natural_frequency(0.0), "w0"),
        (lambda: IntegralActionSettings(anti_windup="back"), "anti_windup"),
        (lambda: IntegralActionSettings(dt=0.0), "dt"),
        (lambda: IntegralActionSettings(tau_max=-1.0), "tau_max"),
        (lambda: IntegralActionSettings(tau_max=True), "tau_max"),
        (lambda: IntegralActionSettings(integral_band=0.0), "integral_band"),
    ],
)
def test_invalid_parameters_are_refused_by_name(make, name):
    with pytest.raises(InvalidParameterError) as info:
        make()
    assert info.value.name == name


def test_per_joint_limits_of_the_wrong_size_are_refused(arm):
    with pytest.raises(InvalidParameterError, match="tau_max"):
        IntegralComputedTorque(
            arm, PID.from_natural_frequency(3.5), IntegralActionSettings(tau_max=(1.0, 2.0, 3.0))
        )


def test_describe_reports_gains_and_settings(arm):
    controller = IntegralComputedTorque(
        arm, PID.from_natural_frequency(3.5), IntegralActionSettings(tau_max=100.0)
    )
    described = controller.describe()
    assert described["name"] == "PID"
    assert described["ki"] == pytest.approx(3.5**3)
    assert described["tau_max"] == [100.0]
    assert described["anti_windup"] == "clamping"
    assert controller.label == "PID (w0 = 3.5, ζ = 1, a = 1)"
