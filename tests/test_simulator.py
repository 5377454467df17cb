"""The closed-loop simulator against analytic responses, a second integrator and physics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from twolink_pin.controllers import (
    PD,
    AnalyticMPC,
    ComputedTorque,
    ConstantReference,
    Controller,
    ControlOutput,
    LQRegulator,
    QuinticReference,
)

from twolink_pin import (
    IntegratorSettings,
    ParameterError,
    SimulationDiverged,
    SimulationOptions,
    load_two_link,
    simulate,
    step_metrics,
)
from twolink_pin.models import closed_form as cf

TIGHT = IntegratorSettings(rtol=1e-11, atol=1e-11)
# Computed torque with an exact model must give e'' + k2 e' + k1 e = 0, to 1e-6 rad.
ANALYTIC_ATOL = 1e-6
# Energy drift of the passive arm over 4 s with TIGHT tolerances [J].
ENERGY_ATOL = 1e-7


def second_order_error(t, e0, de0, k1, k2):
    """Solution of e'' + k2 e' + k1 e = 0 with e(0) = e0, e'(0) = de0 (any damping)."""
    disc = k2**2 - 4 * k1
    if abs(disc) < 1e-12:
        r = -k2 / 2
        return (e0 + (de0 - r * e0) * t) * np.exp(r * t)
    if disc > 0:
        r1, r2 = (-k2 + np.sqrt(disc)) / 2, (-k2 - np.sqrt(disc)) / 2
        c1 = (de0 - r2 * e0) / (r1 - r2)
        return c1 * np.exp(r1 * t) + (e0 - c1) * np.exp(r2 * t)
    sigma, wd = -k2 / 2, np.sqrt(-disc) / 2
    return np.exp(sigma * t) * (e0 * np.cos(wd * t) + (de0 - sigma * e0) / wd * np.sin(wd * t))


@pytest.mark.parametrize(
    "outer",
    [
        AnalyticMPC.from_damping(zeta=[0.9, 1.4], w0=[3.5, 2.0]),  # under- and over-damped
        LQRegulator([1 / 150, 1 / 20]),
        PD(kp=[9.0, 16.0], kd=[6.0, 8.0]),  # critically damped on both joints
    ],
    ids=["mpc", "lq", "pd"],
)
def test_exact_model_gives_the_analytic_second_order_response(paper_arm, outer):
    """Not the paper's symmetric maneuver: qd2 != -qd1 here, so Coriolis terms matter."""
    q0, v0 = np.array([0.3, -1.0]), np.array([0.5, -2.0])
    q_ref = np.array([-0.8, 0.6])
    traj = simulate(
        paper_arm,
        ComputedTorque(paper_arm, outer),
        q_ref,
        q0,
        v0,
        SimulationOptions(duration=4.0, output_dt=1e-3, integrator=TIGHT),
    )
    assert np.abs(traj.v[:, 1] + traj.v[:, 0]).max() > 1.0  # off the line qd2 = -qd1
    k1, k2 = outer.gains(2)
    for j in range(2):
        expected = second_order_error(traj.t, q_ref[j] - q0[j], -v0[j], k1[j], k2[j])
        np.testing.assert_allclose(traj.error[:, j], expected, atol=ANALYTIC_ATOL)
    # The recorded synthetic control is the acceleration the plant really had:
    # central differences of the recorded velocity (O(dt^2) = 1e-4 here).
    qdd = (traj.v[2:] - traj.v[:-2]) / (traj.t[2:, None] - traj.t[:-2, None])
    np.testing.assert_allclose(qdd, traj.v_cmd[1:-1], atol=2e-3)


def test_paper_run_matches_scipy_dop853(paper_arm):
    """Second integrator: scipy's DOP853 on the closed-form model of the paper."""
    outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    k1, k2 = float(outer.k1), float(outer.k2)
    q0, q_ref = np.array([-np.pi / 2, np.pi / 2]), np.array([np.pi / 2, -np.pi / 2])
    traj = simulate(
        paper_arm,
        ComputedTorque(paper_arm, outer),
        q_ref,
        q0,
        options=SimulationOptions(duration=5.0),
    )

    def rhs(t, y):
        q, qd = y[:2], y[2:]
        v = k1 * (q_ref - q) - k2 * qd
        tau = cf.mass_matrix(q) @ v + cf.coriolis(q, qd) + cf.gravity(q)
        return np.concatenate(
            [qd, np.linalg.solve(cf.mass_matrix(q), tau - cf.coriolis(q, qd) - cf.gravity(q))]
        )

    ref = solve_ivp(
        rhs, (0, 5), [*q0, 0, 0], method="DOP853", rtol=1e-11, atol=1e-12, t_eval=traj.t
    )
    # Default tolerances (rtol = atol = 1e-6): states agree to a few 1e-6.
    np.testing.assert_allclose(traj.q, ref.y[:2].T, atol=1e-5)
    np.testing.assert_allclose(traj.v, ref.y[2:].T, atol=1e-5)


