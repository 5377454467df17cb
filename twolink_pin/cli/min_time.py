"""``twolink-pin min-time``: the minimum-time maneuver under torque limits.

The time printed is an upper bound on the true minimum time (the best local optimum
of several starts, :mod:`twolink_pin.studies.min_time`). When no start converges
there is no maneuver and so no bound: one line on stderr and exit status 2, like
every error of the command line (:class:`~twolink_pin.studies.min_time.MinimumTimeError`).
"""

from __future__ import annotations

import json
from pathlib import Path

from . import command_help
from ._args import UsageError, number, positive, whole
from .robot_args import load_robot, robot_section

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from ..studies.min_time import MinimumTimeResult

#: Shooting intervals and RK4 steps per interval by default: the search's own
#: defaults (:data:`twolink_pin.studies.min_time.DEFAULT_NODES` and
#: ``DEFAULT_SUBSTEPS``, which ``tests/test_startup_imports.py`` holds equal),
#: stated here so that the parser loads neither numpy nor the search.
DEFAULT_NODES: int = 200
DEFAULT_SUBSTEPS: int = 1


def add_min_time(sub) -> None:
    from ..models.robot_names import ROBOT_NAMES

    parser = sub.add_parser(
        "min-time",
        help=command_help("min-time"),
        description=(
            "Minimum-time maneuver from rest at q0 to rest at q_ref with |tau_i| <= tau_max_i: "
            "direct multiple shooting (torque held on each of --nodes intervals, RK4 on the "
            "robot's forward dynamics as CasADi expressions, exact derivatives) solved by "
            "IPOPT from several starts on a coarse grid, the best refined on --nodes. The "
            "time is a local optimum, so an upper bound on the true minimum time. Defaults: "
            "the bundled two-link arm and the paper's q0 and q_ref (with --robot NAME, that "
            "robot's documented step), the URDF's effort limits. Exit status 2 with one line "
            "when no start converges."
        ),
    )
    robot = parser.add_argument_group("robot")
    robot.add_argument(
        "--robot",
        metavar="NAME",
        help=f"a known robot: {', '.join(ROBOT_NAMES)} (default: two_link)",
    )
    robot.add_argument("--urdf", type=Path, help="URDF file (default: the bundled arm)")
    robot.add_argument(
        "--package-dir",
        type=Path,
        action="append",
        metavar="DIR",
        help="folder where package:// meshes of --urdf resolve (repeatable)",
    )
    robot.add_argument("--lock", nargs="+", action="extend", metavar="JOINT", help="joints to lock")
    robot.add_argument("--ee-frame", metavar="NAME", help="end-effector frame")
    robot.add_argument(
        "--gravity", type=number, default=9.81, help="gravity [m/s^2] (default 9.81; paper: 10)"
    )
    run = parser.add_argument_group("maneuver")
    run.add_argument("--q0", type=number, nargs="+", help="initial configuration [rad]")
    run.add_argument("--qref", type=number, nargs="+", help="final configuration [rad]")
    run.add_argument(
        "--tau-max",
        type=positive,
        nargs="+",
        help="torque limits [N m], one for all joints or one per joint "
        "(default: the URDF's effort limits)",
    )
    run.add_argument(
        "--nodes",
        type=whole,
        default=DEFAULT_NODES,
        help=f"shooting intervals (default {DEFAULT_NODES})",
    )
    run.add_argument(
        "--substeps",
        type=whole,
        default=DEFAULT_SUBSTEPS,
        help=f"RK4 steps per interval (default {DEFAULT_SUBSTEPS})",
    )
    run.add_argument("--format", choices=("table", "json"), default="table")
    parser.set_defaults(run=run_min_time)


