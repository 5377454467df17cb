"""Plants that differ from the model, against independent results.

- model mismatch: the final configuration is the root of the steady-state
  equation, found by scipy's fsolve on the closed-form model;
- viscous friction: the analytic second-order response with damping k2 + b/M;
- Coulomb friction: the dead band tau_c / (k1 M) and the analytic stop of a
  sliding joint;
- feed-forward: exact tracking of a sine; without it, the analytic frequency
  response |1 - H(jw)|, and the ramp's steady error k2 V / k1.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve
from twolink_pin.controllers import (
    PD,
    AnalyticMPC,
    ComputedTorque,
    RampReference,
    SineReference,
    WithoutFeedforward,
)

from twolink_pin import (
    TWO_LINK_URDF,
    IntegratorSettings,
    RobotModel,
    SimulationOptions,
    TwoLinkParameters,
    simulate,
    write_two_link,
)
from twolink_pin.models import closed_form as cf
from twolink_pin.simulation.plant import STICK_TIME, STICK_VELOCITY, Friction, Plant

TIGHT = IntegratorSettings(rtol=1e-10, atol=1e-10)
# The steady state of a mismatched plant, to 1e-6 rad.
STEADY_ATOL = 1e-6
# Computed torque with an exact model gives the analytic linear response, to 1e-6 rad.
ANALYTIC_ATOL = 1e-6
# A sliding joint enters Karnopp's band at |qd| = STICK_VELOCITY and then
# moves at most STICK_VELOCITY * STICK_TIME more before it holds.
STOP_ATOL = 2.0 * STICK_VELOCITY * STICK_TIME
# Small-step linearization of the coupled arm: O(step^2) with a 1e-3 rad step [rad].
LINEAR_REGIME_ATOL = 1e-6
# Feed-forward tracking of a sine after the transient [rad].
TRACKING_ATOL = 1e-6
# Steady error amplitude without feed-forward against |1 - H(jw)| A.
FREQUENCY_RESPONSE_RTOL = 1e-3

Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])
#: The 1-DOF case: joint 2 locked at pi/2, no gravity, so M = (M1 + M2) L1^2 + M2 L2^2 = 3.
ONE_DOF_M = float(cf.mass_matrix([0.0, np.pi / 2])[0, 0])


@pytest.fixture(scope="module")
def heavy_arm(tmp_path_factory):
    """The plant: the paper's arm with M2 = 1.5 kg (``twolink-pin urdf --m2 1.5``), g = 10."""
    path = write_two_link(
        tmp_path_factory.mktemp("mismatch") / "heavy.urdf", TwoLinkParameters(m2=1.5)
    )
    return RobotModel.from_urdf(path, gravity=10.0)


@pytest.fixture(scope="module")
def one_dof():
    """Joint 1 of the two-link arm with joint 2 locked at pi/2 and zero gravity (M = 3)."""
    return RobotModel.from_urdf(
        TWO_LINK_URDF,
        gravity=0.0,
        locked_joints=["joint2"],
        lock_values={"joint2": np.pi / 2},
        validate=False,
    )


def second_order(t, e0, de0, k1, k2):
    """Solution of e'' + k2 e' + k1 e = 0, e(0) = e0, e'(0) = de0 (any damping)."""
    disc = k2**2 - 4 * k1
    if abs(disc) < 1e-12:
        r = -k2 / 2
        return (e0 + (de0 - r * e0) * t) * np.exp(r * t)
    root = np.sqrt(complex(disc))
    r1, r2 = (-k2 + root) / 2, (-k2 - root) / 2
    c1 = (de0 - r2 * e0) / (r1 - r2)
    return np.real(c1 * np.exp(r1 * t) + (e0 - c1) * np.exp(r2 * t))


