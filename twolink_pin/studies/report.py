"""The files of a comparison report (``twolink-pin compare --out DIR``), made in memory.

:func:`report_files` returns ``{file name: bytes}``; the command writes them all
or none through :func:`twolink_pin.outputs.write_outputs`. The files:

- ``metrics.csv``: one row per controller and joint (:meth:`Comparison.metrics_csv`);
- ``metrics.json``: the resolved scenario, the controllers' gains and every
  metric (:meth:`Comparison.to_dict`);
- ``<label>.csv``: each controller's trajectory (the ``simulate --save`` columns),
  named after its label in lower case (``mpc_w0_3_5_zeta_0_9.csv``);
- ``joint_angles.png``, ``torques.png``, ``errors.png``, ``end_effector.png``;
- ``replay.html``: every controller's arm and end-effector trace in one
  self-contained Meshcat scene, one colour each, with a legend.
"""

from __future__ import annotations

import re
from pathlib import Path

from .comparison import Comparison

#: The file whose presence marks a folder as holding a report.
REPORT_MARKER: str = "metrics.json"


#: Longest file-name stem made from a label (file systems allow 255 bytes).
MAX_SLUG: int = 60


def slug(label: str) -> str:
    """``"MPC (w0 = 3.5, zeta = 0.9)"`` -> ``"mpc_w0_3_5_zeta_0_9"`` (at most :data:`MAX_SLUG`)."""
    text = re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")
    return text[:MAX_SLUG].rstrip("_") or "controller"


def trajectory_names(comparison: Comparison) -> dict[str, str]:
    """File name of each run's trajectory CSV, by label (unique, never a report file)."""
    names: dict[str, str] = {}
    taken = {"metrics"}
    for run in comparison.runs:
        base = slug(run.label)
        name, k = base, 2
        while name in taken:
            name, k = f"{base}_{k}", k + 1
        taken.add(name)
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
            )
        )
    if replay and trajectories:
        from ..visualization.replay import replay_page

        files["replay.html"] = replay_page(trajectories, robot=robot, speed=speed).encode()
    return files


def holds_report(folder: Path) -> bool:
    """True when ``folder`` already holds a comparison report."""
    return (folder / REPORT_MARKER).exists()
