"""Signals of several runs against time, one row of panels per joint, the action zoomed.

:func:`time_series_figure` is what Figures 4-7 of the paper
(:mod:`twolink_pin.visualization.plots`) and the comparison figures
(:mod:`twolink_pin.visualization.comparison_plots`) are drawn with:

- left panel: the first seconds, where the signals move
  (:func:`~twolink_pin.visualization.figure_layout.action_window`), or the whole
  run when they move throughout (a moving reference, noise);
- right panel, when the left one is a zoom: the whole run, the zoomed window
  shaded, on the same vertical scale;
- for an error figure (``band`` given): the right panel is ``|e|`` over the
  whole run on a log scale with labelled decades and the settling band dashed,
  so that a steady-state error of 1e-4 rad shows beside a step of pi.

Each run's data is drawn unchanged (line ``k`` of a linear panel holds exactly
``t[k]`` and one column of ``values[k]``; of the log panel, its absolute value),
so tests can read it back. One legend above the panels names every run. The
figure has fixed margins (:class:`~twolink_pin.visualization.figure_layout.Layout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .figure_layout import (
    BAND_COLOR,
    Layout,
    action_window,
    axes_handles,
    legend_columns,
    legend_rows,
    panel_title,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["MAX_LEGEND_ENTRIES", "time_series_figure"]

Array = NDArray[np.float64]

#: Most entries of a legend; more runs are summed up in a last entry ("... 85 more").
MAX_LEGEND_ENTRIES: int = 16
#: Width of the legend's row [in].
LEGEND_WIDTH: float = 8.5


def _positive_limits(values: Sequence[Array]) -> tuple[float, float] | None:
    """Log-axis limits of the positive finite ``values`` (at most 13 decades), or ``None``."""
    positive = [v[np.isfinite(v) & (v > 0)] for v in values]
    positive = [p for p in positive if p.size]
    if not positive:
        return None
    high = max(float(p.max()) for p in positive)
    low = max(min(float(p.min()) for p in positive), high * 1e-13)
    return low / 2.0, high * 2.0


def time_series_figure(
    t: Sequence[Array],
    values: Sequence[Array],
    labels: Sequence[str],
    *,
    title: str,
    ylabels: Sequence[str],
    styles: Sequence[dict],
    magnitude: str = "e",
    references: Sequence[Array] | None = None,
    band: float | None = None,
    unit: str = "rad",
    limits: Array | None = None,
    log_ylabels: Sequence[str] | None = None,
) -> Figure:
    """Runs ``k`` (``t[k]`` [s], ``values[k]`` of shape ``(n, joints)``) against time.

    Args:
        labels, styles: each run's legend text and line style (matplotlib keywords).
        title: the figure's title (its lines kept).
        ylabels: one per joint panel (units included).
        magnitude: the symbol in the log panel's title (``|e|``).
        references: each run's reference, same shape as ``values[k]``; each
            distinct one drawn once, thin black dashes, label ``"reference"``.
        band: the settling band [``unit``]; given, the figure has the log panel.
        limits: per joint, a symmetric limit drawn as grey dotted lines
            (the torque clip); non-finite ones are left out.
        log_ylabels: the log panels' labels (default ``|ylabel|``).
    """
    joints = len(ylabels)
    window = action_window(t, values)
    log_panel = band is not None
    cols = 2 if (window is not None or log_panel) else 1
    end = max(float(ti[-1]) for ti in t)
    shown = list(labels[: MAX_LEGEND_ENTRIES - 1]) if len(labels) > MAX_LEGEND_ENTRIES else labels
    extra = ["reference"] * (references is not None) + ["settling band"] * log_panel
    layout = Layout(
        rows=joints, cols=cols, width=9.0 if cols == 2 else 7.5,
        panel_height=2.2 if joints <= 3 else 1.6,
        width_ratios=(2.3, 1.0) if cols == 2 else (1.0,),
        wspace=0.85 if log_panel else 0.3, title_lines=title.count("\n") + 1,
        left=0.85 + 0.18 * max(label.count("\n") for label in ylabels),
        legend_rows=legend_rows([*shown, *extra], LEGEND_WIDTH),
    )  # fmt: skip
    fig, grid = layout.figure(title, sharex="col", sharey=False if log_panel else "row")
    for j, row in enumerate(grid):
        for ax in row[: 1 if log_panel else cols]:
            for k in range(len(t)):
                ax.plot(t[k], values[k][:, j], label=labels[k], **styles[k])
            if references is not None:
                _draw_references(ax, t, references, j)
            if limits is not None and np.isfinite(limits[j]):
                for sign in (-1, 1):
                    ax.axhline(sign * limits[j], color="0.5", linewidth=0.8, linestyle=":")
            ax.grid(True, alpha=0.3)
        row[0].set_ylabel(ylabels[j])
        if window is not None:
            row[0].set_xlim(0.0, window)
        if log_panel:
            magnitudes = [np.abs(v[:, j]) for v in values]
            log_label = (
                log_ylabels[j] if log_ylabels is not None
                else f"|{ylabels[j]}".replace(" [", "| [")
            )  # fmt: skip
            _log_panel(row[1], t, magnitudes, labels, styles, log_label)
            if band > 0:
                row[1].axhline(band, color=BAND_COLOR, linestyle=(0, (4, 2)), linewidth=1.0,
                               label=f"settling band {band:g} {unit}")  # fmt: skip
        elif cols == 2:
            row[1].axvspan(0.0, window, color="0.9", zorder=0)
            row[1].tick_params(labelleft=False)
    for ax in grid[-1]:
        ax.set_xlabel("time t [s]")
    if cols == 2:
        left = f"(a) the first {window:g} s" if window is not None else f"(a) 0-{end:g} s"
        right = (
            f"(b) |{magnitude}| on a log scale, 0-{end:g} s" if log_panel
            else f"(b) the whole run, 0-{end:g} s (shaded: (a))"
        )  # fmt: skip
        panel_title(grid[0][0], left)
        panel_title(grid[0][1], right)
    handles, names = axes_handles([grid[0][0], grid[0][-1]])
    if len(labels) > MAX_LEGEND_ENTRIES:
        from matplotlib.lines import Line2D

        keep = MAX_LEGEND_ENTRIES - 1
        handles = [*handles[:keep], Line2D([], [], linestyle="none"), *handles[len(labels) :]]
        names = [*names[:keep], f"\u2026 {len(labels) - keep} more (see metrics.csv)",
                 *names[len(labels) :]]  # fmt: skip
    layout.legend(fig, handles, names, legend_columns(names, LEGEND_WIDTH))
    return fig


def _draw_references(ax, t: Sequence[Array], references: Sequence[Array], j: int) -> None:
    drawn: list[Array] = []
    for ti, reference in zip(t, references, strict=True):
        ref = reference[:, j]
        if any(r.shape == ref.shape and np.array_equal(r, ref) for r in drawn):
            continue
        ax.plot(ti, ref, color="black", linestyle="--", linewidth=0.9, label="reference")
        drawn.append(ref)


_SUPERSCRIPTS = str.maketrans(
    "-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079"
)


def _decade(value: float, _position=None) -> str:
    """``1e-3`` -> ``"10⁻³"`` in plain Unicode (no mathtext to parse)."""
    if value <= 0:
        return ""
    exponent = round(np.log10(value))
    return f"10{str(exponent).translate(_SUPERSCRIPTS)}"


def _log_panel(ax, t, magnitudes: list[Array], labels, styles, ylabel: str) -> None:
    """``|e_j|`` of every run against time on a log scale (linear when none is positive)."""
    for k, mag in enumerate(magnitudes):
        ax.plot(t[k], mag, label=labels[k], **styles[k])
    limits = _positive_limits(magnitudes)
    if limits is not None:
        from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

        ax.set_yscale("log")
        ax.set_ylim(*limits)
        decades = np.log10(limits[1] / limits[0])
        step = max(1, int(np.ceil(decades / 7)))  # at most ~7 labelled decades
        ax.yaxis.set_major_locator(LogLocator(base=10.0**step))
        ax.yaxis.set_minor_locator(NullLocator())  # ~100 unlabelled ticks cost a third of a panel
        ax.yaxis.set_major_formatter(FuncFormatter(_decade))
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", alpha=0.3)
