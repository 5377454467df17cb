"""The files of a comparison report (``twolink-pin compare --out DIR``), made in memory.

:func:`report_files` returns ``{file name: bytes}``; the command writes them all
or none through :func:`twolink_pin.outputs.write_outputs`. The files:

- ``metrics.csv``: one row per controller and joint (:meth:`Comparison.metrics_csv`);
- ``metrics.json``: the resolved scenario, the controllers' gains and every
  metric (:meth:`Comparison.to_dict`);
- ``<label>.csv``: each controller's trajectory (the ``simulate --save`` columns),
  named after its label in lower case (``mpc_w0_3_5_zeta_0_9.csv``);
- ``<label>_signals.csv``: the per-sample signals a stateful law recorded (the
  adaptive law's parameter estimate, the integral state of PID and LQI), time
  and one column per component with its unit in the header; only for runs
  that have some;
- ``joint_angles.png``, ``torques.png``, ``errors.png``, ``end_effector.png``;
- ``controller_signals.png``: those signals, one panel per run that has some
  (absent when none has);
- ``replay.html``: every controller's arm and end-effector trace in one
  self-contained Meshcat scene, one colour each, with a legend;
- ``index.html``: one page with the scenario, the metrics table, every figure
  and the replay, read from disk with no server
  (:func:`twolink_pin.studies.report_page.comparison_page`).
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path
from typing import TYPE_CHECKING

from .comparison import Comparison

if TYPE_CHECKING:
    from twolink_pin.controllers.signals import ControllerSignals

#: The file whose presence marks a folder as holding a report.
REPORT_MARKER: str = "metrics.json"


#: Longest file-name stem made from a label (file systems allow 255 bytes).
MAX_SLUG: int = 60


def slug(label: str) -> str:
    """``"MPC (w0 = 3.5, zeta = 0.9)"`` -> ``"mpc_w0_3_5_zeta_0_9"`` (at most :data:`MAX_SLUG`)."""
    text = re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")
    return text[:MAX_SLUG].rstrip("_") or "controller"


def trajectory_names(comparison: Comparison) -> dict[str, str]:
    """File name of each run's trajectory CSV, by label (unique, never a report file).

    A name is also unique with its signals file's (:func:`signals_name`) among them.
    """
    names: dict[str, str] = {}
    taken = {"metrics"}
    for run in comparison.runs:
        base = slug(run.label)
        name, k = base, 2
        while name in taken or f"{name}_signals" in taken:
            name, k = f"{base}_{k}", k + 1
        taken.update((name, f"{name}_signals"))
        names[run.label] = f"{name}.csv"
    return names


def report_files(
    comparison: Comparison, *, speed: float = 1.0, replay: bool = True, figures: bool = True
) -> dict[str, bytes]:
    """Every file of the report, in memory (nothing is written)."""
    files: dict[str, bytes] = {
        "metrics.csv": comparison.metrics_csv(),
        REPORT_MARKER: comparison.to_json().encode(),
    }
    names = trajectory_names(comparison)
    for run in comparison.runs:
        if run.trajectory is not None:
            files[names[run.label]] = run.trajectory.csv_bytes()
        if run.signals is not None:
            files[signals_name(names[run.label])] = signals_csv(run.signals)
    trajectories = comparison.trajectories
    robot = comparison.prepared.model
    if figures and trajectories:
        from ..visualization.comparison_plots import render_comparison_figures

        files.update(
            render_comparison_figures(
                trajectories,
                robot,
                limits=comparison.prepared.torque_limits,
                tracking=comparison.prepared.moving_reference,
                title=comparison.scenario.name,
                band=comparison.scenario.simulation.settling_band,
            )
        )
    signals = [(run.label, run.signals) for run in comparison.runs if run.signals is not None]
    if figures and signals:
        from ..visualization.comparison_plots import SIGNALS_FIGURE, render_signals_figure

        files[SIGNALS_FIGURE] = render_signals_figure(signals, title=comparison.scenario.name)
    if replay and trajectories:
        from ..visualization.replay import replay_page

        files["replay.html"] = replay_page(trajectories, robot=robot, speed=speed).encode()
    from .report_page import INDEX, comparison_page

    notes = comparison.describe().splitlines()
    notes += [f"{run.label}: {run.status}: {run.reason}" for run in comparison.runs if not run.ok]
    files[INDEX] = comparison_page(
        comparison.scenario.name or "comparison", comparison.scenario.to_dict(), files, notes
    )
    return files


def signals_name(trajectory_name: str) -> str:
    """``mpc.csv`` -> ``mpc_signals.csv``: the file of a run's controller signals."""
    return trajectory_name.removesuffix(".csv") + "_signals.csv"


def signals_csv(signals: ControllerSignals) -> bytes:
    """The signals as CSV: ``t [s]``, then ``name [unit]`` per component, one row per sample."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(signals.header())
    for t, row in zip(signals.t, signals.values):
        writer.writerow([repr(float(t)), *(repr(float(x)) for x in row)])
    return buffer.getvalue().encode()


def holds_report(folder: Path) -> bool:
    """True when ``folder`` already holds a comparison report."""
    return (folder / REPORT_MARKER).exists()
