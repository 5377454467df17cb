"""``twolink-pin replay``: a Meshcat replay of saved trajectories, as HTML or live."""

from __future__ import annotations

from pathlib import Path

from . import command_help, say_wrote
from ._args import UsageError, replay_speed, whole

TYPE_CHECKING = False  # the robot and trajectory modules load when the command runs
if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot_model import RobotModel

#: Accepted suffixes of ``--html``.
HTML_SUFFIXES = (".html", ".htm")


def add_replay(sub) -> None:
    parser = sub.add_parser(
        "replay",
        help=command_help("replay"),
        description=(
            "Replay one or more trajectory files (.csv or .npz, as written by simulate --save or "
            "reproduce --out): the robot drawn from its URDF, one arm per file in its own colour, "
            "overlaid, with end-effector traces that grow with time. "
            "--html writes one self-contained page that loops the motion; --live serves the "
            "scene on 127.0.0.1 (a free port) until Ctrl-C."
        ),
    )
    parser.add_argument("trajectories", nargs="+", type=Path, metavar="TRAJ")
    robot = parser.add_mutually_exclusive_group()
    robot.add_argument("--urdf", type=Path, help="URDF of the robot (default: the bundled arm)")
    robot.add_argument("--robot", metavar="NAME", help="a robot of example-robot-data")
    parser.add_argument("--ee-frame", metavar="NAME", help="frame whose trace is drawn")
    parser.add_argument(
        "--package-dir", type=Path, action="append", default=[], metavar="DIR",
        help="folder where package:// meshes are found (repeatable)",
    )  # fmt: skip
    parser.add_argument(
        "--lock", nargs="+", default=None, metavar="JOINT",
        help="joints to lock (added to the robot's default locks), as in simulate",
    )  # fmt: skip
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--html", type=Path, metavar="OUT", help="write a self-contained HTML file")
    mode.add_argument("--live", action="store_true", help="serve on 127.0.0.1 until Ctrl-C")
    parser.add_argument(
        "--speed", type=replay_speed, default=1.0, help="replay speed in [0.001, 1000] (default 1)"
    )
    parser.add_argument("--port", type=whole, default=7000, help="first web port tried (--live)")
    parser.set_defaults(run=run_replay)


def load_replay_robot(args) -> RobotModel:
    """The robot the trajectories are drawn with, loaded as ``simulate`` loads it."""
    from .robot_args import load_robot

    return load_robot(args, gravity=9.81)  # kinematics only: gravity plays no part in a replay


def run_replay(args) -> int:
    from ..exceptions import TrajectoryFileError
    from ..outputs import check_output_path, write_outputs
    from ..simulation.trajectory import Trajectory
    from ..visualization.replay import replay_page, serve_live
    from ..visualization.replay_limits import check_replay_duration

    # The page may overwrite none of the command's inputs (a trajectory, the URDF).
    inputs = [*args.trajectories, *([args.urdf] if args.urdf is not None else [])]
    if args.html is not None:
        check_output_path(args.html, suffixes=HTML_SUFFIXES, inputs=inputs, what="--html")
    trajectories = [Trajectory.load(p) for p in args.trajectories]
    for path, traj in zip(args.trajectories, trajectories):  # before any robot or scene
        check_replay_duration(traj.duration, args.speed, path, speed_name="--speed")
    robot = load_replay_robot(args)
    for path, traj in zip(args.trajectories, trajectories):
        if traj.nq != robot.nq:
            raise TrajectoryFileError(
                path,
                f"it has {traj.nq} joint coordinates but {robot.name} has {robot.nq} "
                f"({', '.join(robot.joint_names)}); pass the robot with --urdf or --robot",
            )
    if args.html is not None:
        page = replay_page(trajectories, robot=robot, speed=args.speed)
        say_wrote(write_outputs({args.html: page.encode("utf-8")}, inputs=inputs))
        return 0
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port = {args.port} is invalid: expected 0..65535")
    serve_live(trajectories, robot=robot, speed=args.speed, port=args.port)
    return 0
