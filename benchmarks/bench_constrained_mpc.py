"""Benchmark: the constrained receding-horizon MPC at its control rate.

Scenario: the paper's maneuver (g = 10 m/s^2, q0 = (-pi/2, pi/2),
q_ref = (pi/2, -pi/2)), 5 s, control at 100 Hz with a zero-order hold, the
applied torque clipped at 100 N m by the simulator.

- **cmpc**: :class:`twolink_pin.controllers.ConstrainedMPC` (N = 30, dt = 10 ms, the
  tuning of the tests, proxsuite, M and bias along the prediction);
- **cmpc_current**: the same with M and bias at the measured state for all stages;
- **baseline**: the analytic MPC (w0 = 10, zeta = 1) under computed torque,
  sampled at the same rate, its torque clipped at 100 N m by the simulator.

The three closed loops are timed alternately in one process (median of
``--repeats`` runs). Printed as ``name: value`` lines: the median QP solve time
per step (the issue's target: <= 1 ms), the median whole control step, the
total 5-s closed loop of each, the settling times, and the minimum time of the
maneuver (CasADi/IPOPT, once) with the settling time's ratio to it; the last
line, ``speedup``, is baseline time / cmpc time (below 1: the MPC is slower).

Run: ``python benchmarks/bench_constrained_mpc.py [--repeats 7]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from twolink_pin.controllers import (
    AnalyticMPC,
    ComputedTorque,
    ConstrainedMPC,
    ConstrainedMPCSettings,
)

from twolink_pin.simulation.metrics import step_metrics
from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.studies.min_time import minimum_time
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot

DURATION = 5.0
RATE = 100.0
TAU_MAX = 100.0
SETTINGS = ConstrainedMPCSettings(
    horizon=30, dt=1.0 / RATE, q_weight=1.0, v_weight=(0.006, 0.01), a_weight=1e-6, tau_max=TAU_MAX
)


def closed_loop(robot, controller):
    options = SimulationOptions(
        duration=DURATION, control_rate=RATE, torque_limits=TAU_MAX, record_ee=False
    )
    start = time.perf_counter()
    traj = simulate(robot, controller, Q_REF, Q0, options=options)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    robot = paper_robot()
    makers = {
        "cmpc": lambda: ConstrainedMPC(robot, SETTINGS),
        "cmpc_current": lambda: ConstrainedMPC(
            robot,
            ConstrainedMPCSettings(**{**SETTINGS.__dict__, "torque_model": "current"}),
        ),
        "baseline": lambda: ComputedTorque(robot, AnalyticMPC.from_damping(zeta=1.0, w0=10.0)),
    }
    totals: dict[str, list[float]] = {name: [] for name in makers}
    solves: dict[str, list[float]] = {"cmpc": [], "cmpc_current": []}
    steps: dict[str, list[float]] = {"cmpc": [], "cmpc_current": []}
    trajs = {}
    fallbacks = {}
    for _ in range(max(args.repeats, 3)):
        for name, make in makers.items():
            controller = make()
            timer = TimedSteps(controller) if name in solves else None
            elapsed, traj = closed_loop(robot, controller)
            totals[name].append(elapsed)
            trajs[name] = traj
            if timer is not None:
                solves[name].extend(controller.stats.solve_times.tolist())
                steps[name].extend(timer.times)
                fallbacks[name] = controller.stats.fallbacks
    bound = minimum_time(robot, Q0, Q_REF, TAU_MAX)
    for name in ("cmpc", "cmpc_current"):
        print(f"{name}_median_qp_solve_ms: {1e3 * statistics.median(solves[name]):.4f}")
        print(f"{name}_median_step_ms: {1e3 * statistics.median(steps[name]):.4f}")
        print(f"{name}_fallbacks: {fallbacks[name]}")
    for name in makers:
        print(f"{name}_closed_loop_ms: {1e3 * statistics.median(totals[name]):.2f}")
    for name, traj in trajs.items():
        m = step_metrics(traj)
        print(f"{name}_settling_s: {max(m.settling_time):.4f}")
        print(f"{name}_overshoot_rad: {max(m.overshoot):.4f}")
        print(f"{name}_max_abs_tau: {np.abs(traj.tau).max():.6f}")
    print(f"minimum_time_s: {bound.time:.4f}")
    settle = max(step_metrics(trajs["cmpc"]).settling_time)
    print(f"cmpc_settling_over_minimum_time: {settle / bound.time:.3f}")
    base, cmpc = statistics.median(totals["baseline"]), statistics.median(totals["cmpc"])
    print(f"cmpc_current_over_cmpc: {statistics.median(totals['cmpc_current']) / cmpc:.3f}")
    print(f"speedup: {base / cmpc:.4f}")


if __name__ == "__main__":
    main()
