"""``twolink-pin simulate``: one closed-loop run with a chosen controller."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..exceptions import ParameterError, ScenarioError, TwoLinkPinError
from . import say_wrote
from ._args import UsageError, flags, number, number_in, one_or_list, positive
from .scenario_args import (
    add_plant_arguments,
    add_reference_arguments,
    as_usage_error,
    scenario_from_args,
)

# numpy, the controllers, the simulation and the studies load when the command
# runs (inside the functions below), not with the parser of every command.
TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from twolink_pin.controllers import LinearOuterLoop

    from ..models import robots
    from ..models.robot_model import RobotModel
    from ..simulation.metrics import StepMetrics
    from ..simulation.simulator import SimulationOptions
    from ..simulation.trajectory import Trajectory

#: Default duration of ``simulate`` [s].
DEFAULT_DURATION = 10.0
#: Period of the recorded samples [s].
DEFAULT_OUTPUT_DT = 1e-3
#: Largest |q0|, |q_ref| accepted [rad or m] (the integrator's divergence bound is 1e4).
MAX_JOINT_VALUE = 1000.0
#: The library's parameter names as the flags of ``simulate`` (for error messages).
FLAGS: dict[str, str] = {
    "w0": "--w0",
    "zeta": "--zeta",
    "h": "--h",
    "rho": "--rho",
    "R": "--R",
    "kp": "--kp",
    "kd": "--kd",
    "duration": "--duration",
    "output_dt": "--output-step",
    "control_rate": "--control-rate",
    "gravity": "--gravity",
    "q0": "--q0",
    "q_ref": "--qref",
    "settling_band": "--settling-band",
    "ee_frame": "--ee-frame",
}
_JOINT_VALUE = number_in(-MAX_JOINT_VALUE, MAX_JOINT_VALUE, "rad or m")


def _description() -> str:
    """The help's description (it quotes the paper's tunings, so it is made on demand)."""
    from ..studies.paper import SECTION5_W0, ZETA

    return (
        "Computed torque tau = M(q) v + C(q, qd) + G(q) around an outer loop: "
        "mpc (analytic MPC, Eqs. 15-26), lq (LQ regulator, Eqs. 29-37) or pd (Eq. 11); "
        "or cmpc, a receding-horizon MPC that keeps |tau| within --tau-max through a QP. "
        "The plant flags make the simulated robot differ from the controller's model. "
        "Gains and tunings take one value for all joints or one per joint. "
        "Defaults: the bundled two-link arm, the paper's q0 and q_ref, mpc with "
        f"w0 = {SECTION5_W0:g}, zeta = {ZETA:g}; lq with R = 1/150; "
        f"pd with w0 = {SECTION5_W0:g}, zeta = 1. "
        "With --robot NAME, q0 and q_ref default to that robot's documented step "
        "(see twolink_pin.models.robots); with --urdf FILE, to the neutral configuration and "
        "a step of +0.5 rad on every joint. --q0/--qref take one value per joint (an angle "
        "for a continuous joint) or, for continuous joints, the whole configuration vector."
    )


def add_simulate(sub) -> None:
    from ..models import robots
    from ..models.assets import TWO_LINK_URDF
    from ..models.robot_model import MAX_GRAVITY

    parser = sub.add_parser(
        "simulate",
        help="simulate one closed-loop run and print its metrics",
        description=_description,
    )
    parser.add_argument("--controller", choices=("mpc", "lq", "pd", "cmpc"), default="mpc")
    tune = parser.add_argument_group("tuning")
    tune.add_argument("--w0", type=number, nargs="+", help="natural frequency [rad/s] (mpc, pd)")
    tune.add_argument("--zeta", type=number, nargs="+", help="damping [-] (mpc: > sqrt(2)/2; pd)")
    tune.add_argument("--h", type=number, nargs="+", help="MPC horizon [s] (with --rho)")
    tune.add_argument("--rho", type=number, nargs="+", help="MPC velocity-error weight [s^2]")
    tune.add_argument("--R", type=number, nargs="+", help="LQ control weight (e.g. 1/150)")
    tune.add_argument("--kp", type=number, nargs="+", help="PD position gain k1 [1/s^2]")
    tune.add_argument("--kd", type=number, nargs="+", help="PD velocity gain k2 [1/s]")
    cmpc = parser.add_argument_group("constrained MPC (--controller cmpc)")
    cmpc.add_argument(
        "--tau-max", type=positive, nargs="+", metavar="NM",
        help="torque limits of the QP [N m] (default: the URDF's effort limits)",
    )  # fmt: skip
    cmpc.add_argument("--horizon", type=int, metavar="N", help="prediction steps (default 30)")
    cmpc.add_argument(
        "--mpc-dt", type=positive, metavar="S", help="prediction step [s] (default 0.01)"
    )
    cmpc.add_argument("--q-weight", type=positive, nargs="+", metavar="W", help="[1/rad^2]")
    cmpc.add_argument("--v-weight", type=number, nargs="+", metavar="W", help="[s^2/rad^2]")
    cmpc.add_argument("--a-weight", type=positive, nargs="+", metavar="W", help="[s^4/rad^2]")
    cmpc.add_argument("--solver", choices=("proxsuite", "osqp"), help="QP solver")
    robot = parser.add_argument_group("robot")
    robot.add_argument(
        "--robot",
        metavar="NAME",
        help=f"a known robot: {', '.join(robots.robot_names())} (default: two_link)",
    )
    robot.add_argument("--urdf", type=Path, help=f"URDF file (default: {TWO_LINK_URDF.name})")
    robot.add_argument(
        "--package-dir",
        type=Path,
        action="append",
        metavar="DIR",
        help="folder where package:// meshes of --urdf resolve (repeatable)",
    )
    robot.add_argument(
        "--lock",
        nargs="+",
        action="extend",
        metavar="JOINT",
        help="joints to lock (held at 0, or at the robot's default q0), besides the robot's "
        "default locks (panda: its fingers)",
    )
    robot.add_argument("--ee-frame", metavar="NAME", help="end-effector frame (recorded in --save)")
    robot.add_argument(
        "--gravity",
        type=number_in(0.0, MAX_GRAVITY, "m/s^2"),
        default=9.81,
        help=f"gravity [m/s^2] in [0, {MAX_GRAVITY:g}] (default 9.81; paper: 10)",
    )
    robot.add_argument(
        "--saturate",
        action="store_true",
        help="clip the applied torque to the URDF's effort limits",
    )
    run = parser.add_argument_group("run")
    run.add_argument("--q0", type=_JOINT_VALUE, nargs="+", help="initial configuration [rad]")
    run.add_argument("--qref", type=_JOINT_VALUE, nargs="+", help="reference configuration [rad]")
    run.add_argument("--duration", type=number, default=DEFAULT_DURATION, help="[s] (default 10)")
    run.add_argument(
        "--output-step",
        type=positive,
        metavar="S",
        help=f"period of the recorded samples [s] (default {DEFAULT_OUTPUT_DT:g})",
    )
    run.add_argument("--control-rate", type=number, help="sampled control [Hz] (zero-order hold)")
    run.add_argument("--settling-band", type=number, default=None, help="[rad] (default 0.05)")
    add_plant_arguments(parser)
    add_reference_arguments(parser)
    run = parser.add_argument_group("output")
    run.add_argument("--format", choices=("table", "json"), default="table")
    run.add_argument(
        "--save", type=Path, metavar="FILE", help="write the trajectory (.csv or .npz)"
    )
    run.add_argument(
        "--html", type=Path, metavar="OUT", help="write a self-contained Meshcat replay (.html)"
    )
    parser.set_defaults(run=run_simulate)


def run_simulate(args) -> int:
    with flags(FLAGS):  # errors name --w0, --duration... as typed
        return _run_simulate(args)


def _run_simulate(args) -> int:
    from ..limits import (
        MAX_CONTROL_PERIODS,
        check_control_periods,
        check_integration_steps,
        check_sample_memory,
        fastest_pole,
    )
    from ..outputs import check_output_path, write_outputs
    from ..simulation.metrics import DEFAULT_BAND
    from ..studies.runner import build_controller, options_for, prepare, run_controller

    if args.settling_band is None:
        args.settling_band = DEFAULT_BAND
    inputs = output_inputs(args)
    if args.save is not None:
        check_output_path(args.save, suffixes=(".csv", ".npz"), inputs=inputs, what="--save")
    if args.html is not None:
        check_output_path(args.html, suffixes=(".html", ".htm"), inputs=inputs, what="--html")
    robot = load_robot(args)
    outer = None if args.controller == "cmpc" else build_outer_loop(args)
    check_tuning(args, robot)
    if args.q0 is not None:
        robot.configuration(args.q0, "q0")
    if args.qref is not None:
        robot.configuration(args.qref, "q_ref")
    if args.output_step is not None:
        output_dt = args.output_step
    else:  # one sample per millisecond, or two samples for runs shorter than that
        output_dt = min(DEFAULT_OUTPUT_DT, args.duration) if args.duration > 0 else 1.0
    args.output_step = output_dt
    # Refuse before allocating: the samples and the --save file in memory, the ZOH periods.
    suffix = args.save.suffix.lower() if args.save is not None else None
    check_sample_memory(
        args.duration, output_dt, robot.nq, robot.nv, file_suffix=suffix,
        duration_name="--duration", step_name="--output-step",
    )  # fmt: skip
    rate, rate_name = args.control_rate, "--control-rate"
    if rate is None and outer is None:  # the constrained MPC runs at 1 / --mpc-dt
        rate, rate_name = 1.0 / (args.mpc_dt or 0.01), "--mpc-dt"
    if rate is not None and args.duration > 0 and rate_name == "--mpc-dt":
        try:
            check_control_periods(args.duration, rate, duration_name="--duration")
        except ParameterError:  # the period, not the rate, is what was typed
            raise UsageError(
                f"--mpc-dt {args.mpc_dt:g}: the constrained MPC runs every dt: "
                f"{args.duration * rate:.3g} control periods in --duration {args.duration:g} s, "
                f"at most {MAX_CONTROL_PERIODS:.0e} (each costs ~20 us of Python); expected "
                f"dt >= {args.duration / MAX_CONTROL_PERIODS:.3g} s"
            ) from None
    elif rate is not None and args.duration > 0:
        check_control_periods(args.duration, rate, rate_name=rate_name, duration_name="--duration")
    elif args.duration > 0 and outer is not None:  # continuous control: the integrator's steps
        tuning = [f"--{n}" for n in ("w0", "zeta", "h", "rho", "R", "kp", "kd") if getattr(args, n)]
        check_integration_steps(
            args.duration, fastest_pole(*outer.gains(robot.nv)), duration_name="--duration",
            tuning=", ".join(tuning) or "the tuning",
        )  # fmt: skip
    saturation_limits(args, robot)  # --saturate on a robot without effort limits
    # The same scenario a TOML file would give, through the same runner as compare,
    # reproduce and sweep.
    scenario = scenario_from_args(args, controller_entry(args, outer))
    try:
        prepared = prepare(scenario, model=robot)  # the robot loaded above, not again
        controller = build_controller(prepared, scenario.controllers[0])
        run = run_controller(prepared, scenario.controllers[0], controller)
    except ScenarioError as error:
        raise as_usage_error(error) from None
    if not run.ok:
        raise SimulationFailed(run.reason)
    traj, metrics = run.trajectory, run.metrics
    options = options_for(prepared, controller)
    report = controller_report(args.controller, outer, robot.nv) if outer else run.report
    # Every output is made in memory first, then written all or nothing
    # (outputs.write_outputs), and only then is anything printed.
    outputs: list[tuple[Path, bytes]] = []
    if args.save is not None:
        outputs.append((args.save, traj.file_bytes(args.save)))
    if args.html is not None:
        from ..visualization.replay import replay_page

        outputs.append((args.html, replay_page([traj], robot=robot).encode("utf-8")))
    written = write_outputs(dict(outputs), inputs=inputs)
    if args.format == "json":
        doc = {
            "robot": robot_dict(robot, traj, robot_label(args, robot)),
            "controller": report,
            "metrics": metrics_dict(metrics),
        }
        print(json.dumps(doc, indent=2))
    else:
        plant = _plant_line(prepared)
        print(format_run(robot, report, metrics, traj, options, robot_label(args, robot), plant))
    if written:
        sys.stdout.flush()  # the results before the note on stderr
        say_wrote(written)
    return 0


# ----------------------------------------------------------------- building
class SimulationFailed(TwoLinkPinError):
    """The closed loop diverged (the message says when and why)."""


def controller_entry(args, outer: LinearOuterLoop | None) -> dict:
    """The ``[[controllers]]`` entry of the flags (label: the controller's own)."""
    entry: dict = {"kind": args.controller}
    if outer is None:
        names = (
            ("tau_max", "tau_max"), ("horizon", "horizon"), ("mpc_dt", "dt"),
            ("q_weight", "q_weight"), ("v_weight", "v_weight"), ("a_weight", "a_weight"),
            ("solver", "solver"),
        )  # fmt: skip
    else:
        names = tuple((n, n) for n in ("w0", "zeta", "h", "rho", "R", "kp", "kd"))
    for flag, key in names:
        value = getattr(args, flag, None)
        if value is not None:
            entry[key] = value[0] if isinstance(value, list) and len(value) == 1 else value
    if outer is not None:
        entry["label"] = outer.label
    return entry


def load_robot(args) -> RobotModel:
    """The robot of ``--robot`` or ``--urdf`` (default: the bundled arm).

    Also applies ``--gravity``, ``--lock`` (added to the robot's default locks),
    ``--ee-frame`` and ``--package-dir`` (only with ``--urdf``).
    """
    from ..models import robots
    from ..models.assets import TWO_LINK_URDF
    from ..models.robot_model import RobotModel

    robot_name = getattr(args, "robot", None)
    lock = list(getattr(args, "lock", None) or ())
    ee_frame = getattr(args, "ee_frame", None)
    package_dirs = getattr(args, "package_dir", None) or ()
    if robot_name is not None:
        if args.urdf is not None:
            raise UsageError("give either --robot or --urdf, not both")
        if package_dirs:
            raise UsageError("--package-dir goes with --urdf (a --robot knows its meshes)")
        spec = robots.robot_spec(robot_name)
        return robots.load_robot(
            robot_name,
            gravity=args.gravity,
            ee_frame=ee_frame,
            locked_joints=tuple(dict.fromkeys((*spec.locked_joints, *lock))),
        )
    path = args.urdf if args.urdf is not None else TWO_LINK_URDF
    bundled = args.urdf is None  # the bundled file is known to be good: skip yourdfpy
    for folder in package_dirs:
        if not folder.is_dir():
            raise UsageError(f"--package-dir {folder}: no such folder")
    return RobotModel.from_urdf(
        path,
        gravity=args.gravity,
        ee_frame=ee_frame,
        package_dirs=package_dirs,
        locked_joints=lock,
        validate=not bundled,
    )


def robot_spec_of(args) -> robots.RobotSpec | None:
    """The registry entry whose defaults apply: ``--robot``'s, the paper arm's, or none.

    The bundled arm (no ``--urdf``, or ``--urdf`` naming the bundled file) takes
    the paper's q0 and q_ref from the registry's ``two_link`` entry, which also
    knows what remains of them when joints are locked.
    """
    from ..models import robots
    from ..models.assets import TWO_LINK_URDF

    name = getattr(args, "robot", None)
    if name is not None:
        return robots.robot_spec(name)
    if args.urdf is None or args.urdf.resolve() == TWO_LINK_URDF.resolve():
        return robots.robot_spec("two_link")
    return None


def saturation_limits(args, robot: RobotModel) -> np.ndarray | None:
    """``robot.torque_limits`` when ``--saturate`` is given, else ``None``.

    Raises:
        UsageError: ``--saturate`` on a robot whose URDF gives no effort limit.
    """
    if not getattr(args, "saturate", False):
        return None
    limits = robot.torque_limits
    if limits is None:
        raise UsageError(
            f"--saturate: robot '{robot.name}' ({robot.urdf_path}) has no effort limit in its "
            "URDF (all zero or missing, which means 'no limit'); drop --saturate"
        )
    return limits


def check_tuning(args, robot: RobotModel) -> None:
    """Each tuning flag has one value (all joints) or one per joint of ``robot``."""
    for name in ("w0", "zeta", "h", "rho", "R", "kp", "kd"):
        values = getattr(args, name)
        if values is not None and len(values) not in (1, robot.nv):
            raise UsageError(
                f"--{name} has {len(values)} values: expected 1 (all joints) or {robot.nv}, "
                f"one per joint ({', '.join(robot.joint_names)})"
            )


def default_q0(robot: RobotModel) -> np.ndarray:
    """For a URDF outside the registry: the neutral configuration."""
    return robot.neutral()


def default_qref(robot: RobotModel, q0: np.ndarray) -> np.ndarray:
    """For a URDF outside the registry: q0 moved by 0.5 rad on every joint."""
    import numpy as np

    return robot.integrate(q0, np.full(robot.nv, 0.5))


def build_outer_loop(args) -> LinearOuterLoop:
    """The outer loop selected by ``--controller`` and its tuning flags."""
    from twolink_pin.controllers import PD, AnalyticMPC, LQRegulator

    from ..studies.paper import SECTION5_R, SECTION5_W0, ZETA

    given = {
        name: getattr(args, name)
        for name in ("w0", "zeta", "h", "rho", "R", "kp", "kd")
        if getattr(args, name) is not None
    }
    allowed = {"mpc": {"w0", "zeta", "h", "rho"}, "lq": {"R"}, "pd": {"w0", "zeta", "kp", "kd"}}
    extra = sorted(set(given) - allowed[args.controller])
    if extra:
        raise UsageError(
            f"--{extra[0]} does not apply to --controller {args.controller} "
            f"(it takes {', '.join('--' + a for a in sorted(allowed[args.controller]))})"
        )
    if args.controller == "mpc":
        if given.keys() & {"h", "rho"}:
            if given.keys() & {"w0", "zeta"}:
                raise UsageError("give either --w0/--zeta or --h/--rho, not both")
            if not {"h", "rho"} <= given.keys():
                raise UsageError("--h and --rho go together")
            return AnalyticMPC(one_or_list(args.h), one_or_list(args.rho))
        w0 = one_or_list(args.w0) if args.w0 is not None else SECTION5_W0
        zeta = one_or_list(args.zeta) if args.zeta is not None else ZETA
        return AnalyticMPC.from_damping(zeta=zeta, w0=w0)
    if args.controller == "lq":
        return LQRegulator(one_or_list(args.R) if args.R is not None else SECTION5_R)
    if given.keys() & {"kp", "kd"}:
        if given.keys() & {"w0", "zeta"}:
            raise UsageError("give either --kp/--kd or --w0/--zeta, not both")
        if not {"kp", "kd"} <= given.keys():
            raise UsageError("--kp and --kd go together")
        return PD(one_or_list(args.kp), one_or_list(args.kd))
    w0 = one_or_list(args.w0) if args.w0 is not None else SECTION5_W0
    zeta = one_or_list(args.zeta) if args.zeta is not None else 1.0
    return PD.from_natural_frequency(w0, zeta)


def controller_report(name: str, outer: LinearOuterLoop, nv: int) -> dict:
    """``{"name", "k1": [...], "k2": [...], and h, rho or R}`` with one entry per joint."""
    import numpy as np

    from twolink_pin.controllers import AnalyticMPC, LQRegulator

    k1, k2 = outer.gains(nv)
    report: dict = {"name": name, "k1": k1.tolist(), "k2": k2.tolist()}
    if isinstance(outer, AnalyticMPC):
        report["h"] = np.broadcast_to(outer.h, (nv,)).tolist()
        report["rho"] = np.broadcast_to(outer.rho, (nv,)).tolist()
    if isinstance(outer, LQRegulator):
        report["R"] = np.broadcast_to(outer.R, (nv,)).tolist()
    return report


def robot_label(args, robot: RobotModel) -> str:
    """The robot's name as the user gave it: ``--robot NAME``, else the URDF's robot name."""
    return getattr(args, "robot", None) or robot.name


def robot_dict(robot: RobotModel, traj: Trajectory, name: str | None = None) -> dict:
    """The ``robot`` object of the JSON output (joint values [rad], limits [N m] or null).

    ``name`` is the name typed (``--robot``); ``urdf_name`` the URDF's own.
    """
    import numpy as np

    limits = robot.torque_limits
    return {
        "name": name or robot.name,
        "urdf_name": robot.name,
        "urdf": str(robot.urdf_path),
        "joints": list(robot.joint_names),
        "locked_joints": list(robot.locked_joints),
        "ee_frame": robot.ee_frame,
        "gravity": robot.gravity,
        "q0": robot.joint_values(traj.q[0]).tolist(),
        "q_ref": robot.joint_values(traj.q_ref[0]).tolist(),
        "torque_limits": None
        if limits is None
        else [None if not np.isfinite(x) else float(x) for x in limits],
    }


def metrics_dict(m: StepMetrics) -> dict:
    """The ``metrics`` object of the JSON output."""
    keys = ("tau_min", "tau_max", "settling_time", "overshoot", "iae", "ise", "effort", "work")
    out = {k: getattr(m, k) for k in keys}
    out["overshoot_pct_of_step"] = m.overshoot_pct_of_step
    out["max_error"] = m.max_error
    out["rms_error"] = m.rms_error
    out["peak_torque_fraction"] = m.peak_torque_fraction
    return out


def output_inputs(args) -> list[Path]:
    """The command's input files, which ``--save``/``--html`` may not overwrite."""
    return [args.urdf] if getattr(args, "urdf", None) is not None else []


# ----------------------------------------------------------------- printing
def format_run(
    robot: RobotModel,
    report: dict,
    m: StepMetrics,
    traj: Trajectory,
    options: SimulationOptions,
    name: str | None = None,
    comparison_line: str = "",
) -> str:
    """Human-readable summary of one run (``name``: the robot as typed, default its URDF name).

    ``comparison_line``: the plant and reference, when they are not the model and a step.
    """
    from ..simulation.metrics import metrics_table

    shown = {
        k: v for k, v in report.items()
        if k not in ("name", "stats") and _is_number_or_list(v)
    }  # fmt: skip
    params = "  ".join(f"{k} = {_fmt_list(v)}" for k, v in shown.items())
    rate = "continuous" if options.control_rate is None else f"{options.control_rate:g} Hz (ZOH)"
    lines = [
        f"robot: {name or robot.name} ({robot.urdf_path}), {robot.nv} joints, "
        f"gravity {robot.gravity:g} m/s^2, end effector {robot.ee_frame}",
        f"controller: {report['name']}  {params}",
        f"run: {options.duration:g} s, control {rate}, "
        f"q0 = {_fmt_list(robot.joint_values(traj.q[0]).tolist())}, "
        f"q_ref = {_fmt_list(robot.joint_values(traj.q_ref[0]).tolist())}",
    ]
    if comparison_line:
        lines.append(comparison_line)
    stats = report.get("stats")
    if isinstance(stats, dict):
        lines.append(
            f"QP: {stats.get('steps')} steps, {stats.get('fallbacks')} fallbacks to the saturated "
            f"analytic law, median solve {1e3 * (stats.get('median_solve_time') or 0):.3f} ms"
        )
    lines.append("")
    lines += metrics_table(m, traj.joint_names).splitlines()
    if options.torque_limits is not None:
        lines.append("applied torques clipped to the URDF effort limits (--saturate)")
    return "\n".join(lines)


def _plant_line(prepared) -> str:
    """``plant: payload 0.5 kg, ...; reference: sine ...`` when not the model and a step."""
    from ..studies.comparison import Comparison

    first, second = Comparison(prepared.scenario, prepared, ()).describe().splitlines()
    plant = first.split("; plant: ", 1)[1]
    if plant == "the model" and prepared.scenario.reference.kind == "step":
        if prepared.scenario.reference.feedforward:
            return ""
    return f"plant: {plant}; reference: {second.split(',', 1)[0].removeprefix('reference ')}"


def _is_number_or_list(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    return isinstance(value, (list, tuple)) and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) for x in value
    )


def _fmt_list(values) -> str:
    if isinstance(values, (list, tuple)):
        return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"
    return f"{values:.4g}"
