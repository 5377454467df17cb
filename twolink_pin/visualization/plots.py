"""Figures 3-7 of Guechi et al. (Section 5) for an MPC run and an LQ run.

Every function returns a :class:`matplotlib.figure.Figure` built without
``pyplot`` (so no global backend is switched and nothing is shown; PNGs are
rendered by the Agg canvas), with the trajectories' data drawn unchanged: line
``k`` of a panel holds exactly ``traj.t`` and one column of ``traj.q``,
``traj.tau``... so tests can read the data back. The first run (MPC) is a full
blue line, the second (LQ) a dotted red one, as in the paper; references are
thin black dashes. Line labels are the trajectories' labels, which
:func:`twolink_pin.simulate` takes from the controller by default
(``"MPC (w0 = 3.5, ζ = 0.9)"``, ``"LQ (R = 1/150)"``; "run k" when empty), and
``"reference"``; each figure's title names the runs it shows, tunings included.

- Fig. 3 (:func:`plot_end_effector`): the tip's path in the vertical plane
  (x against height z) with the arm in its initial and final pose and the
  target, and a zoomed panel around the goal (Fig. 3a, 3b);
- Fig. 4 (:func:`plot_joint_angles`): ``q1, q2`` and their references [rad];
- Fig. 5 (:func:`plot_torques`): ``tau1, tau2`` [N m];
- Fig. 6 (:func:`plot_synthetic_controls`): the synthetic controls ``v1, v2``
  of Eq. (7) [rad/s^2];
- Fig. 7 (:func:`plot_errors`): the tracking errors ``e1, e2 = q_d - q`` [rad].

:func:`save_paper_figures` writes the five PNGs atomically.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError
from ..outputs import prepare_output_dir, write_outputs
from ..simulation.metrics_record import DEFAULT_BAND
from ..simulation.trajectory import Trajectory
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
    wrap_title,
)
from .time_series import time_series_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..models.robot_model import RobotModel

__all__ = [
    "COLORS",
    "FIGURE_FILES",
    "LINESTYLES",
    "plot_end_effector",
    "plot_errors",
    "plot_joint_angles",
    "plot_synthetic_controls",
    "plot_torques",
    "save_paper_figures",
]

Array = NDArray[np.float64]

#: File names written by :func:`save_paper_figures`, in order.
FIGURE_FILES: tuple[str, ...] = (
    "fig3_end_effector.png",
    "fig4_joint_angles.png",
    "fig5_torques.png",
    "fig6_synthetic_controls.png",
    "fig7_errors.png",
)
#: Resolution of the saved PNGs [dots per inch].
DPI: int = 120
#: Line widths of the 1st, 2nd, ... run [pt]: each narrower than the one it is drawn over,
#: so that runs that coincide (the paper's symmetric paths) still show each colour.
LINEWIDTHS: tuple[float, ...] = (2.8, 2.2, 1.9, 1.6, 1.4)
#: Half-width of the zoomed panel at least [m].
MIN_ZOOM_HALF_WIDTH: float = 0.01


def _runs(
    mpc: Trajectory, lq: Trajectory | None, extra: Sequence[Trajectory] = ()
) -> list[Trajectory]:
    runs = ([mpc] if lq is None else [mpc, lq]) + list(extra)
    names = ["mpc", "lq"][: len(runs) - len(extra)] + [f"extra[{i}]" for i in range(len(extra))]
    for name, run in zip(names, runs, strict=True):
        if not isinstance(run, Trajectory):
            raise ParameterError(name, type(run).__name__, "a Trajectory")
        if run.n_samples == 0:
            raise ParameterError(name, run.label, "a trajectory with at least one sample")
    return runs


def _label(run: Trajectory, index: int) -> str:
    return display_label(run.label) if run.label else f"run {index + 1}"


def _title(title: str, runs: Sequence[Trajectory]) -> str:
    """``"Fig. 4: joint angles\nMPC (w0 = 3.5, ζ = 0.9) vs LQ (R = 1/150)"`` (wrapped)."""
    return wrap_title(title, [_label(run, i) for i, run in enumerate(runs)])


def _style(index: int) -> dict:
    return {
        "color": COLORS[index % len(COLORS)],
        "linestyle": LINESTYLES[index % len(LINESTYLES)],
        "linewidth": LINEWIDTHS[min(index, len(LINEWIDTHS) - 1)],
    }


# --------------------------------------------------------------- time series
def _time_series(
    runs: Sequence[Trajectory],
    values: Callable[[Trajectory], Array],
    symbol: str,
    unit: str,
    title: str,
    reference: Callable[[Trajectory], Array] | None = None,
    band: float | None = None,
) -> Figure:
    """One row of panels per column of ``values(run)``; every run on the same axes
    (:func:`~twolink_pin.visualization.time_series.time_series_figure`)."""
    n = values(runs[0]).shape[1]
    for run in runs[1:]:
        if values(run).shape[1] != n:
            raise ParameterError(
                "trajectories", [values(r).shape[1] for r in runs], f"the same number of {symbol}"
            )
    return time_series_figure(
        [run.t for run in runs],
        [values(run) for run in runs],
        [_label(run, i) for i, run in enumerate(runs)],
        title=_title(title, runs),
        ylabels=[f"{_plain(symbol)}{_SUBSCRIPTS[j + 1]} [{unit}]" for j in range(n)],
        magnitude=_plain(symbol),
        references=None if reference is None else [reference(run) for run in runs],
        band=band,
        unit=unit,
        styles=[_style(i) for i in range(len(runs))],
    )


#: Subscript digits: labels in plain Unicode (mathtext parsing costs a tenth of a figure).
_SUBSCRIPTS: tuple[str, ...] = tuple(
    "".join("\u2080\u2081\u2082\u2083\u2084\u2085\u2086\u2087\u2088\u2089"[int(d)] for d in str(k))
    for k in range(100)
)


def _plain(symbol: str) -> str:
    """``r"\\theta"`` -> ``"θ"`` for plain-text titles."""
    return {r"\theta": "\u03b8", r"\tau": "\u03c4"}.get(symbol, symbol)


def plot_joint_angles(
    mpc: Trajectory, lq: Trajectory | None = None, *, extra: Sequence[Trajectory] = ()
) -> Figure:
    """Fig. 4: joint angles ``q_i(t)`` [rad] of both runs and the reference ``q_id``."""
    return _time_series(
        _runs(mpc, lq, extra),
        lambda r: r.q,
        r"\theta",
        "rad",
        "Fig. 4: joint angles",
        reference=lambda r: r.q_ref,
    )


def plot_torques(
    mpc: Trajectory, lq: Trajectory | None = None, *, extra: Sequence[Trajectory] = ()
) -> Figure:
    """Fig. 5: applied torques ``tau_i(t)`` [N m] of both runs."""
    return _time_series(
        _runs(mpc, lq, extra), lambda r: r.tau, r"\tau", "N m", "Fig. 5: joint torques"
    )


def plot_synthetic_controls(
    mpc: Trajectory, lq: Trajectory | None = None, *, extra: Sequence[Trajectory] = ()
) -> Figure:
    """Fig. 6: synthetic controls ``v_i(t)`` [rad/s^2] (Eq. 7: ``qdd = v``) of both runs."""
    return _time_series(
        _runs(mpc, lq, extra),
        lambda r: r.v_cmd,
        "v",
        "rad/s\u00b2",
        "Fig. 6: synthetic controls",
    )


def plot_errors(
    mpc: Trajectory,
    lq: Trajectory | None = None,
    *,
    extra: Sequence[Trajectory] = (),
    band: float = DEFAULT_BAND,
) -> Figure:
    """Fig. 7: tracking errors ``e_i(t) = q_id - q_i`` [rad] of both runs.

    Left: ``e_i`` on a linear axis where it moves; right: ``|e_i|`` over the
    whole run on a log scale with the settling band ``band`` [rad].
    """
    return _time_series(
        _runs(mpc, lq, extra), lambda r: r.error, "e", "rad", "Fig. 7: tracking errors", band=band
    )


# -------------------------------------------------------------- end effector
def _chain_points(robot: RobotModel, q: Array) -> Array:
    """World positions [m] of the joints from the base to the end effector, then the tip."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    frame = model.frames[robot.ee_frame_id]
    joints = [j for j in model.supports[frame.parentJoint] if j > 0]
    points = [data.oMi[j].translation.copy() for j in joints]
    points.append(robot.ee_position(q))
    return np.array(points)


