"""Pictures of a sweep: the torque/settling-time trade-off and the robustness curves.

- :func:`plot_pareto`: peak ``|tau|`` [N m] against settling time [s] of every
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

import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from .plots import COLORS, DPI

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
    """The front as a step function: after each front point, the best y reached so far."""
    xs = np.repeat(x, 2)[1:]
    ys = np.repeat(y, 2)[:-1]
    return np.append(xs, xmax), np.append(ys, y[-1])


def plot_pareto(
    series: Sequence[ParetoSeries],
    marks: Sequence[MarkedPoint] = (),
    *,
    budget: float | None = None,
    title: str = "Peak torque against settling time",
) -> Figure:
    """Every run of every family, its Pareto front, the marked points and the budget.

    Artists, for tests: per family ``k``, a scatter of its finite points
    (``ax.collections``, label ``"<label> runs"``) and a line through its front
    points (``ax.lines``, label ``"<label> front"``, data = the front's points
    in order, then its staircase as a second line without label).
    """
    from matplotlib.figure import Figure

    if not series:
        raise ParameterError("series", 0, "at least one controller family")
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.subplots()
    finite = [np.isfinite(s.x) & np.isfinite(s.y) for s in series]
    xmax = max([float(np.max(s.x[m])) for s, m in zip(series, finite) if m.any()] + [1.0])
    xmax = max([xmax] + [p.x for p in marks])
    for k, (s, ok) in enumerate(zip(series, finite)):
        color = COLORS[k % len(COLORS)]
        ax.scatter(s.x[ok], s.y[ok], s=10, color=color, alpha=0.35, label=f"{s.label} runs")
        if s.front.size:
            fx, fy = s.x[s.front], s.y[s.front]
            ax.plot(fx, fy, "o", color=color, markersize=4, label=f"{s.label} front")
            sx, sy = _front_staircase(fx, fy, xmax * 1.02)
            ax.plot(sx, sy, "-", color=color, linewidth=1.5)
    groups = list(dict.fromkeys(p.group for p in marks))
    for g, group in enumerate(groups):
        points = [p for p in marks if p.group == group]
        ax.scatter(
            [p.x for p in points], [p.y for p in points], marker=MARKERS[g % len(MARKERS)],
            s=90, facecolor="none" if g else "gold", edgecolor="black", linewidth=1.0,
            zorder=5, label=group,
        )  # fmt: skip
        for p in points:
            ax.annotate(p.label, (p.x, p.y), textcoords="offset points", xytext=(6, 4),
                        fontsize="x-small")  # fmt: skip
    if budget is not None:
        ax.axvline(budget, color="0.4", linestyle="--", linewidth=1.0,
                   label=f"budget {budget:g} N m")  # fmt: skip
    ax.set_xlabel("peak |τ| over both joints [N m]")
    ax.set_ylabel("settling time, slowest joint [s]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    return fig


def plot_robustness(
    series: Sequence[RobustnessSeries],
    *,
    parameter: str,
    nominal: float | None = None,
    title: str = "Robustness to the plant",
) -> Figure:
    """Settling time, overshoot and steady-state error against ``parameter``.

    Artists, for tests: panel ``i`` (settling, overshoot, steady-state error)
    holds one line per series, labelled with the series' label, whose data are
    the series' ``x`` and that metric (points not finite are left out); runs
    that never settle are crosses along the top of the settling panel (label
    ``"<label>: never settles"``).
    """
    from matplotlib.figure import Figure

    if not series:
        raise ParameterError("series", 0, "at least one controller")
    fig = Figure(figsize=(7.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    panels = (
        ("settling", "settling time [s]"),
        ("overshoot", "overshoot [rad]"),
        ("steady_state_error", "steady-state error |e(T)| [rad]"),
    )
    for ax, (key, ylabel) in zip(axes, panels):
        for k, s in enumerate(series):
            y = getattr(s, key)
            ok = np.isfinite(y) & np.isfinite(s.x)
            ax.plot(s.x[ok], y[ok], marker="o", markersize=3, color=COLORS[k % len(COLORS)],
                    label=s.label)  # fmt: skip
        if key == "settling":
            _mark_never_settled(ax, series)
        if nominal is not None:
            ax.axvline(nominal, color="0.4", linestyle=":", linewidth=1.0)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    if key == "steady_state_error" and any(np.any(s.steady_state_error > 0) for s in series):
        positive = [s.steady_state_error[s.steady_state_error > 0] for s in series]
        if all(p.size for p in positive) and max(p.max() for p in positive) > 100 * min(
            p.min() for p in positive
        ):
            axes[2].set_yscale("log")
    axes[0].legend(loc="best", fontsize="small")
    nominal_text = f" (dotted: nominal {nominal:g})" if nominal is not None else ""
    axes[-1].set_xlabel(f"{parameter}{nominal_text}")
    fig.suptitle(title)
    return fig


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
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()
