"""models/regressor.py: the projection with every body's eigendecomposition in one call is the
body-by-body ``np.linalg.eigh`` projection to the bit (fast paths on and off), its pseudo-inertias
are :func:`pseudo_inertia`'s, the payload's clip is ``np.clip``'s, and the regressor is
Pinocchio's two calls' difference to the bit."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import fast_paths
from twolink_pin.models import robots
from twolink_pin.models.regressor import (
    PinocchioRegressor,
    _parameters_of_pseudo_inertia,
    from_pseudo_inertia,
    pseudo_inertia,
    pseudo_inertias,
)

ROBOTS = ("two_link", "ur5", "panda")
#: Entries that IEEE arithmetic treats apart (signed zeros, infinities, NaN).
SPECIAL = np.array([0.0, -0.0, 1.0, -1.0, 1e-300, np.inf, -np.inf, np.nan])


def _same(a, b) -> bool:
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


def test_pseudo_inertias_are_pseudo_inertia_of_each_row_to_the_bit():
    rng = np.random.default_rng(1)
    for _ in range(300):
        phi = rng.normal(size=(int(rng.integers(1, 7)), 10)) * 10.0 ** rng.integers(-4, 4)
        mask = rng.random(phi.shape) < 0.3
        phi[mask] = rng.choice(SPECIAL, int(mask.sum()))
        with np.errstate(all="ignore"):
            stacked = pseudo_inertias(phi)
            assert all(_same(stacked[k], pseudo_inertia(phi[k])) for k in range(len(phi)))


def test_parameters_of_a_pseudo_inertia_in_floats_are_from_pseudo_inertias_to_the_bit():
    rng = np.random.default_rng(6)
    for _ in range(300):
        J = rng.normal(size=(4, 4)) * 10.0 ** rng.integers(-4, 4)
        mask = rng.random(J.shape) < 0.2
        J[mask] = rng.choice(SPECIAL, int(mask.sum()))
        with np.errstate(all="ignore"):
            assert _same(_parameters_of_pseudo_inertia(J), from_pseudo_inertia(J))


@pytest.mark.parametrize("name", ROBOTS)
def test_inertia_projection_is_the_body_by_body_one_to_the_bit(name):
    regressor = PinocchioRegressor(robots.load_robot(name, gravity=9.81), "inertia")
    nominal = regressor.nominal_parameters()
    rng = np.random.default_rng(2)
    changed = 0
    for scale in (0.0, 1e-9, 1e-4, 1e-2, 0.3):
        for _ in range(20):
            theta = nominal + scale * rng.normal(size=nominal.shape)
            fast = regressor.project(theta)
            with fast_paths.disabled():
                plain = regressor.project(theta)
            assert _same(fast, plain)
            changed += not _same(fast, theta)
    assert changed > 0  # the comparison covers projected bodies too


def test_inertia_projection_of_non_finite_parameters_is_the_plain_one():
    regressor = PinocchioRegressor(robots.load_robot("two_link", gravity=9.81), "inertia")
    for bad in (np.nan, np.inf):
        theta = regressor.nominal_parameters()
        theta[13] = bad
        outcomes = []
        for plain in (False, True):
            try:
                if plain:
                    with fast_paths.disabled():
                        outcomes.append(regressor.project(theta).tobytes())
                else:
                    outcomes.append(regressor.project(theta).tobytes())
            except np.linalg.LinAlgError as error:
                outcomes.append(str(error))
        assert outcomes[0] == outcomes[1]


def test_payload_projection_is_numpy_clip_to_the_bit():
    regressor = PinocchioRegressor(robots.load_robot("two_link"), "payload", payload_max=2.0)
    values = [*SPECIAL, 2.0, 2.5, -0.3, 0.7, 1e308]
    for x in values:
        theta = np.array([x])
        assert _same(regressor.project(theta), np.clip(theta, 0.0, 2.0)), x


@pytest.mark.parametrize("name", ROBOTS)
def test_full_regressor_is_the_difference_of_pinocchios_two_calls(name):
    robot = robots.load_robot(name, gravity=9.81)
    regressor = PinocchioRegressor(robot, "inertia")
    model0 = robot.model.copy()
    model0.gravity.linear = np.zeros(3)
    rng = np.random.default_rng(4)
    q = robot.integrate(robot.neutral(), rng.uniform(-2.0, 2.0, robot.nv))
    v, v_r, a_r = (rng.normal(size=robot.nv) for _ in range(3))
    up, um = 0.5 * (v + v_r), 0.5 * (v - v_r)
    expected = pin.computeJointTorqueRegressor(robot.model, robot.model.createData(), q, up, a_r)
    expected = expected.copy()
    expected -= pin.computeJointTorqueRegressor(
        model0, model0.createData(), q, um, np.zeros(robot.nv)
    )
    assert _same(regressor.full_regressor(q, v, v_r, a_r), expected)
