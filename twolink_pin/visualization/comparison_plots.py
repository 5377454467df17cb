"""Figures of a comparison: any number of controllers on any robot.

The paper's Figures 3-7 (:mod:`twolink_pin.visualization.plots`) compare two
runs of the two-link arm; these compare every run of a scenario, one colour
per controller, with one row of panels per joint; each time axis shows the
first seconds, where the runs move, beside the whole run
(:mod:`twolink_pin.visualization.time_series`):

- ``joint_angles.png``: ``q_i(t)`` and the reference [rad];
- ``torques.png``: applied ``tau_i(t)`` [N m], with the clipping limits if any;
- ``errors.png``: ``e_i = q_ref (-) q`` [rad] -- the tracking error for a
  moving reference (titled so): linear where it moves, and ``|e_i|`` over the
  whole run on a log scale with labelled decades and the settling band, so that
  steady-state errors of 1e-4 rad stay visible beside a step of pi;
- ``end_effector.png``: the end-effector path projected on the plane in which
  it moves most (x-z for the two-link arm), with the start and the target;
- ``controller_signals.png`` (:func:`render_signals_figure`): the per-sample
  signals of the stateful laws (parameter estimate, integral state), one panel
  per run that recorded some, each component with its unit in the legend.

Each figure is built without ``pyplot`` and rendered to PNG bytes in memory.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..simulation.metrics_record import DEFAULT_BAND
from .figure_layout import (
    COLORS,
    LINESTYLES,
    TARGET_COLOR,
    Layout,
    axes_handles,
    display_label,
    legend_columns,
    legend_rows,
    panel_title,
    png_bytes,
)
from .plots import DPI, LINEWIDTHS
from .time_series import MAX_LEGEND_ENTRIES, time_series_figure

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


def _style(index: int) -> dict:
    return {
        "color": COLORS[index % len(COLORS)],
        "linestyle": LINESTYLES[index % len(LINESTYLES)],
        "linewidth": LINEWIDTHS[min(index, len(LINEWIDTHS) - 1)],
    }


def _labels(runs: Sequence[Trajectory]) -> list[str]:
    return [legend_label(display_label(run.label)) for run in runs]


def _joint_values(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """One angle per joint (continuous joints' ``(cos, sin)`` turned into angles)."""
    if robot.nq == robot.nv:
        return q
    return robot.difference_batch(np.tile(robot.neutral(), (len(q), 1)), q)


#: Joint names longer than this put the quantity on a second line of the axis label.
LONG_NAME: int = 10


def _series(runs, values, title: str, ylabel: str, **keywords) -> Figure:
    """``ylabel``: ``"{name} [rad]"``-like; a long joint name gets a line of its own."""
    n = min(runs[0].nv, MAX_PANELS)
    names = runs[0].joint_names
    split = max(len(name) for name in names[:n]) > LONG_NAME
    quantity, unit = (part.strip() for part in ylabel.split("{name}"))
    labels = [
        f"{names[j]}\n{quantity} {unit}".replace("\n ", "\n") if split
        else ylabel.format(name=names[j])
        for j in range(n)
    ]  # fmt: skip
    if "band" in keywords:
        keywords["log_ylabels"] = [f"|{quantity or 'e'}| {unit}"] * n
    return time_series_figure(
        [run.t for run in runs],
        [v[:, :n] for v in values],
        _labels(runs),
        title=title,
        ylabels=labels,
        styles=[_style(i) for i in range(len(runs))],
        **keywords,
    )


def plot_joint_angles(runs: Sequence[Trajectory], robot: RobotModel, title: str = "") -> Figure:
    """Joint angles of every run beside the reference (one row of panels per joint)."""
    angles = [_joint_values(robot, run.q) for run in runs]
    ref = _joint_values(robot, runs[0].q_ref)[:, :MAX_PANELS]
    return _series(runs, angles, title or "joint angles", "{name} [rad]",
                   references=[ref] * len(runs))  # fmt: skip


def plot_torques(
    runs: Sequence[Trajectory], limits: np.ndarray | None = None, title: str = ""
) -> Figure:
    """Applied torques of every run; the clipping limits as grey dotted lines when given."""
    return _series(runs, [run.tau for run in runs], title or "applied torques",
                   "\u03c4 {name} [N m]", limits=limits)  # fmt: skip


def plot_errors(
    runs: Sequence[Trajectory],
    tracking: bool = False,
    title: str = "",
    band: float = DEFAULT_BAND,
) -> Figure:
    """Errors ``q_ref (-) q`` of every run: linear where they move, ``|e|`` on a log
    scale over the whole run with the settling band ``band`` [rad]."""
    default = "tracking error q_ref(t) - q(t)" if tracking else "error q_ref - q"
    return _series(runs, [run.error for run in runs], title or default, "e {name} [rad]",
                   band=band)  # fmt: skip


def projection_axes(points: np.ndarray) -> tuple[int, int]:
    """The two world axes (0 = x, 1 = y, 2 = z) along which ``points`` spread most."""
    spread = np.ptp(points, axis=0)
    first, second = sorted(np.argsort(spread)[-2:])
    return int(first), int(second)


def plot_end_effector(runs: Sequence[Trajectory], robot: RobotModel, title: str = "") -> Figure:
    """End-effector paths, projected on the plane of largest extent, start and target [m]."""
    paths = [run.ee if np.all(np.isfinite(run.ee)) else robot.ee_positions(run.q) for run in runs]
    a, b = projection_axes(np.vstack(paths))
    axis = "xyz"
    target = robot.ee_position(runs[0].q_ref[-1])
    labels = _labels(runs)
    shown = labels[: MAX_LEGEND_ENTRIES - 1] if len(labels) > MAX_LEGEND_ENTRIES else labels
    layout = Layout(rows=1, width=7.5, panel_height=5.2, left=0.9,
                    legend_rows=legend_rows([*shown, "start", "final target"], 7.0))  # fmt: skip
    fig, ((ax,),) = layout.figure(title or "end-effector path", sharex=False)
    for i, p in enumerate(paths):
        ax.plot(p[:, a], p[:, b], label=labels[i], **_style(i))
    ax.plot([paths[0][0, a]], [paths[0][0, b]], "o", color="0.3", label="start")
    ax.plot([target[a]], [target[b]], "*", markersize=15, markerfacecolor=TARGET_COLOR,
            markeredgecolor="black", linestyle="none", label="final target")  # fmt: skip
    ax.set_xlabel(f"{axis[a]} [m]")
    ax.set_ylabel(f"{axis[b]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    handles, names = axes_handles([ax])
    if len(runs) > MAX_LEGEND_ENTRIES:
        keep = MAX_LEGEND_ENTRIES - 1
        handles = [*handles[:keep], *handles[len(runs) :]]
        names = [*names[:keep], *names[len(runs) :]]
        names[keep - 1] += f" (\u2026 {len(runs) - keep} more in metrics.csv)"
    layout.legend(fig, handles, names, legend_columns(names, 7.0))
    return fig


def render_comparison_figures(
    runs: Sequence[Trajectory],
    robot: RobotModel,
    *,
    limits: np.ndarray | None = None,
    tracking: bool = False,
    title: str = "",
    dpi: int = DPI,
    band: float = DEFAULT_BAND,
) -> dict[str, bytes]:
    """The four figures as ``{file name: PNG bytes}`` (:data:`COMPARISON_FIGURES`).

    ``band``: the settling band [rad] drawn in ``errors.png``.
    """
    prefix = f"{title}: " if title else ""
    figures = {
        "joint_angles.png": lambda: plot_joint_angles(runs, robot, prefix + "joint angles"),
        "torques.png": lambda: plot_torques(runs, limits, prefix + "applied torques"),
        "errors.png": lambda: plot_errors(
            runs, tracking, prefix + ("tracking error" if tracking else "error q_ref - q"), band
        ),
        "end_effector.png": lambda: plot_end_effector(runs, robot, prefix + "end-effector path"),
    }
    out = {}
    for name in COMPARISON_FIGURES:
        out[name] = png_bytes(figures[name](), dpi)
    return out


def plot_signals(signals: Sequence[tuple[str, ControllerSignals]], title: str = "") -> Figure:
    """The controllers' signals against time: one panel per ``(label, signals)``
    (at most :data:`MAX_PANELS`), one line per component, ``name [unit]`` in the legend."""
    shown = list(signals)[:MAX_PANELS]
    names = [legend_label(n) for _, sig in shown for n in sig.header()[1:]]
    columns = max((1 + min(len(sig.header()) - 1, MAX_LEGEND_ENTRIES) // 9 for _, sig in shown),
                  default=1)  # fmt: skip
    right = 0.3 + columns * (0.7 + 0.065 * max((len(n) for n in names), default=8))
    layout = Layout(rows=len(shown), width=6.8 + right, panel_height=2.0, right=right, hspace=0.5)
    fig, grid = layout.figure(title or "controller signals")
    grid[-1][0].set_xlabel("time t [s]")
    for (ax,), (label, sig) in zip(grid, shown, strict=True):
        header = sig.header()[1:]
        for k, name in enumerate(header):
            ax.plot(sig.t, sig.values[:, k], label=legend_label(name), **_style(k))
        panel_title(ax, legend_label(display_label(f"{label}: {sig.title}")))
        ax.grid(True, alpha=0.3)
        if header:
            handles, names = ax.get_legend_handles_labels()
            if len(names) > MAX_LEGEND_ENTRIES:
                handles, names = handles[:MAX_LEGEND_ENTRIES], names[:MAX_LEGEND_ENTRIES]
                names[-1] = f"\u2026 {len(header) - MAX_LEGEND_ENTRIES + 1} more (see the CSV)"
            ax.legend(handles, names, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      fontsize="small" if len(names) <= 8 else "x-small",
                      ncols=1 + len(names) // 9, frameon=False)  # fmt: skip
    return fig


def render_signals_figure(
    signals: Sequence[tuple[str, ControllerSignals]], *, title: str = "", dpi: int = DPI
) -> bytes:
    """:func:`plot_signals` as PNG bytes (the file :data:`SIGNALS_FIGURE` of a report)."""
    prefix = f"{title}: " if title else ""
    return png_bytes(plot_signals(signals, prefix + "controller signals"), dpi)