def _zoom_half_width(points: Sequence[Array], target: Array, start: Array) -> float:
    """Half-width [m] of a window around ``target`` showing the final approach."""
    reach = max(float(np.linalg.norm(start - target)), 1e-9)
    half = MIN_ZOOM_HALF_WIDTH
    for xz in points:
        dist = np.linalg.norm(xz - target, axis=1)
        near = np.flatnonzero(dist <= 0.1 * reach)
        if near.size:
            half = max(half, 1.2 * float(dist[near[0] :].max()))
    return half


def plot_end_effector(
    mpc: Trajectory,
    lq: Trajectory | None = None,
    *,
    robot: RobotModel | None = None,
    extra: Sequence[Trajectory] = (),
) -> Figure:
    """Fig. 3: the end effector's path in the vertical x-z plane [m].

    Panel (a) shows the whole path of each run (height ``z`` against ``x``, equal
    scales), the arm (a polyline through its joints and tip) in the first run's
    initial and final configurations, and the target: the tip position of the
    final reference. Panel (b) zooms on the goal: the window is centred on the
    target and wide enough for the paths from the moment they first come within
    10 % of the start-to-target distance (overshoot included).

    Args:
        mpc: the first run (full line).
        lq: the second run (dotted), or ``None``.
        robot: the robot, for the arm poses and the target; default the bundled
            two-link arm.
        extra: further runs drawn beside them (the constrained MPC and the PID of
            ``reproduce``).
    """
    runs = _runs(mpc, lq, extra)
    if robot is None:
        from ..models.assets import load_two_link

        robot = load_two_link()
    paths = [
        (run.ee if np.all(np.isfinite(run.ee)) else robot.ee_positions(run.q))[:, [0, 2]]
        for run in runs
    ]
    target = robot.ee_position(runs[0].q_ref[-1])[[0, 2]]

    labels = [_label(run, i) for i, run in enumerate(runs)]
    title = _title("Fig. 3: end-effector path in the vertical plane", runs)
    entries = [*labels, "target", "initial pose", "final pose"]
    layout = Layout(
        rows=1, cols=2, width=11.0, panel_height=4.2, width_ratios=(1.4, 1.0), wspace=0.8,
        title_lines=title.count("\n") + 1, legend_rows=legend_rows(entries, 10.5),
    )  # fmt: skip
    fig, ((ax_full, ax_zoom),) = layout.figure(title, sharex=False)
    for ax in (ax_full, ax_zoom):
        for i, xz in enumerate(paths):
            ax.plot(xz[:, 0], xz[:, 1], label=labels[i], **_style(i))
        ax.plot(
            [target[0]], [target[1]], marker="*", markersize=15, markerfacecolor=TARGET_COLOR,
            markeredgecolor="black", linestyle="none", label="target", zorder=6,
        )  # fmt: skip
        ax.set_xlabel("x [m]")
        ax.set_ylabel("height z [m]")
        ax.grid(True, alpha=0.3)
    for name, q, shade in (
        ("initial pose", runs[0].q[0], "0.6"),
        ("final pose", runs[0].q[-1], "0.2"),
    ):
        arm = _chain_points(robot, q)[:, [0, 2]]
        ax_full.plot(
            arm[:, 0], arm[:, 1], color=shade, linewidth=3.0, marker="o", markersize=6,
            alpha=0.8, label=name, zorder=1,
        )  # fmt: skip
    ax_full.set_aspect("equal", adjustable="datalim")
    panel_title(ax_full, "(a) path and arm poses")

    half = _zoom_half_width(paths, target, paths[0][0])
    ax_zoom.set_xlim(target[0] - half, target[0] + half)
    ax_zoom.set_ylim(target[1] - half, target[1] + half)
    ax_zoom.set_aspect("equal", adjustable="box")
    panel_title(ax_zoom, f"(b) around the goal (\u00b1{half:.3g} m)")
    handles, names = axes_handles([ax_full])
    layout.legend(fig, handles, names, legend_columns(names, 10.5))
    return fig


