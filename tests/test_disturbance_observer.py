"""controllers/disturbance_observer.py: the model's RK4 prediction over a control period is the
plain one (``np.linalg.solve`` per stage, the model called per stage) to the bit, on vector and
non-vector configurations, with the model's methods or Pinocchio called directly
(models/stage_dynamics.py; the model's methods with the fast paths off); a singular mass
matrix raises ``LinAlgError`` as ``np.linalg.solve`` does."""

from __future__ import annotations

import math

import numpy as np
import pytest
from twolink_pin.controllers import (
    AccelerationDisturbanceObserver,
    ConstrainedMPC,
    ConstrainedMPCSettings,
)
from twolink_pin.controllers.disturbance_observer import (
    MAX_PREDICTION_STEP,
    MAX_PREDICTION_STEPS,
    DynamicsFunctions,
)
from twolink_pin.controllers.reference import ConstantReference

from twolink_pin import fast_paths
from twolink_pin.models import robots
from twolink_pin.models.stage_dynamics import PinocchioStageDynamics, stage_dynamics_for

ROBOTS = ("two_link", "ur5", "panda", "double_pendulum_continuous")
#: Control periods [s]: one RK4 step, ten steps, a capped count of longer steps.
PERIODS = (1e-3, 0.01, 0.0137, 0.1)


def _plain_prediction(model, q, v, tau, dt):
    """The RK4 of the observer's docstring, one ``np.linalg.solve`` and model call per stage."""
    steps = min(MAX_PREDICTION_STEPS, max(1, math.ceil(dt / MAX_PREDICTION_STEP - 1e-9)))
    h = dt / steps
    integrate = getattr(model, "integrate", None)

    def step(q, dq):
        return integrate(q, dq) if integrate is not None else q + dq

    def acc(q, v):
        return np.linalg.solve(model.mass_matrix(q), tau - model.nonlinear_effects(q, v))

    for _ in range(steps):
        k1q, k1v = v, acc(q, v)
        k2q = v + 0.5 * h * k1v
        k2v = acc(step(q, 0.5 * h * k1q), k2q)
        k3q = v + 0.5 * h * k2v
        k3v = acc(step(q, 0.5 * h * k2q), k3q)
        k4q = v + h * k3v
        k4v = acc(step(q, h * k3q), k4q)
        q = step(q, h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q))
        v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return v


@pytest.mark.parametrize("name", ROBOTS)
def test_prediction_is_the_plain_rk4_to_the_bit(name):
    robot = robots.load_robot(name, gravity=10.0)
    rng = np.random.default_rng(3)
    observer = AccelerationDisturbanceObserver(robot, 0.05)
    for dt in PERIODS:
        q = robot.configuration(rng.uniform(-1.0, 1.0, robot.nv))
        v, tau = rng.normal(0.0, 1.0, robot.nv), rng.normal(0.0, 5.0, robot.nv)
        expected = _plain_prediction(robot, q, v, tau, dt)
        np.testing.assert_array_equal(observer.predict_velocity(q, v, tau, dt), expected)


def test_estimate_sequence_is_the_plain_one_to_the_bit():
    robot = robots.load_robot("two_link", gravity=10.0)
    rng = np.random.default_rng(5)
    observer = AccelerationDisturbanceObserver(robot, 0.05)
    estimate = np.zeros(2)
    q, v, t = np.array([-1.0, 1.2]), np.array([0.3, -0.2]), 0.0
    for _ in range(20):
        tau = rng.normal(0.0, 10.0, 2)
        observer.record(t, q, v, tau)
        q1, v1 = q + 0.01 * v, v + rng.normal(0.0, 0.05, 2)
        t1 = t + 0.01
        dt = t1 - t
        v_pred = _plain_prediction(robot, q, v, tau, dt)
        gain = -math.expm1(-dt / 0.05)
        estimate = estimate + gain * ((v1 - v_pred) / dt - estimate)
        t, q, v = t1, q1, v1
        np.testing.assert_array_equal(observer.update(t, q, v), estimate)


class SingularInertia:
    """``M`` of rank one: no acceleration solves the model."""

    nq = nv = 2

    def mass_matrix(self, q):
        return np.ones((2, 2))

    def nonlinear_effects(self, q, v):
        return np.zeros(2)


def test_a_singular_mass_matrix_raises_as_numpy_solve_does():
    observer = AccelerationDisturbanceObserver(SingularInertia(), 0.05)
    with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
        observer.predict_velocity(np.zeros(2), np.zeros(2), np.ones(2), 0.01)


@pytest.mark.parametrize("name", ROBOTS)
def test_prediction_with_direct_pinocchio_functions_is_the_plain_one_to_the_bit(name):
    robot = robots.load_robot(name, gravity=10.0)
    functions = PinocchioStageDynamics(robot)
    assert isinstance(functions, DynamicsFunctions)
    observer = AccelerationDisturbanceObserver(robot, 0.05, functions)
    rng = np.random.default_rng(7)
    for dt in PERIODS:
        q = robot.configuration(rng.uniform(-1.0, 1.0, robot.nv))
        v, tau = rng.normal(0.0, 1.0, robot.nv), rng.normal(0.0, 5.0, robot.nv)
        expected = _plain_prediction(robot, q, v, tau, dt)
        np.testing.assert_array_equal(observer.predict_velocity(q, v, tau, dt), expected)


def test_with_fast_paths_off_the_observer_calls_the_model(monkeypatch):
    robot = robots.load_robot("two_link", gravity=10.0)
    calls = []
    mass_matrix = robot.mass_matrix
    monkeypatch.setattr(robot, "mass_matrix", lambda q: calls.append(1) or mass_matrix(q))
    observer = AccelerationDisturbanceObserver(robot, 0.05, PinocchioStageDynamics(robot))
    q, v, tau = np.array([0.2, -0.4]), np.array([0.5, 0.1]), np.array([3.0, 1.0])
    fast = observer.predict_velocity(q, v, tau, 0.01)
    assert calls == []
    with fast_paths.disabled():
        plain = observer.predict_velocity(q, v, tau, 0.01)
    assert len(calls) == 40
    np.testing.assert_array_equal(fast, plain)


def test_offset_free_controller_steps_are_identical_with_either_form():
    """The same measured states through two offset-free controllers: identical torques."""
    robot = robots.load_robot("two_link", gravity=10.0)
    settings = ConstrainedMPCSettings(horizon=20, dt=0.01, tau_max=100.0, offset_free=True)
    plain = ConstrainedMPC(robot, settings)
    direct = ConstrainedMPC(robot, settings, stage_dynamics_for(robot))
    assert direct.observer._functions is not None and plain.observer._functions is None
    rng = np.random.default_rng(1)
    reference = ConstantReference(np.full(2, 0.5), 2)
    q, v = np.zeros(2), np.zeros(2)
    for step in range(20):
        t = 0.01 * step
        ref = reference.sample(t)
        a, b = plain.compute(t, q, v, ref), direct.compute(t, q, v, ref)
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(plain.disturbance, direct.disturbance)
        q, v = q + 0.01 * v, v + rng.normal(0.0, 0.1, 2)