def run_min_time(args) -> int:
    from ..studies.min_time import MinimumTimeError, check_shooting_size, minimum_time

    if args.nodes < 2:
        raise UsageError(f"--nodes {args.nodes}: expected an integer >= 2")
    if args.substeps < 1:
        raise UsageError(f"--substeps {args.substeps}: expected an integer >= 1")
    check_shooting_size(args.nodes, args.substeps, nodes_name="--nodes", substeps_name="--substeps")
    robot = load_robot(args)
    if robot.nq != robot.nv:
        raise UsageError(
            f"--robot/--urdf: min-time needs joints whose configuration is a vector; "
            f"'{robot.name}' has continuous joints (nq = {robot.nq}, nv = {robot.nv})"
        )
    from ..studies.runner import default_step

    q0 = None if args.q0 is None else robot.configuration(args.q0, "q0")
    q0, q_ref = default_step(robot_section(args), robot, q0)
    if args.qref is not None:
        q_ref = robot.configuration(args.qref, "q_ref")
    tau_max = torque_limits(args, robot)
    # A stored solution of this very problem is used (TWOLINK_PIN_FAST_PATHS=0: never).
    result = minimum_time(robot, q0, q_ref, tau_max, nodes=args.nodes, substeps=args.substeps)
    if not result.success:
        raise MinimumTimeError(not_converged(result), result)
    if args.format == "json":
        doc = {
            "robot": {"name": robot.name, "joints": list(robot.joint_names)},
            "gravity": robot.gravity,
            "q0": q0.tolist(),
            "q_ref": q_ref.tolist(),
            **result.as_dict(),
        }
        print(json.dumps(doc, indent=2))
    else:
        print(format_result(robot.name, robot.joint_names, robot.gravity, q0, q_ref, result))
    return 0


def not_converged(result: MinimumTimeResult) -> str:
    """The one line of a search that found no maneuver: each start's IPOPT status."""
    statuses = sorted({s.status for s in result.starts})
    return (
        f"min-time: IPOPT converged from none of the {len(result.starts)} starts "
        f"({', '.join(statuses)}): no maneuver found, so no bound; the limits may not hold "
        "the robot against gravity (--tau-max, --gravity) or the step may be too large "
        "(--q0, --qref)"
    )


def torque_limits(args, robot) -> np.ndarray:
    """``--tau-max`` broadcast to the joints, else the URDF's finite effort limits."""
    import numpy as np

    n = robot.nv
    if args.tau_max is not None:
        if len(args.tau_max) not in (1, n):
            raise UsageError(
                f"--tau-max has {len(args.tau_max)} values: expected 1 (all joints) or {n}, "
                f"one per joint ({', '.join(robot.joint_names)})"
            )
        return np.broadcast_to(np.asarray(args.tau_max, dtype=float), (n,)).copy()
    limits = robot.torque_limits
    if limits is None or not np.all(np.isfinite(limits)):
        raise UsageError(
            f"--tau-max: robot '{robot.name}' has no effort limit on every joint in its URDF; "
            "give --tau-max"
        )
    return np.asarray(limits, dtype=float)


def format_result(name, joints, gravity, q0, q_ref, result: MinimumTimeResult) -> str:
    """Human-readable summary."""
    import numpy as np

    def fmt(values) -> str:
        return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"

    peak = np.abs(result.tau).max(axis=0)
    search = result.search
    converged = sum(s.success for s in search)
    grid = f"{search[0].nodes} x {search[0].substeps}" if search else "-"
    spread = "" if converged < 2 else f", their local optima within {result.spread:.2g} s"
    lines = [
        f"robot: {name}, {len(joints)} joints, gravity {gravity:g} m/s^2",
        f"maneuver: q0 = {fmt(q0)} -> q_ref = {fmt(q_ref)} [rad], from rest to rest",
        f"torque limits: {fmt(result.tau_max)} N m",
        f"minimum time: {result.time:.4f} s (an upper bound: the best local optimum found)",
        f"starts: {converged} of {len(search)} converged on {grid}{spread}",
        f"solver: IPOPT {result.status}, {result.iterations} iterations in all, "
        f"{result.nodes} intervals x {result.substeps} RK4 steps"
        + (" (a stored solution of this problem, replayed and checked)" if result.cached else ""),
        f"peak |tau| / limit: {fmt(peak / result.tau_max)}; "
        f"intervals with a joint at its limit: {100 * result.saturation:.0f} %",
    ]
    return "\n".join(lines)
