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
