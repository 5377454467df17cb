"""Benchmark: the constrained receding-horizon MPC at its control rate.

Scenario: the paper's maneuver (g = 10 m/s^2, q0 = (-pi/2, pi/2),
q_ref = (pi/2, -pi/2)), 5 s, control at 100 Hz with a zero-order hold, the
applied torque clipped at 100 N m by the simulator.

- **cmpc**: :class:`twolink_pin.controllers.ConstrainedMPC` (N = 30, dt = 10 ms, the
  tuning of the tests, proxsuite, M and bias along the prediction), built as the
  runner builds it (``CMPCSpec.build``: the stage dynamics call Pinocchio directly);
- **cmpc_plain**: the same with the fast paths off (``fast_paths.disabled()``: one
  checked model call per stage and quantity, the code before the direct form);
- **cmpc_current**: M and bias at the measured state for all stages;
- **baseline**: the analytic MPC (w0 = 10, zeta = 1) under computed torque,
  sampled at the same rate, its torque clipped at 100 N m by the simulator.

The closed loops are timed alternately in one process (``--repeats`` rounds).
Printed as ``name: value`` lines: the median QP solve time per step (the
backend call) and its maximum, the median whole control step (with the QP,
its polish, the warm start and the Pinocchio calls), the median 5-s closed
loop of each, the settling times, and the minimum time of the maneuver
(CasADi/IPOPT, once; ``--no-min-time`` skips it) with the settling time's ratio
to it; ``plain_over_cmpc_step`` is the median step with the fast paths off over
the median step with them on (its range over the rounds in brackets), and the last
line, ``speedup``, is baseline time / cmpc time (below 1: the MPC is slower).

``--robots ur5 panda`` adds, per robot, a 1-rad step on every joint from the
robot's default configuration under its URDF effort limits (N = 30, 2 s at 100 Hz):
the median step and QP with the fast paths on and off, interleaved.

Run: ``python benchmarks/bench_constrained_mpc.py [--repeats 7] [--robots ur5 panda]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from twolink_pin.controllers import AnalyticMPC, ComputedTorque, ConstrainedMPCSettings

from twolink_pin import fast_paths
from twolink_pin.models import robots
from twolink_pin.simulation.metrics import step_metrics
from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.studies.cmpc_spec import CMPCSpec
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

DURATION = 5.0
RATE = 100.0
TAU_MAX = 100.0
SETTINGS = ConstrainedMPCSettings(
    horizon=30, dt=1.0 / RATE, q_weight=1.0, v_weight=(0.006, 0.01), a_weight=1e-6, tau_max=TAU_MAX
)
SPEC = CMPCSpec(label="CMPC", horizon=30, dt=1.0 / RATE, q_weight=1.0, v_weight=(0.006, 0.01),
                a_weight=1e-6, tau_max=TAU_MAX)  # fmt: skip


def closed_loop(robot, controller, q0=Q0, q_ref=Q_REF, duration=DURATION, limits=TAU_MAX):
    options = SimulationOptions(
        duration=duration, control_rate=RATE, torque_limits=limits, record_ee=False
    )
    start = time.perf_counter()
    traj = simulate(robot, controller, q_ref, q0, options=options)
    return time.perf_counter() - start, traj


class TimedSteps:
    """Wraps a controller's ``compute`` to time each control step."""

    def __init__(self, controller) -> None:
        self.controller = controller
        self.times: list[float] = []
        inner = controller.compute

        def compute(t, q, v, ref):
            start = time.perf_counter()
            out = inner(t, q, v, ref)
            self.times.append(time.perf_counter() - start)
            return out

        controller.compute = compute


def timed_run(robot, make, plain: bool, **loop):
    """One closed loop: (total [s], step times, QP times, trajectory, fallbacks)."""
    if plain:
        with fast_paths.disabled():
            controller = make()
            timer = TimedSteps(controller)
            elapsed, traj = closed_loop(robot, controller, **loop)
    else:
        controller = make()
        timer = TimedSteps(controller)
        elapsed, traj = closed_loop(robot, controller, **loop)
    stats = getattr(controller, "stats", None)
    if stats is None:  # the analytic law: no QP
        return elapsed, timer.times, [], traj, 0
    return elapsed, timer.times, stats.solve_times.tolist(), traj, stats.fallbacks


def spread(values) -> str:
    return f"{statistics.median(values):.3f}  [{min(values):.3f} .. {max(values):.3f}]"