class ZeroTorque(Controller):
    def compute(self, t, q, v, ref):
        return ControlOutput(tau=np.zeros_like(v), v_cmd=np.full_like(v, np.nan))


def test_passive_arm_conserves_energy():
    arm = load_two_link(gravity=10.0)
    q0 = np.array([2.0, -0.5])
    traj = simulate(
        arm,
        ZeroTorque(),
        q0,
        q0,
        np.array([0.5, 1.0]),
        SimulationOptions(duration=4.0, output_dt=0.01, integrator=TIGHT),
    )
    energy = [cf.kinetic_energy(q, v) + cf.potential_energy(q) for q, v in zip(traj.q, traj.v)]
    assert np.ptp(traj.q[:, 0]) > 1.0  # it really moved
    np.testing.assert_allclose(energy, energy[0], atol=ENERGY_ATOL)


def test_gravity_mismatch_leaves_the_predicted_steady_state_error():
    """Controller thinks g = 9.81, plant has g = 10: at rest M v = G_p - G_m, e = M^-1 dG / k1."""
    plant, model = load_two_link(gravity=10.0), load_two_link(gravity=9.81)
    outer = PD(kp=25.0, kd=10.0)
    q_ref = np.array([0.6, -0.4])
    traj = simulate(
        plant,
        ComputedTorque(model, outer),
        q_ref,
        np.zeros(2),
        options=SimulationOptions(duration=8.0, integrator=TIGHT),
    )
    q_end = traj.q[-1]
    dG = plant.gravity_torque(q_end) - model.gravity_torque(q_end)
    predicted = np.linalg.solve(model.mass_matrix(q_end), dG) / 25.0
    np.testing.assert_allclose(traj.error[-1], predicted, atol=1e-6)
    assert np.abs(predicted).min() > 1e-3  # the mismatch is visible


def test_sampled_control_holds_torque_and_converges_to_continuous(paper_arm):
    ct = ComputedTorque(paper_arm, AnalyticMPC.from_damping(zeta=0.9, w0=3.5))
    q0, q_ref = np.array([-np.pi / 2, np.pi / 2]), np.array([np.pi / 2, -np.pi / 2])
    cont = step_metrics(simulate(paper_arm, ct, q_ref, q0, options=SimulationOptions(duration=4.0)))
    fast = simulate(
        paper_arm, ct, q_ref, q0, options=SimulationOptions(duration=4.0, control_rate=1000.0)
    )
    slow = simulate(
        paper_arm, ct, q_ref, q0, options=SimulationOptions(duration=4.0, control_rate=20.0)
    )
    # 20 Hz: torque constant over each 50 ms period (50 samples of 1 ms).
    assert np.all(slow.tau[1:50] == slow.tau[0])
    assert np.any(slow.tau[50] != slow.tau[49])
    mf, ms = step_metrics(fast), step_metrics(slow)
    np.testing.assert_allclose(mf.settling_time, cont.settling_time, atol=5e-3)
    np.testing.assert_allclose(mf.tau_min, cont.tau_min, atol=0.1)
    assert abs(ms.tau_min[0] - cont.tau_min[0]) > 1.0  # a slow loop does change the result


def test_torque_limits_saturate_the_applied_torque(paper_arm):
    ct = ComputedTorque(paper_arm, LQRegulator(1 / 200))  # peak tau1 = 108.9 N m unsaturated
    q0, q_ref = np.array([-np.pi / 2, np.pi / 2]), np.array([np.pi / 2, -np.pi / 2])
    free = simulate(paper_arm, ct, q_ref, q0, options=SimulationOptions(duration=3.0))
    sat = simulate(
        paper_arm, ct, q_ref, q0, options=SimulationOptions(duration=3.0, torque_limits=100.0)
    )
    assert free.tau[:, 0].max() > 108.0
    np.testing.assert_allclose(sat.tau[:, 0].max(), 100.0, rtol=1e-12)
    assert not np.allclose(sat.q, free.q, atol=1e-3)


