"""``twolink-pin simulate``: one closed-loop run with a chosen controller.

A thin adapter: the flags become a :class:`~twolink_pin.studies.scenario.Scenario`
(:func:`~twolink_pin.cli.scenario_args.scenario_from_args`, the controller's from
the registry of kinds), which goes to the runner like a scenario file's
(:func:`~twolink_pin.studies.runner.prepare`, which loads the robot and bounds the
run); its messages name the flags through the one table of
:mod:`twolink_pin.cli.scenario_args`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..exceptions import ScenarioError, TwoLinkPinError
from . import command_help, say_wrote
from ._args import UsageError, number, number_in, positive
from .controller_args import add_controller_arguments, controller_spec
from .robot_args import check_robot_flags
from .scenario_args import (
    add_plant_arguments,
    add_reference_arguments,
    as_usage_error,
    flag_names,
    scenario_from_args,
)

#: Default duration of ``simulate`` [s].
DEFAULT_DURATION = 10.0
#: Largest |q0|, |q_ref| accepted [rad or m] (the integrator's divergence bound is 1e4).
MAX_JOINT_VALUE = 1000.0
_JOINT_VALUE = number_in(-MAX_JOINT_VALUE, MAX_JOINT_VALUE, "rad or m")


def _description() -> str:
    """The help's description (it lists the registered kinds, so it is made on demand)."""
    from ..studies.controller_specs import CONTROLLER_KINDS

    kinds = "; ".join(f"{kind}: {spec.summary}" for kind, spec in CONTROLLER_KINDS.items())
    return (
        "Computed torque tau = M(q) v + C(q, qd) + G(q) around an outer loop, or a "
        f"controller of its own (--controller): {kinds}. "
        "The plant flags make the simulated robot differ from the controller's model. "
        "Gains and tunings take one value for all joints or one per joint. "
        "Defaults: the bundled two-link arm, the paper's q0 and q_ref. "
        "With --robot NAME, q0 and q_ref default to that robot's documented step "
        "(see twolink_pin.models.robots); with --urdf FILE, to the neutral configuration and "
        "a step of +0.5 rad on every joint. --q0/--qref take one value per joint (an angle "
        "for a continuous joint) or, for continuous joints, the whole configuration vector."
    )


def add_simulate(sub) -> None:
    from ..models.assets import TWO_LINK_URDF
    from ..models.robot_names import ROBOT_NAMES
    from ..studies.sections import MAX_GRAVITY

    parser = sub.add_parser(
        "simulate",
        help=command_help("simulate"),
        description=_description,
    )
    add_controller_arguments(parser)
    robot = parser.add_argument_group("robot")
    robot.add_argument(
        "--robot",
        metavar="NAME",
        help=f"a known robot: {', '.join(ROBOT_NAMES)} (default: two_link)",
    )
    robot.add_argument("--urdf", type=Path, help=f"URDF file (default: {TWO_LINK_URDF.name})")
    robot.add_argument(
        "--package-dir", type=Path, action="append", metavar="DIR",
        help="folder where package:// meshes of --urdf resolve (repeatable)",
    )  # fmt: skip
    robot.add_argument(
        "--lock", nargs="+", action="extend", metavar="JOINT",
        help="joints to lock (held at 0, or at the robot's default q0), besides the robot's "
        "default locks (panda: its fingers)",
    )  # fmt: skip
    robot.add_argument("--ee-frame", metavar="NAME", help="end-effector frame (recorded in --save)")
    robot.add_argument(
        "--gravity", type=number_in(0.0, MAX_GRAVITY, "m/s^2"), default=9.81,
        help=f"gravity [m/s^2] in [0, {MAX_GRAVITY:g}] (default 9.81; paper: 10)",
    )  # fmt: skip
    robot.add_argument(
        "--saturate", action="store_true",
        help="clip the applied torque to the URDF's effort limits",
    )  # fmt: skip
    run = parser.add_argument_group("run")
    run.add_argument("--q0", type=_JOINT_VALUE, nargs="+", help="initial configuration [rad]")
    run.add_argument("--qref", type=_JOINT_VALUE, nargs="+", help="reference configuration [rad]")
    run.add_argument("--duration", type=number, default=DEFAULT_DURATION, help="[s] (default 10)")
    run.add_argument(
        "--output-step", type=positive, metavar="S",
        help="period of the recorded samples [s] (default 0.001)",
    )  # fmt: skip
    run.add_argument("--control-rate", type=positive, help="sampled control [Hz] (zero-order hold)")
    run.add_argument("--settling-band", type=number, default=None, help="[rad] (default 0.05)")
    add_plant_arguments(parser)
    add_reference_arguments(parser)
    out = parser.add_argument_group("output")
    out.add_argument("--format", choices=("table", "json"), default="table")
    out.add_argument(
        "--save", type=Path, metavar="FILE", help="write the trajectory (.csv or .npz)"
    )
    out.add_argument(
        "--html", type=Path, metavar="OUT", help="write a self-contained Meshcat replay (.html)"
    )
    parser.set_defaults(run=run_simulate)


