"""Benchmark: what the figures of a report cost, against work measured in the same run.

The figures of ``reproduce --out`` (Figures 3-7), of ``compare --out`` (four
comparison figures) and of ``sweep --out`` (``pareto.png``, ``robustness.png``)
are timed in one process, interleaved with two baselines:

- **empty_savefig**: one ``savefig`` to PNG of an empty figure of the paper
  figures' size and resolution (Agg). A stable unit of the machine's speed:
  ``figures_over_empty`` says how many such saves the five figures cost, which
  can be compared between two versions of the code run at different times.
- **simulations**: the runs the figures draw (Section 5's four controllers,
  :func:`twolink_pin.studies.paper.section5_comparison`), and for the sweep
  figures the sweep itself (:func:`twolink_pin.studies.sweep.sweep` of
  ``examples/scenarios/pareto.toml`` with one job, no files).

Each figure is the median of ``--repeats`` interleaved timings, with the
smallest and largest in brackets; the load average is printed first (the
machine is shared). ``--command`` also times ``twolink-pin reproduce --out``
end to end in a fresh process (once per repeat; the minimum-time solve and the
imports included).

``--baseline-tree DIR`` times ``twolink-pin reproduce --out`` end to end with
this checkout and with another one (e.g. ``git worktree add /tmp/base HEAD``,
with ``twolink_pin/controllers -> ../controllers`` and ``twolink_pin/urdf ->
../urdf`` linked inside it), alternately, in fresh processes run from a
temporary folder (``PYTHONPATH`` names the checkout, so the working folder
cannot shadow it), the bytecode cached as in an installed package (the first,
untimed run of each fills a cache of its own). It prints each side's wall and
CPU time (user + system of the process and its children), median [min ..
max] and the spread ``(max - min) / median``, then ``reproduce_new_over_base``:
the median of the rounds' ratios, in wall and in CPU time, with the load
average before and after. ``--command-only`` skips the in-process figure timings.

``--against REV`` also times the figures of the git revision ``REV`` (its
``visualization/plots.py`` and ``comparison_plots.py``, read with ``git show``
into a temporary package, on the same runs), interleaved with today's:
``paper_figures_new_over_old`` is the ratio measured in one process.

Run: ``python benchmarks/bench_reports.py [--repeats 5] [--command] [--against REV]
[--baseline-tree DIR [--command-only]]``
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _fmt(values: list[float], scale: float = 1.0, digits: int = 3) -> str:
    low, med, high = (f"{x * scale:.{digits}f}" for x in (min(values), statistics.median(values),
                                                             max(values)))  # fmt: skip
    return f"{med}  [{low} .. {high}]"


def old_figures(rev: str, folder: Path):
    """The ``plots`` and ``comparison_plots`` modules of git revision ``rev``, imported."""
    import importlib
    import re

    package = folder / "_old_figures"
    package.mkdir()
    (package / "__init__.py").write_text("")
    for name in ("plots", "comparison_plots"):
        text = subprocess.run(
            ["git", "show", f"{rev}:twolink_pin/visualization/{name}.py"], cwd=ROOT,
            check=True, capture_output=True, text=True,
        ).stdout  # fmt: skip
        text = re.sub(r"from \.\.(\w)", r"from twolink_pin.\1", text)
        (package / f"{name}.py").write_text(text)
    sys.path.insert(0, str(folder))
    return (importlib.import_module("_old_figures.plots"),
            importlib.import_module("_old_figures.comparison_plots"))  # fmt: skip


def _spread(values: list[float]) -> str:
    return f"{(max(values) - min(values)) / statistics.median(values):.2f}"


def _reproduce_once(tree: Path, cwd: Path, env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU time [s] of one ``reproduce --out`` of checkout ``tree``."""
    out = cwd / "out"
    exe = [sys.executable, "-m", "twolink_pin.cli", "reproduce", "--out", str(out)]
    exe += ["--force", "--quiet"]
    env = {**env, "PYTHONPATH": str(tree)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(exe, check=True, capture_output=True, cwd=cwd, env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def compare_trees(base: Path, repeats: int) -> None:
    """``reproduce --out`` of this checkout against ``base``, interleaved (printed):
    ``new / base`` is what every change since ``base`` gains."""
    trees = {"new": ROOT, "base": base.resolve()}
    with tempfile.TemporaryDirectory() as scratch:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        folders: dict[str, tuple[Path, dict[str, str]]] = {}
        for name, tree in trees.items():
            cwd = Path(scratch) / name
            cwd.mkdir()
            cache = str(Path(scratch) / f"pyc_{name}")
            folders[name] = (cwd, {**env, "PYTHONPYCACHEPREFIX": cache})
            _reproduce_once(tree, *folders[name])  # bytecode cached
        print(f"load_average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        wall: dict[str, list[float]] = {name: [] for name in trees}
        cpu: dict[str, list[float]] = {name: [] for name in trees}
        for k in range(repeats):
            order = list(trees)[k % 2 :] + list(trees)[: k % 2]  # each side first in turn
            for name in order:
                w, c = _reproduce_once(trees[name], *folders[name])
                wall[name].append(w)
                cpu[name].append(c)
        for name in trees:
            print(f"reproduce_{name}_wall_s: {_fmt(wall[name], 1.0, 2)}  "
                  f"spread {_spread(wall[name])}")  # fmt: skip
            print(f"reproduce_{name}_cpu_s: {_fmt(cpu[name], 1.0, 2)}  "
                  f"spread {_spread(cpu[name])}")  # fmt: skip
        for what, table in (("wall", wall), ("cpu", cpu)):
            per = [a / b for a, b in zip(table["new"], table["base"], strict=True)]
            print(f"reproduce_new_over_base_{what}: {_fmt(per, 1.0, 2)}  "
                  f"spread {_spread(per)}")  # fmt: skip
        print(f"load_average_after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--command", action="store_true", help="also time reproduce --out")
    parser.add_argument("--against", metavar="REV", help="also time the figures of git REV")
    parser.add_argument("--no-sweeps", action="store_true", help="leave the sweep figures out")
    parser.add_argument("--baseline-tree", type=Path, metavar="DIR",
                        help="time reproduce --out of this checkout against DIR's")  # fmt: skip
    parser.add_argument("--command-only", action="store_true",
                        help="with --baseline-tree: the command only")  # fmt: skip
    args = parser.parse_args(argv)
    if args.baseline_tree is not None:
        if not (args.baseline_tree / "twolink_pin").is_dir():
            parser.error(f"--baseline-tree {args.baseline_tree}: no twolink_pin/ in it")
        compare_trees(args.baseline_tree, args.repeats)
        if args.command_only:
            return 0

    from matplotlib.figure import Figure

    from twolink_pin.studies.paper import section5_comparison
    from twolink_pin.studies.scenario import load_scenario
    from twolink_pin.studies.sweep import sweep
    from twolink_pin.studies.sweep_report import pareto_figure, robustness_figure
    from twolink_pin.visualization.comparison_plots import render_comparison_figures
    from twolink_pin.visualization.plots import DPI, render_paper_figures
    from twolink_pin.visualization.sweep_plots import figure_png

    print(f"load_average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")

    def empty_savefig() -> None:
        Figure(figsize=(7.0, 5.8)).savefig(io.BytesIO(), format="png", dpi=DPI)

    section5 = section5_comparison()
    trajectories = section5.trajectories
    robot = section5.prepared.model
    pareto_scenario = load_scenario(ROOT / "examples" / "scenarios" / "pareto.toml")
    robust_scenario = load_scenario(ROOT / "examples" / "scenarios" / "robustness.toml")
    if not args.no_sweeps:
        pareto_result = sweep(pareto_scenario, jobs=1, progress=False)
        robust_result = sweep(robust_scenario, jobs=1, progress=False)
    empty_savefig()  # fonts and caches warm before the first timing

    cases: dict[str, Callable[[], object]] = {
        "empty_savefig": empty_savefig,
        "simulations": section5_comparison,
        "paper_figures": lambda: render_paper_figures(
            trajectories[0], trajectories[1], robot=robot, extra=trajectories[2:]
        ),
        "comparison_figures": lambda: render_comparison_figures(
            trajectories, robot, limits=section5.prepared.torque_limits, title="paper"
        ),
    }
    if not args.no_sweeps:
        cases["pareto_sweep"] = lambda: sweep(pareto_scenario, jobs=1, progress=False)
        cases["pareto_figure"] = lambda: figure_png(
            pareto_figure(pareto_result, paper=True, scenario=pareto_scenario)
        )
        cases["robustness_figure"] = lambda: figure_png(
            robustness_figure(robust_result, robust_scenario)
        )
    folder = tempfile.TemporaryDirectory()
    if args.against:
        old_plots, old_comparison = old_figures(args.against, Path(folder.name))
        cases["old_paper_figures"] = lambda: old_plots.render_paper_figures(
            trajectories[0], trajectories[1], robot=robot, extra=trajectories[2:]
        )
        cases["old_comparison_figures"] = lambda: old_comparison.render_comparison_figures(
            trajectories, robot, limits=section5.prepared.torque_limits, title="paper"
        )
    times: dict[str, list[float]] = {name: [] for name in cases}
    command: list[float] = []
    for _ in range(args.repeats):
        for name, fn in cases.items():
            times[name].append(_timed(fn))
        if args.command:
            with tempfile.TemporaryDirectory() as folder:
                exe = [sys.executable, "-m", "twolink_pin.cli", "reproduce", "--out", folder]
                start = time.perf_counter()
                subprocess.run(exe, check=True, capture_output=True)
                command.append(time.perf_counter() - start)
    for name, values in times.items():
        print(f"{name}_ms: {_fmt(values, 1e3, 1)}")
    if command:
        print(f"reproduce_out_s: {_fmt(command)}")
    if not args.no_sweeps:
        print(f"pareto_rows: {len(pareto_result.rows)}")
    ratios = {
        "paper_figures_over_empty": ("paper_figures", "empty_savefig"),
        "paper_figures_over_simulations": ("paper_figures", "simulations"),
        "comparison_figures_over_simulations": ("comparison_figures", "simulations"),
        "robustness_figure_over_empty": ("robustness_figure", "empty_savefig"),
        "pareto_figure_over_empty": ("pareto_figure", "empty_savefig"),
        "pareto_figure_over_rows": ("pareto_figure", "pareto_sweep"),
        "paper_figures_new_over_old": ("paper_figures", "old_paper_figures"),
        "comparison_figures_new_over_old": ("comparison_figures", "old_comparison_figures"),
    }
    for label, (num, den) in ratios.items():
        if num not in times or den not in times:
            continue
        per = [a / b for a, b in zip(times[num], times[den], strict=True)]
        print(f"{label}: {_fmt(per, 1.0, 2)}")
    print(f"load_average_after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
