"""Every fast path against the plain path it stands for, with the switch that turns them off.

The fast paths (the fused computed-torque closed loop, the law at the samples
from one vectorized RNEA pass, the lock-step batch) compute what the plain
layered calls compute, with fewer Python calls. With the switch off
(``fast_paths.disabled()`` or ``TWOLINK_PIN_FAST_PATHS=0``) the same runs go
through the plain paths and must agree to the integrator's tolerance: both
integrate the same closed loop with the same adaptive method at the default
``rtol = atol = 1e-6`` per step, so they agree to the global error those steps
allow (a saturated batch row, whose steps may be accepted differently at a
kink, differs by about 1e-5 rad). Bit equality, where it holds, is tested by
name in ``tests/test_closed_loop.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from twolink_pin.controllers import (
    PID,
    AnalyticMPC,
    ComputedTorque,
    ConstantReference,
    QuinticReference,
)
from twolink_pin.controllers.outer_loop import constant_law_in_floats, linear_law

from twolink_pin import PAPER_GRAVITY, SimulationOptions, fast_paths, load_robot, load_two_link
from twolink_pin import simulate as simulate_run
from twolink_pin.simulation import intervals
from twolink_pin.simulation.batch import batch_key, simulate_batch
from twolink_pin.simulation.closed_loop import _fused_computed_torque
from twolink_pin.simulation.integrator import IntegrationCounters
from twolink_pin.simulation.metrics import step_metrics
from twolink_pin.simulation.plant import Friction, MeasurementNoise, Plant

#: Per-step tolerance of the default integrator (rtol = atol) [rad, rad/s].
INTEGRATOR_TOLERANCE = SimulationOptions().integrator.rtol
#: Fast and plain runs: states agree to the global error of steps at that tolerance.
STATE_ATOL = 100 * INTEGRATOR_TOLERANCE
#: Torques [N m] of up to ~100 N m follow the states through gains of up to ~100.
TORQUE_ATOL = 1e4 * INTEGRATOR_TOLERANCE
#: Metrics (seconds, radians, integrals) agree as the samples they are computed from.
METRIC_RTOL, METRIC_ATOL = 1e-4, 1e-4

Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])
FIELDS = ("q", "v", "tau", "v_cmd", "error")


def assert_runs_agree(fast, plain):
    for name in FIELDS:
        atol = TORQUE_ATOL if name in ("tau", "v_cmd") else STATE_ATOL
        np.testing.assert_allclose(
            getattr(plain, name), getattr(fast, name), rtol=0, atol=atol, err_msg=name
        )
    assert_metrics_agree(step_metrics(fast).as_dict(), step_metrics(plain).as_dict())


def assert_metrics_agree(fast: dict, plain: dict):
    for key, value in fast.items():
        if isinstance(value, list):
            got = np.array(plain[key], dtype=float)
            want = np.array(value, dtype=float)
            np.testing.assert_allclose(got, want, rtol=METRIC_RTOL, atol=METRIC_ATOL, err_msg=key)


def both_ways(run):
    fast = run()
    with fast_paths.disabled():
        plain = run()
    return fast, plain


@pytest.fixture(scope="module")
def paper_arm():
    return load_two_link(gravity=PAPER_GRAVITY)


def test_the_switch_nests_and_reads_the_environment(monkeypatch):
    monkeypatch.delenv(fast_paths.ENVIRONMENT_VARIABLE, raising=False)
    assert fast_paths.enabled()
    with fast_paths.disabled():
        assert not fast_paths.enabled()
        with fast_paths.disabled():
            assert not fast_paths.enabled()
        assert not fast_paths.enabled()
    assert fast_paths.enabled()
    for word in ("0", "false", "No", " off "):
        monkeypatch.setenv(fast_paths.ENVIRONMENT_VARIABLE, word)
        assert not fast_paths.enabled(), word
    monkeypatch.setenv(fast_paths.ENVIRONMENT_VARIABLE, "1")
    assert fast_paths.enabled()


def test_no_fast_path_is_taken_when_switched_off(paper_arm, monkeypatch):
    controller = ComputedTorque(paper_arm, AnalyticMPC.from_damping(0.9, 3.5))
    plant, reference = Plant(paper_arm), ConstantReference(Q_REF)
    options = SimulationOptions()

    def fused():
        return _fused_computed_torque(
            plant, paper_arm.forward_dynamics, controller, reference, None
        )

    assert fused() is not None
    assert batch_key(paper_arm, controller, options) is not None
    with fast_paths.disabled():
        assert fused() is None
        assert batch_key(paper_arm, controller, options) is None
    monkeypatch.setenv(fast_paths.ENVIRONMENT_VARIABLE, "0")
    assert fused() is None
    assert batch_key(paper_arm, controller, options) is None


def test_paper_run_without_fast_paths(paper_arm):
    controller = ComputedTorque(paper_arm, AnalyticMPC.from_damping(0.9, 3.5))
    fast, plain = both_ways(lambda: simulate_run(paper_arm, controller, Q_REF, Q0))
    assert_runs_agree(fast, plain)
    np.testing.assert_allclose(plain.ee, fast.ee, rtol=0, atol=STATE_ATOL)


def test_moving_reference_run_without_fast_paths(paper_arm):
    controller = ComputedTorque(paper_arm, AnalyticMPC.from_damping(0.9, 3.5))
    reference = QuinticReference(Q0, Q_REF, duration=1.5)
    options = SimulationOptions(duration=3.0, torque_limits=100.0)
    fast, plain = both_ways(
        lambda: simulate_run(paper_arm, controller, reference, Q0, options=options)
    )
    assert_runs_agree(fast, plain)


def test_sweep_style_batch_without_fast_paths(paper_arm):
    """A grid of MPC tunings under the paper's 100 N m limits, as a sweep batches them."""
    tunings = [AnalyticMPC.from_damping(z, w) for z in (0.8, 1.0, 1.5) for w in (1.0, 3.5, 6.0)]
    k1 = np.array([t.gains(2)[0] for t in tunings])
    k2 = np.array([t.gains(2)[1] for t in tunings])
    options = SimulationOptions(duration=3.0, torque_limits=100.0)
    fast, plain = both_ways(lambda: simulate_batch(paper_arm, (k1, k2), Q_REF, Q0, options=options))
    assert fast.status == plain.status == ("ok",) * len(tunings)
    for name in ("q", "v"):
        np.testing.assert_allclose(getattr(plain, name), getattr(fast, name), atol=STATE_ATOL)
    for name in ("tau", "v_cmd"):
        np.testing.assert_allclose(getattr(plain, name), getattr(fast, name), atol=TORQUE_ATOL)
    for i in range(len(tunings)):
        assert_metrics_agree(fast.metrics.row(i).as_dict(), plain.metrics.row(i).as_dict())
        assert_runs_agree(fast.trajectory(i), plain.trajectory(i))
    np.testing.assert_array_equal(plain.steps > 0, True)


