"""``twolink-pin reproduce``: Tables 1 and 2 of the paper, ours beside theirs."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from . import command_help, say_wrote
from ._args import replay_speed

TYPE_CHECKING = False  # the studies load when the command runs, not with the parser
if TYPE_CHECKING:  # pragma: no cover
    from ..studies.paper import RowResult


_QUANTITIES = (
    # (metric key, row label, factor to the paper's printed unit)
    ("tau_min", "min tau{j} [N m]", 1.0),
    ("tau_max", "max tau{j} [N m]", 1.0),
    ("settling_time", "t_5% q{j} [s]", 1.0),
    ("overshoot", "D q{j} [%]", 100.0),
)


def add_reproduce(sub) -> None:
    parser = sub.add_parser(
        "reproduce",
        help=command_help("reproduce"),
        description=(
            "Simulate the 8 rows of Tables 1 (analytic MPC, zeta = 0.9) and 2 (LQ, Q = diag(1, 0)) "
            "with g = 10 m/s^2, q0 = (-pi/2, pi/2), q_ref = (pi/2, -pi/2), and print each metric "
            "beside the paper's value. Overshoots are printed as the paper's D (%) = 100 x "
            "overshoot [rad]; JSON gives them in radians. Then Section 5's MPC and LQ beside a "
            "constrained receding-horizon MPC with |tau| <= 100 N m, and each one's settling "
            "time as a ratio to the minimum-time maneuver under the same limit."
        ),
    )
    parser.add_argument("--format", choices=("table", "json"), default="table")
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="also write Figures 3-7, mpc.csv, lq.csv, cmpc.csv, pid.csv, metrics.json and "
        "replay.html to DIR",
    )
    parser.add_argument(
        "--speed",
        type=replay_speed,
        default=1.0,
        help="replay speed of replay.html, in [0.001, 1000] (default 1)",
    )
    parser.add_argument("--force", action="store_true", help="write over a report already in --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


#: What ``reproduce`` does, in order, as its progress bar counts it.
STEPS: tuple[str, ...] = ("Table 1", "Table 2", "Section 5", "minimum time", "files")


def progress_bar(total: int, enabled: bool | None = None):
    """tqdm on stderr when it is a terminal (cleared when done), else ``None``."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    import shutil

    import tqdm

    tqdm.tqdm.monitor_interval = 0
    size = shutil.get_terminal_size((80, 24))
    return tqdm.tqdm(total=total, file=sys.stderr, desc="reproduce", unit="step", leave=False,
                     ncols=min(size.columns, 100), bar_format="{desc}: {n}/{total} {bar} "
                     "{elapsed} {postfix}")  # fmt: skip


def run(args) -> int:
    """Simulate both tables and Section 5; with ``--out``, write every file first, then print.

    Nothing is printed before the outputs are in place: an output error leaves
    no file behind and no tables on the screen. A folder that already holds a
    report (``metrics.json``) is refused unless ``--force``, as by ``compare``.
    On a terminal a progress bar on stderr names the step running (cleared at
    the end); in a pipe, or with ``--quiet``, nothing.
    """
    if args.out is not None:
        from ..exceptions import OutputPathError
        from ..outputs import prepare_output_dir
        from ..studies.report import holds_report

        if args.out.is_dir() and holds_report(args.out) and not args.force:
            raise OutputPathError(
                args.out, "--out already holds a report (metrics.json): pass --force to replace it"
            )
        prepare_output_dir(args.out, what="--out")
    from ..studies.paper import reproduce_table1, reproduce_table2, section5_comparison
    from ..studies.paper_outputs import section5_dict, section5_minimum_time

    steps = STEPS if args.out is not None else STEPS[:-1]
    bar = None if getattr(args, "quiet", False) else progress_bar(len(steps))
    try:
        results = []
        work = (reproduce_table1, reproduce_table2, section5_comparison, section5_minimum_time)
        for name, step in zip(steps, work):
            if bar is not None:
                bar.set_postfix_str(name)
            results.append(step())
            if bar is not None:
                bar.update(1)
        table1, table2, section5, bound = results
        written = []
        if args.out is not None:
            from .paper_outputs import write_paper_outputs

            if bar is not None:
                bar.set_postfix_str("figures, replay")
            written = write_paper_outputs(
                args.out, table1, table2, section5, bound, speed=args.speed
            )
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    if args.format == "json":
        doc = {
            "table1": [r.as_dict() for r in table1],
            "table2": [r.as_dict() for r in table2],
            "section5": section5_dict(section5, bound),
        }
        print(json.dumps(doc, indent=2))
    else:
        print(format_tables(table1, table2))
        print()
        print(format_section5(section5, bound))
    if args.out is not None:
        sys.stdout.flush()  # the tables before the note on stderr
        say_wrote(written, folder=args.out)
    return 0


