"""The lock-step batch engine against a loop of ``simulate()`` and against analytic responses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from twolink_pin.controllers import (
    PD,
    AnalyticMPC,
    ComputedTorque,
    LQRegulator,
    OuterLoop,
    QuinticReference,
)

from twolink_pin import (
    IntegrationCounters,
    IntegratorSettings,
    ParameterError,
    SimulationDiverged,
    SimulationOptions,
    load_robot,
    load_two_link,
    simulate,
    step_metrics,
)
from twolink_pin.simulation.batch import (
    STATUS_DIVERGED,
    STATUS_OK,
    batch_incompatibility,
    batch_key,
    can_batch,
    simulate_batch,
    stack_gains,
)
from twolink_pin.simulation.plant import Friction, MeasurementNoise, Plant

# Matched tight tolerances for both engines; rows must equal single runs' metrics to 1e-6.
TIGHT = IntegratorSettings(rtol=1e-10, atol=1e-10)
METRIC_RTOL = 1e-6
METRIC_ATOL = 1e-9  # for metrics that are zero (overshoot of an overdamped joint)
# Sampled states, batch vs single run: the same steps give rounding-level
# differences; where torques saturate, the kinks of the clipped law make the
# error estimate unreliable and rounding changes some steps (measured 1.3e-7 rad).
SMOOTH_STATE_ATOL = 1e-9
SATURATED_STATE_ATOL = 1e-6
# The closed loop of computed torque on an exact model is e'' + k2 e' + k1 e = 0.
ANALYTIC_ATOL = 1e-6
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])


class RawLinear(OuterLoop):
    """``v = a_d + k1 e + k2 de`` with gains of any sign (an unstable tuning for the tests)."""

    def __init__(self, k1, k2):
        self.k1, self.k2 = np.asarray(k1, float), np.asarray(k2, float)

    def synthetic_control(self, e, de, a_ref):
        return a_ref + self.k1 * e + self.k2 * de


def mixed_grid(arm):
    """MPC, LQ and PD tunings, several q0/targets, torque limits, an unstable row."""
    outers = [
        AnalyticMPC.from_damping(zeta=0.9, w0=3.5),
        AnalyticMPC.from_damping(zeta=[0.75, 1.2], w0=[6.0, 2.0]),
        LQRegulator(1 / 150),
        LQRegulator([1 / 20, 1 / 300]),
        PD(kp=[9.0, 16.0], kd=[6.0, 8.0]),
        PD(kp=400.0, kd=10.0),
        RawLinear([9.0, 9.0], [-4.0, -4.0]),  # negative damping: diverges
    ]
    rows = []
    for i, outer in enumerate(outers):
        for j, (q0, q_ref) in enumerate([(Q0, Q_REF), ([0.3, -1.0], [-0.8, 0.6])]):
            # Limits on stable tunings only: a saturated unstable loop is chaotic.
            unstable = isinstance(outer, RawLinear)
            limit = [60.0, 25.0] if (i + j) % 3 == 0 and not unstable else [np.inf, np.inf]
            rows.append((ComputedTorque(arm, outer), np.array(q0), np.array(q_ref), limit))
    return rows


def metric_arrays(m):
    return {
        k: np.array([np.nan if x is None else x for x in v], dtype=float)
        for k, v in m.as_dict().items()
        if isinstance(v, list)
    }


def assert_same_metrics(batch_row, single, context):
    got, want = metric_arrays(batch_row), metric_arrays(single)
    for key in want:
        np.testing.assert_array_equal(np.isnan(got[key]), np.isnan(want[key]), err_msg=key)
        np.testing.assert_allclose(
            got[key], want[key], rtol=METRIC_RTOL, atol=METRIC_ATOL, err_msg=f"{context}: {key}"
        )


def test_batch_equals_a_loop_of_simulate_on_a_mixed_grid(paper_arm):
    rows = mixed_grid(paper_arm)
    k1 = np.array([c.outer_loop.k1 * np.ones(2) for c, *_ in rows])
    k2 = np.array([c.outer_loop.k2 * np.ones(2) for c, *_ in rows])
    limits = np.array([lim for *_, lim in rows])
    options = SimulationOptions(duration=5.0, integrator=TIGHT)
    result = simulate_batch(
        paper_arm,
        (k1, k2),
        np.array([r for _, _, r, _ in rows]),
        np.array([q for _, q, _, _ in rows]),
        options=options,
        torque_limits=limits,
    )
    assert len(result) == len(rows)
    statuses = []
    for i, (controller, q0, q_ref, limit) in enumerate(rows):
        single = SimulationOptions(duration=5.0, integrator=TIGHT, torque_limits=limit)
        counters = IntegrationCounters()
        try:
            traj = simulate(paper_arm, controller, q_ref, q0, options=single, counters=counters)
        except SimulationDiverged as error:
            statuses.append(STATUS_DIVERGED)
            assert result.status[i] == STATUS_DIVERGED
            # The same time and quantity (which joint may tie: the paper's maneuver
            # has qd2 = -qd1, so both velocities cross the bound together).
            np.testing.assert_allclose(result.diverged_at[i], error.time, rtol=METRIC_RTOL)
            assert error.reason.split(" ", 2)[2] == result.reason[i].split(" ", 2)[2]
            assert result.step_metrics(i) is None
            assert np.all(np.isnan(result.q[i]))
            continue
        statuses.append(STATUS_OK)
        assert result.status[i] == STATUS_OK, result.message(i)
        # The same step sequence as the single run; where the torque saturates,
        # rounding decides some accept/reject calls at the kinks (a few steps).
        if np.all(np.isinf(limit)):
            assert (result.steps[i], result.rejected[i]) == (counters.steps, counters.rejected)
        else:
            assert abs(result.steps[i] - counters.steps) <= 0.02 * counters.steps
        assert_same_metrics(result.step_metrics(i), step_metrics(traj, torque_limits=limit), i)
        batch_traj = result.trajectory(i)
        smooth = np.all(np.isinf(limit))
        state_atol = SMOOTH_STATE_ATOL if smooth else SATURATED_STATE_ATOL
        np.testing.assert_allclose(batch_traj.q, traj.q, rtol=0, atol=state_atol)
        np.testing.assert_allclose(batch_traj.v, traj.v, rtol=0, atol=10 * state_atol)
        np.testing.assert_allclose(batch_traj.ee, traj.ee, rtol=0, atol=state_atol)
        if smooth:
            np.testing.assert_allclose(batch_traj.tau, traj.tau, rtol=1e-9, atol=1e-7)
            np.testing.assert_allclose(batch_traj.v_cmd, traj.v_cmd, rtol=1e-9, atol=1e-7)
        np.testing.assert_allclose(batch_traj.error, traj.error, rtol=0, atol=state_atol)
        # The full derived arrays hold the same rows.
        np.testing.assert_array_equal(result.error[i], batch_traj.error)
        np.testing.assert_array_equal(result.v_cmd[i], batch_traj.v_cmd)
    assert STATUS_DIVERGED in statuses and statuses.count(STATUS_OK) >= 12
    assert np.any(np.isfinite(limits)) and np.any(np.isinf(limits))
    # The saturated rows really saturate.
    saturated = np.isfinite(limits[:, 0]) & result.ok
    assert np.any(np.abs(np.nanmax(np.abs(result.tau[saturated]), axis=1) - 60.0) < 1e-9)


def test_batch_matches_the_analytic_second_order_response(paper_arm):
    """Independent of simulate(): e'' + k2 e' + k1 e = 0 per joint (Eq. 19), off qd2 = -qd1."""
    k1 = np.array([[9.0, 16.0], [12.25, 4.0], [30.0, 30.0]])
    k2 = np.array([[6.0, 4.0], [6.3, 1.0], [4.0, 12.0]])  # critical, under-, over-damped mixes
    q0 = np.array([[0.3, -1.0], [-0.5, 0.2], [1.0, 1.0]])
    v0 = np.array([[0.5, -2.0], [0.0, 1.0], [-1.0, 0.0]])
    q_ref = np.array([-0.8, 0.6])
    result = simulate_batch(
        paper_arm,
        (k1, k2),
        q_ref,
        q0,
        v0,
        SimulationOptions(duration=4.0, integrator=IntegratorSettings(rtol=1e-11, atol=1e-11)),
    )
    t = result.t
    for i in range(3):
        for j in range(2):
            expected = second_order_error(t, q_ref[j] - q0[i, j], -v0[i, j], k1[i, j], k2[i, j])
            np.testing.assert_allclose(result.error[i][:, j], expected, atol=ANALYTIC_ATOL)