class Integrating(Controller):
    """A PD with integral action: keeps state, so it needs a control rate."""

    stateless = False

    def __init__(self, arm):
        self.arm, self.integral, self.last = arm, np.zeros(2), None

    def reset(self):
        self.integral, self.last = np.zeros(2), None

    def compute(self, t, q, v, ref):
        e = ref.q - q
        if self.last is not None:
            self.integral += e * (t - self.last)
        self.last = t
        v_cmd = 12 * e - 6 * v + 8 * self.integral  # poles (s + 2)^3
        return ControlOutput(self.arm.inverse_dynamics(q, v, v_cmd), v_cmd)


def test_stateful_controller_needs_a_control_rate(paper_arm):
    with pytest.raises(ParameterError, match="control_rate"):
        simulate(paper_arm, Integrating(paper_arm), [0.5, 0.5], [0.0, 0.0])
    traj = simulate(
        paper_arm,
        Integrating(paper_arm),
        [0.5, 0.5],
        [0.0, 0.0],
        options=SimulationOptions(duration=6.0, control_rate=200.0),
    )
    np.testing.assert_allclose(traj.error[-1], 0.0, atol=1e-3)


class Destabilizing(Controller):
    def compute(self, t, q, v, ref):
        return ControlOutput(tau=500.0 * (q - ref.q) + 50.0 * v, v_cmd=np.zeros(2))


