"""``twolink-pin sweep``: every variant of a scenario that a grid makes, in parallel.

``twolink-pin sweep SCENARIO.toml --param controllers.mpc.w0=1:8:0.25
--param controllers.mpc.zeta=0.75,0.9 --out DIR`` runs each row of the grid
(see :mod:`twolink_pin.studies.grid`: ranges ``a:b:step`` with ``b`` included,
lists ``a,b,c``; a controller's parameters vary only that controller) and
writes to ``DIR``:

- ``sweep.json``: the manifest (scenario, grid, columns, identity);
- ``results.csv``: one row per variant, appended as chunks finish (an
  interrupted sweep keeps them; ``--resume`` runs the rest and ends with the
  same file as an uninterrupted sweep), sorted by row at the end;
- ``summary.json``: counts, timing, each controller's Pareto front and its
  fastest row under 50, 100 and 150 N m;
- ``pareto.png`` (peak |tau| against settling time, when a controller's
  parameter varies) and ``robustness.png`` (settling, overshoot, steady-state
  error against the first plant parameter), unless ``--no-plots``.

Rows run on ``--jobs`` local processes (default: every core), or on a Dask
cluster with ``--scheduler tcp://HOST:PORT``. A progress bar shows on stderr
when it is a terminal (not with ``--quiet``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import command_help


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def _scheduler(text: str) -> str:
    address = text.strip()
    host_port = address.split("://", 1)[-1]
    host, _, port = host_port.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise argparse.ArgumentTypeError(f"expected tcp://HOST:PORT, got {text!r}")
    return address if "://" in address else f"tcp://{address}"


def add_sweep(sub) -> None:
    parser = sub.add_parser(
        "sweep",
        help=command_help("sweep"),
        description=(
            "Vary numeric values of a TOML scenario by their dotted paths (--param "
            "controllers.mpc.w0=1:8:0.25, plant.payload=0,0.5,1; ranges include their end) "
            "and run every row of the grid: for each controller, the product of its own "
            "parameters and of the plant/reference/simulation ones. A [sweep] table in the "
            "scenario holds the same grid (--param adds to it or replaces an axis). Writes "
            "sweep.json, results.csv (row by row: an interrupted sweep keeps its rows; "
            "--resume runs the rest), summary.json, pareto.png and robustness.png to --out."
        ),
    )
    parser.add_argument("scenario", type=Path, metavar="SCENARIO.toml")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="PATH=VALUES",
        help="an axis: PATH=a:b:step (b included), PATH=a:b (step 1), PATH=a,b,c (repeatable)",
    )
    parser.add_argument(
        "--out",
        dest="out_dir",
        type=Path,
        required=True,
        metavar="DIR",
        help="folder for the results (created if needed)",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--jobs",
        type=_jobs,
        metavar="N",
        help="local worker processes (default: every core; 1: this process)",
    )
    where.add_argument(
        "--scheduler",
        type=_scheduler,
        metavar="tcp://HOST:PORT",
        help="run the rows on this Dask scheduler (pip install 'twolink-pin[dask]')",
    )
    again = parser.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        action="store_true",
        help="keep the rows already in --out (same sweep) and run the missing ones",
    )
    again.add_argument(
        "--force", action="store_true", help="replace the results of another sweep found in --out"
    )
    parser.add_argument("--yes", action="store_true", help="allow a grid of more than 1e6 rows")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--no-plots", action="store_true", help="skip pareto.png/robustness.png")
    parser.set_defaults(run=run_sweep)


def run_sweep(args) -> int:
    from ..outputs import write_outputs
    from ..studies.scenario import load_scenario
    from ..studies.sweep import RESULTS_CSV, as_grid, sweep

    scenario = load_scenario(args.scenario)
    grid = as_grid(args.param, scenario)
    try:
        result = sweep(
            scenario,
            grid,
            jobs=args.jobs,
            client=args.scheduler,
            out=args.out_dir,
            resume=args.resume,
            force=args.force,
            progress=False if args.quiet else None,
            yes=args.yes,
        )
    except KeyboardInterrupt as interrupt:
        return interrupted(interrupt, args.out_dir / RESULTS_CSV)
    written = ["sweep.json", RESULTS_CSV, "summary.json"]
    if not args.no_plots:
        from ..studies.sweep_report import render_figures
        from ..studies.sweep_store import scenario_inputs

        figures = render_figures(result, scenario)
        write_outputs(
            {args.out_dir / name: data for name, data in figures.items()},
            inputs=scenario_inputs(scenario),
        )
        written += list(figures)
    print(describe(result))
    from . import say_wrote

    say_wrote(written, folder=args.out_dir, detail=", ".join(written))
    return 0


def interrupted(interrupt: KeyboardInterrupt, results: Path) -> int:
    """The one line of an interrupted sweep (the rows kept, how to finish); its exit status.

    ``twolink-pin: interrupted: N rows kept in DIR/results.csv; run the same command
    with --resume to finish``; the status is ``128 + signum`` (130 for Ctrl-C). The
    signal is handled here, so the command line adds no second line.
    """
    from .. import interrupts

    status = getattr(interrupt, "exit_status", 130)
    interrupts.handled()
    line = "twolink-pin: interrupted"
    try:
        with open(results, "rb") as file:
            kept = max(0, sum(1 for _ in file) - 1)
    except OSError:
        kept = None
    if kept is not None:
        line += f": {kept} rows kept in {results}; run the same command with --resume to finish"
    print(line, file=sys.stderr, flush=True)
    return status


def describe(result) -> str:
    """A few lines: the counts, the speed, and the fastest row of each family under 100 N m."""
    from ..studies.sweep_report import fastest_under, format_value, worst_case_lines

    counts = {k: v for k, v in result.status_counts().items() if v}
    per = {}
    for r in result.rows:
        per[r.controller] = per.get(r.controller, 0) + 1
    run_time = float(result.extra.get("run_time", result.elapsed))
    speed = f", {1e3 * run_time / result.computed:.2f} ms per run" if result.computed else ""
    lines = [
        f"sweep: {len(result)} rows ({', '.join(f'{n} {c}' for c, n in per.items())}): "
        + ", ".join(f"{n} {s}" for s, n in counts.items())
        + f"; {result.computed} computed, {result.reused} reused in {result.elapsed:.2f} s"
        + speed
    ]
    for label in per:
        best = fastest_under([r for r in result.rows if r.controller == label], 100.0)
        if best is None:
            lines.append(f"  {label}: no run settles with peak |tau| <= 100 N m")
            continue
        values = ", ".join(f"{p.rpartition('.')[2]} = {format_value(p, v)}" for p, v in best.values)
        lines.append(
            f"  {label}: fastest with peak |tau| <= 100 N m: settles in "
            f"{best['settling_time']:.3f} s at peak {best['peak_torque']:.2f} N m"
            + (f" ({values})" if values else "")
        )
    return "\n".join(lines + worst_case_lines(result))
