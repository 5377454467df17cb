"""The adaptive computed torque of Slotine and Li (1987): the law, its Lyapunov function,
the payload estimate's convergence and the tracking error where the paper's laws stop short.

Independent references: ``M``, ``C`` and ``G`` of Pinocchio (``crba``,
``computeCoriolisMatrix``, ``computeGeneralizedGravity``) on the plant, the
true payload that :func:`~twolink_pin.models.payload.add_payload` adds, and the
analytic MPC (computed torque on the nominal model) on the same plant.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from twolink_pin.controllers import (
    AnalyticMPC,
    ComputedTorque,
    ConstantReference,
    ReferenceSample,
    SineReference,
)
from twolink_pin.controllers.adaptive import AdaptiveComputedTorque, AdaptiveSettings
from twolink_pin.controllers.exceptions import DimensionError, InvalidParameterError

from twolink_pin.models import robots
from twolink_pin.models.payload import add_payload
from twolink_pin.models.regressor import PinocchioRegressor
from twolink_pin.simulation.simulator import SimulationOptions, simulate

#: The law's torque against M a_r + C v_r + G + K_D s from Pinocchio [N m].
TORQUE_ATOL = 1e-10
PAPER_Q0 = np.array([-np.pi / 2, np.pi / 2])
PAYLOAD_TARGET = np.array([np.pi / 4, -np.pi / 4])


@pytest.fixture(scope="module")
def arm():
    return robots.load_robot("two_link", gravity=10.0)


@pytest.fixture(scope="module")
def ur5():
    return robots.load_robot("ur5", gravity=9.81)


def _gains(robot, lam=5.0):
    """``K_D = 2 Lambda M_ii(q_n)`` [N m s/rad]: ``s`` decays at about ``2 Lambda``."""
    return AdaptiveSettings(
        lam=lam, sliding_gain=tuple(2 * lam * np.diag(robot.mass_matrix(robot.neutral()))),
        gamma=1.0,
    )  # fmt: skip


def _run(plant, controller, reference, q0, duration, rate=1000.0):
    options = SimulationOptions(duration=duration, output_dt=1.0 / rate, control_rate=rate)
    return simulate(plant, controller, reference, q0, options=options)


# ------------------------------------------------------------------ the law
def test_torque_is_the_reference_form_plus_damping(arm):
    """With the true parameters: ``tau = M a_r + C(q, qd) v_r + G + K_D s``."""
    plant = add_payload(arm, 0.5)
    settings = AdaptiveSettings(lam=(3.0, 4.0), sliding_gain=(20.0, 7.0))
    law = AdaptiveComputedTorque(PinocchioRegressor(arm, "payload"), settings, theta0=[0.5])
    rng = np.random.default_rng(0)
    lam, kd = np.array([3.0, 4.0]), np.array([20.0, 7.0])
    for _ in range(4):
        q, v, qd, vd, ad = (rng.normal(size=2) for _ in range(5))
        law.reset()
        out = law.compute(0.0, q, v, ReferenceSample(qd, vd, ad))
        e, de = qd - q, vd - v
        v_r, a_r, s = vd + lam * e, ad + lam * de, de + lam * e
        M = pin.crba(plant.model, plant.data, q)
        C = pin.computeCoriolisMatrix(plant.model, plant.data, q, v).copy()
        G = pin.computeGeneralizedGravity(plant.model, plant.data, q)
        np.testing.assert_allclose(out.tau, M @ a_r + C @ v_r + G + kd * s, atol=TORQUE_ATOL)
        np.testing.assert_allclose(out.v_cmd, a_r, atol=0)


def test_update_is_euler_of_gamma_y_transpose_s_then_projected(arm):
    regressor = PinocchioRegressor(arm, "payload", payload_max=2.0)
    law = AdaptiveComputedTorque(regressor, AdaptiveSettings(lam=2.0, sliding_gain=5.0, gamma=3.0))
    q, v = np.array([0.3, -0.2]), np.array([0.1, 0.4])
    ref = ReferenceSample(np.array([0.5, 0.1]), np.zeros(2), np.zeros(2))
    law.compute(0.0, q, v, ref)
    e, de = ref.q - q, ref.v - v
    s = de + 2.0 * e
    Y, _ = regressor.regressor(q, v, ref.v + 2.0 * e, ref.a + 2.0 * de)
    law.compute(0.004, q, v, ref)
    np.testing.assert_allclose(law.theta, np.clip(0.004 * 3.0 * Y.T @ s, 0.0, 2.0), rtol=1e-14)
    np.testing.assert_array_equal(law.stats.t, [0.0, 0.004])
    columns = law.stats.columns()
    assert list(columns) == ["t", "payload.mass"]
    np.testing.assert_array_equal(columns["payload.mass"], [0.0, law.theta[0]])
    law.reset()
    assert law.stats.t.size == 0 and law.theta[0] == 0.0


def test_gain_is_gamma_times_the_inverse_metric(arm):
    regressor = PinocchioRegressor(arm, "inertia")
    law = AdaptiveComputedTorque(regressor, AdaptiveSettings(gamma=0.5))
    np.testing.assert_allclose(
        law.gain @ regressor.parameter_metric(), 0.5 * np.eye(20), atol=1e-12
    )


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"lam": 0.0}, "lam"),
        ({"lam": (1.0, -1.0)}, "lam"),
        ({"sliding_gain": float("inf")}, "sliding_gain"),
        ({"gamma": -1.0}, "gamma"),
        ({"gamma": True}, "gamma"),
        ({"dt": 0.0}, "dt"),
    ],
)
def test_settings_refuse_bad_gains(kwargs, name):
    with pytest.raises(InvalidParameterError) as info:
        AdaptiveSettings(**kwargs)
    assert info.value.name == name


def test_sizes_are_checked(arm):
    regressor = PinocchioRegressor(arm, "payload")
    with pytest.raises(DimensionError, match="sliding_gain has 3 values, expected 2"):
        AdaptiveComputedTorque(regressor, AdaptiveSettings(sliding_gain=(1.0, 2.0, 3.0)))
    with pytest.raises(DimensionError, match="theta0 has 2 values, expected 1"):
        AdaptiveComputedTorque(regressor, theta0=[0.1, 0.2])


# ------------------------------------------------------------------ Lyapunov
#: Control period of the Lyapunov check [s]: the law is sampled, so V decreases by
#: dt s^T K_D s per period up to terms of order dt^2.
LYAPUNOV_DT = 2.5e-4
#: Slack for an increase of V between two periods, as a fraction of V(0), left to the
#: sampling's second-order residue. Measured: V decreases at every period (the largest
#: change is -3.0e-6 V(0) with the payload set, -6.8e-6 V(0) with the inertia set,
#: whose projection is active at every period on the arm's point masses).
LYAPUNOV_RTOL = 1e-6


@pytest.mark.parametrize("estimate", ["payload", "inertia"])
def test_lyapunov_function_does_not_increase(arm, estimate):
    """``V = 1/2 s^T M s + 1/2 theta~^T Gamma^-1 theta~`` along a run with a 0.5 kg
    payload the model does not know, from rest on the paper's step."""
    plant = add_payload(arm, 0.5)
    regressor = PinocchioRegressor(arm, estimate)
    law = AdaptiveComputedTorque(regressor, _gains(arm, lam=2.0))
    theta = regressor.parameters_of(plant)
    reference = ConstantReference(PAYLOAD_TARGET, nv=2)
    traj = _run(plant, law, reference, PAPER_Q0, duration=0.5, rate=1.0 / LYAPUNOV_DT)
    stats = law.stats
    np.testing.assert_allclose(stats.t, traj.t[: len(stats.t)], atol=1e-12)
    lam = np.asarray(law.lam)
    gain_inv = np.linalg.inv(law.gain)
    V = []
    for k in range(len(stats.t)):
        q, v = traj.q[k], traj.v[k]
        s = lam * (PAYLOAD_TARGET - q) - v
        M = plant.mass_matrix(q)
        dtheta = theta - stats.theta[k]
        V.append(0.5 * s @ M @ s + 0.5 * dtheta @ gain_inv @ dtheta)
    V = np.array(V)
    increase = np.max(np.diff(V))
    assert increase <= LYAPUNOV_RTOL * V[0], (increase, V[0])
    assert V[-1] < 0.5 * V[0]


