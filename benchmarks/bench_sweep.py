"""Benchmark: the sweep as a user runs it -- the command, end to end -- against a plain loop.

Scenario: ``examples/scenarios/paper.toml`` (MPC, LQ, the constrained MPC and the
PID on the paper's maneuver, g = 10 m/s^2) with its duration set to
``--duration`` (default 5 s, outputs every 1 ms), swept over the MPC's ``w0``
from 1 to 8 rad/s in steps of ``--step`` (0.007: 1001 MPC rows, 1004 in all).

- **cli_jobs1**, **cli_jobs2**: ``twolink-pin sweep S --param
  controllers.mpc.w0=1:8:STEP --jobs J --out D --quiet`` in a fresh process
  (started in a temporary folder, this checkout first on ``PYTHONPATH``): its
  wall time over its rows (start-up, the grid, every row, ``results.csv``,
  ``summary.json`` and the figures: everything the user waits for);
  ``cli_jobs1_cpu`` is the CPU time (user + system) of the ``--jobs 1`` process
  over its rows, which the machine's load moves less than the wall time.
- **cli_jobs2_no_plots**: the same with ``--no-plots``: the difference is what
  the figures cost the user.
- **base_jobs1**, **base_jobs2** (with ``--baseline-tree DIR``): the same
  commands run from another checkout of the package (``DIR`` first on
  ``PYTHONPATH``; a ``git worktree`` of an earlier commit, with the links
  ``twolink_pin/controllers -> ../controllers`` and ``twolink_pin/urdf ->
  ../urdf`` that the installed layout has), in the same rounds:
  ``speedup_vs_base_jobs1``/``_jobs2`` are its times over ours.
- **loop** (the baseline): in this process, what a user writes without the
  sweep, a plain loop of :func:`~twolink_pin.simulate` (computed torque around
  :class:`~twolink_pin.controllers.AnalyticMPC`, no end effector) and
  :func:`~twolink_pin.step_metrics`, over ``--loop-rows`` values of ``w0``
  spread over the grid: its time per row.

The cases are interleaved: each of ``--repeats`` rounds runs every case once,
in an order rotated from round to round, so that the machine's load falls on
all of them alike. Each figure is the median of the rounds with ``[min-max]``
and its spread ``(max - min) / median``; the ratios are of medians. The load
average is printed before and after. ``results.csv`` of ``--jobs 1``,
``--jobs 2`` and ``--no-plots`` (and Dask, with ``--dask``: a local cluster of
two one-thread worker processes) must be the same bytes (``identical_results``);
``identical_to_base`` compares them with the other checkout's (which differ
where that checkout computes other numbers).

Beside these, the engine's own figures (``benchmarks/bench_sweep_engine.py``:
the lock-step batch in a warm pool against solve_ivp) are printed first,
unless ``--no-engine``. The last line, ``speedup``, is the loop's time per row
over the command's with ``--jobs 2``. ``--quick`` (a 0.5-s run, 11 rows, one
round, no ``--no-plots`` case, the engine's quick figures) only shows that the script runs.

Run: ``python benchmarks/bench_sweep.py [--repeats 5] [--baseline-tree DIR] [--quick] [--dask]``
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "scenarios" / "paper.toml"


def scenario_file(folder: Path, duration: float) -> Path:
    """``paper.toml`` with its ``[simulation] duration`` set to ``duration`` [s]."""
    text, count = re.subn(
        r"(?m)^duration = .*$", f"duration = {duration!r}", SCENARIO.read_text(), count=1
    )
    if count != 1:
        raise SystemExit(f"{SCENARIO}: no 'duration = ...' line to set")
    path = folder / "paper.toml"
    path.write_text(text)
    return path


def command(scenario: Path, axis: str, out: Path, *extra: str) -> list[str]:
    cli = [sys.executable, "-m", "twolink_pin.cli"]
    return [*cli, "sweep", str(scenario), "--param", axis, "--out", str(out), "--quiet", *extra]


def run_cli(argv: list[str], tree: Path, cwd: Path) -> tuple[float, float, int]:
    """Wall and CPU (user + system) time [s] of the command run from ``tree``, and its
    number of rows (from ``results.csv``). The CPU time is the process's and that of
    the children it waited for (a pool's workers are the fork server's: not counted)."""
    out = Path(argv[argv.index("--out") + 1])
    shutil.rmtree(out, ignore_errors=True)
    env = {**os.environ, "PYTHONPATH": str(tree)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)}: exit {proc.returncode}\n{proc.stderr}")
    rows = len((out / "results.csv").read_text().splitlines()) - 1
    return elapsed, cpu, rows


def loop_rows(w0_values: np.ndarray, duration: float) -> float:
    """Seconds per row of a plain loop of simulate() + step_metrics() over ``w0_values``."""
    from twolink_pin.controllers import AnalyticMPC, ComputedTorque

    from twolink_pin import PAPER_GRAVITY, SimulationOptions, load_two_link, simulate, step_metrics

    robot = load_two_link(gravity=PAPER_GRAVITY)
    q0, q_ref = np.array([-np.pi / 2, np.pi / 2]), np.array([np.pi / 2, -np.pi / 2])
    options = SimulationOptions(duration=duration, output_dt=1e-3, record_ee=False)
    start = time.perf_counter()
    for w0 in w0_values:
        controller = ComputedTorque(robot, AnalyticMPC.from_damping(zeta=0.9, w0=float(w0)))
        step_metrics(simulate(robot, controller, q_ref, q0, options=options))
    return (time.perf_counter() - start) / len(w0_values)


def summary(times: list[float]) -> str:
    """``median [min-max] spread x`` of times given in ms."""
    med, low, high = statistics.median(times), min(times), max(times)
    return f"{med:.3f} [{low:.3f}-{high:.3f}] spread {(high - low) / med:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="run length [s] (5)")
    parser.add_argument("--step", type=float, default=0.007, help="w0 step [rad/s] (0.007)")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved rounds (5)")
    parser.add_argument("--loop-rows", type=int, default=20, help="rows of the plain loop (20)")
    parser.add_argument("--baseline-tree", type=Path, help="another checkout, timed alike")
    parser.add_argument("--dask", action="store_true", help="also check a local Dask cluster")
    parser.add_argument("--no-engine", action="store_true", help="skip the engine's figures")
    parser.add_argument("--jobs", type=int, default=2, help="jobs of the engine's figures (2)")
    parser.add_argument("--quick", action="store_true", help="a small grid, one round")
    args = parser.parse_args()
    if args.quick:  # 11 rows of 0.5-s runs, once: that the script runs, not a figure
        args.step, args.repeats, args.loop_rows = 1.0, 1, 2
        args.duration = min(args.duration, 0.5)
    for name in ("repeats", "loop_rows", "jobs"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} {getattr(args, name)}: expected >= 1")
    if not (args.duration > 0 and args.step > 0):
        parser.error("--duration and --step: expected numbers > 0")
    base = args.baseline_tree.resolve() if args.baseline_tree is not None else None
    if base is not None and not (base / "twolink_pin" / "cli" / "__main__.py").is_file():
        parser.error(f"--baseline-tree {base}: expected a checkout (twolink_pin/cli/__main__.py)")

    if not args.no_engine:
        import bench_sweep_engine

        engine_args = ["--jobs", str(args.jobs)] + (["--quick"] if args.quick else [])
        bench_sweep_engine.main(engine_args)
        sys.stdout.flush()

    axis = f"controllers.mpc.w0=1:8:{args.step:g}"
    w0_all = np.arange(1.0, 8.0 + 1e-9, args.step)
    w0_loop = w0_all[np.unique(np.linspace(0, len(w0_all) - 1, args.loop_rows).round().astype(int))]
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        folder = Path(tmp)
        scenario = scenario_file(folder, args.duration)
        cases = {
            "cli_jobs1": (ROOT, command(scenario, axis, folder / "j1", "--jobs", "1")),
            "cli_jobs2": (ROOT, command(scenario, axis, folder / "j2", "--jobs", "2")),
        }
        if not args.quick:  # the figures' cost: not a quick check's business
            cases["cli_jobs2_no_plots"] = (
                ROOT, command(scenario, axis, folder / "np", "--jobs", "2", "--no-plots"),
            )  # fmt: skip
        if base is not None:
            cases["base_jobs1"] = (base, command(scenario, axis, folder / "b1", "--jobs", "1"))
            cases["base_jobs2"] = (base, command(scenario, axis, folder / "b2", "--jobs", "2"))
        names = [*cases, "loop"]
        times: dict[str, list[float]] = {name: [] for name in names}
        cpu: dict[str, list[float]] = {"cli_jobs1": [], "base_jobs1": []}
        rows = 0
        loop_rows(w0_loop[:1], args.duration)  # warm: imports, the model, the traced RNEA
        for k in range(args.repeats):
            for name in names[k % len(names) :] + names[: k % len(names)]:
                if name == "loop":
                    times[name].append(1e3 * loop_rows(w0_loop, args.duration))
                    continue
                tree, argv = cases[name]
                elapsed, used, rows = run_cli(argv, tree, folder)
                times[name].append(1e3 * elapsed / rows)
                if name in cpu:
                    cpu[name].append(1e3 * used / rows)
        ours = [(folder / d / "results.csv").read_bytes() for d in ("j1", "j2", "np")
                if (folder / d).is_dir()]  # fmt: skip
        if args.dask:
            ours.append(dask_results(scenario, axis, folder / "dask", folder))
        theirs = [(folder / d / "results.csv").read_bytes() for d in ("b1", "b2")] if base else []
    load_after = os.getloadavg()
    med = {name: statistics.median(t) for name, t in times.items()}
    print(
        f"scenario: paper.toml at {args.duration:g} s, --param {axis}: {rows} rows; "
        f"{args.repeats} interleaved rounds, median [min-max] spread"
    )
    print(f"load_before: {' '.join(f'{x:.2f}' for x in load_before)}")
    print(f"load_after: {' '.join(f'{x:.2f}' for x in load_after)}")
    print(f"cpus: {os.cpu_count()}")
    print(f"sweep_rows: {rows}")
    if base is not None:
        print(f"baseline_tree: {base}")
    for name in names:
        print(f"{name}_ms_per_row: {summary(times[name])}")
        if cpu.get(name):
            print(f"{name}_cpu_ms_per_row: {summary(cpu[name])}")
    if "cli_jobs2_no_plots" in med:
        print(f"plots_ms_per_row: {med['cli_jobs2'] - med['cli_jobs2_no_plots']:.3f}")
    print(f"jobs2_over_jobs1: {med['cli_jobs1'] / med['cli_jobs2']:.2f}")
    if base is not None:
        print(f"base_jobs2_over_jobs1: {med['base_jobs1'] / med['base_jobs2']:.2f}")
        print(f"speedup_vs_base_jobs1: {med['base_jobs1'] / med['cli_jobs1']:.2f}")
        print(f"speedup_vs_base_jobs2: {med['base_jobs2'] / med['cli_jobs2']:.2f}")
        cpu_ratio = statistics.median(cpu["base_jobs1"]) / statistics.median(cpu["cli_jobs1"])
        print(f"cpu_speedup_vs_base_jobs1: {cpu_ratio:.2f}")
        print(f"identical_to_base: {all(f == ours[0] for f in theirs)} ({len(theirs)} files)")
    print(f"identical_results: {all(f == ours[0] for f in ours)} ({len(ours)} files)")
    print(f"speedup: {med['loop'] / med['cli_jobs2']:.2f}")


def dask_results(scenario: Path, axis: str, out: Path, cwd: Path) -> bytes:
    """``results.csv`` of the command on a local Dask cluster (two one-thread workers)."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        run_cli(command(scenario, axis, out, "--scheduler", cluster.scheduler_address), ROOT, cwd)
    return (out / "results.csv").read_bytes()


if __name__ == "__main__":
    main()
