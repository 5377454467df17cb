"""The compiled continuous closed loop: whole runs against the plain path (paper laws, a
UR5, a plant heavier than the model), the same steps, where it applies and where not."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from twolink_pin.controllers import (
    PD,
    AnalyticMPC,
    ComputedTorque,
    ConstantReference,
    LQRegulator,
    QuinticReference,
)

from twolink_pin import (
    PAPER_GRAVITY,
    RobotModel,
    SimulationDiverged,
    SimulationOptions,
    fast_paths,
    load_robot,
    load_two_link,
    native,
    simulate,
)
from twolink_pin.simulation import intervals, loop_kernel
from twolink_pin.simulation.integrator import IntegrationCounters
from twolink_pin.simulation.plant import Friction, Plant

#: Whole runs, compiled loop against the plain path [rad, rad/s, N m]: rounding,
#: carried through the closed loop (the forward dynamics by Cholesky, not ``aba``).
STATE_ATOL = 1e-10
TORQUE_ATOL = 1e-8

HEAVIER = Path(__file__).resolve().parent.parent / "examples" / "scenarios" / "two_link_m2_1.5.urdf"
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])
needs_compiler = pytest.mark.skipif(native.compiler() is None, reason="no C compiler here")


def run(plant, controller, target, q0, duration=3.0, counters=None, **integrator):
    opts = SimulationOptions(duration=duration)
    if integrator:
        opts = dataclasses.replace(
            opts, integrator=dataclasses.replace(opts.integrator, **integrator)
        )
    return simulate(plant, controller, target, q0, options=opts, counters=counters)


def cases():
    arm = load_two_link(gravity=PAPER_GRAVITY)
    ur5 = load_robot("ur5")
    heavier = Plant(RobotModel.from_urdf(HEAVIER, gravity=PAPER_GRAVITY, validate=False))
    mpc = AnalyticMPC.from_damping(0.9, 3.5)
    return {
        "paper MPC": (arm, ComputedTorque(arm, mpc), Q_REF, Q0),
        "paper LQ": (arm, ComputedTorque(arm, LQRegulator(R=1 / 150)), Q_REF, Q0),
        "PD": (arm, ComputedTorque(arm, PD(kp=25.0, kd=10.0)), Q_REF, Q0),
        "UR5 MPC": (ur5, ComputedTorque(ur5, mpc), ur5.neutral() + 0.5, ur5.neutral()),
        "plant heavier than the model": (heavier, ComputedTorque(arm, mpc), Q_REF, Q0),
    }


@needs_compiler
@pytest.mark.parametrize("case", list(cases()))
def test_compiled_loop_agrees_with_the_plain_path(case):
    plant, controller, target, q0 = cases()[case]
    counted, counted_plain = IntegrationCounters(), IntegrationCounters()
    fast = run(plant, controller, target, q0, counters=counted)
    with fast_paths.disabled():
        plain = run(plant, controller, target, q0, counters=counted_plain)
    fields = {"q": STATE_ATOL, "v": STATE_ATOL, "error": STATE_ATOL, "ee": STATE_ATOL,
              "tau": TORQUE_ATOL, "v_cmd": TORQUE_ATOL}  # fmt: skip
    for name, atol in fields.items():
        np.testing.assert_allclose(getattr(fast, name), getattr(plain, name), rtol=0, atol=atol)
    assert counted == counted_plain  # the same steps, accepted and rejected


@needs_compiler
def test_without_the_end_effector_the_rest_is_the_same():
    arm = load_two_link(gravity=PAPER_GRAVITY)
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    options = SimulationOptions(duration=2.0, record_ee=False)
    fast = simulate(arm, controller, Q_REF, Q0, options=options)
    with fast_paths.disabled():
        plain = simulate(arm, controller, Q_REF, Q0, options=options)
    assert np.all(np.isnan(fast.ee)) and np.all(np.isnan(plain.ee))
    for name in ("q", "v", "tau", "v_cmd", "error"):
        np.testing.assert_allclose(getattr(fast, name), getattr(plain, name), atol=TORQUE_ATOL)


@needs_compiler
def test_the_steps_do_not_depend_on_how_often_they_are_handed_over(monkeypatch):
    arm = load_two_link(gravity=PAPER_GRAVITY)
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    told: list[tuple[float, float]] = []
    whole = run(arm, controller, Q_REF, Q0, duration=5.0)
    monkeypatch.setattr(loop_kernel, "STEPS_PER_REPORT", 3)
    monkeypatch.setattr("twolink_pin.progress.REPORT_INTERVAL", 0.0)
    options = SimulationOptions(duration=5.0)
    pieces = simulate(arm, controller, Q_REF, Q0, options=options,
                      progress=lambda t, end: told.append((t, end)))  # fmt: skip
    np.testing.assert_array_equal(pieces.q, whole.q)
    np.testing.assert_array_equal(pieces.tau, whole.tau)
    assert len(told) > 2 and all(0.0 < t <= 5.0 and end == 5.0 for t, end in told)
    assert [t for t, _ in told] == sorted(t for t, _ in told)


def test_the_compiled_loop_is_taken_only_where_it_computes_the_same_law():
    arm = load_two_link(gravity=PAPER_GRAVITY)
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    constant = controller_reference(Q_REF)
    moving = QuinticReference(Q0, Q_REF, duration=1.0)
    limits = np.array([50.0, 50.0])
    friction = Plant(arm, Friction(viscous=0.5, coulomb=0.5))
    pendulum = load_robot("double_pendulum_continuous")
    assert loop_kernel.compiled_run(Plant(arm), controller, moving, None) is None
    assert loop_kernel.compiled_run(Plant(arm), controller, constant, limits) is None
    assert loop_kernel.compiled_run(friction, controller, constant, None) is None
    on_pendulum = ComputedTorque(pendulum, AnalyticMPC.from_damping(0.9, 3.5))
    target = controller_reference(pendulum.neutral())
    assert loop_kernel.compiled_run(Plant(pendulum), on_pendulum, target, None) is None
    with fast_paths.disabled():
        assert loop_kernel.compiled_run(Plant(arm), controller, constant, None) is None
    if native.compiler() is not None:
        assert loop_kernel.compiled_run(Plant(arm), controller, constant, None) is not None


def controller_reference(q):
    return ConstantReference(np.asarray(q, dtype=float))


@needs_compiler
def test_a_run_that_leaves_the_bound_stops_where_the_plain_one_does():
    """The paper's step swings joint 2 faster than 3 rad/s: with that bound, the run stops."""
    arm = load_two_link(gravity=PAPER_GRAVITY)
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    with pytest.raises(SimulationDiverged) as fast:
        run(arm, controller, Q_REF, Q0, duration=2.0, bound=3.0)
    with fast_paths.disabled(), pytest.raises(SimulationDiverged) as plain:
        run(arm, controller, Q_REF, Q0, duration=2.0, bound=3.0)
    assert fast.value.reason == plain.value.reason
    assert fast.value.time == pytest.approx(plain.value.time, rel=1e-9)  # step sizes to rounding


def test_without_a_compiler_the_run_is_the_python_paths(monkeypatch, tmp_path):
    """A new machine without a compiler: nothing built, nothing cached."""
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(native, "_loaded", {})  # as a new process
    monkeypatch.setenv(native.CACHE_ENVIRONMENT_VARIABLE, str(tmp_path / "cache"))
    arm = load_two_link(gravity=PAPER_GRAVITY)  # a new model: nothing built for it yet
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    ours = run(arm, controller, Q_REF, Q0, duration=1.0)
    monkeypatch.setattr(intervals, "compiled_run", lambda *args: None)
    python = run(arm, controller, Q_REF, Q0, duration=1.0)
    np.testing.assert_array_equal(ours.q, python.q)
