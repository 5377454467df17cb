"""The offset-free constrained MPC: the disturbance observer against a known acceleration
error, the plain MPC when model = plant, and a heavier plant brought to its target within
the torque limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from twolink_pin.controllers import (
    AccelerationDisturbanceObserver,
    ConstrainedMPC,
    ConstrainedMPCSettings,
    InvalidParameterError,
)

from twolink_pin.models.payload import add_payload
from twolink_pin.simulation.integrator import IntegratorSettings
from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

#: The tuning of the paper's maneuver under 100 N m (tests/test_constrained_mpc.py).
PAPER_SETTINGS = ConstrainedMPCSettings(
    horizon=30, dt=0.01, q_weight=1.0, v_weight=(0.006, 0.01), a_weight=1e-6, tau_max=100.0
)
#: A plant integration tight enough that the observer sees only the model's error.
TIGHT = IntegratorSettings(rtol=1e-11, atol=1e-11)
#: With model = plant the estimate is the observer's RK4 residue (about 1e-6 rad/s^2 with
#: 1-ms steps, the fourth power of the step), which moves the states by 4e-10 rad and the
#: torques by 2.5e-7 N m over the maneuver: the plain MPC's result to these tolerances.
SAME_Q_ATOL = 1e-8
SAME_TAU_ATOL = 1e-5
#: The steady-state error the offset-free MPC must reach on a 50 % heavier second link.
OFFSET_ATOL = 1e-4
MISMATCH_TARGET = np.array([np.pi / 4, -np.pi / 4])


class UnitInertia:
    """``M = I``, no bias: the model predicts ``qdd = tau`` exactly under a held torque."""

    nq = nv = 2

    def mass_matrix(self, q):
        return np.eye(2)

    def nonlinear_effects(self, q, v):
        return np.zeros(2)

    def inverse_dynamics(self, q, v, a):
        return np.asarray(a, dtype=float)

    def difference(self, q0, q1):
        return np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float)


@pytest.fixture(scope="module")
def arm():
    return paper_robot()


def _run(plant, model, settings, target=Q_REF, duration=1.5, integrator=None, raw=None):
    controller = ConstrainedMPC(model, settings)
    if raw is not None:
        compute = controller.compute

        def recording(t, q, v, ref):
            out = compute(t, q, v, ref)
            raw.append(out.tau.copy())
            return out

        controller.compute = recording
    options = SimulationOptions(
        duration=duration, control_rate=100.0, torque_limits=100.0, record_ee=False,
        **({"integrator": integrator} if integrator else {}),
    )  # fmt: skip
    return simulate(plant, controller, target, Q0, options=options), controller


# ------------------------------------------------------------------ the observer
def test_observer_converges_to_a_constant_acceleration_error_at_its_filter_rate():
    """Plant ``qdd = tau + d``: the estimate after k periods is ``d (1 - exp(-k dt / T))``."""
    d = np.array([0.7, -2.0])
    dt, T = 0.01, 0.05
    observer = AccelerationDisturbanceObserver(UnitInertia(), T)
    q, v = np.zeros(2), np.zeros(2)
    for k in range(40):
        tau = np.array([np.sin(k), np.cos(k)])  # any held torque
        observer.update(k * dt, q, v)
        np.testing.assert_allclose(
            observer.estimate, d * (1.0 - np.exp(-k * dt / T)), rtol=1e-9, atol=1e-12
        )
        observer.record(k * dt, q, v, tau)
        a = tau + d
        q, v = q + dt * v + 0.5 * dt * dt * a, v + dt * a


def test_observer_refuses_a_time_constant_that_is_not_positive():
    with pytest.raises(InvalidParameterError, match="disturbance_time_constant"):
        AccelerationDisturbanceObserver(UnitInertia(), 0.0)


@pytest.mark.parametrize(
    ("key", "value"), [("offset_free", "yes"), ("disturbance_time_constant", -1.0)]
)
def test_settings_refuse_bad_values_by_name(key, value):
    with pytest.raises(InvalidParameterError) as info:
        dataclasses.replace(PAPER_SETTINGS, **{key: value})
    assert info.value.name == key


# ------------------------------------------------------------------ model = plant
def test_with_model_equal_to_plant_it_is_the_plain_mpc(arm):
    plain, _ = _run(arm, arm, PAPER_SETTINGS, integrator=TIGHT)
    free, controller = _run(
        arm, arm, dataclasses.replace(PAPER_SETTINGS, offset_free=True), integrator=TIGHT
    )
    np.testing.assert_allclose(free.q, plain.q, rtol=0, atol=SAME_Q_ATOL)
    np.testing.assert_allclose(free.tau, plain.tau, rtol=0, atol=SAME_TAU_ATOL)
    assert np.abs(controller.disturbance).max() < 1e-5
    assert controller.stats.fallbacks == 0
    assert len(controller.stats.as_dict()["disturbance"]) == 2


def test_plain_mpc_keeps_no_estimate(arm):
    controller = ConstrainedMPC(arm, PAPER_SETTINGS)
    np.testing.assert_array_equal(controller.disturbance, 0.0)
    assert "disturbance" not in controller.stats.as_dict()
    assert controller.describe()["offset_free"] is False


# ------------------------------------------------------------------ model error
def test_heavier_plant_reaches_the_target_within_the_torque_limits(arm):
    heavy = add_payload(arm, 0.5)  # the second link 50 % heavier than the model
    raw: list[np.ndarray] = []
    plain, _ = _run(heavy, arm, PAPER_SETTINGS, MISMATCH_TARGET, duration=3.0)
    settings = dataclasses.replace(PAPER_SETTINGS, offset_free=True)
    free, controller = _run(heavy, arm, settings, MISMATCH_TARGET, duration=3.0, raw=raw)
    # measured: the plain MPC stops (-3.7e-3, +6.8e-3) rad short; offset-free ends ~1e-6 rad
    assert np.abs(plain.error[-1]).min() > 1e-3
    np.testing.assert_allclose(free.error[-1], 0.0, atol=OFFSET_ATOL)
    # The compensation is inside the QP's torque constraints: the law never asks for more.
    assert np.abs(np.array(raw)).max() <= 100.0
    assert controller.stats.clipped == 0 and controller.stats.fallbacks == 0
    # At rest the estimate is the acceleration the model expects of the held torque.
    tau_end = raw[-1]
    expected = -np.linalg.solve(
        arm.mass_matrix(free.q[-1]), tau_end - arm.nonlinear_effects(free.q[-1], np.zeros(2))
    )
    np.testing.assert_allclose(controller.disturbance, expected, rtol=1e-3, atol=1e-4)
