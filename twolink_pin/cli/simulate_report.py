"""What ``twolink-pin simulate`` prints: the summary lines and the JSON document of one run.

Everything comes from structured results: the robot (``RobotModel``), the
controller's report (:meth:`~twolink_pin.studies.controller_spec.ControllerSpec.joint_report`),
the step metrics, the trajectory, the simulator's options, and the plant and
reference notes of the comparison (:meth:`~twolink_pin.studies.comparison.Comparison.plant_notes`).
"""

from __future__ import annotations

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot_model import RobotModel
    from ..simulation.metrics import StepMetrics
    from ..simulation.simulator import SimulationOptions
    from ..simulation.trajectory import Trajectory
    from ..studies.comparison import Comparison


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


def plant_line(comparison: Comparison) -> str:
    """``plant: payload 0.5 kg, ...; reference: sine`` when not the model and a plain step."""
    notes = comparison.plant_notes()
    reference = comparison.reference_note()
    if not notes and reference == "step":
        return ""
    return f"plant: {', '.join(notes) or 'the model'}; reference: {reference}"


def format_run(
    robot: RobotModel,
    report: dict,
    m: StepMetrics,
    traj: Trajectory,
    options: SimulationOptions,
    name: str | None = None,
    comparison_line: str = "",
    summary: str = "",
) -> str:
    """Human-readable summary of one run (``name``: the robot as typed, default its URDF name).

    ``comparison_line``: the plant and reference, when they are not the model and a step.
    ``summary``: what the controller did, in its statistics' own words
    (:attr:`~twolink_pin.studies.comparison.Run.summary`), when it says.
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
    if summary:
        lines.append(summary)
    lines.append("")
    lines += metrics_table(m, traj.joint_names).splitlines()
    from ..studies.comparison import EFFORT_LINE

    lines.append(EFFORT_LINE)  # the table's effort column, explained
    if options.torque_limits is not None:
        lines.append("applied torques clipped to the URDF effort limits (--saturate)")
    return "\n".join(lines)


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


__all__ = ["format_run", "metrics_dict", "plant_line", "robot_dict"]
