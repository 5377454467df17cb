"""Plant, Friction and MeasurementNoise: validation, determinism and what the noise touches."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from twolink_pin.controllers import AnalyticMPC, ComputedTorque, ReferenceSample

from twolink_pin import (
    IntegratorSettings,
    ParameterError,
    SimulationOptions,
    load_two_link,
    simulate,
)
from twolink_pin.simulation.plant import Friction, MeasurementNoise, Plant

TIGHT = IntegratorSettings(rtol=1e-10, atol=1e-10)
# Zero-std noise integrates interval by interval: same ODE, other step grid.
GRID_ATOL = 1e-8
# Central differences of the recorded velocity at 0.1 ms against ABA [rad/s^2].
ACCEL_ATOL = 1e-4
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])
NOISE = MeasurementNoise(q_std=1e-3, v_std=1e-2, seed=1)


@pytest.fixture(scope="module")
def mpc(paper_arm):
    return ComputedTorque(paper_arm, AnalyticMPC.from_damping(zeta=0.9, w0=3.5))


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"viscous": -0.1}, "friction.viscous"),
        ({"viscous": float("nan")}, "friction.viscous"),
        ({"coulomb": [0.1, -1.0]}, "friction.coulomb"),
        ({"coulomb": "0.5"}, "friction.coulomb"),
        ({"coulomb": []}, "friction.coulomb"),
        ({"coulomb": [[1.0]]}, "friction.coulomb"),
        ({"viscous": True}, "friction.viscous"),
        ({"stick_velocity": 0.0}, "friction.stick_velocity"),
        ({"stick_time": float("inf")}, "friction.stick_time"),
    ],
)
def test_bad_friction(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        Friction(**kwargs)


def test_friction_per_joint_and_zero():
    f = Friction(viscous=0.1, coulomb=[0.5, 0.2])
    assert f.viscous == (0.1,) and f.coulomb == (0.5, 0.2)
    b, tc = f.per_joint(2)
    np.testing.assert_array_equal(b, [0.1, 0.1])
    np.testing.assert_array_equal(tc, [0.5, 0.2])
    assert Friction().is_zero and not f.is_zero
    assert Friction(0.1) == Friction(viscous=[0.1])  # frozen, comparable (sweeps)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"q_std": -1e-3}, "noise.q_std"),
        ({"v_std": [1e-3, float("inf")]}, "noise.v_std"),
        ({"seed": -1}, "noise.seed"),
        ({"seed": 1.5}, "noise.seed"),
        ({"seed": True}, "noise.seed"),
        ({"rate": 0.0}, "noise.rate"),
        ({"rate": float("nan")}, "noise.rate"),
    ],
)
def test_bad_noise(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        MeasurementNoise(**kwargs)


def test_plant_checks_per_joint_sizes_and_types(paper_arm):
    with pytest.raises(ParameterError, match="friction.coulomb"):
        Plant(paper_arm, Friction(coulomb=[0.1, 0.2, 0.3]))
    with pytest.raises(ParameterError, match="noise.q_std"):
        Plant(paper_arm, noise=MeasurementNoise(q_std=[1e-3] * 3))
    with pytest.raises(ParameterError, match="plant.model"):
        Plant("two_link")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="plant.friction"):
        Plant(paper_arm, friction=0.1)  # type: ignore[arg-type]
    plant = Plant(paper_arm, Friction(coulomb=[0.1, 0.2]))
    assert (plant.nq, plant.nv, plant.has_friction) == (2, 2, True)


def test_noise_rate_is_bounded(paper_arm, mpc):
    plant = Plant(paper_arm, noise=MeasurementNoise(q_std=1e-3, rate=1e7))
    with pytest.raises(ParameterError, match="noise.rate"):
        simulate(plant, mpc, Q_REF, Q0, options=SimulationOptions(duration=1.0))


# ----------------------------------------------------------------- noise law
def test_noise_samples_are_seeded_held_draws_and_extend_with_duration():
    noise = MeasurementNoise(q_std=[1e-3, 2e-3], v_std=0.5, seed=4, rate=200.0)
    nq1, nv1 = noise.samples(1.0, 2)
    nq2, nv2 = noise.samples(2.0, 2)
    assert nq1.shape == (201, 2) and nq2.shape == (401, 2)
    np.testing.assert_array_equal(nq2[:201], nq1)
    np.testing.assert_array_equal(nv2[:201], nv1)
    z = np.random.default_rng(4).standard_normal((201, 4))
    np.testing.assert_array_equal(nq1, z[:, :2] * [1e-3, 2e-3])
    np.testing.assert_array_equal(nv1, z[:, 2:] * 0.5)
    np.testing.assert_array_equal(noise.index([0.0, 0.0049, 0.005, 0.0151]), [0, 0, 1, 3])


@pytest.mark.parametrize("control_rate", [None, 100.0], ids=["continuous", "sampled"])
def test_same_seed_same_run_other_seed_other_run(paper_arm, mpc, control_rate):
    options = SimulationOptions(duration=2.0, control_rate=control_rate)
    a = simulate(Plant(paper_arm, noise=NOISE), mpc, Q_REF, Q0, options=options)
    b = simulate(Plant(paper_arm, noise=NOISE), mpc, Q_REF, Q0, options=options)
    for name in ("q", "v", "tau", "v_cmd", "error"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    other = MeasurementNoise(q_std=1e-3, v_std=1e-2, seed=2)
    c = simulate(Plant(paper_arm, noise=other), mpc, Q_REF, Q0, options=options)
    assert np.max(np.abs(a.tau - c.tau)) > 1e-2
    assert np.max(np.abs(a.q - c.q)) > 1e-6


@pytest.mark.parametrize("control_rate", [None, 100.0], ids=["continuous", "sampled"])
def test_zero_std_is_noise_free(paper_arm, mpc, control_rate):
    options = SimulationOptions(duration=2.0, control_rate=control_rate, integrator=TIGHT)
    clean = simulate(paper_arm, mpc, Q_REF, Q0, options=options)
    zero = simulate(
        Plant(paper_arm, noise=MeasurementNoise(seed=9)), mpc, Q_REF, Q0, options=options
    )
    np.testing.assert_allclose(zero.q, clean.q, rtol=0, atol=GRID_ATOL)
    np.testing.assert_allclose(zero.v, clean.v, rtol=0, atol=GRID_ATOL)
    np.testing.assert_allclose(zero.tau, clean.tau, rtol=0, atol=100 * GRID_ATOL)


def test_noise_reaches_the_controller_only(paper_arm, mpc):
    """Recorded q, v are the plant's; recorded tau is the law on the noisy measurement;
    the plant's acceleration is ABA of its own state under that torque."""
    noise = MeasurementNoise(q_std=2e-3, v_std=2e-2, seed=5, rate=250.0)
    options = SimulationOptions(duration=1.0, output_dt=1e-4, integrator=TIGHT)
    run = simulate(Plant(paper_arm, noise=noise), mpc, Q_REF, Q0, options=options)
    n_q, n_v = noise.samples(1.0, 2)
    k = noise.index(run.t)
    zero = np.zeros(2)
    for i in range(0, len(run.t), 97):
        sample = ReferenceSample(Q_REF, zero, zero)
        measured = mpc.compute(run.t[i], run.q[i] + n_q[k[i]], run.v[i] + n_v[k[i]], sample)
        np.testing.assert_allclose(run.tau[i], measured.tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.error, Q_REF - run.q, atol=1e-15)
    # Inside a noise interval the torque is smooth: compare dv/dt with ABA(q, v, tau).
    inside = np.flatnonzero((k[:-2] == k[2:]) & (np.arange(len(k) - 2) % 37 == 0)) + 1
    dt = options.output_dt
    for i in inside:
        fd = (run.v[i + 1] - run.v[i - 1]) / (2 * dt)
        aba = pin.aba(paper_arm.model, paper_arm.data, run.q[i], run.v[i], run.tau[i])
        np.testing.assert_allclose(fd, aba, rtol=0, atol=ACCEL_ATOL)