def test_ur5_run_without_fast_paths():
    ur5 = load_robot("ur5")
    controller = ComputedTorque(ur5, AnalyticMPC.from_damping(0.9, 3.5))
    q0 = ur5.neutral()
    options = SimulationOptions(duration=1.0)
    fast, plain = both_ways(lambda: simulate_run(ur5, controller, q0 + 0.5, q0, options=options))
    assert_runs_agree(fast, plain)
    np.testing.assert_allclose(plain.ee, fast.ee, rtol=0, atol=STATE_ATOL)


def sampled_cases():
    """Zero-order-hold runs: (robot name, plant options, controller, rate [Hz], options)."""
    mpc = AnalyticMPC.from_damping(0.9, 3.5)
    return {
        "mpc-1kHz": ("paper", {}, lambda arm: ComputedTorque(arm, mpc), 1000.0, {}),
        "mpc-100Hz-limits": (
            "paper", {}, lambda arm: ComputedTorque(arm, mpc), 100.0, {"torque_limits": 30.0},
        ),
        "moving-reference-250Hz": (
            "paper", {}, lambda arm: ComputedTorque(arm, mpc), 250.0, {"moving": True},
        ),
        "friction-noise": (
            "paper",
            {
                "friction": Friction(viscous=0.5, coulomb=0.2),
                "noise": MeasurementNoise(q_std=1e-3, v_std=1e-3, seed=3, rate=500.0),
            },
            lambda arm: ComputedTorque(arm, mpc), 500.0, {},
        ),
        "pid-stateful": (
            "paper", {}, lambda arm: ComputedTorque(arm, PID(12.25, 4.0, 7.0)), 1000.0, {},
        ),
        "continuous-joints": (
            "double_pendulum_continuous", {}, lambda arm: ComputedTorque(arm, mpc), 200.0, {},
        ),
    }  # fmt: skip


def run_sampled(case: str, counters: IntegrationCounters | None = None):
    name, plant_options, make, rate, extra = sampled_cases()[case]
    arm = load_two_link(gravity=PAPER_GRAVITY) if name == "paper" else load_robot(name)
    extra = dict(extra)
    if name == "paper":
        q0, target = Q0, Q_REF
    else:
        q0, target = arm.configuration([0.3, -0.2]), arm.configuration([2.0, -1.0])
    reference = QuinticReference(q0, target, duration=0.8) if extra.pop("moving", False) else target
    options = SimulationOptions(duration=1.5, control_rate=rate, **extra)
    plant = Plant(arm, **plant_options)
    return simulate_run(plant, make(arm), reference, q0, options=options, counters=counters)


