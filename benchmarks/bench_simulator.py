"""Benchmark: our closed-loop simulator against scipy's DOP853 on the same dynamics.

Scenario: the paper's MPC run (w0 = 3.5 rad/s, zeta = 0.9, g = 10 m/s^2,
q0 = (-pi/2, pi/2), q_ref = (pi/2, -pi/2)), 5 s, outputs every 1 ms.

- **ours**: :func:`twolink_pin.simulate` with its default settings (adaptive
  Dormand-Prince 5(4), control law inside every stage, dense output, torques
  and end-effector positions at the samples from one vectorized RNEA pass);
  ``ours_no_ee`` is the same call with ``record_ee=False`` (the end effector
  is not part of the metrics, and the baseline does not record it).
- **baseline**: ``scipy.integrate.solve_ivp(method="DOP853", rtol=1e-10,
  atol=1e-12, t_eval=...)`` on the same Pinocchio model, with the control law
  ``v = k1 (q_d - q) - k2 qd``, ``tau = rnea(q, qd, v)``, ``qdd = aba(q, qd, tau)``
  written inline in the right-hand side, then the torque at every sample, which
  the metrics need: one ``rnea`` call per sample as a solve_ivp user writes it
  (``baseline``), and also with ``RobotModel.inverse_dynamics_batch``, the
  vectorized RNEA that ours uses (``baseline_batched``), which isolates the
  integration.

The user's path is the default call followed by ``step_metrics()`` (``user``,
against ``baseline_user``: the baseline and the same ``step_metrics``), and its
floor is :mod:`floor_simulator`: the same computation (method, step control,
closed loop at every stage with RNEA and ABA written out, dense output, torques,
tip and metrics) compiled with numba, on the closed-form arm.

All are timed alternately in the same process (median of ``--repeats``
runs, at least 5) and every metric of :class:`~twolink_pin.StepMetrics` is
compared. Prints ``name: value`` lines; ``speedup`` is baseline time / our time for
the default call, ``speedup_no_ee`` the same without the end effector,
``speedup_batched`` the default call against ``baseline_batched``,
``speedup_user`` the user's path against the baseline's, and ``floor_ratio`` the
user's path / the floor; the ratios are medians of the rounds' ratios with the
smallest and largest in brackets. ``--quick`` (a smoke test) times 3 rounds and
leaves the floor out (numba compiles it on first use, about a minute on a loaded
2-core machine; later runs load it from ``__pycache__``). ``--clock cpu`` times
with the thread's CPU time (``time.thread_time``) instead of the wall clock: on a
machine shared with other work it leaves out the time the process waits for a
core (it still counts what sharing a core's caches costs).

Run: ``python benchmarks/bench_simulator.py [--repeats 15] [--quick] [--clock wall|cpu]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from twolink_pin.controllers import AnalyticMPC, ComputedTorque

from twolink_pin import PAPER_GRAVITY, SimulationOptions, Trajectory, load_two_link, simulate
from twolink_pin.simulation.metrics import step_metrics

try:  # numba is a test extra: without it the floor is not measured
    import floor_simulator
except ImportError:  # pragma: no cover - depends on the environment
    floor_simulator = None

DURATION = 5.0
OUTPUT_DT = 1e-3
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])


def run_ours(robot, controller, record_ee: bool = True) -> Trajectory:
    options = SimulationOptions(duration=DURATION, output_dt=OUTPUT_DT, record_ee=record_ee)
    return simulate(robot, controller, Q_REF, Q0, options=options)


def run_baseline(robot, k1: float, k2: float, batched: bool = False) -> Trajectory:
    model, data = robot.model, robot.data
    rnea, aba = pin.rnea, pin.aba

    def rhs(t, y):
        q, v = y[:2], y[2:]
        v_cmd = k1 * (Q_REF - q) - k2 * v
        tau = rnea(model, data, q, v, v_cmd)
        return np.concatenate([v, aba(model, data, q, v, tau)])

    t_eval = np.arange(int(round(DURATION / OUTPUT_DT)) + 1) * OUTPUT_DT
    y0 = np.concatenate([Q0, np.zeros(2)])
    sol = solve_ivp(
        rhs, (0.0, DURATION), y0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval
    )
    q, v = sol.y[:2].T, sol.y[2:].T
    v_cmd = k1 * (Q_REF - q) - k2 * v
    if batched:
        tau = robot.inverse_dynamics_batch(q, v, v_cmd)
    else:
        tau = np.array([rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, v_cmd)])
    n = len(t_eval)
    return Trajectory(
        t=t_eval, q=q, v=v, tau=tau, v_cmd=v_cmd, q_ref=np.tile(Q_REF, (n, 1)),
        ee=np.full((n, 3), np.nan),
    )  # fmt: skip


def metric_difference(a: Trajectory, b: Trajectory) -> dict[str, float]:
    """Largest difference between the two runs, for every per-joint metric."""
    ma, mb = step_metrics(a).as_dict(), step_metrics(b).as_dict()
    out = {}
    for key, values in ma.items():
        if not isinstance(values, list) or key == "peak_torque_fraction":
            continue  # the band; peak fractions are None without limits
        out[key] = float(np.max(np.abs(np.asarray(values, float) - np.asarray(mb[key], float))))
    return out


def spread(numerator: list[float], denominator: list[float]) -> str:
    """Median of the rounds' ratios, with the smallest and largest in brackets."""
    ratios = [a / b for a, b in zip(numerator, denominator)]
    return f"{statistics.median(ratios):.2f} [{min(ratios):.2f} .. {max(ratios):.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed runs of each (median)")
    parser.add_argument(
        "--quick", action="store_true", help="3 rounds, no floor (a smoke test, not a figure)"
    )
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="wall: time.perf_counter; cpu: the thread's CPU time (time.thread_time)",
    )
    args = parser.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.thread_time
    if args.quick:
        args.repeats = 3
    elif args.repeats < 5:
        parser.error(f"--repeats {args.repeats}: expected at least 5 (a median of fewer is noise)")

    robot = load_two_link(gravity=PAPER_GRAVITY)
    outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    controller = ComputedTorque(robot, outer)
    k1, k2 = float(outer.k1), float(outer.k2)
    t_out = np.arange(int(round(DURATION / OUTPUT_DT)) + 1) * OUTPUT_DT
    runs = {
        "ours": lambda: run_ours(robot, controller),
        "ours_no_ee": lambda: run_ours(robot, controller, record_ee=False),
        "user": lambda: step_metrics(run_ours(robot, controller)),
        "baseline": lambda: run_baseline(robot, k1, k2),
        "baseline_batched": lambda: run_baseline(robot, k1, k2, batched=True),
        "baseline_user": lambda: step_metrics(run_baseline(robot, k1, k2)),
    }
    use_floor = floor_simulator is not None and not args.quick
    if use_floor:
        runs["floor"] = lambda: floor_simulator.paper_floor(Q0, Q_REF, k1, k2, DURATION, t_out)
    results = {name: run() for name, run in runs.items()}  # warm-up (and the floor's compile)
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, run in runs.items():
            start = clock()
            results[name] = run()
            times[name].append(clock() - start)

    ours, base = results["ours"], results["baseline"]
    diffs = metric_difference(ours, base)
    state_err = max(np.abs(ours.q - base.q).max(), np.abs(ours.v - base.v).max())
    med = {name: statistics.median(t) for name, t in times.items()}
    print(
        f"scenario: paper MPC w0=3.5 zeta=0.9, {DURATION:g} s, "
        f"output every {OUTPUT_DT * 1e3:g} ms, median of {args.repeats}, {args.clock} clock; "
        "ours = the default call (end effector recorded), ours_no_ee = record_ee=False, "
        "user = the default call + step_metrics()"
    )
    print(f"ours_ms: {med['ours'] * 1e3:.2f}")
    print(f"ours_no_ee_ms: {med['ours_no_ee'] * 1e3:.2f}")
    print(f"user_ms: {med['user'] * 1e3:.2f}")
    print(f"baseline_ms: {med['baseline'] * 1e3:.2f}")
    print(f"baseline_batched_ms: {med['baseline_batched'] * 1e3:.2f}")
    print(f"baseline_user_ms: {med['baseline_user'] * 1e3:.2f}")
    if use_floor:
        X, _, _, floor_metrics, evaluations = results["floor"]
        floor_state = max(np.abs(X[:, :2] - ours.q).max(), np.abs(X[:, 2:] - ours.v).max())
        print(f"floor_ms: {med['floor'] * 1e3:.3f}")
        print(f"floor_evaluations: {evaluations}")
        print(f"max_floor_state_difference: {floor_state:.3e}")
    else:
        why = "--quick" if args.quick else "numba is not installed"
        print(f"floor_ms: not measured ({why})")
    print(f"max_state_difference: {state_err:.3e}")
    for key, value in diffs.items():
        print(f"max_{key}_difference: {value:.3e}")
    print(f"max_metric_difference: {max(diffs.values()):.3e}")
    if use_floor:
        print(f"floor_ratio: {spread(times['user'], times['floor'])}")
    print(f"speedup_user: {spread(times['baseline_user'], times['user'])}")
    print(f"speedup_batched: {spread(times['baseline_batched'], times['ours'])}")
    print(f"speedup_no_ee: {spread(times['baseline'], times['ours_no_ee'])}")
    print(f"speedup: {spread(times['baseline'], times['ours'])}")


if __name__ == "__main__":
    main()