def test_noise_with_friction_is_deterministic(paper_arm, mpc):
    plant = Plant(paper_arm, Friction(viscous=0.1, coulomb=0.5), NOISE)
    options = SimulationOptions(duration=1.0)
    a = simulate(plant, mpc, Q_REF, Q0, options=options)
    b = simulate(plant, mpc, Q_REF, Q0, options=options)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


# ------------------------------------------------------------------ friction
def test_friction_torque_is_viscous_plus_coulomb_when_sliding(paper_arm):
    plant = Plant(paper_arm, Friction(viscous=[0.2, 0.4], coulomb=[0.5, 1.0]))
    q, v, tau = np.array([0.3, -0.4]), np.array([1.5, -2.0]), np.array([3.0, 1.0])
    np.testing.assert_allclose(
        plant.friction_torque(q, v, tau), [0.2 * 1.5 + 0.5, -0.4 * 2.0 - 1.0], atol=1e-15
    )
    qdd = plant.forward_dynamics_function()(q, v, tau)
    expected = pin.aba(
        paper_arm.model, paper_arm.data, q, v, tau - plant.friction_torque(q, v, tau)
    )
    np.testing.assert_allclose(qdd, expected, atol=1e-12)


def test_stuck_joint_friction_is_the_holding_torque_at_rest(paper_arm):
    """At rest with |tau - G| < tau_c on both joints, the plant holds: qdd = 0, tau_f = tau - G."""
    plant = Plant(paper_arm, Friction(coulomb=50.0))
    q, v = np.array([0.3, -0.4]), np.zeros(2)
    tau = paper_arm.gravity_torque(q) + np.array([10.0, -20.0])
    np.testing.assert_allclose(plant.forward_dynamics_function()(q, v, tau), 0.0, atol=1e-12)
    np.testing.assert_allclose(plant.friction_torque(q, v, tau), [10.0, -20.0], atol=1e-12)


def test_no_friction_uses_the_plain_forward_dynamics(paper_arm):
    plant = Plant(paper_arm, Friction())
    assert plant.forward_dynamics_function() == paper_arm.forward_dynamics
    np.testing.assert_array_equal(plant.friction_torque(Q0, np.ones(2), np.ones(2)), 0.0)


def test_plain_plant_equals_the_model(paper_arm, mpc):
    options = SimulationOptions(duration=1.0)
    a = simulate(paper_arm, mpc, Q_REF, Q0, options=options)
    b = simulate(Plant(load_two_link(gravity=10.0)), mpc, Q_REF, Q0, options=options)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