def second_order_error(t, e0, de0, k1, k2):
    disc = k2**2 - 4 * k1
    if abs(disc) < 1e-12:
        r = -k2 / 2
        return (e0 + (de0 - r * e0) * t) * np.exp(r * t)
    if disc > 0:
        r1, r2 = (-k2 + math.sqrt(disc)) / 2, (-k2 - math.sqrt(disc)) / 2
        c1 = (de0 - r2 * e0) / (r1 - r2)
        return c1 * np.exp(r1 * t) + (e0 - c1) * np.exp(r2 * t)
    sigma, wd = -k2 / 2, math.sqrt(-disc) / 2
    return np.exp(sigma * t) * (e0 * np.cos(wd * t) + (de0 - sigma * e0) / wd * np.sin(wd * t))


def test_other_plants_model_mismatch_and_viscous_friction(paper_arm):
    """A heavier plant (g = 9.81 model for the controller) and per-variant viscous friction."""
    model = load_two_link(gravity=9.81)  # the controller's model: wrong gravity
    b = np.array([[0.0, 0.0], [0.5, 0.2], [2.0, 2.0]])
    outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    k1, k2 = outer.gains(2)
    options = SimulationOptions(duration=3.0, integrator=TIGHT)
    result = simulate_batch(
        Plant(paper_arm), (k1, k2), Q_REF, Q0, options=options, model=model, viscous=b
    )
    for i in range(3):
        plant = Plant(paper_arm, friction=Friction(viscous=tuple(b[i])))
        traj = simulate(plant, ComputedTorque(model, outer), Q_REF, Q0, options=options)
        assert_same_metrics(result.step_metrics(i), step_metrics(traj), f"viscous {b[i]}")
    # Friction and the mismatch change the response: the rows differ.
    assert abs(result.metrics.iae[0, 0] - result.metrics.iae[2, 0]) > 1e-3