# ------------------------------------------------------------------ mismatch
@pytest.mark.parametrize(
    "outer",
    [PD(kp=[9.0, 16.0], kd=[6.0, 8.0]), AnalyticMPC.from_damping(zeta=0.9, w0=3.5)],
    ids=["pd", "mpc"],
)
def test_heavier_plant_stops_at_the_steady_state_root(paper_arm, heavy_arm, outer):
    """``k1 M_model(q) (q_ref - q) + G_model(q) = G_plant(q)``, solved on the closed form."""
    model_p, plant_p = cf.PointMassParameters(), cf.PointMassParameters(m2=1.5)
    k1 = np.broadcast_to(outer.k1, (2,))

    def residual(q):
        return (
            cf.mass_matrix(q, model_p) @ (k1 * (Q_REF - q))
            + cf.gravity(q, model_p)
            - cf.gravity(q, plant_p)
        )

    root = fsolve(residual, Q_REF, xtol=1e-14)
    np.testing.assert_allclose(residual(root), 0.0, atol=1e-10)
    options = SimulationOptions(duration=15.0, integrator=TIGHT, record_ee=False)
    run = simulate(heavy_arm, ComputedTorque(paper_arm, outer), Q_REF, Q0, options=options)
    np.testing.assert_allclose(run.q[-1], root, rtol=0, atol=STEADY_ATOL)
    np.testing.assert_allclose(run.v[-1], 0.0, atol=STEADY_ATOL)
    # The offset is real (no integral action), far above the tolerance.
    assert np.min(np.abs(root - Q_REF)) > 1e-2


# ---------------------------------------------------------- viscous friction
@pytest.mark.parametrize("b", [0.0, 1.5, 6.0])
def test_viscous_friction_adds_b_over_m_to_the_damping(one_dof, b):
    kp, kd, e0 = 4.0, 2.0, 0.5
    options = SimulationOptions(duration=6.0, integrator=TIGHT, record_ee=False)
    plant = Plant(one_dof, Friction(viscous=b))
    run = simulate(plant, ComputedTorque(one_dof, PD(kp, kd)), [e0], [0.0], options=options)
    expected = second_order(run.t, e0, 0.0, kp, kd + b / ONE_DOF_M)
    np.testing.assert_allclose(run.error[:, 0], expected, rtol=0, atol=ANALYTIC_ATOL)
    if b:
        without = second_order(run.t, e0, 0.0, kp, kd)
        assert np.max(np.abs(run.error[:, 0] - without)) > 1e-2


def test_viscous_friction_in_the_small_step_linear_regime_of_the_two_link_arm(paper_arm):
    """A 1e-3 rad step on the coupled arm (gravity compensated by the exact model).

    The closed loop is ``e'' = -k1 e - (k2 + M(q)^-1 B) e'``: with M frozen at the
    target, the damping matrix is ``k2 I + M^-1 B`` (``k2 + b / M`` on one joint).
    """
    k1, k2, b = 9.0, 6.0, np.array([0.8, 0.3])
    step = np.array([1e-3, -1e-3])
    q_ref = np.array([0.4, 0.9])
    options = SimulationOptions(duration=4.0, integrator=TIGHT, record_ee=False)
    plant = Plant(paper_arm, Friction(viscous=tuple(b)))
    run = simulate(
        plant, ComputedTorque(paper_arm, PD(k1, k2)), q_ref, q_ref - step, options=options
    )
    M = cf.mass_matrix(q_ref, cf.PointMassParameters())
    # State x = (e, e'): x' = A x with e'' = -k1 e - (k2 + M^-1 B) e'.
    A = np.block(
        [
            [np.zeros((2, 2)), np.eye(2)],
            [-k1 * np.eye(2), -k2 * np.eye(2) - np.linalg.solve(M, np.diag(b))],
        ]
    )
    lam, vec = np.linalg.eig(A)
    coef = np.linalg.solve(vec, np.concatenate([step, np.zeros(2)]))
    linear = np.real(vec[:2] @ (coef[:, None] * np.exp(np.outer(lam, run.t)))).T
    # M(q) varies by O(step) along the run: the residue is O(step^2), 1e-3 of the step.
    np.testing.assert_allclose(run.error, linear, rtol=0, atol=LINEAR_REGIME_ATOL)
    no_friction = second_order(run.t, step[0], 0.0, k1, k2)
    assert np.max(np.abs(run.error[:, 0] - no_friction)) > 1e-2 * step[0]


