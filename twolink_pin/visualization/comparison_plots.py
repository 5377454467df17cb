"""Figures of a comparison: any number of controllers on any robot.

The paper's Figures 3-7 (:mod:`twolink_pin.visualization.plots`) compare two
runs of the two-link arm; these compare every run of a scenario, one colour
per controller (the same colours as the replay), with one panel per joint:

- ``joint_angles.png``: ``q_i(t)`` and the reference [rad];
- ``torques.png``: applied ``tau_i(t)`` [N m], with the clipping limits if any;
- ``errors.png``: ``e_i = q_ref (-) q`` [rad] -- the tracking error for a
  moving reference (titled so), on a symmetric-log scale so that steady-state
  errors of 1e-4 rad stay visible beside a step of pi;
- ``end_effector.png``: the end-effector path projected on the plane in which
  it moves most (x-z for the two-link arm), with the start and the target;
- ``controller_signals.png`` (:func:`render_signals_figure`): the per-sample
  signals of the stateful laws (parameter estimate, integral state), one panel
  per run that recorded some, each component with its unit in the legend.

Each figure is built without ``pyplot`` and rendered to PNG bytes in memory.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .plots import COLORS, DPI, LINESTYLES, TARGET_COLOR

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from twolink_pin.controllers.signals import ControllerSignals

    from ..models.robot_model import RobotModel
    from ..simulation.trajectory import Trajectory

#: Files of :func:`render_comparison_figures`, in order.
COMPARISON_FIGURES: tuple[str, ...] = (
    "joint_angles.png",
    "torques.png",
    "errors.png",
    "end_effector.png",
)
#: File of :func:`render_signals_figure`.
SIGNALS_FIGURE: str = "controller_signals.png"
#: Most joint panels drawn in one figure (a 7-DOF arm fits).
MAX_PANELS: int = 8
#: Longest label in a legend (a longer one is cut, with an ellipsis).
MAX_LEGEND_LABEL: int = 40


def legend_label(label: str) -> str:
    """``label``, cut to :data:`MAX_LEGEND_LABEL` characters with an ellipsis."""
    return label if len(label) <= MAX_LEGEND_LABEL else label[: MAX_LEGEND_LABEL - 1] + "\u2026"


#: Most entries of a legend; more runs are summed up in a last entry ("... 85 more").
MAX_LEGEND_ENTRIES: int = 16


def _legend(ax, runs: int) -> None:
    """The legend: at most :data:`MAX_LEGEND_ENTRIES` entries, so the panel keeps its room.

    The first ``runs`` entries are the runs; the others (reference, limits, start,
    target) are always kept.
    """
    handles, labels = ax.get_legend_handles_labels()
    if len(labels) > MAX_LEGEND_ENTRIES:
        from matplotlib.lines import Line2D

        extra = len(labels) - runs
        keep = max(1, MAX_LEGEND_ENTRIES - 1 - extra)
        handles = [*handles[:keep], Line2D([], [], linestyle="none"), *handles[runs:]]
        labels = [*labels[:keep], f"\u2026 {runs - keep} more (see metrics.csv)", *labels[runs:]]
    ax.legend(handles, labels, loc="best", fontsize="small" if len(labels) <= 8 else "x-small",
              ncols=1 + len(labels) // 9)  # fmt: skip


def _style(index: int) -> dict:
    return {
        "color": COLORS[index % len(COLORS)],
        "linestyle": LINESTYLES[index % len(LINESTYLES)],
        "linewidth": 1.5,
    }


def _panels(runs: Sequence[Trajectory], title: str) -> tuple[Figure, list]:
    from matplotlib.figure import Figure

    n = min(runs[0].nv, MAX_PANELS)
    fig = Figure(figsize=(8.0, 1.9 * n + 1.0), layout="constrained")
    axes = list(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    fig.suptitle(title)
    axes[-1].set_xlabel("t [s]")
    return fig, axes


def _joint_values(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """One angle per joint (continuous joints' ``(cos, sin)`` turned into angles)."""
    if robot.nq == robot.nv:
        return q
    return robot.difference_batch(np.tile(robot.neutral(), (len(q), 1)), q)


def plot_joint_angles(runs: Sequence[Trajectory], robot: RobotModel, title: str = "") -> Figure:
    """Joint angles of every run beside the reference (one panel per joint)."""
    fig, axes = _panels(runs, title or "joint angles")
    names = runs[0].joint_names
    angles = [_joint_values(robot, run.q) for run in runs]
    ref = _joint_values(robot, runs[0].q_ref)
    for j, ax in enumerate(axes):
        for i, run in enumerate(runs):
            ax.plot(run.t, angles[i][:, j], label=legend_label(run.label), **_style(i))
        ax.plot(runs[0].t, ref[:, j], color="k", linewidth=0.8, linestyle="--", label="reference")
        ax.set_ylabel(f"{names[j]} [rad]")
        ax.grid(True, alpha=0.3)
    _legend(axes[0], len(runs))
    return fig


def plot_torques(
    runs: Sequence[Trajectory], limits: np.ndarray | None = None, title: str = ""
) -> Figure:
    """Applied torques of every run; the clipping limits as grey lines when given."""
    fig, axes = _panels(runs, title or "applied torques")
    names = runs[0].joint_names
    for j, ax in enumerate(axes):
        for i, run in enumerate(runs):
            ax.plot(run.t, run.tau[:, j], label=legend_label(run.label), **_style(i))
        if limits is not None and np.isfinite(limits[j]):
            for sign in (-1, 1):
                ax.axhline(sign * limits[j], color="0.5", linewidth=0.8, linestyle=":")
        ax.set_ylabel(f"tau {names[j]} [N m]")
        ax.grid(True, alpha=0.3)
    _legend(axes[0], len(runs))
    return fig


def plot_errors(runs: Sequence[Trajectory], tracking: bool = False, title: str = "") -> Figure:
    """Errors ``q_ref (-) q`` of every run, symmetric-log scale below 1e-3 rad."""
    default = "tracking error q_ref(t) - q(t)" if tracking else "error q_ref - q"
    fig, axes = _panels(runs, title or default)
    names = runs[0].joint_names
    for j, ax in enumerate(axes):
        for i, run in enumerate(runs):
            ax.plot(run.t, run.error[:, j], label=legend_label(run.label), **_style(i))
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.set_ylabel(f"e {names[j]} [rad]")
        ax.grid(True, alpha=0.3)
    _legend(axes[0], len(runs))
    return fig


def projection_axes(points: np.ndarray) -> tuple[int, int]:
    """The two world axes (0 = x, 1 = y, 2 = z) along which ``points`` spread most."""
    spread = np.ptp(points, axis=0)
    first, second = sorted(np.argsort(spread)[-2:])
    return int(first), int(second)


def plot_end_effector(runs: Sequence[Trajectory], robot: RobotModel, title: str = "") -> Figure:
    """End-effector paths, projected on the plane of largest extent, start and target."""
    from matplotlib.figure import Figure

    paths = [run.ee if np.all(np.isfinite(run.ee)) else robot.ee_positions(run.q) for run in runs]
    a, b = projection_axes(np.vstack(paths))
    axis = "xyz"
    target = robot.ee_position(runs[0].q_ref[-1])
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax = fig.subplots()
    fig.suptitle(title or "end-effector path")
    for i, (run, p) in enumerate(zip(runs, paths, strict=True)):
        ax.plot(p[:, a], p[:, b], label=legend_label(run.label), **_style(i))
    ax.plot([paths[0][0, a]], [paths[0][0, b]], "o", color="0.3", label="start")
    ax.plot([target[a]], [target[b]], "*", markersize=14, color=TARGET_COLOR,
            linestyle="none", label="final target")  # fmt: skip
    ax.set_xlabel(f"{axis[a]} [m]")
    ax.set_ylabel(f"{axis[b]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    _legend(ax, len(runs))
    return fig


def render_comparison_figures(
    runs: Sequence[Trajectory],
    robot: RobotModel,
    *,
    limits: np.ndarray | None = None,
    tracking: bool = False,
    title: str = "",
    dpi: int = DPI,
) -> dict[str, bytes]:
    """The four figures as ``{file name: PNG bytes}`` (:data:`COMPARISON_FIGURES`)."""
    prefix = f"{title}: " if title else ""
    figures = {
        "joint_angles.png": lambda: plot_joint_angles(runs, robot, prefix + "joint angles"),
        "torques.png": lambda: plot_torques(runs, limits, prefix + "applied torques"),
        "errors.png": lambda: plot_errors(
            runs, tracking, prefix + ("tracking error" if tracking else "error q_ref - q")
        ),
        "end_effector.png": lambda: plot_end_effector(runs, robot, prefix + "end-effector path"),
    }
    out = {}
    for name in COMPARISON_FIGURES:
        buffer = io.BytesIO()
        figures[name]().savefig(buffer, format="png", dpi=dpi)
        out[name] = buffer.getvalue()
    return out


def plot_signals(signals: Sequence[tuple[str, ControllerSignals]], title: str = "") -> Figure:
    """The controllers' signals against time: one panel per ``(label, signals)``
    (at most :data:`MAX_PANELS`), one line per component, ``name [unit]`` in the legend."""
    from matplotlib.figure import Figure

    shown = list(signals)[:MAX_PANELS]
    fig = Figure(figsize=(8.0, 2.2 * len(shown) + 1.0), layout="constrained")
    axes = list(fig.subplots(len(shown), 1, sharex=True, squeeze=False)[:, 0])
    fig.suptitle(title or "controller signals")
    axes[-1].set_xlabel("t [s]")
    for ax, (label, sig) in zip(axes, shown, strict=True):
        header = sig.header()[1:]
        for k, name in enumerate(header):
            ax.plot(sig.t, sig.values[:, k], label=legend_label(name), **_style(k))
        ax.set_title(legend_label(f"{label}: {sig.title}"), fontsize="medium")
        ax.grid(True, alpha=0.3)
        if header:
            _legend(ax, len(header))
    return fig


def render_signals_figure(
    signals: Sequence[tuple[str, ControllerSignals]], *, title: str = "", dpi: int = DPI
) -> bytes:
    """:func:`plot_signals` as PNG bytes (the file :data:`SIGNALS_FIGURE` of a report)."""
    buffer = io.BytesIO()
    prefix = f"{title}: " if title else ""
    plot_signals(signals, prefix + "controller signals").savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()
