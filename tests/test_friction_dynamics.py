"""Karnopp stick-slip friction: the two-joint float form against the numpy form (to the bit),
and both against an independent reference that solves the stuck/free blocks with ``M``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import fast_paths, load_robot
from twolink_pin.simulation.plant import Friction, friction_dynamics

#: The RNEA/ABA form and the block solve with ``M`` are the same law in another
#: order of operations: they agree to rounding (relative to the accelerations' size).
REFERENCE_RTOL = 1e-12
STATES = 4000


def reference_evaluate(model, b, tau_c, stick_velocity, stick_rate, q, v, tau):
    """The stick-slip law written with the inertia matrix: rows ``F`` of
    ``M qdd = tau - C - G - b qd - f`` solved for the free joints, ``f_S`` from rows ``S``."""
    data = model.createData()
    viscous = b * v
    stuck = (tau_c > 0.0) & (np.abs(v) < stick_velocity)
    coulomb = tau_c * np.sign(v)
    M = pin.crba(model, data, q)
    u = tau - pin.nonLinearEffects(model, data, q, v) - viscous
    while np.any(stuck):
        S, F = np.flatnonzero(stuck), np.flatnonzero(~stuck)
        qdd = np.empty_like(v)
        qdd[S] = -v[S] * stick_rate
        if F.size:
            rhs = u[F] - coulomb[F] - M[np.ix_(F, S)] @ qdd[S]
            qdd[F] = np.linalg.solve(M[np.ix_(F, F)], rhs)
        hold = u[S] - M[S] @ qdd
        excess = np.abs(hold) / tau_c[S]
        worst = int(np.argmax(excess))
        if excess[worst] <= 1.0:
            coulomb[S] = hold
            return qdd, viscous + coulomb
        stuck[S[worst]] = False
        coulomb[S[worst]] = tau_c[S[worst]] * np.sign(hold[worst])
    return np.linalg.solve(M, u - coulomb), viscous + coulomb


def random_states(robot, rng, count):
    """States in and out of the sticking band (some exactly at rest), torques about gravity."""
    nv = robot.nv
    for _ in range(count):
        q = robot.configuration(rng.uniform(-3.0, 3.0, nv)) if nv == 2 else rng.uniform(-3, 3, nv)
        v = rng.uniform(-3e-4, 3e-4, nv) * (rng.random(nv) < 0.8)
        v += rng.uniform(-2.0, 2.0, nv) * (rng.random(nv) < 0.3)
        if rng.random() < 0.2:
            v[rng.integers(nv)] = 0.0
        tau = robot.gravity_torque(q) + rng.normal(0.0, 2.0, nv)
        yield q, v, tau


def classify(dyn, v, qdd, tau_f):
    """Per joint: 'slide' (outside the band), 'held' (stuck) or 'broke' (in the band, freed)."""
    out = []
    for i in range(len(v)):
        if not (dyn.tau_c[i] > 0.0 and abs(v[i]) < dyn.stick_velocity):
            out.append("slide")
        elif qdd[i] == -v[i] * dyn.stick_rate and abs(tau_f[i] - dyn.b[i] * v[i]) <= dyn.tau_c[i]:
            out.append("held")
        else:
            out.append("broke")
    return tuple(out)


@pytest.fixture(scope="module")
def two_link_friction(paper_arm):
    friction = Friction(viscous=[0.5, 0.3], coulomb=[0.5, 2.0])
    fast = friction_dynamics(paper_arm, friction)
    with fast_paths.disabled():
        plain = friction_dynamics(paper_arm, friction)
    return paper_arm, fast, plain


def test_two_joint_form_is_bit_identical_to_the_numpy_form(two_link_friction):
    arm, fast, plain = two_link_friction
    assert fast._two and not plain._two  # the fast path is taken, and only while enabled
    seen = {}
    for q, v, tau in random_states(arm, np.random.default_rng(0), STATES):
        qdd, tau_f = fast.evaluate(q, v, tau)
        qdd_plain, tau_f_plain = plain.evaluate(q, v, tau)
        np.testing.assert_array_equal(qdd, qdd_plain)
        np.testing.assert_array_equal(tau_f, tau_f_plain)
        np.testing.assert_array_equal(fast.acceleration(q, v, tau), qdd)
        np.testing.assert_array_equal(plain.acceleration(q, v, tau), qdd)
        kind = classify(fast, v, qdd, tau_f)
        seen[kind] = seen.get(kind, 0) + 1
    # Every combination of sliding, held and broken-away joints was drawn.
    for kind in [(a, b) for a in ("slide", "held", "broke") for b in ("slide", "held", "broke")]:
        assert seen.get(kind, 0) >= 5, (kind, seen)


def test_both_forms_follow_the_block_solve_reference(two_link_friction):
    arm, fast, plain = two_link_friction
    for q, v, tau in random_states(arm, np.random.default_rng(1), STATES):
        qdd_ref, tau_f_ref = reference_evaluate(
            arm.model, fast.b, fast.tau_c, fast.stick_velocity, fast.stick_rate, q, v, tau
        )
        for dyn in (fast, plain):
            qdd, tau_f = dyn.evaluate(q, v, tau)
            scale = 1.0 + np.abs(qdd_ref).max()
            np.testing.assert_allclose(qdd, qdd_ref, rtol=0, atol=REFERENCE_RTOL * scale)
            np.testing.assert_allclose(tau_f, tau_f_ref, rtol=0, atol=REFERENCE_RTOL * 10.0)


def test_many_joints_follow_the_block_solve_reference():
    """Six joints: stuck and free blocks of every size, solved with ``M``'s blocks."""
    ur5 = load_robot("ur5")
    dyn = friction_dynamics(ur5, Friction(viscous=0.2, coulomb=[0.5, 1.0, 0.3, 0.2, 0.1, 0.0]))
    assert not dyn._two
    blocks = set()
    for q, v, tau in random_states(ur5, np.random.default_rng(2), 1500):
        qdd_ref, tau_f_ref = reference_evaluate(
            ur5.model, dyn.b, dyn.tau_c, dyn.stick_velocity, dyn.stick_rate, q, v, tau
        )
        qdd, tau_f = dyn.evaluate(q, v, tau)
        scale = 1.0 + np.abs(qdd_ref).max()
        np.testing.assert_allclose(qdd, qdd_ref, rtol=0, atol=REFERENCE_RTOL * scale)
        np.testing.assert_allclose(tau_f, tau_f_ref, rtol=0, atol=REFERENCE_RTOL * 10.0)
        np.testing.assert_array_equal(dyn.acceleration(q, v, tau), qdd)
        blocks.add(classify(dyn, v, qdd, tau_f).count("held"))
    assert {0, 1, 2, 3} <= blocks, blocks