# ---------------------------------------------------------- Coulomb friction
@pytest.mark.parametrize(
    "outer", [PD(4.0, 2.0), AnalyticMPC.from_damping(zeta=0.8, w0=2.5)], ids=["pd", "mpc"]
)
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_coulomb_dead_band_is_tau_c_over_k1_m(one_dof, outer, side):
    tau_c = 0.6
    k1 = float(outer.k1)
    band = tau_c / (k1 * ONE_DOF_M)
    plant = Plant(one_dof, Friction(coulomb=tau_c))
    controller = ComputedTorque(one_dof, outer)
    options = SimulationOptions(duration=3.0, integrator=TIGHT, record_ee=False)
    inside = simulate(plant, controller, [side * 0.98 * band], [0.0], options=options)
    np.testing.assert_array_equal(inside.q, 0.0)  # held at rest: it never moves
    outside = simulate(plant, controller, [side * 1.02 * band], [0.0], options=options)
    assert np.max(np.abs(outside.q)) > 1e-3 * band
    assert abs(outside.error[-1, 0]) <= band


@pytest.mark.parametrize("e0_over_band", [1.02, 3.0, 10.0])
def test_coulomb_sliding_stops_where_the_analytic_response_first_stops(one_dof, e0_over_band):
    """Sliding one way, ``e - w`` is the free response from ``e0 - w``.

    At its first velocity zero (``t = pi / wd``) the error is ``w - (e0 - w) r``
    with ``r = exp(-pi zeta / sqrt(1 - zeta^2))``, inside the band here, so the
    joint holds there.
    """
    kp, kd, tau_c = 4.0, 2.0, 0.6
    band = tau_c / (kp * ONE_DOF_M)
    e0 = e0_over_band * band
    zeta = kd / (2 * np.sqrt(kp))
    wd = np.sqrt(kp) * np.sqrt(1 - zeta**2)
    stop = band - (e0 - band) * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))
    assert abs(stop) < band
    plant = Plant(one_dof, Friction(coulomb=tau_c))
    options = SimulationOptions(duration=6.0, integrator=TIGHT, record_ee=False)
    run = simulate(plant, ComputedTorque(one_dof, PD(kp, kd)), [e0], [0.0], options=options)
    sliding = run.t < np.pi / wd - 0.05
    expected = band + second_order(run.t[sliding], e0 - band, 0.0, kp, kd)
    np.testing.assert_allclose(run.error[sliding, 0], expected, rtol=0, atol=ANALYTIC_ATOL)
    held = run.t > np.pi / wd + 0.05
    np.testing.assert_allclose(run.error[held, 0], stop, rtol=0, atol=STOP_ATOL)
    np.testing.assert_allclose(run.v[held, 0], 0.0, atol=STICK_VELOCITY)