def test_diverging_loop_raises(paper_arm):
    with pytest.raises(SimulationDiverged, match="diverged at t ="):
        simulate(
            paper_arm,
            Destabilizing(),
            [0.1, 0.0],
            [0.0, 0.0],
            options=SimulationOptions(duration=20.0),
        )


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"q0": [0.0]}, "q0"),
        ({"q0": [0.0, np.nan]}, "q0"),
        ({"v0": [0.0, 0.0, 0.0]}, "v0"),
        ({"reference": [1.0, 2.0, 3.0]}, "q_ref"),
    ],
)
def test_bad_vectors(paper_arm, kwargs, name):
    args = {"reference": [0.0, 0.0], "q0": [0.0, 0.0], **kwargs}
    with pytest.raises(ParameterError, match=name):
        simulate(paper_arm, ZeroTorque(), **args)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"duration": 0.0}, "duration"),
        ({"duration": -1.0}, "duration"),
        ({"output_dt": 0.0}, "output_dt"),
        ({"control_rate": -5.0}, "control_rate"),
        ({"torque_limits": [0.0, 1.0]}, "torque_limits"),
        ({"duration": float("nan")}, "duration"),
    ],
)
def test_bad_options(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        SimulationOptions(**kwargs)


def test_output_grid_and_shapes(paper_arm):
    traj = simulate(
        paper_arm, ZeroTorque(), [0.0, 0.0], [0.0, 0.0], options=SimulationOptions(duration=0.5)
    )
    assert traj.t.shape == (501,)
    np.testing.assert_allclose(np.diff(traj.t), 1e-3, rtol=1e-9)
    assert traj.q.shape == traj.v.shape == traj.tau.shape == traj.q_ref.shape == (501, 2)
    assert traj.ee.shape == (501, 3)


def test_paper_run_matches_a_fixed_step_rk4_at_1khz(paper_arm):
    """Third integrator: classical RK4, 1 ms steps, control law inside every stage."""
    outer = LQRegulator(1 / 150)
    ct = ComputedTorque(paper_arm, outer)
    q0, q_ref = np.array([-np.pi / 2, np.pi / 2]), np.array([np.pi / 2, -np.pi / 2])
    ref = ConstantReference(q_ref).sample(0.0)
    ours = simulate(paper_arm, ct, q_ref, q0, options=SimulationOptions(duration=3.0))

    def f(y):
        q, v = y[:2], y[2:]
        return np.concatenate([v, paper_arm.forward_dynamics(q, v, ct.torque(0.0, q, v, ref))])

    dt, y = 1e-3, np.concatenate([q0, np.zeros(2)])
    states = [y]
    for _ in range(3000):
        k1 = f(y)
        k2 = f(y + dt / 2 * k1)
        k3 = f(y + dt / 2 * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(y)
    states = np.array(states)
    np.testing.assert_allclose(ours.q, states[:, :2], atol=1e-5)
    tau = np.array([ct.torque(0.0, s[:2], s[2:], ref) for s in states])
    # Torque extremes (the quantities where the paper deviates by up to 3.7 %) agree to 0.01.
    np.testing.assert_allclose(ours.tau.max(axis=0), tau.max(axis=0), atol=0.01)
    np.testing.assert_allclose(ours.tau.min(axis=0), tau.min(axis=0), atol=0.01)
    np.testing.assert_allclose(ours.tau.max(axis=0), [96.95, 22.27], atol=0.01)


def test_moving_reference_is_tracked_exactly_with_feedforward(paper_arm):
    """A quintic blend: with v = a_d + k1 e + k2 de and an exact model, e stays 0."""
    q0, q1 = np.array([-0.5, 1.0]), np.array([1.2, -0.4])
    ref = QuinticReference(q0, q1, duration=2.0)
    ct = ComputedTorque(paper_arm, PD(kp=12.25, kd=6.3))
    traj = simulate(
        paper_arm, ct, ref, q0, options=SimulationOptions(duration=3.0, integrator=TIGHT)
    )
    assert np.abs(traj.q[-1] - traj.q[0]).min() > 1.0  # it moved
    np.testing.assert_allclose(traj.error, 0.0, atol=1e-8)
    # Without the reference velocity and acceleration the same loop lags behind.
    lagging = ComputedTorque(paper_arm, PD(kp=12.25, kd=6.3))
    stepped = simulate(paper_arm, lagging, ConstantReference(q1), q0,
                       options=SimulationOptions(duration=3.0))  # fmt: skip
    assert np.abs(stepped.error).max() > 0.5


class ClippingInside(Controller):
    """The saturation done by the controller itself: the reference for the simulator's."""

    def __init__(self, inner, limit):
        self.inner, self.limit = inner, limit

    def compute(self, t, q, v, ref):
        out = self.inner.compute(t, q, v, ref)
        return ControlOutput(np.clip(out.tau, -self.limit, self.limit), out.v_cmd)


def test_saturation_acts_on_the_torque_the_plant_receives(paper_arm):
    ct = ComputedTorque(paper_arm, LQRegulator(1 / 200))
    q0, q_ref = np.array([-np.pi / 2, np.pi / 2]), np.array([np.pi / 2, -np.pi / 2])
    options = SimulationOptions(duration=3.0, integrator=TIGHT)
    by_simulator = simulate(paper_arm, ct, q_ref, q0, options=SimulationOptions(
        duration=3.0, integrator=TIGHT, torque_limits=100.0))  # fmt: skip
    by_controller = simulate(paper_arm, ClippingInside(ct, 100.0), q_ref, q0, options=options)
    np.testing.assert_allclose(by_simulator.q, by_controller.q, atol=1e-9)
    np.testing.assert_allclose(by_simulator.tau, by_controller.tau, atol=1e-9)
    # The recorded torque drives the recorded motion: ABA of it is the velocity's slope.
    qdd = np.array(
        [
            paper_arm.forward_dynamics(*x)
            for x in zip(by_simulator.q, by_simulator.v, by_simulator.tau)
        ]
    )
    slope = (by_simulator.v[2:] - by_simulator.v[:-2]) / 2e-3
    clipped = np.abs(by_simulator.tau[:, 0]) >= 100.0 - 1e-9
    # Samples inside a saturated stretch (the central difference must not straddle its ends).
    saturated = clipped[:-2] & clipped[1:-1] & clipped[2:]
    assert saturated.sum() > 10
    np.testing.assert_allclose(slope[saturated], qdd[1:-1][saturated], atol=5e-3)


def test_controller_model_of_another_robot_is_refused(paper_arm):
    from twolink_pin import load_robot

    ur5 = load_robot("ur5")
    with pytest.raises(ParameterError, match="controller model"):
        simulate(paper_arm, ComputedTorque(ur5, PD(1.0, 1.0)), [0.0, 0.0], [0.0, 0.0])


def test_reference_of_the_wrong_size_is_refused(paper_arm):
    ref = QuinticReference([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 1.0)
    with pytest.raises(ParameterError, match="q_ref"):
        simulate(paper_arm, ZeroTorque(), ref, [0.0, 0.0])


def test_too_many_control_periods_are_refused():
    with pytest.raises(ParameterError, match="control periods"):
        SimulationOptions(duration=10.0, control_rate=1e6)
