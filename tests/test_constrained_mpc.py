"""The receding-horizon constrained MPC: LQ equivalence, KKT, limits, the paper's maneuver."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from twolink_pin.controllers import (
    AnalyticMPC,
    ConstrainedMPC,
    ConstrainedMPCSettings,
    InvalidParameterError,
    ReferenceSample,
)

from twolink_pin.simulation.metrics import step_metrics
from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.simulation.trajectory import Trajectory
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

#: The tuning found for the paper's maneuver under 100 N m: both joints settle within 0.6 s.
PAPER_SETTINGS = ConstrainedMPCSettings(
    horizon=30, dt=0.01, q_weight=1.0, v_weight=(0.006, 0.01), a_weight=1e-6, tau_max=100.0
)
#: First move against the discrete LQ law: the QP is solved to eps_abs = 1e-9 on a
#: Hessian scaled to max diag 1; u is ~1e3 rad/s^2, so 1e-6 relative is the bar.
LQ_RTOL = 1e-6
#: Angle agreement of the saved trajectory with a fresh integration of the plant.
REPLAY_ATOL = 1e-5


class ConstantInertia:
    """A robot-agnostic test double: constant SPD inertia, position-dependent bias."""

    nq = nv = 2

    def __init__(self) -> None:
        self.M = np.array([[2.0, 0.3], [0.3, 0.5]])

    def mass_matrix(self, q):
        return self.M

    def nonlinear_effects(self, q, v):
        return np.array([3.0 * np.sin(q[0]), 0.5 * v[1]])

    def inverse_dynamics(self, q, v, a):
        return self.M @ a + self.nonlinear_effects(q, v)

    def difference(self, q0, q1):
        return np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float)


@pytest.fixture(scope="module")
def robot():
    return paper_robot()


@pytest.fixture(scope="module")
def paper_run(robot):
    """The paper's maneuver under the constrained MPC, with the controller's raw outputs."""
    controller = ConstrainedMPC(robot, PAPER_SETTINGS)
    raw = []
    compute = controller.compute

    def recording(t, q, v, ref):
        out = compute(t, q, v, ref)
        raw.append(out.tau.copy())
        return out

    controller.compute = recording
    options = SimulationOptions(duration=2.0, control_rate=100.0, torque_limits=100.0)
    traj = simulate(robot, controller, Q_REF, Q0, options=options, label="cmpc")
    return traj, np.array(raw), controller


# ------------------------------------------------------------------ MPC = LQR
@pytest.mark.parametrize("horizon", [1, 5, 30])
def test_unconstrained_first_move_is_the_discrete_lq_law(horizon):
    dt, qw, vw, aw = 0.01, np.array([1.0, 2.0]), np.array([0.01, 0.0]), np.array([1e-4, 1e-6])
    settings = ConstrainedMPCSettings(
        horizon=horizon, dt=dt, q_weight=tuple(qw), v_weight=tuple(vw), a_weight=tuple(aw)
    )
    mpc = ConstrainedMPC(ConstantInertia(), settings)
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([[dt * dt / 2], [dt]])
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v, q_ref = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        mpc.reset()
        out = mpc.compute(0.0, q, v, ReferenceSample(q_ref, np.zeros(2), np.zeros(2)))
        for j in range(2):
            Q, R = np.diag([qw[j], vw[j]]), np.array([[aw[j]]])
            P = scipy.linalg.solve_discrete_are(A, B, Q, R)
            K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
            u_lq = -(K @ np.array([q[j] - q_ref[j], v[j]]))[0]
            np.testing.assert_allclose(out.v_cmd[j], u_lq, rtol=LQ_RTOL, atol=LQ_RTOL)
        np.testing.assert_allclose(
            out.tau, ConstantInertia().inverse_dynamics(q, v, out.v_cmd), rtol=1e-12
        )


def test_reference_feedforward_and_velocity_enter_the_error():
    """With a moving reference, ``v = a_d - K (q - q_d, qd - qd_d)``."""
    settings = ConstrainedMPCSettings(horizon=10, dt=0.02, a_weight=1e-3)
    mpc = ConstrainedMPC(ConstantInertia(), settings)
    q, v = np.array([0.2, -0.1]), np.array([0.5, 0.3])
    ref = ReferenceSample(np.array([0.0, 0.4]), np.array([1.0, -1.0]), np.array([2.0, 3.0]))
    out = mpc.compute(0.0, q, v, ref)
    K = mpc.lq_gain()
    expected = ref.a - (K[:, 0] * (q - ref.q) + K[:, 1] * (v - ref.v))
    np.testing.assert_allclose(out.v_cmd, expected, rtol=LQ_RTOL, atol=LQ_RTOL)


# ------------------------------------------------------------------ KKT
def test_qp_solution_satisfies_kkt_with_active_torque_limits(robot):
    settings = PAPER_SETTINGS
    mpc = ConstrainedMPC(robot, settings)
    ref = ReferenceSample(Q_REF, np.zeros(2), np.zeros(2))
    q, v = Q0.copy(), np.zeros(2)
    for k in range(12):  # a few steps into the maneuver, limits active
        out = mpc.compute(0.01 * k, q, v, ref)
        sol = scipy.integrate.solve_ivp(
            lambda t, x, tau=out.tau: np.concatenate(
                [x[2:], robot.forward_dynamics(x[:2], x[2:], tau)]
            ),
            (0.0, 0.01),
            np.concatenate([q, v]),
            rtol=1e-10,
            atol=1e-12,
        )
        q, v = sol.y[:2, -1], sol.y[2:, -1]
    step = mpc.last_step
    assert step is not None and not step.fallback and step.result.solved
    problem, result = step.problem, step.result
    active = np.abs(result.z) > 1e-6 * np.abs(result.z).max()
    assert active.sum() >= 2, "expected active torque limits in this state"
    res = problem.kkt_residuals(result.x, result.z)
    eps = settings.eps_abs
    assert res.stationarity <= eps
    assert res.primal <= eps
    assert res.dual_sign <= eps
    assert res.complementarity <= eps * max(1.0, np.abs(result.z).max())
    # Independently: the equality-constrained QP on the active set has the same solution.
    C_a = problem.C[active]
    bound = np.where(result.z[active] > 0, problem.upper[active], problem.lower[active])
    n = problem.H.shape[0]
    kkt = np.block([[problem.H, C_a.T], [C_a, np.zeros((C_a.shape[0],) * 2)]])
    x_eq = np.linalg.solve(kkt, np.concatenate([-problem.g, bound]))[:n]
    np.testing.assert_allclose(result.x, x_eq, rtol=1e-6, atol=1e-6 * np.abs(x_eq).max())
    # The applied torque is on the limit it pushes against, not beyond.
    assert np.all(np.abs(out.tau) <= 100.0 + 1e-9)


def test_osqp_and_proxsuite_agree(robot):
    ref = ReferenceSample(Q_REF, np.zeros(2), np.zeros(2))
    outs = []
    for solver in ("proxsuite", "osqp"):
        settings = ConstrainedMPCSettings(
            horizon=20, dt=0.01, v_weight=0.01, a_weight=1e-4, tau_max=100.0, solver=solver,
            eps_abs=1e-7, max_iter=20000 if solver == "osqp" else None,
        )  # fmt: skip
        outs.append(ConstrainedMPC(robot, settings).compute(0.0, Q0, np.zeros(2), ref))
    np.testing.assert_allclose(outs[1].tau, outs[0].tau, rtol=0, atol=1e-3)


# ------------------------------------------------------------------ the paper's maneuver
def test_paper_maneuver_settles_within_the_torque_budget(paper_run):
    traj, raw, controller = paper_run
    m = step_metrics(traj)
    assert max(m.settling_time) <= 0.6
    assert max(m.overshoot) <= 0.05
    assert np.abs(traj.tau).max() <= 100.0 + 1e-9
    # The controller's own output is already within the limit: clipping never acts.
    assert np.abs(raw).max() <= 100.0 + 1e-9
    stats = controller.stats
    assert stats.fallbacks == 0 and stats.clipped == 0
    assert stats.steps == len(raw) == 200


def test_saved_trajectory_is_physically_consistent(paper_run, robot, tmp_path):
    traj, _, _ = paper_run
    saved = Trajectory.from_csv(traj.to_csv(tmp_path / "cmpc.csv"))
    period = 0.01
    per = int(round(period / (saved.t[1] - saved.t[0])))
    for start in (0, 10 * per, 25 * per, 60 * per):  # control instants, limits active early on
        tau = saved.tau[start]  # held over the period
        np.testing.assert_array_equal(saved.tau[start : start + per], np.tile(tau, (per, 1)))
        x0 = np.concatenate([saved.q[start], saved.v[start]])
        t_rel = saved.t[start : start + per + 1] - saved.t[start]
        sol = scipy.integrate.solve_ivp(
            lambda t, x, tau=tau: np.concatenate(
                [x[2:], robot.forward_dynamics(x[:2], x[2:], tau)]
            ),
            (0.0, t_rel[-1]),
            x0,
            t_eval=t_rel,
            method="DOP853",
            rtol=1e-11,
            atol=1e-12,
        )
        np.testing.assert_allclose(
            sol.y[:2].T, saved.q[start : start + per + 1], rtol=0, atol=REPLAY_ATOL
        )


# ------------------------------------------------------------------ fallback
def test_infeasible_state_limits_fall_back_to_the_saturated_analytic_law(robot):
    """q0 outside the position limits: no acceleration gets stage 1 inside them."""
    settings = ConstrainedMPCSettings(
        horizon=10, dt=0.01, tau_max=100.0, q_min=(-1.0, -1.0), q_max=(1.0, 1.0)
    )
    mpc = ConstrainedMPC(robot, settings)
    ref = ReferenceSample(Q_REF, np.zeros(2), np.zeros(2))
    out = mpc.compute(0.0, Q0, np.zeros(2), ref)
    assert mpc.stats.fallbacks == 1
    assert mpc.last_step.fallback
    assert mpc.stats.fallback_events[0][1] in ("primal infeasible", "max iter reached")
    law = AnalyticMPC.from_damping(zeta=settings.fallback_zeta, w0=settings.fallback_w0)
    v = law.synthetic_control(Q_REF - Q0, np.zeros(2), np.zeros(2))
    expected = np.clip(robot.inverse_dynamics(Q0, np.zeros(2), v), -100.0, 100.0)
    np.testing.assert_allclose(out.tau, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(
        robot.inverse_dynamics(Q0, np.zeros(2), out.v_cmd), out.tau, rtol=1e-12, atol=1e-9
    )
    # A whole run completes and reports the events.
    options = SimulationOptions(duration=0.2, control_rate=100.0, torque_limits=100.0)
    traj = simulate(robot, mpc, Q_REF, Q0, options=options)
    assert np.all(np.isfinite(traj.q))
    assert mpc.stats.fallbacks >= 1
    assert mpc.stats.as_dict()["fallbacks"] == mpc.stats.fallbacks


def test_velocity_limit_holds_in_the_prediction(robot):
    settings = ConstrainedMPCSettings(horizon=20, dt=0.01, tau_max=100.0, v_max=3.0)
    mpc = ConstrainedMPC(robot, settings)
    options = SimulationOptions(duration=1.0, control_rate=100.0, torque_limits=100.0)
    traj = simulate(robot, mpc, Q_REF, Q0, options=options)
    assert mpc.stats.fallbacks == 0
    # The plant's speed differs from the prediction by the model's held-v approximation.
    assert np.abs(traj.v).max() <= 3.0 * 1.02


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("horizon", 0),
        ("horizon", 2.5),
        ("dt", 0.0),
        ("dt", -0.01),
        ("q_weight", 0.0),
        ("v_weight", -1.0),
        ("a_weight", 0.0),
        ("a_weight", (1.0, -1.0)),
        ("tau_max", 0.0),
        ("tau_max", -5.0),
        ("v_max", 0.0),
        ("terminal", "riccati"),
        ("solver", "cvxopt"),
        ("torque_model", "exact"),
        ("eps_abs", 0.0),
        ("max_iter", 0),
    ],
)
def test_bad_settings_name_the_field(field, value):
    with pytest.raises(InvalidParameterError) as info:
        ConstrainedMPCSettings(**{field: value})
    assert info.value.name == field
    assert repr(value) in str(info.value) or str(value) in str(info.value)


def test_wrong_length_limit_vector_names_the_field(robot):
    with pytest.raises(InvalidParameterError, match="tau_max") as info:
        ConstrainedMPC(robot, ConstrainedMPCSettings(tau_max=(100.0, 100.0, 100.0)))
    assert "1 or 2 values" in info.value.expected
    with pytest.raises(InvalidParameterError, match="q_min"):
        ConstrainedMPCSettings(q_min=(0.0,))
    with pytest.raises(InvalidParameterError, match="q_max"):
        ConstrainedMPCSettings(q_min=(0.0, 0.0), q_max=(1.0, -1.0))


def test_describe_and_stats_are_json_ready(robot):
    import json

    mpc = ConstrainedMPC(robot, PAPER_SETTINGS)
    mpc.compute(0.0, Q0, np.zeros(2), ReferenceSample(Q_REF, np.zeros(2), np.zeros(2)))
    doc = json.loads(json.dumps({"c": mpc.describe(), "s": mpc.stats.as_dict()}))
    assert doc["c"]["name"] == "ConstrainedMPC" and doc["c"]["v_weight"] == [0.006, 0.01]
    assert doc["s"]["steps"] == 1


# ------------------------------------------------------------------ any robot: UR5
def test_ur5_large_step_stays_within_the_effort_limits():
    """1 rad on every joint: cmpc never exceeds a URDF limit; the analytic MPC would."""
    from twolink_pin.controllers import ComputedTorque

    from twolink_pin.models import robots

    ur5 = robots.load_robot("ur5")
    spec = robots.robot_spec("ur5")
    limits = ur5.torque_limits
    q0 = robots.default_q0(spec, ur5)
    q_ref = q0 + 1.0
    # q_w / a_w = 1e4 s^-4: the unconstrained LQ law has k1 = 100, i.e. w0 = 10 rad/s.
    settings = ConstrainedMPCSettings(
        horizon=30, dt=0.01, v_weight=0.01, a_weight=1e-4, tau_max=tuple(limits)
    )
    mpc = ConstrainedMPC(ur5, settings)
    raw = []
    compute = mpc.compute

    def recording(t, q, v, ref):
        out = compute(t, q, v, ref)
        raw.append(np.abs(out.tau) / limits)
        return out

    mpc.compute = recording
    options = SimulationOptions(duration=1.5, control_rate=100.0, torque_limits=limits)
    traj = simulate(ur5, mpc, q_ref, q0, options=options)
    assert np.max(raw) <= 1.0 + 1e-9
    assert mpc.stats.fallbacks == 0 and mpc.stats.clipped == 0
    m = step_metrics(traj)
    assert all(ts is not None and ts < 1.0 for ts in m.settling_time)
    assert np.abs(traj.error[-1]).max() < 1e-3
    # The analytic MPC with the same nominal speed (w0 = 10, paper's zeta), unclipped.
    analytic = ComputedTorque(ur5, AnalyticMPC.from_damping(zeta=0.9, w0=10.0))
    free = simulate(ur5, analytic, q_ref, q0, options=SimulationOptions(duration=1.5))
    assert (np.abs(free.tau).max(axis=0) / limits).max() > 2.0  # 3.4 x on the shoulder lift
