"""Pictures of a sweep: the torque/settling-time trade-off and the robustness curves.

- :func:`plot_pareto`: settling time [s] against peak ``|tau|`` [N m] of every
  run, one colour per controller family, each family's Pareto front drawn as a
  staircase (for a torque budget on the x axis, the front's height is the
  fastest settling any tuning of that family reaches within it), optional
  marked points (the paper's eight table rows) and a vertical torque budget
  (the arm's 100 N m effort limit);
- :func:`plot_robustness`: settling time [s], overshoot [rad] and steady-state
  error [rad] against one plant parameter (a payload, a mass scale), one line
  per controller, the nominal value marked.

The functions take plain typed data (:class:`ParetoSeries`,
:class:`MarkedPoint`, :class:`RobustnessSeries`), which
:mod:`twolink_pin.studies.sweep_report` makes from a sweep's table, and
return a :class:`matplotlib.figure.Figure` built without ``pyplot``. Each
series' points are drawn unchanged, so tests can read them back from the
artists. Runs that never settle are left out of the settling-time axes
(``inf``), failed ones (NaN) everywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from .figure_layout import (
    COLORS,
    LINESTYLES,
    Layout,
    axes_handles,
    legend_columns,
    legend_rows,
    png_bytes,
)
from .plots import DPI

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Array = NDArray[np.float64]

__all__ = [
    "MarkedPoint",
    "ParetoSeries",
    "RobustnessSeries",
    "figure_png",
    "plot_pareto",
    "plot_robustness",
]

#: Markers of the marked points, per group (the paper's MPC rows, then LQ rows).
MARKERS: tuple[str, ...] = ("*", "P", "X", "D")


def _array(name: str, values: ArrayLike) -> Array:
    arr = np.asarray(values, dtype=float).reshape(-1)
    return arr


@dataclass(frozen=True, eq=False)
class ParetoSeries:
    """The runs of one controller family.

    Attributes:
        label: legend text (``"MPC"``).
        x, y: peak torque [N m] and settling time [s] of each run.
        front: indices into ``x``/``y`` of the Pareto front, by increasing ``x``.
    """

    label: str
    x: Array
    y: Array
    front: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    def __post_init__(self) -> None:
        x, y = _array("x", self.x), _array("y", self.y)
        if x.shape != y.shape:
            raise ParameterError(f"{self.label} y", y.size, f"as many values as x ({x.size})")
        front = np.asarray(self.front, dtype=np.intp).reshape(-1)
        if front.size and (front.min() < 0 or front.max() >= x.size):
            raise ParameterError(f"{self.label} front", front.tolist(), f"indices < {x.size}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "front", front)


@dataclass(frozen=True)
class MarkedPoint:
    """A point to mark (a row of the paper's tables).

    Attributes:
        label: its annotation (``"w0 = 3.5"``); group: its legend entry
            (``"paper, Table 1 (MPC)"``); x, y: as in :class:`ParetoSeries`.
    """

    label: str
    group: str
    x: float
    y: float


@dataclass(frozen=True, eq=False)
class RobustnessSeries:
    """One controller's metrics along a plant parameter.

    Attributes:
        label: legend text; x: the parameter's values (increasing);
        settling, overshoot, steady_state_error: one value per ``x``
        ([s], [rad], [rad]; NaN for a failed run, ``inf`` for never settled).
    """

    label: str
    x: Array
    settling: Array
    overshoot: Array
    steady_state_error: Array

    def __post_init__(self) -> None:
        x = _array("x", self.x)
        object.__setattr__(self, "x", x)
        for name in ("settling", "overshoot", "steady_state_error"):
            arr = _array(name, getattr(self, name))
            if arr.shape != x.shape:
                raise ParameterError(f"{self.label} {name}", arr.size, f"{x.size} values")
            object.__setattr__(self, name, arr)


def _front_staircase(x: Array, y: Array, xmax: float) -> tuple[Array, Array]:
    """The front as a step function: after each front point, the best y reached so far,
    up to ``xmax`` (the family's largest peak torque)."""
    xs = np.repeat(x, 2)[1:]
    ys = np.repeat(y, 2)[:-1]
    return np.append(xs, xmax), np.append(ys, y[-1])


#: Candidate offsets [points] of a marked point's annotation, tried in order.
_OFFSETS: tuple[tuple[float, float, str], ...] = (
    (6, 5, "left"), (6, -12, "left"), (-6, 5, "right"), (-6, -12, "right"),
    (8, 16, "left"), (-8, 16, "right"), (8, -24, "left"), (-8, -24, "right"),
    (14, -4, "left"), (-14, -4, "right"), (10, 28, "left"), (-10, 28, "right"),
    (10, -36, "left"), (-10, -36, "right"),
)  # fmt: skip


def _place_annotations(
    ax, marks: Sequence[MarkedPoint], dpi: float, points: Array | None = None
) -> None:
    """Annotate each mark where its text overlaps no mark, no data point of ``points``
    (``(n, 2)`` data coordinates) and no text placed before.

    The boxes are estimated in display units from the font size (no draw
    needed): about 0.6 em per character, 1.2 em per line.
    """
    size = 7.0 * dpi / 72.0  # x-small type [px]
    to_px = ax.transData.transform
    centres = to_px(np.array([[p.x, p.y] for p in marks])) if marks else np.zeros((0, 2))
    taken: list[tuple[float, float, float, float]] = [
        (cx - 6, cy - 6, cx + 6, cy + 6) for cx, cy in centres
    ]
    if points is not None and len(points):
        data = to_px(points[np.all(np.isfinite(points), axis=1)])
        taken += [(px - 2, py - 2, px + 2, py + 2) for px, py in data]
    for p, (cx, cy) in zip(marks, centres, strict=True):
        width, height = 0.62 * size * len(p.label), 1.2 * size
        choice = _OFFSETS[0]
        for dx, dy, ha in _OFFSETS:
            x0 = cx + dx * dpi / 72.0 - (width if ha == "right" else 0.0)
            y0 = cy + dy * dpi / 72.0
            box = (x0, y0, x0 + width, y0 + height)
            own = (cx - 6, cy - 6, cx + 6, cy + 6)
            if not any(_overlap(box, other) for other in taken if other != own):
                choice = (dx, dy, ha)
                taken.append(box)
                break
        else:  # no free place: the first candidate, overlapping
            dx, dy, ha = choice
            x0 = cx + dx * dpi / 72.0 - (width if ha == "right" else 0.0)
            taken.append((x0, cy + dy * dpi / 72.0, x0 + width, cy + dy * dpi / 72.0 + height))
        dx, dy, ha = choice
        far = abs(dy) > 12 or abs(dx) > 8  # a leader line says which mark a far label names
        ax.annotate(p.label, (p.x, p.y), textcoords="offset points", xytext=(dx, dy),
                    ha=ha, fontsize="x-small", zorder=6,
                    arrowprops={"arrowstyle": "-", "color": "0.45", "linewidth": 0.6,
                                "shrinkA": 0, "shrinkB": 5} if far else None,
                    bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none",
                          "alpha": 0.8})  # fmt: skip


def _overlap(a: tuple, b: tuple) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def plot_pareto(
    series: Sequence[ParetoSeries],
    marks: Sequence[MarkedPoint] = (),
    *,
    budget: float | None = None,
    title: str = "Settling time against peak torque",
) -> Figure:
    """Every run of every family, its Pareto front, the marked points and the budget.

    Artists, for tests: per family ``k``, a scatter of its finite points
    (``ax.collections``, label ``"<label> runs"``) and a line through its front
    points (``ax.lines``, label ``"<label> front"``, data = the front's points
    in order); a front of two points or more also has its staircase, a second
    line without label, from its first point to the family's largest peak torque.
    Marked points are annotated where the text overlaps no other mark or text.
    """
    if not series:
        raise ParameterError("series", 0, "at least one controller family")
    layout = Layout(rows=1, width=8.0, panel_height=4.6, left=0.8, bottom=0.6, panel_titles=0.1)
    fig, ((ax,),) = layout.figure(title, sharex=False)
    finite = [np.isfinite(s.x) & np.isfinite(s.y) for s in series]
    for k, (s, ok) in enumerate(zip(series, finite, strict=True)):
        color = COLORS[k % len(COLORS)]
        ax.scatter(s.x[ok], s.y[ok], s=10, color=color, alpha=0.35, label=f"{s.label} runs",
                   linewidths=0)  # fmt: skip
        if s.front.size:
            fx, fy = s.x[s.front], s.y[s.front]
            ax.plot(fx, fy, "o", color=color, markersize=4, label=f"{s.label} front")
            if s.front.size >= 2:
                sx, sy = _front_staircase(fx, fy, float(np.max(s.x[ok])))
                ax.plot(sx, sy, color=color, linewidth=1.5,
                        linestyle=LINESTYLES[k % len(LINESTYLES)])  # fmt: skip
    groups = list(dict.fromkeys(p.group for p in marks))
    for g, group in enumerate(groups):
        points = [p for p in marks if p.group == group]
        ax.scatter(
            [p.x for p in points], [p.y for p in points], marker=MARKERS[g % len(MARKERS)],
            s=90, facecolor="none" if g else "gold", edgecolor="black", linewidth=1.0,
            zorder=5, label=group,
        )  # fmt: skip
    if budget is not None:
        ax.axvline(budget, color="0.4", linestyle="--", linewidth=1.0,
                   label=f"budget {budget:g} N m")  # fmt: skip
    ax.set_xlabel("peak |\u03c4| over both joints [N m]")
    ax.set_ylabel("settling time, slowest joint [s]")
    ax.grid(True, alpha=0.3)
    ax.autoscale_view()
    everything = [np.column_stack([s.x, s.y]) for s in series]
    _place_annotations(ax, marks, fig.dpi, np.vstack(everything) if everything else None)
    ax.legend(loc="upper right", fontsize="small")
    return fig


#: Markers of the robustness lines, per series.
LINE_MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v", "P", "X", "*")


def plot_robustness(
    series: Sequence[RobustnessSeries],
    *,
    parameter: str,
    nominal: float | None = None,
    title: str = "Robustness to the plant",
    unit: str = "",
) -> Figure:
    """Settling time, overshoot and steady-state error against ``parameter``.

    ``parameter`` is the x axis' label, its unit included (``"payload [kg]
    (plant.payload)"``), ``unit`` the nominal value's.

    Artists, for tests: panel ``i`` (settling, overshoot,
    steady-state error) holds one line per series, labelled with the series'
    label, whose data are the series' ``x`` and that metric (points not finite
    are left out); runs that never settle are crosses along the top of the
    settling panel (label ``"<label>: never settles"``). Series are drawn with
    their own colour, marker and dash pattern, each narrower than the one
    before, so that curves that coincide (laws with the same stiffness leave the
    same steady-state error) all stay visible.
    """
    if not series:
        raise ParameterError("series", 0, "at least one controller")
    labels = [s.label for s in series]
    entries = [*labels, *(f"{s}: never settles" for s in labels)]
    nominal_entry = [] if nominal is None else ["nominal"]
    layout = Layout(rows=3, width=7.5, panel_height=2.1, left=0.95,
                    legend_rows=legend_rows([*entries, *nominal_entry], 7.0),
                    panel_titles=0.1)  # fmt: skip
    fig, grid = layout.figure(title)
    axes = [row[0] for row in grid]
    panels = (
        ("settling", "settling time [s]"),
        ("overshoot", "overshoot [rad]"),
        ("steady_state_error", "steady-state error\n|e(T)| [rad]"),
    )
    for ax, (key, ylabel) in zip(axes, panels, strict=True):
        for k, s in enumerate(series):
            y = getattr(s, key)
            ok = np.isfinite(y) & np.isfinite(s.x)
            ax.plot(s.x[ok], y[ok], label=s.label, **_robust_style(k))
        if key == "settling":
            _mark_never_settled(ax, series)
        if nominal is not None:
            ax.axvline(nominal, color="0.4", linestyle=":", linewidth=1.0,
                       label="nominal" if key == "settling" else None)  # fmt: skip
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    positive = [s.steady_state_error[s.steady_state_error > 0] for s in series]
    if all(p.size for p in positive) and max(p.max() for p in positive) > 100 * min(
        p.min() for p in positive
    ):
        axes[2].set_yscale("log")
    nominal_text = (
        f" (dotted: nominal {nominal:g}{' ' + unit if unit else ''})" if nominal is not None else ""
    )
    axes[-1].set_xlabel(f"{parameter}{nominal_text}")
    handles, names = axes_handles(axes[:1])
    layout.legend(fig, handles, names, legend_columns(names, 7.0))
    return fig


def _robust_style(k: int) -> dict:
    return {
        "color": COLORS[k % len(COLORS)],
        "linestyle": LINESTYLES[k % len(LINESTYLES)],
        "marker": LINE_MARKERS[k % len(LINE_MARKERS)],
        "markersize": max(3.0, 6.5 - 1.5 * k),
        "linewidth": max(1.0, 2.6 - 0.6 * k),
        "markerfacecolor": COLORS[k % len(COLORS)] if k == 0 else "none",
    }


def _mark_never_settled(ax, series: Sequence[RobustnessSeries]) -> None:
    """Runs that never settle (``inf``), as crosses along the top of the settling panel."""
    finite = [s.settling[np.isfinite(s.settling)] for s in series]
    values = np.concatenate(finite) if finite else np.zeros(0)
    top = float(values.max()) * 1.08 if values.size else 1.0
    for k, s in enumerate(series):
        never = np.isposinf(s.settling) & np.isfinite(s.x)
        if never.any():
            row = top * (1.0 + 0.025 * k)  # one row of crosses per series, so none hides another
            ax.plot(s.x[never], np.full(int(never.sum()), row), "x", linestyle="none",
                    color=COLORS[k % len(COLORS)], label=f"{s.label}: never settles")  # fmt: skip


def figure_png(fig: Figure, dpi: int = DPI) -> bytes:
    """The figure rendered as PNG bytes (Agg)."""
    return png_bytes(fig, dpi)