@pytest.mark.parametrize("case", list(sampled_cases()))
def test_sampled_run_without_fast_paths(case):
    """The periods integrated in one loop under the held law equal one interval a period."""
    fast, plain = both_ways(lambda: run_sampled(case))
    assert_runs_agree(fast, plain)


@pytest.mark.parametrize("case", list(sampled_cases()))
def test_sampled_run_is_bit_identical_to_the_plain_run(case, monkeypatch):
    """The held loop in Python (its compiled periods, which agree to rounding, are
    tests/test_held_kernel.py's): same steps, same arithmetic, states and held torques
    equal to the bit, and the integrator does the same work (the synthetic control may
    differ in the sign of a zero)."""
    monkeypatch.setattr(intervals, "held_kernel", lambda plant: None)
    counters_fast, counters_plain = IntegrationCounters(), IntegrationCounters()
    fast = run_sampled(case, counters_fast)
    with fast_paths.disabled():
        plain = run_sampled(case, counters_plain)
    # With continuous joints the samples' configurations (and so the errors) come from the
    # robot's row-wise integrate, which has a vectorized fast path of its own.
    fields = FIELDS if case != "continuous-joints" else ("v", "tau", "v_cmd")
    for name in fields:
        np.testing.assert_array_equal(getattr(fast, name), getattr(plain, name), err_msg=name)
    assert counters_fast == counters_plain


def test_sampled_fast_path_is_not_taken_when_switched_off(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("integrate_held called with fast paths off")

    monkeypatch.setattr(intervals, "integrate_held", refuse)
    with fast_paths.disabled():
        run_sampled("mpc-1kHz")
    with pytest.raises(AssertionError, match="fast paths off"):
        run_sampled("mpc-1kHz")


SCRIPT = """
import json, numpy as np
from twolink_pin import PAPER_GRAVITY, fast_paths, load_two_link, simulate
from twolink_pin.controllers import AnalyticMPC, ComputedTorque
from twolink_pin.simulation.metrics import step_metrics
assert not fast_paths.enabled()
arm = load_two_link(gravity=PAPER_GRAVITY)
run = simulate(arm, ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5)),
               [np.pi / 2, -np.pi / 2], [-np.pi / 2, np.pi / 2])
print(json.dumps({"q": run.q[::250].tolist(), "metrics": step_metrics(run).as_dict()}))
"""


def test_the_environment_variable_turns_them_off_in_a_new_process(paper_arm):
    env = {**os.environ, fast_paths.ENVIRONMENT_VARIABLE: "0"}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    plain = json.loads(done.stdout)
    controller = ComputedTorque(paper_arm, AnalyticMPC.from_damping(0.9, 3.5))
    fast = simulate_run(paper_arm, controller, Q_REF, Q0)
    np.testing.assert_allclose(plain["q"], fast.q[::250], rtol=0, atol=STATE_ATOL)
    assert_metrics_agree(step_metrics(fast).as_dict(), plain["metrics"])


@pytest.mark.parametrize("nv", [1, 2, 6])
def test_law_in_floats_is_bit_identical_to_the_linear_law(nv):
    """The fused loop's constant-reference law in plain floats gives linear_law's numbers."""
    rng = np.random.default_rng(nv)
    k1, k2 = rng.uniform(1.0, 100.0, nv), rng.uniform(0.5, 20.0, nv)
    q_ref = rng.uniform(-3.0, 3.0, nv)
    law = constant_law_in_floats(k1, k2, q_ref)
    for _ in range(50):
        x = rng.standard_normal(2 * nv) * 10.0 ** rng.integers(-8, 3)
        q, qd = x[:nv], x[nv:]
        np.testing.assert_array_equal(law(q, qd), linear_law(k1, k2, q_ref - q, None, None, qd))


def test_paper_arm_uses_the_law_in_floats_only_with_fast_paths(monkeypatch):
    from twolink_pin.simulation import closed_loop

    calls = []
    original = closed_loop.constant_law_in_floats

    def counted(*args):
        calls.append(args)
        return original(*args)

    monkeypatch.setattr(closed_loop, "constant_law_in_floats", counted)
    monkeypatch.setenv("TWOLINK_PIN_NATIVE", "0")  # the fused loop in Python, not compiled
    arm = load_two_link(gravity=PAPER_GRAVITY)
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    options = SimulationOptions(duration=0.5)
    with fast_paths.disabled():
        plain = simulate_run(arm, controller, Q_REF, Q0, options=options)
    assert not calls
    fast = simulate_run(arm, controller, Q_REF, Q0, options=options)
    assert len(calls) == 1
    assert_runs_agree(fast, plain)
