"""The joint-torque regressor of twolink_pin.models.regressor against Pinocchio's own dynamics.

Independent references: ``pin.rnea`` (``M a + C v + G`` of the plant), the
Coriolis matrix of ``pin.computeCoriolisMatrix`` and the mass matrix of
``pin.crba`` (with a central difference of ``M`` for ``dM/dt``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from twolink_pin.controllers.regressor import RegressorDynamics

from twolink_pin.exceptions import ParameterError
from twolink_pin.models import robots
from twolink_pin.models.payload import add_payload
from twolink_pin.models.regressor import (
    PinocchioRegressor,
    from_pseudo_inertia,
    pseudo_inertia,
)

#: The regressor times the true parameters against Pinocchio's RNEA [N m].
RNEA_ATOL = 1e-10
#: Central differences of M(q) with a 1e-6 rad step [kg m^2 / s].
FD_ATOL = 1e-6
PAYLOAD = {"two_link": 0.5, "ur5": 1.5}


@pytest.fixture(scope="module", params=["two_link", "ur5"])
def robot(request):
    return robots.load_robot(request.param, gravity=9.81)


def _states(robot, n=5, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = robot.integrate(robot.neutral(), rng.uniform(-2.0, 2.0, robot.nv))
        yield q, *(rng.normal(size=robot.nv) for _ in range(3))


def _true(robot, estimate):
    """(regressor on the model, plant, true theta of the plant)."""
    regressor = PinocchioRegressor(robot, estimate)
    if estimate == "payload":
        plant = add_payload(robot, PAYLOAD[robot.name])
        return regressor, plant, np.array([PAYLOAD[robot.name]])
    plant = add_payload(robot, PAYLOAD[robot.name])  # the inertia set covers any plant
    return regressor, plant, regressor.parameters_of(plant)


@pytest.mark.parametrize("estimate", ["payload", "inertia"])
def test_regressor_times_true_parameters_is_rnea(robot, estimate):
    regressor, plant, theta = _true(robot, estimate)
    for q, v, _, a in _states(robot):
        Y, tau0 = regressor.regressor(q, v, v, a)
        assert Y.shape == (robot.nv, len(theta))
        desired = pin.rnea(plant.model, plant.data, q, v, a)
        np.testing.assert_allclose(Y @ theta + tau0, desired, rtol=0, atol=RNEA_ATOL)


@pytest.mark.parametrize("estimate", ["payload", "inertia"])
def test_reference_form_uses_the_coriolis_matrix(robot, estimate):
    """``Y(q, v, v_r, a_r) theta = M a_r + C(q, v) v_r + G`` with two different velocities."""
    regressor, plant, theta = _true(robot, estimate)
    model, data = plant.model, plant.data
    for q, v, v_ref, a_ref in _states(robot, seed=1):
        Y, tau0 = regressor.regressor(q, v, v_ref, a_ref)
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        G = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(
            Y @ theta + tau0, M @ a_ref + C @ v_ref + G, rtol=0, atol=RNEA_ATOL
        )


def test_coriolis_of_the_regressor_makes_mdot_minus_2c_skew(robot):
    """The Lyapunov argument of the adaptive law: ``x^T (dM/dt - 2 C) x = 0``."""
    regressor = PinocchioRegressor(robot, "inertia")
    theta = regressor.nominal_parameters()
    zero = np.zeros(robot.nv)
    eps = 1e-6
    for q, v, _, _ in _states(robot, n=3, seed=2):
        G = regressor.regressor(q, v, zero, zero)[0] @ theta
        C = np.column_stack(
            [regressor.regressor(q, v, e, zero)[0] @ theta - G for e in np.eye(robot.nv)]
        )
        Mdot = (
            robot.mass_matrix(robot.integrate(q, eps * v))
            - robot.mass_matrix(robot.integrate(q, -eps * v))
        ) / (2 * eps)
        N = Mdot - 2 * C
        np.testing.assert_allclose(N, -N.T, rtol=0, atol=FD_ATOL)


def test_armature_is_the_known_torque():
    robot = robots.load_robot("two_link", gravity=10.0)
    model = robot.model.copy()
    model.armature = np.array([0.1, 0.2])
    with_rotors = robot.with_model(model)
    for estimate in ("payload", "inertia"):
        regressor = PinocchioRegressor(with_rotors, estimate)
        theta = regressor.nominal_parameters()
        for q, v, _, a in _states(robot, n=2):
            Y, tau0 = regressor.regressor(q, v, v, a)
            desired = pin.rnea(model, with_rotors.data, q, v, a)
            np.testing.assert_allclose(Y @ theta + tau0, desired, rtol=0, atol=RNEA_ATOL)


def test_is_the_controllers_protocol(robot):
    assert isinstance(PinocchioRegressor(robot, "payload"), RegressorDynamics)
    regressor = PinocchioRegressor(robot, "inertia")
    assert isinstance(regressor, RegressorDynamics)
    p = 10 * (robot.model.njoints - 1)
    assert len(regressor.parameter_names) == p == regressor.parameter_metric().shape[0]
    assert regressor.parameter_names[0].endswith(".m")


def test_pseudo_inertia_round_trip_and_metric():
    rng = np.random.default_rng(3)
    regressor = PinocchioRegressor(robots.load_robot("ur5"), "inertia")
    P = regressor.parameter_metric()[:10, :10]
    for _ in range(5):
        phi = rng.normal(size=10)
        np.testing.assert_allclose(from_pseudo_inertia(pseudo_inertia(phi)), phi, atol=1e-14)
        np.testing.assert_allclose(phi @ P @ phi, np.sum(pseudo_inertia(phi) ** 2), rtol=1e-12)


def test_projection_keeps_consistent_parameters_and_fixes_others(robot):
    regressor = PinocchioRegressor(robot, "inertia")
    theta = regressor.nominal_parameters()
    np.testing.assert_array_equal(regressor.project(theta), theta)
    bad = theta.copy()
    bad[0] = -1.0  # a negative mass
    bad[4] = -0.5  # and a negative moment of inertia
    fixed = regressor.project(bad)
    J = pseudo_inertia(fixed[:10])
    assert np.linalg.eigvalsh(J)[0] >= -1e-12
    # the Frobenius-nearest PSD matrix: the residual is negative semidefinite and
    # orthogonal to the projection (the KKT conditions of the PSD cone)
    R = pseudo_inertia(bad[:10]) - J
    assert np.linalg.eigvalsh(R)[-1] <= 1e-12
    assert abs(np.sum(R * J)) <= 1e-10
    np.testing.assert_array_equal(fixed[10:], theta[10:])


def test_payload_projection_is_a_box():
    regressor = PinocchioRegressor(robots.load_robot("two_link"), "payload", payload_max=2.0)
    np.testing.assert_array_equal(regressor.project(np.array([-0.3])), [0.0])
    np.testing.assert_array_equal(regressor.project(np.array([2.5])), [2.0])
    np.testing.assert_array_equal(regressor.project(np.array([0.7])), [0.7])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"estimate": "mass"}, "estimate"),
        ({"payload": -1.0}, "payload"),
        ({"payload": 3.0, "payload_max": 2.0}, "payload"),
        ({"payload_max": 0.0}, "payload_max"),
        ({"payload_max": float("nan")}, "payload_max"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as info:
        PinocchioRegressor(robots.load_robot("two_link"), **kwargs)
    assert info.value.name == name