def paper_arm(repeats: int, with_min_time: bool) -> None:
    robot = paper_robot()
    current = CMPCSpec(**{**SPEC.__dict__, "torque_model": "current"})
    makers = {
        "cmpc": (lambda: SPEC.build(robot), False),
        "cmpc_plain": (lambda: SPEC.build(robot), True),
        "cmpc_current": (lambda: current.build(robot), False),
        "baseline": (
            lambda: ComputedTorque(robot, AnalyticMPC.from_damping(zeta=1.0, w0=10.0)),
            False,
        ),
    }
    totals = {name: [] for name in makers}
    steps = {name: [] for name in makers}
    solves = {name: [] for name in makers}
    round_steps = {name: [] for name in makers}
    trajs, fallbacks = {}, {}
    for _ in range(max(repeats, 3)):
        for name, (make, plain) in makers.items():
            elapsed, times, qp, traj, fell = timed_run(robot, make, plain)
            totals[name].append(elapsed)
            steps[name].extend(times)
            solves[name].extend(qp)
            if times:  # the analytic law may run fused, without its compute
                round_steps[name].append(statistics.median(times))
            trajs[name], fallbacks[name] = traj, fell
    for name in ("cmpc", "cmpc_plain", "cmpc_current"):
        print(f"{name}_median_qp_solve_ms: {1e3 * statistics.median(solves[name]):.4f}")
        print(f"{name}_max_qp_solve_ms: {1e3 * max(solves[name]):.3f}")
        print(f"{name}_median_step_ms: {1e3 * statistics.median(steps[name]):.4f}")
        print(f"{name}_fallbacks: {fallbacks[name]}")
    for name in makers:
        print(f"{name}_closed_loop_ms: {1e3 * statistics.median(totals[name]):.2f}")
    for name, traj in trajs.items():
        m = step_metrics(traj)
        print(f"{name}_settling_s: {max(m.settling_time):.4f}")
        print(f"{name}_overshoot_rad: {max(m.overshoot):.4f}")
        print(f"{name}_max_abs_tau: {np.abs(traj.tau).max():.6f}")
    same = np.array_equal(trajs["cmpc"].q, trajs["cmpc_plain"].q)
    print(f"cmpc_equals_cmpc_plain_bitwise: {same}")
    if with_min_time:
        from twolink_pin.studies.min_time import minimum_time

        bound = minimum_time(robot, Q0, Q_REF, TAU_MAX)
        print(f"minimum_time_s: {bound.time:.4f}")
        settle = max(step_metrics(trajs["cmpc"]).settling_time)
        print(f"cmpc_settling_over_minimum_time: {settle / bound.time:.3f}")
    ratios = [p / f for p, f in zip(round_steps["cmpc_plain"], round_steps["cmpc"])]
    print(f"plain_over_cmpc_step: {spread(ratios)}")
    base, cmpc = statistics.median(totals["baseline"]), statistics.median(totals["cmpc"])
    print(f"cmpc_current_over_cmpc: {statistics.median(totals['cmpc_current']) / cmpc:.3f}")
    print(f"speedup: {base / cmpc:.4f}")


def other_robot(name: str, repeats: int) -> None:
    robot = robots.load_robot(name, gravity=9.81)
    spec = robots.robot_spec(name)
    q0 = robots.default_q0(spec, robot)
    q_ref = robot.integrate(q0, np.ones(robot.nv))
    limits = robot.torque_limits
    cmpc = CMPCSpec(label="CMPC", horizon=30, dt=1.0 / RATE)
    loop = {"q0": q0, "q_ref": q_ref, "duration": 2.0, "limits": limits}
    steps = {False: [], True: []}
    solves = {False: [], True: []}
    rounds = {False: [], True: []}
    for _ in range(max(repeats, 3)):
        for plain in (False, True):
            _, times, qp, _, _ = timed_run(robot, lambda: cmpc.build(robot), plain, **loop)
            steps[plain].extend(times)
            solves[plain].extend(qp)
            rounds[plain].append(statistics.median(times))
    for plain, label in ((False, ""), (True, "_plain")):
        print(f"{name}{label}_median_step_ms: {1e3 * statistics.median(steps[plain]):.4f}")
        print(f"{name}{label}_median_qp_solve_ms: {1e3 * statistics.median(solves[plain]):.4f}")
        print(f"{name}{label}_max_qp_solve_ms: {1e3 * max(solves[plain]):.3f}")
    ratios = [p / f for p, f in zip(rounds[True], rounds[False])]
    print(f"{name}_plain_over_cmpc_step: {spread(ratios)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--robots", nargs="*", default=[], choices=robots.robot_names())
    parser.add_argument("--no-min-time", action="store_true", help="skip the minimum-time solve")
    args = parser.parse_args()
    paper_arm(args.repeats, not args.no_min_time)
    for name in args.robots:
        other_robot(name, args.repeats)


if __name__ == "__main__":
    main()
