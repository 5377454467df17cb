"""add_payload against the URDF generator (``twolink-pin urdf --m2 (1 + m)``) and physics."""

from __future__ import annotations

import numpy as np
import pytest
from twolink_pin.controllers import AnalyticMPC, ComputedTorque

from twolink_pin import (
    IntegratorSettings,
    ParameterError,
    RobotModel,
    SimulationOptions,
    TwoLinkParameters,
    load_two_link,
    simulate,
    write_two_link,
)
from twolink_pin.models import closed_form as cf
from twolink_pin.models.payload import add_payload

# A payload equals the --m2 (1 + m) arm to 1e-9 (M, G, trajectory).
PAYLOAD_ATOL = 1e-9
# The URDF's tip inertia (1e-9 kg m^2 per mass) against the point-mass closed form.
CLOSED_FORM_ATOL = 5e-9
PAYLOAD = 0.5
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])


@pytest.fixture(scope="module")
def heavy_arm(tmp_path_factory):
    """What ``twolink-pin urdf --m2 1.5`` writes, loaded with g = 10."""
    path = write_two_link(
        tmp_path_factory.mktemp("payload") / "m2.urdf", TwoLinkParameters(m2=1.0 + PAYLOAD)
    )
    return RobotModel.from_urdf(path, gravity=10.0)


def test_payload_equals_the_heavier_urdf_in_m_g_and_c(paper_arm, heavy_arm):
    loaded = add_payload(paper_arm, PAYLOAD)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        np.testing.assert_allclose(
            loaded.mass_matrix(q), heavy_arm.mass_matrix(q), rtol=0, atol=PAYLOAD_ATOL
        )
        np.testing.assert_allclose(
            loaded.gravity_torque(q), heavy_arm.gravity_torque(q), rtol=0, atol=PAYLOAD_ATOL
        )
        np.testing.assert_allclose(
            loaded.nonlinear_effects(q, v),
            heavy_arm.nonlinear_effects(q, v),
            rtol=0,
            atol=PAYLOAD_ATOL,
        )
        # ... and both are the paper's closed form with M2 = 1.5 kg.
        p = cf.PointMassParameters(m2=1.0 + PAYLOAD)
        np.testing.assert_allclose(
            loaded.mass_matrix(q), cf.mass_matrix(q, p), atol=CLOSED_FORM_ATOL
        )
        np.testing.assert_allclose(
            loaded.gravity_torque(q), cf.gravity(q, p), atol=CLOSED_FORM_ATOL
        )


def test_payload_plant_gives_the_heavier_urdf_trajectory(paper_arm, heavy_arm):
    controller = ComputedTorque(paper_arm, AnalyticMPC.from_damping(zeta=0.9, w0=3.5))
    options = SimulationOptions(duration=4.0, integrator=IntegratorSettings(rtol=1e-10, atol=1e-10))
    a = simulate(add_payload(paper_arm, PAYLOAD), controller, Q_REF, Q0, options=options)
    b = simulate(heavy_arm, controller, Q_REF, Q0, options=options)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=PAYLOAD_ATOL)
    np.testing.assert_allclose(a.v, b.v, rtol=0, atol=PAYLOAD_ATOL)
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=PAYLOAD_ATOL)
    # The mismatch is real: the plant stops short of the target.
    assert np.max(np.abs(a.q[-1] - Q_REF)) > 1e-3


def test_payload_leaves_the_original_untouched_and_zero_is_a_copy(paper_arm):
    q = np.array([0.3, -0.7])
    before = paper_arm.mass_matrix(q)
    heavier = add_payload(paper_arm, 2.0)
    np.testing.assert_array_equal(paper_arm.mass_matrix(q), before)
    assert heavier.model is not paper_arm.model
    assert heavier.gravity == paper_arm.gravity and heavier.ee_frame == paper_arm.ee_frame
    np.testing.assert_array_equal(add_payload(paper_arm, 0.0).mass_matrix(q), before)
    # 2 kg at the tip: M22 grows by m l2^2 = 2 kg m^2.
    np.testing.assert_allclose(heavier.mass_matrix(q)[1, 1] - before[1, 1], 2.0, atol=1e-12)


def test_payload_on_another_frame_is_a_mass_at_that_point(paper_arm):
    """1 kg at link2's origin (the elbow, moved by joint2): the arm with M1 = 2 kg."""
    loaded = add_payload(paper_arm, 1.0, frame="link2")
    p = cf.PointMassParameters(m1=2.0)
    for q in (np.array([0.2, 0.4]), np.array([-1.0, 2.5])):
        np.testing.assert_allclose(
            loaded.mass_matrix(q), cf.mass_matrix(q, p), atol=CLOSED_FORM_ATOL
        )
        np.testing.assert_allclose(
            loaded.gravity_torque(q), cf.gravity(q, p), atol=CLOSED_FORM_ATOL
        )


def test_payload_on_a_locked_model_keeps_the_lock():
    arm = load_two_link(gravity=10.0)
    locked = RobotModel.from_urdf(
        arm.urdf_path, gravity=10.0, locked_joints=["joint1"], validate=False
    )
    loaded = add_payload(locked, 1.0)
    assert loaded.nv == 1 and loaded.locked_joints == ("joint1",)
    # Joint 2 alone: M = (M2 + m) L2^2 and G = -(M2 + m) g L2 sin(q2).
    np.testing.assert_allclose(loaded.mass_matrix(np.array([0.4])), [[2.0]], atol=CLOSED_FORM_ATOL)
    np.testing.assert_allclose(
        loaded.gravity_torque(np.array([0.4])), [-2.0 * 10.0 * np.sin(0.4)], atol=1e-12
    )


@pytest.mark.parametrize("mass", [-0.1, float("nan"), float("inf"), "1", True])
def test_bad_payload_mass(paper_arm, mass):
    with pytest.raises(ParameterError, match="payload"):
        add_payload(paper_arm, mass)


def test_unknown_payload_frame_lists_the_frames(paper_arm):
    with pytest.raises(ParameterError, match="ee"):
        add_payload(paper_arm, 1.0, frame="hand")


def test_payload_on_a_world_frame_is_refused(paper_arm):
    with pytest.raises(ParameterError, match="fixed to the world"):
        add_payload(paper_arm, 1.0, frame="base_link")
