"""The paper's trade-off generalized: peak torque against settling time for every tuning.

Tables 1-2 of Guechi et al. are eight hand-picked tunings. This script sweeps
the analytic MPC (``k1 = w0^2``, ``k2 = 2 zeta w0``, Eqs. 19-26) over ``w0``
and ``zeta`` and the LQ regulator with ``Q = diag(1, 0)`` (``k1 = R^-1/2``,
``k2 = sqrt(2) R^-1/4``, Eq. 37) over ``R`` on the paper's maneuver (the grid
of ``examples/scenarios/pareto.toml``, or a coarse one with ``--coarse``), with
:func:`twolink_pin.studies.sweep.sweep`, and prints

- each family's Pareto front: the tunings no other tuning beats on both the
  peak ``|tau|`` [N m] and the settling time [s] (0.05 rad band);
- for a torque budget (``--budget``, default the arm's 100 N m effort limit),
  the fastest tuning of each family within it.

``--out FILE.png`` saves the picture (the paper's eight rows marked); without
``--headless`` it is also shown in a window.

    python examples/pareto.py [--coarse] [--jobs N] [--budget 100] [--out pareto.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twolink_pin import TwoLinkPinError
from twolink_pin.studies.scenario import load_scenario
from twolink_pin.studies.sweep import sweep
from twolink_pin.studies.sweep_report import fastest_under, pareto_figure
from twolink_pin.visualization.figure_layout import format_value

SCENARIO = Path(__file__).resolve().parent / "scenarios" / "pareto.toml"
#: A grid of 15 MPC and 5 LQ tunings (seconds instead of the full grid's 193 runs).
COARSE = [
    "controllers.MPC.w0=1:5:1",
    "controllers.MPC.zeta=0.8,0.9,1",
    "controllers.LQ.R=1,1/10,1/100,1/150,1/200",
]


def describe(row) -> str:
    values = ", ".join(
        f"{path.rpartition('.')[2]} = {format_value(path, value)}" for path, value in row.values
    )
    return (
        f"{values:<24} peak |tau| {row['peak_torque']:7.2f} N m   "
        f"settles in {row['settling_time']:.3f} s   overshoot {row['overshoot']:.4f} rad"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--coarse", action="store_true", help="a 20-run grid instead of 193")
    parser.add_argument("--jobs", type=int, default=None, help="processes (default: all cores)")
    parser.add_argument("--budget", type=float, default=100.0, help="torque budget [N m]")
    parser.add_argument("--out", type=Path, metavar="FILE.png", help="save the Pareto picture")
    parser.add_argument("--headless", action="store_true", help="do not show the picture")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(SCENARIO)
        result = sweep(scenario, COARSE if args.coarse else None, jobs=args.jobs, progress=False)
    except TwoLinkPinError as error:
        print(f"pareto.py: error: {error}", file=sys.stderr)
        return 2
    print(f"{len(result)} runs of the paper's maneuver, {result.status_counts()['ok']} ok")
    for label, front in result.pareto("peak_torque", "settling_time").items():
        print(f"\n{label} front ({len(front)} of {len(result.where(controller=label))} tunings):")
        for row in front:
            print("  " + describe(row))
    print(f"\nfastest within {args.budget:g} N m:")
    for label in ("MPC", "LQ"):
        best = fastest_under(list(result.where(controller=label)), args.budget)
        print(f"  {label:<4}" + (describe(best) if best else "none settles"))
    if args.out is not None or not args.headless:
        figure = pareto_figure(result, paper=True, scenario=scenario)  # the rows it ran
        if args.out is not None:
            figure.savefig(args.out, dpi=120)
            print(f"\nwrote {args.out}")
        if not args.headless:
            show(figure)
    return 0


def show(figure) -> None:
    """Show a Figure made without pyplot in a pyplot window."""
    import matplotlib.pyplot as plt

    manager = plt.figure().canvas.manager
    manager.canvas.figure = figure
    figure.set_canvas(manager.canvas)
    plt.show()


if __name__ == "__main__":
    sys.exit(main())