class SimulationFailed(TwoLinkPinError):
    """The closed loop diverged (the message says when and why)."""


def run_simulate(args) -> int:
    from ..outputs import check_output_path, write_outputs
    from ..progress import terminal_progress
    from ..studies.comparison import Comparison
    from ..studies.runner import build_controller, options_for, prepare, run_controller
    from .simulate_report import format_run, metrics_dict, plant_line, robot_dict

    inputs = [args.urdf] if args.urdf is not None else []
    if args.save is not None:
        check_output_path(args.save, suffixes=(".csv", ".npz"), inputs=inputs, what="--save")
    if args.html is not None:
        check_output_path(args.html, suffixes=(".html", ".htm"), inputs=inputs, what="--html")
    _check_flags(args)
    try:
        names = flag_names(args.controller)
        spec = controller_spec(args, names)
        scenario = scenario_from_args(args, spec)
        prepared = prepare(
            scenario, names=names,
            file_suffix=args.save.suffix.lower() if args.save is not None else None,
        )  # fmt: skip
        spec = scenario.controllers[0]
        controller = build_controller(prepared, spec)
        run = run_controller(prepared, spec, controller, progress=terminal_progress("simulate"))
    except ScenarioError as error:
        raise as_usage_error(error, args.controller) from None
    if not run.ok:
        raise SimulationFailed(run.reason)
    traj, robot = run.trajectory, prepared.model
    report = spec.joint_report(run.report, robot.nv)
    # Every output is made in memory first, then written all or nothing, then printed.
    outputs: dict[Path, bytes] = {}
    if args.save is not None:
        outputs[args.save] = traj.file_bytes(args.save)
    if args.html is not None:
        from ..visualization.replay import replay_page

        outputs[args.html] = replay_page([traj], robot=robot).encode("utf-8")
    written = write_outputs(outputs, inputs=inputs) if outputs else []
    name = args.robot or robot.name
    if args.format == "json":
        import json

        doc = {
            "robot": robot_dict(robot, traj, name),
            "controller": report,
            "metrics": metrics_dict(run.metrics),
        }
        print(json.dumps(doc, indent=2))
    else:
        options = options_for(prepared, controller)
        line = plant_line(Comparison(scenario, prepared, (run,)))
        print(format_run(robot, report, run.metrics, traj, options, name, line, run.summary))
    if written:
        sys.stdout.flush()  # the results before the note on stderr
        say_wrote(written)
    return 0


def _check_flags(args) -> None:
    """Flags that go together (:func:`~twolink_pin.cli.robot_args.check_robot_flags`), and the
    sample count of ``--duration``, which needs no model."""
    from ..limits import check_sample_count

    check_robot_flags(args)
    if args.duration > 0:  # the simulation section bounds the duration before the samples
        output_dt = args.output_step or min(1e-3, args.duration)
        try:
            check_sample_count(args.duration, output_dt, duration_name="--duration")
        except TwoLinkPinError as error:
            raise UsageError(str(error)) from None