def test_shared_moving_reference_and_continuous_joints():
    pendulum = load_robot("double_pendulum_continuous", gravity=9.81)
    assert pendulum.nq == 4 and pendulum.nv == 2
    q0 = pendulum.configuration([0.2, -0.4])
    reference = QuinticReference(np.array([0.2, -0.4]), np.array([2.5, -2.0]), 1.5)
    options = SimulationOptions(duration=3.0, integrator=TIGHT)
    outers = [PD(kp=25.0, kd=10.0), LQRegulator(1 / 100)]
    k1, k2 = stack_gains([ComputedTorque(pendulum, o) for o in outers], 2)
    # The quintic works on joint values; turn it into configurations on the circle.
    ref = _OnCircle(pendulum, reference)
    result = simulate_batch(pendulum, (k1, k2), ref, q0, options=options)
    for i, outer in enumerate(outers):
        traj = simulate(pendulum, ComputedTorque(pendulum, outer), ref, q0, options=options)
        assert_same_metrics(result.step_metrics(i), step_metrics(traj), type(outer).__name__)
        np.testing.assert_allclose(result.trajectory(i).q, traj.q, atol=1e-8)


class _OnCircle(QuinticReference):
    """A quintic in joint angles, given as (cos, sin) configurations of continuous joints."""

    def __init__(self, robot, inner):
        super().__init__(inner.q_start, inner.q_end, inner.duration)
        self.robot = robot

    def sample(self, t):
        s = super().sample(t)
        return type(s)(q=self.robot.configuration(s.q), v=s.v, a=s.a)

    def sample_batch(self, t):
        q, v, a = super().sample_batch(t)
        return np.array([self.robot.configuration(x) for x in q]), v, a


