"""``twolink-pin compare``: every controller of a scenario file on the same plant and reference."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from . import command_help
from ._args import positive


def add_compare(sub) -> None:
    parser = sub.add_parser(
        "compare",
        help=command_help("compare"),
        description=(
            "Load a TOML scenario (robot, plant, reference, simulation, controllers; see the "
            "README's 'Scenario files'), run every controller on the same plant and reference, "
            "and print the metrics with one column per controller. With --out DIR: "
            "metrics.csv, metrics.json (with the resolved scenario), one trajectory CSV per "
            "controller, joint_angles.png, torques.png, errors.png, end_effector.png, "
            "replay.html and index.html (one page with all of them), all written or none. "
            "Exit status 2 when every controller diverged."
        ),
    )
    parser.add_argument("scenario", type=Path, metavar="SCENARIO.toml")
    parser.add_argument("--out", type=Path, metavar="DIR", help="write the report to DIR")
    parser.add_argument("--format", choices=("table", "json"), default="table")
    parser.add_argument("--force", action="store_true", help="write over a report already in --out")
    parser.add_argument(
        "--speed", type=positive, default=1.0, help="replay speed of replay.html (default 1)"
    )
    parser.add_argument(
        "--no-replay", action="store_true", help="leave replay.html out of the report (faster)"
    )
    parser.set_defaults(run=run_compare)


def run_compare(args) -> int:
    from ..exceptions import OutputPathError
    from ..studies.report import holds_report, report_files
    from ..studies.runner import run_scenario
    from ..studies.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    created: list[Path] = []
    if args.out is not None:
        from ..outputs import prepare_output_dir
        from ..visualization.replay_limits import check_speed

        if not args.no_replay:
            check_speed(args.speed, "--speed")
        if args.out.exists() and not args.out.is_dir():
            raise OutputPathError(args.out, "--out exists and is not a folder")
        if args.out.is_dir() and holds_report(args.out) and not args.force:
            raise OutputPathError(
                args.out, "--out already holds a report (metrics.json): pass --force to replace it"
            )
        created = [p for p in (args.out, *args.out.parents) if not p.exists()]
        prepare_output_dir(args.out)
    try:
        return _compare(args, scenario, run_scenario, report_files)
    except BaseException:
        for folder in created or ():  # folders this run made, left empty by its failure
            try:
                folder.rmdir()
            except OSError:
                break
        raise


def _compare(args, scenario, run_scenario, report_files) -> int:
    """Run, write the report (all or nothing), print; every run diverged: one error line."""
    comparison = run_scenario(scenario)
    if comparison.runs and not any(run.ok for run in comparison.runs):
        from ..exceptions import TwoLinkPinError

        reasons = "; ".join(f"{run.label}: {run.reason}" for run in comparison.runs)
        raise TwoLinkPinError(
            f"{args.scenario}: every controller diverged, no report written ({reasons})"
        )
    text = (
        json.dumps(comparison.to_dict(), indent=2, allow_nan=False)
        if args.format == "json"
        else comparison.describe() + "\n\n" + comparison.table()
    )
    if args.out is not None:
        from ..outputs import write_outputs

        files = report_files(comparison, speed=args.speed, replay=not args.no_replay)
        written = write_outputs(
            {args.out / name: data for name, data in files.items()}, inputs=[args.scenario]
        )
        print(f"twolink-pin: wrote {len(written)} files to {args.out}", file=sys.stderr)
    print(text)
    for run in comparison.runs:
        if not run.ok:
            print(f"twolink-pin: {run.label}: {run.reason}", file=sys.stderr)
    if scenario.sweep:
        axes = ", ".join(path for path, _ in scenario.sweep)
        note = f"the [sweep] table of {args.scenario} ({axes}) is for 'twolink-pin sweep'"
        print(f"twolink-pin: note: {note}; compare ran the scenario as written", file=sys.stderr)
    return 0