def test_stuck_joint_coupled_to_a_moving_joint(paper_arm):
    """Joint 1 (tau_c = 100 N m) holds while joint 2 moves, though its PD law pushes it.

    With q1 held at 0.2, v1 = k1 (q1_ref - 0.2) is constant and the computed torque
    gives ``qdd2 = v2 + (M21 / M22) v1``; joint 1 needs the holding torque
    ``f1 = v1 (M11 - M12 M21 / M22)``. Both against the closed form (scipy for q2).
    """
    k1, k2 = 9.0, 6.0
    q0, q_ref = np.array([0.2, 0.5]), np.array([0.4, -0.5])
    plant = Plant(paper_arm, Friction(coulomb=(100.0, 0.0)))
    controller = ComputedTorque(paper_arm, PD(k1, k2))
    options = SimulationOptions(duration=3.0, integrator=TIGHT, record_ee=False)
    run = simulate(plant, controller, q_ref, q0, options=options)
    np.testing.assert_array_equal(run.q[:, 0], 0.2)
    v1 = k1 * (q_ref[0] - q0[0])
    p = cf.PointMassParameters()

    def joint2(t, y):
        M = cf.mass_matrix([0.2, y[0]], p)
        v2 = k1 * (q_ref[1] - y[0]) - k2 * y[1]
        return [y[1], v2 + M[1, 0] / M[1, 1] * v1]

    ref = solve_ivp(joint2, (0, 3.0), [q0[1], 0.0], t_eval=run.t, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(run.q[:, 1], ref.y[0], rtol=0, atol=ANALYTIC_ATOL)
    holding = np.array(
        [plant.friction_torque(q, v, tau)[0] for q, v, tau in zip(run.q, run.v, run.tau)]
    )
    M = np.array([cf.mass_matrix(q, p) for q in run.q])
    expected = v1 * (M[:, 0, 0] - M[:, 0, 1] * M[:, 1, 0] / M[:, 1, 1])
    np.testing.assert_allclose(holding, expected, rtol=0, atol=1e-6)
    # With a Coulomb level below the holding torque at t = 0, joint 1 breaks away.
    weak = Plant(paper_arm, Friction(coulomb=(0.5 * abs(expected[0]), 0.0)))
    moved = simulate(weak, controller, q_ref, q0, options=options)
    assert np.max(np.abs(moved.q[:, 0] - 0.2)) > 1e-2


# --------------------------------------------------------- moving references
SINE = SineReference(center=[0.3, -0.2], amplitude=[0.5, 0.4], frequency=[0.4, 0.7])


def test_feedforward_tracks_a_sine_exactly(paper_arm):
    outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    k1, k2 = float(outer.k1), float(outer.k2)
    options = SimulationOptions(duration=12.0, integrator=TIGHT, record_ee=False)
    run = simulate(paper_arm, ComputedTorque(paper_arm, outer), SINE, SINE.center, options=options)
    # From rest on the sine's centre: e(0) = 0, e'(0) = A w, then e'' + k2 e' + k1 e = 0.
    for j in range(2):
        expected = second_order(run.t, 0.0, SINE.amplitude[j] * SINE.omega[j], k1, k2)
        np.testing.assert_allclose(run.error[:, j], expected, rtol=0, atol=ANALYTIC_ATOL)
    assert np.max(np.abs(run.error[run.t > 8.0])) < TRACKING_ATOL


def test_without_feedforward_the_error_is_the_second_order_frequency_response(paper_arm):
    outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    k1, k2 = float(outer.k1), float(outer.k2)
    options = SimulationOptions(duration=20.0, integrator=TIGHT, record_ee=False)
    run = simulate(
        paper_arm,
        ComputedTorque(paper_arm, outer),
        WithoutFeedforward(SINE),
        SINE.center,
        options=options,
    )
    steady = run.t >= 10.0  # the transient has decayed by exp(-zeta w0 10) ~ 1e-14
    for j in range(2):
        w = SINE.omega[j]
        basis = np.column_stack([np.sin(w * run.t[steady]), np.cos(w * run.t[steady])])
        coef, *_ = np.linalg.lstsq(basis, run.error[steady, j], rcond=None)
        H = k1 / ((1j * w) ** 2 + k2 * (1j * w) + k1)
        np.testing.assert_allclose(
            np.hypot(*coef), abs(1 - H) * SINE.amplitude[j], rtol=FREQUENCY_RESPONSE_RTOL
        )
    # The lag is large against the feed-forward case.
    assert np.max(np.abs(run.error[steady])) > 0.1


def test_ramp_error_with_and_without_feedforward(paper_arm):
    """A ramp of velocity V: zero error with feed-forward, k2 V / k1 without (v = k1 e - k2 qd)."""
    outer = PD(kp=[9.0, 4.0], kd=[6.0, 3.0])
    velocity = np.array([0.3, -0.5])
    ramp = RampReference([0.1, 0.2], velocity)
    options = SimulationOptions(duration=12.0, integrator=TIGHT, record_ee=False)
    controller = ComputedTorque(paper_arm, outer)
    exact = simulate(paper_arm, controller, ramp, ramp.q_start, v0=velocity, options=options)
    np.testing.assert_allclose(exact.error, 0.0, atol=ANALYTIC_ATOL)
    lagging = simulate(
        paper_arm, controller, WithoutFeedforward(ramp), ramp.q_start, options=options
    )
    np.testing.assert_allclose(
        lagging.error[-1], outer.k2 * velocity / outer.k1, atol=ANALYTIC_ATOL
    )