# ---------------------------------------------------------------------- files
def render_paper_figures(
    mpc: Trajectory,
    lq: Trajectory,
    *,
    robot: RobotModel | None = None,
    dpi: int = DPI,
    extra: Sequence[Trajectory] = (),
) -> dict[str, bytes]:
    """Figures 3-7 rendered in memory: ``{file name: PNG bytes}`` (:data:`FIGURE_FILES`).

    ``extra`` runs are drawn beside MPC and LQ in every figure.
    """
    figures = (
        lambda: plot_end_effector(mpc, lq, robot=robot, extra=extra),
        lambda: plot_joint_angles(mpc, lq, extra=extra),
        lambda: plot_torques(mpc, lq, extra=extra),
        lambda: plot_synthetic_controls(mpc, lq, extra=extra),
        lambda: plot_errors(mpc, lq, extra=extra),
    )
    out = {}
    for name, make in zip(FIGURE_FILES, figures, strict=True):
        out[name] = png_bytes(make(), dpi)
    return out


def save_paper_figures(
    mpc: Trajectory,
    lq: Trajectory,
    out_dir: str | Path,
    *,
    robot: RobotModel | None = None,
    dpi: int = DPI,
) -> list[Path]:
    """Write Figures 3-7 as PNG files (:data:`FIGURE_FILES`) into ``out_dir``.

    The folder is created if needed. All five are rendered in memory first,
    then each is written atomically (temporary file + rename): a failure leaves
    no partial file.

    Returns:
        The paths written, in the order of :data:`FIGURE_FILES`.

    Raises:
        OutputPathError: ``out_dir`` cannot be created or a file cannot be written.
    """
    out = prepare_output_dir(out_dir, what="out_dir")
    pngs = render_paper_figures(mpc, lq, robot=robot, dpi=dpi)
    return write_outputs({out / name: png for name, png in pngs.items()})
