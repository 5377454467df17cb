"""Compare the analytic MPC and the LQ regulator on a plant heavier than their model.

Loads ``examples/scenarios/paper.toml`` (Section 5 of Guechi et al.), puts a
payload the controllers do not know at the tip, runs both laws on the same
plant and reference through :func:`twolink_pin.studies.runner.run_scenario`,
and prints the metrics side by side. Without integral action both stop short
of the target: the printed final error is the steady-state error.

    python examples/compare_mpc_lq.py [--payload 0.5] [--out report/]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twolink_pin.studies.runner import run_scenario
from twolink_pin.studies.scenario import load_scenario

PAPER = Path(__file__).resolve().parent / "scenarios" / "paper.toml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--payload", type=float, default=0.5, help="kg at the tip (default 0.5)")
    parser.add_argument("--out", type=Path, help="also write the report (CSV, JSON, figures)")
    parser.add_argument("--headless", action="store_true", help="never open a window (default)")
    args = parser.parse_args(argv)

    paper = load_scenario(PAPER)  # MPC, LQ and a constrained MPC: keep the paper's two
    scenario = paper.with_controllers(paper.controllers[:2]).replace("plant.payload", args.payload)
    comparison = run_scenario(scenario)
    print(comparison.describe(), comparison.table(), sep="\n\n")
    for run in comparison.runs:
        error = ", ".join(f"{e:+.4f}" for e in run.metric("final_error"))
        print(f"{run.label}: steady-state error [{error}] rad")
    if args.out is not None:
        from twolink_pin.outputs import prepare_output_dir, write_outputs
        from twolink_pin.studies.report import report_files

        prepare_output_dir(args.out)
        files = report_files(comparison, replay=False)
        write_outputs({args.out / name: data for name, data in files.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