# ------------------------------------------------------------------ convergence
def test_payload_estimate_converges_under_a_sine_on_the_arm(arm):
    """True payload 0.5 kg, model 0: within 3 % from 2 s on (measured: 1.9 %, the
    estimate's ripple at 1 kHz), the error of the order of the 1 kHz sampling from 3 s
    on (measured 5.1e-4 rad; the exact model under the same sampling leaves ~6e-4 rad)."""
    plant = add_payload(arm, 0.5)
    law = AdaptiveComputedTorque(PinocchioRegressor(arm, "payload"), _gains(arm))
    reference = SineReference(PAYLOAD_TARGET, 0.5, 0.5)
    traj = _run(plant, law, reference, PAYLOAD_TARGET, duration=5.0)
    stats = law.stats
    late = stats.t >= 2.0
    assert np.max(np.abs(stats.theta[late, 0] - 0.5)) < 0.015
    assert np.max(np.abs(traj.error[traj.t >= 3.0])) < 1e-3


def test_payload_estimate_converges_on_a_step_and_the_error_vanishes(arm):
    """Where the paper's MPC stops (0.20, 0.35) rad short, the adaptive law reaches the
    target and learns the payload (the step of examples/scenarios/payload.toml)."""
    plant = add_payload(arm, 0.5)
    law = AdaptiveComputedTorque(PinocchioRegressor(arm, "payload"), _gains(arm, lam=2.5))
    reference = ConstantReference(PAYLOAD_TARGET, nv=2)
    traj = _run(plant, law, reference, PAPER_Q0, duration=8.0)
    assert abs(law.stats.final[0] - 0.5) < 1e-4
    assert np.max(np.abs(traj.error[-1])) < 1e-5
    mpc = ComputedTorque(arm, AnalyticMPC.from_damping(zeta=0.9, w0=3.5))
    paper = simulate(plant, mpc, reference, PAPER_Q0, options=SimulationOptions(duration=8.0))
    assert np.min(np.abs(paper.error[-1])) > 0.1


def test_payload_estimate_converges_on_the_ur5(ur5):
    """1.5 kg at the UR5's end effector, its documented step (+0.5 rad on every joint)."""
    plant = add_payload(ur5, 1.5)
    law = AdaptiveComputedTorque(PinocchioRegressor(ur5, "payload"), _gains(ur5))
    q0 = ur5.neutral()
    reference = ConstantReference(ur5.integrate(q0, np.full(6, 0.5)), nv=6)
    traj = _run(plant, law, reference, q0, duration=5.0)
    assert abs(law.stats.final[0] - 1.5) < 2e-3
    assert np.max(np.abs(traj.error[-1])) < 1e-4


def test_stats_reach_a_json_report(arm):
    law = AdaptiveComputedTorque(PinocchioRegressor(arm, "payload"))
    law.compute(
        0.0, PAPER_Q0, np.zeros(2), ReferenceSample(PAYLOAD_TARGET, np.zeros(2), np.zeros(2))
    )
    doc = json.loads(json.dumps({"c": law.describe(), "s": law.stats.as_dict()}))
    assert doc["s"]["estimate"] == {"payload.mass": 0.0}
    assert doc["c"]["parameters"] == ["payload.mass"] and doc["c"]["dt"] == 1e-3
