"""Benchmark of the engine under a sweep: the lock-step batch against solve_ivp.

``benchmarks/bench_sweep.py`` runs it beside the user's path (the command end to
end), which is the figure to quote; these are the engine's figures.

Scenario: the paper's 5-s maneuver (g = 10 m/s^2, q0 = (-pi/2, pi/2) ->
q_ref = (pi/2, -pi/2), outputs every 1 ms: 5001 samples), computed-torque
MPC on a grid of ``w0`` (1 to 8 rad/s) x ``zeta`` (0.75 to 1.2): 1000
variants by default.

- **ours**: :func:`twolink_pin.simulation.batch.simulate_batch` in a warm pool
  of ``--jobs`` worker processes (one per core; each Pinocchio call on one
  thread), each batch a slice of the grid; every batch computes the dense
  output at all samples, the output torques (one batched RNEA call per chunk)
  and the metrics (``samples=True``); the metrics and statuses come back.
  ``ms_per_sim`` is the wall time of the whole grid over the number of
  variants. The pool's start-up (imports, loading the arm) is printed apart.
- **ours_1proc**: the same grid in this process, one batch, one core.
- **shared_step**: the same single batch with one step size for all (the
  largest error norm): the alternative to per-variant steps.
- **sweep_api**: the user's path: the public
  :func:`twolink_pin.studies.sweep.sweep` on a scenario of the same maneuver
  and the same ``w0`` x ``zeta`` values (``--param`` lists), ``--jobs``
  processes, end to end (the grid checked, each row's scenario made and
  prepared, its own pool started, the rows batched per chunk, no files):
  ``sweep_api_ms_per_row`` is its wall time over its rows.
- **baseline**: Pinocchio + ``scipy.integrate.solve_ivp(method="DOP853",
  rtol=1e-10, atol=1e-12)`` with the control law in the right-hand side and
  one ``rnea`` per sample for the torques, as in ``bench_simulator.py``, on
  ``--baseline-variants`` variants spread over the grid.

All are timed alternately in the same run (median of ``--repeats``).
``max_metric_difference`` is the largest difference of any metric of
:class:`~twolink_pin.StepMetrics` (any joint) between a batched row and a
single :func:`~twolink_pin.simulate` run of the same variant, over
``--check-variants`` variants spread over the grid. ``engine_speedup`` (last line)
is baseline ms per simulation / ours.

``--quick`` (8 variants of 1 s, one worker, one repeat) only shows that it runs.

Run: ``python benchmarks/bench_sweep_engine.py [--variants 1000] [--jobs 2] [--quick]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from twolink_pin.controllers import AnalyticMPC, ComputedTorque, mpc_gains, mpc_tuning

from twolink_pin import PAPER_GRAVITY, SimulationOptions, load_two_link, simulate, step_metrics
from twolink_pin.simulation.batch import simulate_batch
from twolink_pin.studies.controller_specs import MPCSpec
from twolink_pin.studies.scenario import (
    ReferenceSection,
    RobotSection,
    Scenario,
    SimulationSection,
)
from twolink_pin.studies.sweep import sweep

DURATION = 5.0
OUTPUT_DT = 1e-3
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])

_ROBOT = None  # the arm of a worker process
_OPTIONS = SimulationOptions(duration=DURATION, output_dt=OUTPUT_DT, record_ee=False)


def options(duration: float) -> SimulationOptions:
    """The run's options: ``duration`` [s], outputs every :data:`OUTPUT_DT`, no end effector."""
    return SimulationOptions(duration=duration, output_dt=OUTPUT_DT, record_ee=False)


def grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` (w0, zeta) pairs: a w0 x zeta grid (40 x 25 for n = 1000), row-major."""
    n_zeta = max(1, int(round(np.sqrt(n / 1.6))))
    n_w0 = int(np.ceil(n / n_zeta))
    w0, zeta = np.meshgrid(np.linspace(1.0, 8.0, n_w0), np.linspace(0.75, 1.2, n_zeta))
    return w0.ravel()[:n], zeta.ravel()[:n]


def gains(w0: np.ndarray, zeta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-variant ``(k1, k2)`` of shape ``(B, 2)``: Eqs. (16) and (22)-(26)."""
    k1, k2 = mpc_gains(*mpc_tuning(zeta, w0))
    return np.repeat(k1[:, None], 2, axis=1), np.repeat(k2[:, None], 2, axis=1)


def sweep_case(w0: np.ndarray, zeta: np.ndarray, duration: float) -> tuple[Scenario, list[str]]:
    """The same maneuver as a scenario, and the grid's ``w0`` and ``zeta`` as ``--param`` lists."""
    scenario = Scenario(
        robot=RobotSection(name="two_link", gravity=PAPER_GRAVITY),
        reference=ReferenceSection(q0=tuple(Q0), target=tuple(Q_REF)),
        simulation=SimulationSection(duration=duration, output_dt=OUTPUT_DT),
        controllers=(MPCSpec(label="MPC"),),
    )
    axes = [
        f"controllers.MPC.{name}=" + ",".join(repr(float(x)) for x in np.unique(values))
        for name, values in (("w0", w0), ("zeta", zeta))
    ]
    return scenario, axes


def _worker_start(duration: float = DURATION) -> None:
    global _ROBOT, _OPTIONS
    _ROBOT = load_two_link(gravity=PAPER_GRAVITY)
    _OPTIONS = options(duration)


def _worker_ready(_: int) -> bool:
    return _ROBOT is not None


def run_slice(k1: np.ndarray, k2: np.ndarray):
    """One batch in a worker: samples, torques and metrics computed; metrics returned."""
    result = simulate_batch(_ROBOT, (k1, k2), Q_REF, Q0, options=_OPTIONS)
    return result.status, result.metrics, int(np.isfinite(result.tau).all(axis=(1, 2)).sum())


def run_pool(pool: ProcessPoolExecutor, k1, k2, tasks: int):
    parts = np.array_split(np.arange(len(k1)), tasks)
    futures = [pool.submit(run_slice, k1[p], k2[p]) for p in parts if p.size]
    results = [f.result() for f in futures]
    status = [s for r in results for s in r[0]]
    return status, [r[1] for r in results], sum(r[2] for r in results)


def run_baseline(robot, k1: float, k2: float, duration: float):
    """solve_ivp DOP853 with the law inline, then one rnea per sample (bench_simulator)."""
    model, data = robot.model, robot.data
    rnea, aba = pin.rnea, pin.aba

    def rhs(t, y):
        q, v = y[:2], y[2:]
        tau = rnea(model, data, q, v, k1 * (Q_REF - q) - k2 * v)
        return np.concatenate([v, aba(model, data, q, v, tau)])

    t_eval = np.arange(int(round(duration / OUTPUT_DT)) + 1) * OUTPUT_DT
    y0 = np.concatenate([Q0, np.zeros(2)])
    sol = solve_ivp(
        rhs, (0.0, duration), y0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval
    )
    q, v = sol.y[:2].T, sol.y[2:].T
    v_cmd = k1 * (Q_REF - q) - k2 * v
    return np.array([rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, v_cmd)])


def metric_difference(batch_row, single) -> float:
    """Largest difference over every metric and joint (inf if one settles and not the other)."""
    worst = 0.0
    a, b = batch_row.as_dict(), single.as_dict()
    for key, values in b.items():
        if not isinstance(values, list):
            continue
        for x, y in zip(a[key], values):
            if (x is None) != (y is None):
                return float("inf")
            if x is not None:
                worst = max(worst, abs(x - y))
    return worst


def spread(n: int, k: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(k, n)).round().astype(int))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=1000, help="grid size (default 1000)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each (median)")
    parser.add_argument("--baseline-variants", type=int, default=20, help="solve_ivp subset")
    parser.add_argument("--check-variants", type=int, default=50, help="simulate() checks")
    parser.add_argument("--duration", type=float, default=DURATION, help="run length [s] (5)")
    parser.add_argument("--quick", action="store_true", help="a few 1-s variants, one repeat")
    args = parser.parse_args(argv)
    if args.quick:  # that the script runs: one worker, 8 variants of 1 s
        args.variants, args.repeats, args.jobs = 8, 1, 1
        args.baseline_variants, args.check_variants = 1, 2
        args.duration = min(args.duration, 1.0)
    if not args.duration > 0:
        parser.error(f"--duration {args.duration}: expected a number > 0 [s]")
    for name in ("variants", "jobs", "repeats", "baseline_variants", "check_variants"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} {getattr(args, name)}: expected >= 1")

    robot = load_two_link(gravity=PAPER_GRAVITY)
    w0, zeta = grid(args.variants)
    k1, k2 = gains(w0, zeta)
    n = len(k1)
    base_rows = spread(n, args.baseline_variants)
    tasks = 4 * args.jobs  # a few slices per worker: balance when a core is busy

    start = time.perf_counter()
    pool = ProcessPoolExecutor(
        args.jobs, mp_context=get_context("spawn"), initializer=_worker_start,
        initargs=(args.duration,),
    )  # fmt: skip
    assert all(pool.map(_worker_ready, range(args.jobs)))
    pool_startup = time.perf_counter() - start

    scenario, axes = sweep_case(w0, zeta, args.duration)
    run_options = options(args.duration)
    times: dict[str, list[float]] = {
        "ours": [], "ours_1proc": [], "shared": [], "sweep_api": [], "baseline": [],
    }  # fmt: skip
    try:
        run_pool(pool, k1, k2, tasks)  # warm-up
        for _ in range(args.repeats):
            start = time.perf_counter()
            status, parts, finite_rows = run_pool(pool, k1, k2, tasks)
            times["ours"].append((time.perf_counter() - start) / n)
            start = time.perf_counter()
            single_batch = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=run_options)
            times["ours_1proc"].append((time.perf_counter() - start) / n)
            start = time.perf_counter()
            shared = simulate_batch(
                robot, (k1, k2), Q_REF, Q0, options=run_options, shared_step=True
            )
            times["shared"].append((time.perf_counter() - start) / n)
            start = time.perf_counter()
            swept = sweep(scenario, axes, jobs=args.jobs, progress=False)
            times["sweep_api"].append((time.perf_counter() - start) / len(swept.rows))
            start = time.perf_counter()
            base_tau = [run_baseline(robot, k1[i, 0], k2[i, 0], args.duration) for i in base_rows]
            times["baseline"].append((time.perf_counter() - start) / len(base_rows))
    finally:
        pool.shutdown()

    diffs, shared_diffs = [], []
    for i in spread(n, args.check_variants):
        outer = AnalyticMPC.from_damping(zeta=zeta[i], w0=w0[i])
        single = step_metrics(
            simulate(robot, ComputedTorque(robot, outer), Q_REF, Q0, options=run_options)
        )
        diffs.append(metric_difference(single_batch.metrics.row(i), single))
        shared_diffs.append(metric_difference(shared.metrics.row(i), single))
    tau_vs_baseline = max(
        float(np.abs(single_batch.tau[i] - tau).max()) for i, tau in zip(base_rows, base_tau)
    )
    med = {name: statistics.median(t) * 1e3 for name, t in times.items()}
    rng = {name: (min(t) * 1e3, max(t) * 1e3) for name, t in times.items()}
    print(
        f"scenario: paper MPC sweep, {n} variants (w0 {w0.min():g}..{w0.max():g} rad/s x zeta "
        f"{zeta.min():g}..{zeta.max():g}), {args.duration:g} s, "
        f"output every {OUTPUT_DT * 1e3:g} ms, "
        f"{args.jobs} jobs, median of {args.repeats} [min-max]"
    )
    print(f"pool_startup_s: {pool_startup:.2f}")
    print(f"rows: {len(status)}")
    print(f"ok_rows: {status.count('ok')}")
    print(f"rows_with_finite_torques: {finite_rows}")
    print(f"steps_per_sim: {single_batch.steps.mean():.1f}")
    print(f"steps_per_sim_max: {single_batch.steps.max()}")
    print(f"shared_step_steps: {shared.steps.max()}")
    print(f"shared_step_max_metric_difference: {max(shared_diffs):.3e}")
    print(f"sweep_api_rows: {len(swept.rows)}")
    print(f"sweep_api_ok_rows: {sum(r.ok for r in swept.rows)}")
    for name, label in (
        ("ours", "ms_per_sim"),
        ("ours_1proc", "ms_per_sim_1proc"),
        ("shared", "ms_per_sim_shared_step_1proc"),
        ("sweep_api", "sweep_api_ms_per_row"),
        ("baseline", "baseline_ms_per_sim"),
    ):
        print(f"{label}: {med[name]:.3f} [{rng[name][0]:.3f}-{rng[name][1]:.3f}]")
    print(f"max_tau_difference_vs_baseline: {tau_vs_baseline:.3e}")
    print(f"max_metric_difference: {max(diffs):.3e}")
    print(f"engine_speedup: {med['baseline'] / med['ours']:.2f}")


if __name__ == "__main__":
    main()