def format_section5(section5, bound) -> str:
    """Section 5's two laws beside a constrained MPC and the PID, and the minimum-time bound."""
    from ..studies.paper import SECTION5_TAU_MAX
    from ..studies.paper_outputs import settling

    lines = [
        f"Section 5 - the paper's two laws, a constrained MPC (|tau| <= "
        f"{SECTION5_TAU_MAX:g} N m, not in the paper)",
        "  and the PID of David and Robles [24] (its proportional gain the MPC's k1)",
        f"  minimum time under |tau| <= {SECTION5_TAU_MAX:g} N m (multiple shooting, IPOPT "
        f"{bound.status}): {bound.time:.4f} s",
        f"    {'controller':<30}{'t_5% [s]':>10}{'/ t_min':>9}{'D q1, q2 [rad]':>18}"
        f"{'max|tau| [N m]':>16}",
    ]
    for run in section5.runs:
        if not run.ok:
            lines.append(f"    {run.label:<30}{run.status}: {run.reason}")
            continue
        settle = settling(run)
        over = ", ".join(f"{x:.4f}" for x in run.metrics.overshoot)
        peak = max(abs(x) for x in (*run.metrics.tau_min, *run.metrics.tau_max))
        ratio = "-" if settle is None else f"{settle / bound.time:.2f}"
        shown = "never" if settle is None else f"{settle:.3f}"
        lines.append(f"    {run.label:<30}{shown:>10}{ratio:>9}{over:>18}{peak:>16.2f}")
    return "\n".join(lines)


def format_tables(table1: list[RowResult], table2: list[RowResult]) -> str:
    """Both tables as text: each quantity of every row, ours, the paper's and the difference."""
    from ..studies.paper import ZETA

    lines = [
        "Guechi et al., two-link arm, g = 10 m/s^2, q0 = (-pi/2, pi/2) -> q_ref = (pi/2, -pi/2)",
        "Settling band: |q - q_ref| <= 0.05 rad; D = 100 x overshoot [rad] (as in the paper).",
        "",
        f"Table 1 - analytic MPC, zeta = {ZETA:g}",
    ]
    for r in table1:
        p = r.parameters
        pp = r.paper_parameters
        lines.append(
            f"  w0 = {p['w0']:g} rad/s:  h = {p['h']:.4f} s (paper {pp['h']:.4f}),  "
            f"rho = {p['rho']:.4f} (paper {pp['rho']:.4f}),  "
            f"k1 = {p['k1']:.4f},  k2 = {p['k2']:.4f}"
        )
        lines.extend(_metric_lines(r))
    lines += ["", "Table 2 - LQ regulator, Q = diag(1, 0)"]
    for r in table2:
        p = r.parameters
        lines.append(f"  R = {p['R_label']}:  k1 = {p['k1']:.4f},  k2 = {p['k2']:.4f}")
        lines.extend(_metric_lines(r))
    return "\n".join(lines)


def _metric_lines(r: RowResult) -> list[str]:
    out = [f"    {'quantity':<18}{'ours':>10}{'paper':>10}{'diff':>10}"]
    for key, label, scale in _QUANTITIES:
        ours = getattr(r.metrics, key)
        paper = getattr(r.paper, key)
        for j in range(2):
            a = ours[j]
            b = paper[j] * scale
            if a is None:
                out.append(f"    {label.format(j=j + 1):<18}{'never':>10}{b:>10.2f}{'':>10}")
                continue
            a *= scale
            diff = a - b
            out.append(f"    {label.format(j=j + 1):<18}{a:>10.3f}{b:>10.2f}{_signed(diff):>10}")
    return out


def _signed(x: float) -> str:
    return "nan" if math.isnan(x) else f"{x:+.3f}"
