"""The result of a study: every controller's run on the same plant and reference.

A :class:`Comparison` prints as one table with a column per controller
(:meth:`Comparison.table`), and becomes ``metrics.csv`` (one row per
controller and joint) and ``metrics.json`` (the resolved scenario, the
controllers' gains and every metric, so a run can be reproduced from its
report).

Besides the step metrics of :func:`~twolink_pin.simulation.metrics.step_metrics`,
each run reports

- ``final_error`` [rad]: the error ``q_ref (-) q`` at the end of the run -- the
  steady-state error when the plant differs from the model;
- ``tracking_rms``, ``tracking_peak`` [rad]: RMS and peak of the error over the
  second half of the run (after the transient), the measures of a moving
  reference.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..simulation.metrics import StepMetrics
from ..simulation.trajectory import Trajectory
from .controller_spec import ControllerSpec

if TYPE_CHECKING:
    from twolink_pin.controllers.signals import ControllerSignals

    from .prepared import Prepared
    from .scenario import Scenario

#: Metric rows of the table: (key, label, unit, format).
#: What ``effort`` is, said under the table that shows it.
EFFORT_LINE: str = (
    "effort = integral of tau^2 dt over the whole run (holding torque included: it grows "
    "with the duration)"
)
TABLE_ROWS: tuple[tuple[str, str, str, str], ...] = (
    ("tau_min", "min tau", "N m", ".2f"),
    ("tau_max", "max tau", "N m", ".2f"),
    ("peak_torque_fraction", "peak/limit", "-", ".3f"),
    ("settling_time", "t_settle", "s", ".4f"),
    ("overshoot", "overshoot", "rad", ".4g"),
    ("final_error", "final error", "rad", ".3e"),
    ("tracking_rms", "tracking RMS", "rad", ".3e"),
    ("tracking_peak", "tracking peak", "rad", ".3e"),
    ("iae", "IAE", "rad s", ".4g"),
    ("effort", "effort", "N2 m2 s", ".4g"),
)


@dataclass(frozen=True, eq=False)
class Run:
    """One controller's run.

    Attributes:
        spec: the controller entry of the scenario.
        status: ``"ok"`` or ``"diverged"``.
        reason: why it did not finish (empty when ``ok``).
        trajectory: the sampled run (``None`` when it diverged).
        metrics: its step metrics (``None`` when it diverged).
        report: the controller's parameters (gains per joint...).
        signals: the per-sample signals its law recorded (an estimate, an integral
            state; :class:`~twolink_pin.controllers.signals.ControllerSignals`), or ``None``.
        summary: one line on what the controller did, in its statistics' own words
            (empty when they say nothing).
    """

    spec: ControllerSpec
    status: str
    reason: str
    trajectory: Trajectory | None
    metrics: StepMetrics | None
    report: dict = field(default_factory=dict)
    signals: ControllerSignals | None = None
    summary: str = ""

    @property
    def label(self) -> str:
        return self.spec.label

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def extra_metrics(self) -> dict[str, list[float]]:
        """``final_error``, ``tracking_rms`` and ``tracking_peak`` per joint [rad]."""
        if self.trajectory is None:
            return {}
        traj = self.trajectory
        late = traj.t >= traj.t[-1] / 2.0
        e = traj.error[late]
        return {
            "final_error": traj.error[-1].tolist(),
            "tracking_rms": np.sqrt(np.mean(e**2, axis=0)).tolist(),
            "tracking_peak": np.max(np.abs(e), axis=0).tolist(),
        }

    def metric(self, key: str) -> list[Any]:
        """Per-joint values of one metric (step metric or extra)."""
        if self.metrics is None:
            return []
        extra = self.extra_metrics()
        if key in extra:
            return extra[key]
        return list(getattr(self.metrics, key))

    def to_dict(self) -> dict:
        out: dict = {
            "label": self.label,
            "kind": self.spec.kind,
            "status": self.status,
            "controller": _plain(self.report),
        }
        if self.reason:
            out["reason"] = self.reason
        if self.metrics is not None:
            out["metrics"] = {**_plain(self.metrics.as_dict()), **self.extra_metrics()}
        return out


@dataclass(frozen=True, eq=False)
class Comparison:
    """Every controller of a scenario on the same plant and reference."""

    scenario: Scenario
    prepared: Prepared
    runs: tuple[Run, ...]

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.prepared.model.joint_names

    def run(self, label_or_kind: str) -> Run:
        """The run of the controller with this label (or this kind, when unique)."""
        for run in self.runs:
            if run.label == label_or_kind:
                return run
        matches = [r for r in self.runs if r.spec.kind == label_or_kind]
        if len(matches) == 1:
            return matches[0]
        labels = ", ".join(r.label for r in self.runs)
        raise KeyError(f"no controller '{label_or_kind}' (controllers: {labels})")

    @property
    def trajectories(self) -> list[Trajectory]:
        return [r.trajectory for r in self.runs if r.trajectory is not None]

    # ------------------------------------------------------------- reports
    def to_dict(self) -> dict:
        """``metrics.json``: the resolved scenario, then every run."""
        p = self.prepared
        return {
            "scenario": self.scenario.to_dict(),
            "source": str(self.scenario.source) if self.scenario.source else None,
            "robot": {
                "name": p.model.name,
                "urdf": str(p.model.urdf_path),
                "joints": list(p.model.joint_names),
                "gravity": p.model.gravity,
                "q0": p.model.joint_values(p.q0).tolist(),
                "torque_limits": _plain(p.torque_limits),
            },
            "runs": [r.to_dict() for r in self.runs],
        }

    def to_json(self) -> str:
        import json  # only for a file or --format json (start-up)

        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    def metrics_csv(self) -> bytes:
        """``metrics.csv``: one row per controller and joint, one column per metric."""
        keys = [k for k, *_ in TABLE_ROWS] + ["overshoot_pct_of_step", "max_error", "rms_error",
                                              "ise", "work"]  # fmt: skip
        import csv  # only where a file is written (start-up of the CLI)

        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["controller", "kind", "status", "joint", *keys])
        for run in self.runs:
            if not run.ok:
                writer.writerow([run.label, run.spec.kind, run.status, "", *[""] * len(keys)])
                continue
            for j, joint in enumerate(self.joint_names):
                values = [_cell(run.metric(k)[j]) for k in keys]
                writer.writerow([run.label, run.spec.kind, run.status, joint, *values])
        return buffer.getvalue().encode()

    def table(self) -> str:
        """The metrics side by side: one column per controller, one line per metric and joint."""
        labels = [r.label for r in self.runs]
        width = max(14, *(len(x) + 2 for x in labels))
        longest = max(len(f"{name} {joint} [{unit}]") for name in ("tracking peak",)
                      for joint in self.joint_names for unit in ("N2 m2 s",))  # fmt: skip
        head = max(28, longest + 2)
        lines = [f"{'':<{head}}" + "".join(f"{x:>{width}}" for x in labels)]
        for run in self.runs:
            if not run.ok:
                lines.append(f"{run.label}: {run.status}: {run.reason}")
        for key, name, unit, fmt in TABLE_ROWS:
            if key in ("tracking_rms", "tracking_peak") and not self.prepared.moving_reference:
                continue
            for j, joint in enumerate(self.joint_names):
                row = f"{f'{name} {joint} [{unit}]':<{head}}"
                for run in self.runs:
                    value = run.metric(key)[j] if run.ok else None
                    row += f"{_fmt(value, fmt):>{width}}"
                lines.append(row)
        lines.append(EFFORT_LINE)
        return "\n".join(lines)

    def plant_notes(self) -> list[str]:
        """How the plant differs from the model (``["payload 0.5 kg", "torque clipped"]``),
        empty when it is the model."""
        s, p = self.scenario, self.prepared
        plant = []
        if s.plant.urdf is not None:
            plant.append(f"urdf {s.plant.urdf.name}")
        if s.plant.payload:
            plant.append(f"payload {s.plant.payload:g} kg")
        if s.plant.mass_scale != 1.0:
            plant.append(f"masses x{s.plant.mass_scale:g}")
        if s.plant.gravity is not None and s.plant.gravity != s.robot.gravity:
            plant.append(f"gravity {s.plant.gravity:g}")
        if s.plant.friction.active:
            plant.append(f"friction {s.plant.friction.viscous}/{s.plant.friction.coulomb}")
        if s.plant.noise.active:
            plant.append(f"noise q {s.plant.noise.q_std:g} v {s.plant.noise.v_std:g}")
        if p.torque_limits is not None:
            plant.append("torque clipped")
        return plant

    def reference_note(self) -> str:
        """The reference's kind, ``"(no feed-forward)"`` appended when it is ignored."""
        reference = self.scenario.reference
        return reference.kind + ("" if reference.feedforward else " (no feed-forward)")

    def describe(self) -> str:
        """Two header lines: robot, plant and reference."""
        s, p = self.scenario, self.prepared
        rate = s.simulation.control_rate
        return "\n".join(
            [
                f"{s.name}: robot {p.model.name}, {p.model.nv} joints, gravity "
                f"{p.model.gravity:g} m/s^2; plant: {', '.join(self.plant_notes()) or 'the model'}",
                f"reference {self.reference_note()}, "
                f"{s.simulation.duration:g} s, control "
                f"{'continuous' if not rate else f'{rate:g} Hz (ZOH)'}, "
                f"settling band {s.simulation.settling_band:g} rad",
            ]
        )


def _fmt(value: Any, fmt: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return format(value, fmt)


def _cell(value: Any) -> str:
    return "" if value is None else repr(float(value))


def _plain(value: Any) -> Any:
    """JSON-ready: arrays to lists, inf/NaN to None."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value
