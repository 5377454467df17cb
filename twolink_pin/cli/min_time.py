"""``twolink-pin min-time``: the minimum-time maneuver under torque limits (the physical bound)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..models import robots
from ..studies.min_time import (
    DEFAULT_NODES,
    DEFAULT_SUBSTEPS,
    MinimumTimeResult,
    check_shooting_size,
    minimum_time,
)
from ._args import UsageError, number, positive
from .robot_args import load_robot, robot_section

#: Exit status when IPOPT stops without converging (the time is then no bound).
EXIT_NOT_CONVERGED = 1


def add_min_time(sub) -> None:
    parser = sub.add_parser(
        "min-time",
        help="the shortest rest-to-rest maneuver under torque limits (a bound for any controller)",
        description=(
            "Minimum-time maneuver from rest at q0 to rest at q_ref with |tau_i| <= tau_max_i: "
            "direct multiple shooting (torque held on each of --nodes intervals, RK4 on "
            "Pinocchio's forward dynamics with its analytic derivatives) solved by CasADi "
            "with IPOPT. Defaults: the bundled two-link arm and the paper's q0 and q_ref "
            "(with --robot NAME, that robot's documented step), the URDF's effort limits."
        ),
    )
    robot = parser.add_argument_group("robot")
    robot.add_argument(
        "--robot",
        metavar="NAME",
        help=f"a known robot: {', '.join(robots.robot_names())} (default: two_link)",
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
        type=int,
        default=DEFAULT_NODES,
        help=f"shooting intervals (default {DEFAULT_NODES})",
    )
    run.add_argument(
        "--substeps",
        type=int,
        default=DEFAULT_SUBSTEPS,
        help=f"RK4 steps per interval (default {DEFAULT_SUBSTEPS})",
    )
    run.add_argument("--format", choices=("table", "json"), default="table")
    parser.set_defaults(run=run_min_time)


def run_min_time(args) -> int:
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
    result = minimum_time(robot, q0, q_ref, tau_max, nodes=args.nodes, substeps=args.substeps)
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
    if not result.success:
        print(
            f"twolink-pin: min-time: IPOPT did not converge ({result.status}); "
            "the time above is not a bound",
            file=sys.stderr,
        )
        return EXIT_NOT_CONVERGED
    return 0


def torque_limits(args, robot) -> np.ndarray:
    """``--tau-max`` broadcast to the joints, else the URDF's finite effort limits."""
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

    def fmt(values) -> str:
        return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"

    peak = np.abs(result.tau).max(axis=0)
    lines = [
        f"robot: {name}, {len(joints)} joints, gravity {gravity:g} m/s^2",
        f"maneuver: q0 = {fmt(q0)} -> q_ref = {fmt(q_ref)} [rad], from rest to rest",
        f"torque limits: {fmt(result.tau_max)} N m",
        f"minimum time: {result.time:.4f} s",
        f"solver: IPOPT {result.status}, {result.iterations} iterations, "
        f"{result.nodes} intervals x {result.substeps} RK4 steps",
        f"peak |tau| / limit: {fmt(peak / result.tau_max)}; "
        f"intervals with a joint at its limit: {100 * result.saturation:.0f} %",
    ]
    return "\n".join(lines)