def test_batch_key_and_incompatibilities(paper_arm):
    options = SimulationOptions()
    mpc = ComputedTorque(paper_arm, AnalyticMPC.from_damping(0.9, 3.5))
    lq = ComputedTorque(paper_arm, LQRegulator(1 / 150))
    pd = ComputedTorque(paper_arm, PD(9.0, 6.0))
    other = load_two_link(gravity=9.81)
    assert batch_key(paper_arm, mpc, options) == batch_key(paper_arm, lq, options)
    assert batch_key(Plant(load_two_link(gravity=10.0)), pd, options) == batch_key(
        paper_arm, pd, options
    )
    assert batch_key(other, mpc, options) != batch_key(paper_arm, mpc, options)
    assert batch_key(paper_arm, ComputedTorque(other, PD(9.0, 6.0)), options) != batch_key(
        paper_arm, pd, options
    )
    raw = ComputedTorque(paper_arm, RawLinear(1.0, 1.0))
    cases = {
        "control_rate": (paper_arm, mpc, SimulationOptions(control_rate=1000.0)),
        "noise": (Plant(paper_arm, noise=MeasurementNoise(q_std=1e-3)), mpc, options),
        "Coulomb": (Plant(paper_arm, friction=Friction(coulomb=0.5)), mpc, options),
        "linear outer loop": (paper_arm, raw, options),
    }
    for words, (plant, controller, opts) in cases.items():
        assert batch_key(plant, controller, opts) is None
        reason = batch_incompatibility(plant, controller, opts)
        assert reason is not None and (words.split()[0].lower() in reason.lower()), reason
    assert batch_incompatibility(Plant(paper_arm, Friction(viscous=0.3)), mpc, options) is None
    assert can_batch([paper_arm] * 3, [mpc, lq, pd], options)
    assert not can_batch([paper_arm, other], [mpc, lq], options)
    assert not can_batch([paper_arm, paper_arm], [mpc, raw], options)


def test_bad_inputs_are_refused_naming_the_input(paper_arm):
    gains = (np.ones((3, 2)), np.ones((3, 2)))
    with pytest.raises(ParameterError, match="batch size"):
        simulate_batch(paper_arm, gains, Q_REF, np.zeros((4, 2)))
    with pytest.raises(ParameterError, match="q0"):
        simulate_batch(paper_arm, gains, Q_REF, [0.0, np.nan])
    with pytest.raises(ParameterError, match="q_ref"):
        simulate_batch(paper_arm, gains, np.zeros((3, 3)), Q0)
    with pytest.raises(ParameterError, match="control_rate"):
        simulate_batch(paper_arm, gains, Q_REF, Q0, options=SimulationOptions(control_rate=100.0))
    with pytest.raises(ParameterError, match="torque_limits"):
        simulate_batch(paper_arm, gains, Q_REF, Q0, torque_limits=[[1.0, -1.0]] * 3)
    with pytest.raises(ParameterError, match="coulomb"):
        simulate_batch(Plant(paper_arm, Friction(coulomb=1.0)), gains, Q_REF, Q0)
    result = simulate_batch(paper_arm, gains, Q_REF, Q0, samples=False)
    with pytest.raises(ParameterError, match="samples"):
        result.trajectory(0)
