"""Computed torque (Eq. 8) on a dynamics model that is not Pinocchio."""

from __future__ import annotations

import numpy as np
from twolink_pin.controllers import (
    PD,
    ComputedTorque,
    ConstantReference,
    ReferenceSample,
    RobotDynamics,
)
from twolink_pin.controllers.computed_torque import LinearComputedTorque
from twolink_pin.controllers.outer_loop import linear_law

from twolink_pin.models import closed_form as cf


class ClosedFormArm:
    """The paper's arm written out by hand: implements controllers.RobotDynamics."""

    nq = 2
    nv = 2

    def mass_matrix(self, q):
        return cf.mass_matrix(q)

    def nonlinear_effects(self, q, v):
        return cf.coriolis(q, v) + cf.gravity(q)

    def inverse_dynamics(self, q, v, a):
        return self.mass_matrix(q) @ a + self.nonlinear_effects(q, v)

    def difference(self, q0, q1):
        return q1 - q0


def test_fake_model_satisfies_the_protocol():
    assert isinstance(ClosedFormArm(), RobotDynamics)


def test_torque_is_m_v_plus_c_plus_g():
    arm = ClosedFormArm()
    outer = PD(kp=[12.25, 4.0], kd=[6.3, 3.0])
    ct = ComputedTorque(arm, outer)
    q, v = np.array([-0.4, 1.2]), np.array([0.7, -0.2])
    ref = ReferenceSample(q=np.array([1.0, -1.0]), v=np.zeros(2), a=np.zeros(2))
    out = ct.compute(0.0, q, v, ref)
    v_cmd = outer.k1 * (ref.q - q) - outer.k2 * v
    np.testing.assert_allclose(out.v_cmd, v_cmd, rtol=1e-14)
    expected = cf.mass_matrix(q) @ v_cmd + cf.coriolis(q, v) + cf.gravity(q)
    np.testing.assert_allclose(out.tau, expected, rtol=1e-12)
    np.testing.assert_allclose(ct.torque(0.0, q, v, ref), expected, rtol=1e-12)


def test_paper_initial_torque_is_table1s():
    """At t = 0 (qd = 0): tau1 = M v + G = 2 pi w0^2 ... = 26.28 N m for w0 = 1 (Table 1)."""
    ct = ComputedTorque(ClosedFormArm(), PD(kp=1.0, kd=1.8))
    q0 = np.array([-np.pi / 2, np.pi / 2])
    ref = ConstantReference([np.pi / 2, -np.pi / 2]).sample(0.0)
    np.testing.assert_allclose(
        ct.compute(0.0, q0, np.zeros(2), ref).tau[0], 2 * np.pi + 20, rtol=1e-12
    )


def test_batch_equals_single_evaluations():
    ct = ComputedTorque(ClosedFormArm(), PD(kp=3.0, kd=2.0))
    rng = np.random.default_rng(3)
    q, v, qr = rng.normal(size=(3, 7, 2))
    zeros = np.zeros((7, 2))
    tau, v_cmd = ct.compute_batch(np.zeros(7), q, v, qr, zeros, zeros)
    for i in range(7):
        out = ct.compute(0.0, q[i], v[i], ReferenceSample(qr[i], np.zeros(2), np.zeros(2)))
        np.testing.assert_allclose(tau[i], out.tau, rtol=1e-12)
        np.testing.assert_allclose(v_cmd[i], out.v_cmd, rtol=1e-12)


def test_reference_velocity_and_acceleration_enter_the_law():
    """v = a_d + k1 (q_d - q) + k2 (qd_d - qd): every term counts."""
    arm = ClosedFormArm()
    outer = PD(kp=[4.0, 9.0], kd=[3.0, 5.0])
    ct = ComputedTorque(arm, outer)
    q, v = np.array([0.2, -0.3]), np.array([0.5, 1.0])
    ref = ReferenceSample(q=np.array([0.4, 0.1]), v=np.array([1.5, -2.0]), a=np.array([0.7, 3.0]))
    out = ct.compute(0.0, q, v, ref)
    expected = ref.a + outer.k1 * (ref.q - q) + outer.k2 * (ref.v - v)
    np.testing.assert_allclose(out.v_cmd, expected, rtol=1e-14)
    np.testing.assert_allclose(ct.torque(0.0, q, v, ref), out.tau, rtol=1e-14)
    zeros = np.zeros((1, 2))
    tau, v_cmd = ct.compute_batch(
        np.zeros(1), q[None], v[None], ref.q[None], ref.v[None], ref.a[None]
    )
    np.testing.assert_allclose(v_cmd[0], expected, rtol=1e-14)
    assert not np.allclose(
        ct.compute_batch(np.zeros(1), q[None], v[None], ref.q[None], zeros, zeros)[1], v_cmd
    )


# ------------------------------------------------ the declared linear law (fast paths)
class OwnTorque(ComputedTorque):
    """Writes its own law: not declared linear."""

    def torque(self, t, q, v, ref):
        return 2.0 * super().torque(t, q, v, ref)


class OwnTorqueDeclared(OwnTorque):
    """Writes its own law and says which linear law it is."""

    def linear_gains(self, nv):
        return None if nv != 2 else (np.full(2, 7.0), np.full(2, 3.0))


class Tripled(PD):
    """A PD subclass whose synthetic control is not Eq. (11)'s."""

    def synthetic_control(self, e, de, a_ref):
        return 3.0 * super().synthetic_control(e, de, a_ref)


class Stateful(PD):
    stateless = False


def test_computed_torque_around_a_linear_loop_declares_its_gains():
    controller = ComputedTorque(ClosedFormArm(), PD([20.0, 30.0], [5.0, 9.0]))
    assert isinstance(controller, LinearComputedTorque)
    k1, k2 = controller.linear_gains(2)
    np.testing.assert_array_equal(k1, [20.0, 30.0])
    np.testing.assert_array_equal(k2, [5.0, 9.0])
    assert controller.pd_gains(2) == controller.linear_gains(2)  # the older name


def test_a_law_written_anew_is_not_declared_linear_unless_it_says_so():
    arm = ClosedFormArm()
    assert OwnTorque(arm, PD(4.0, 3.0)).linear_gains(2) is None
    assert ComputedTorque(arm, Tripled(4.0, 3.0)).linear_gains(2) is None
    assert ComputedTorque(arm, Stateful(4.0, 3.0)).linear_gains(2) is None
    k1, k2 = OwnTorqueDeclared(arm, PD(4.0, 3.0)).linear_gains(2)
    np.testing.assert_array_equal(k1, 7.0)


def test_linear_law_is_the_outer_loops_law():
    """``v = a_d + k1 e + k2 de``, and for a constant reference ``k1 e - k2 qd``."""
    rng = np.random.default_rng(3)
    k1, k2, e, de, a, qd = rng.standard_normal((6, 5, 2))
    np.testing.assert_array_equal(linear_law(k1, k2, e, de, a), a + k1 * e + k2 * de)
    np.testing.assert_array_equal(PD(4.0, 3.0).synthetic_control(e, de, a), linear_law(
        np.full(2, 4.0), np.full(2, 3.0), e, de, a))  # fmt: skip
    np.testing.assert_array_equal(linear_law(k1, k2, e, de), k1 * e + k2 * de)
    # The constant-reference form is the general one with de = -qd, a_d = 0 (up to a zero's sign).
    np.testing.assert_array_equal(
        linear_law(k1, k2, e, qd=qd), linear_law(k1, k2, e, 0.0 - qd, np.zeros_like(e))
    )
