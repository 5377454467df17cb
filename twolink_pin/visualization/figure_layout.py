"""What every figure of a report shares: palette, labels, the time window, a fixed layout.

- :data:`COLORS`, :data:`LINESTYLES`: run ``k`` of a figure is drawn in
  ``COLORS[k]`` with ``LINESTYLES[k]``. The colours are Okabe and Ito's
  colour-blind-safe set (M. Okabe, K. Ito, *Color Universal Design*, 2008) in
  an order where neighbours differ in lightness as well as hue, and each run's
  line style differs from the three before it, so that every series stays
  distinct in grey scale too.
- :func:`display_label`: a run's label as figures and pages show it (``zeta``
  written ``ζ``, ``tau`` written ``τ``, ``<=`` written ``≤``; one spelling
  whatever made the label).
- :func:`format_number`: ``0.00625 -> "1/160"``, ``3.5 -> "3.5"``, as the
  README writes tunings.
- :func:`action_window`: the end [s] of the part of a run where its signals
  still move, so that a time axis can zoom on it beside the whole run.
- :class:`Layout`: a figure's axes placed at fixed margins in inches, with the
  title and one legend above them. Figures use it instead of matplotlib's
  constrained layout, which costs as much as drawing them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "COLORS",
    "LINESTYLES",
    "TARGET_COLOR",
    "Layout",
    "action_window",
    "display_label",
    "format_number",
    "format_value",
    "panel_title",
    "png_bytes",
    "wrap_title",
]

#: Colours of the 1st, 2nd, ... run: blue, vermillion, reddish purple, bluish green,
#: orange, sky blue, black, yellow (Okabe and Ito).
COLORS: tuple[str, ...] = (
    "#0072B2", "#D55E00", "#CC79A7", "#009E73", "#E69F00", "#56B4E9", "#000000", "#F0E442",
)  # fmt: skip
#: Line styles of the 1st, 2nd, ... run: the first full, the second dotted (as in the paper).
LINESTYLES: tuple[str | tuple, ...] = (
    "-", ":", "--", "-.", (0, (5, 1.5, 1, 1.5, 1, 1.5)), (0, (1, 3)), (0, (8, 2)),
    (0, (3, 1, 1, 1)),
)  # fmt: skip
#: The target's marker face (with a black edge).
TARGET_COLOR: str = "#F0E442"
#: The settling band's line in error panels.
BAND_COLOR: str = "0.35"

#: A signal still moves while it is farther than this fraction of its figure's range
#: from its final value.
ACTIVITY_FRACTION: float = 0.02
#: The zoomed window is used when it is at most this fraction of the run.
ZOOM_FRACTION: float = 0.6

_WORDS = ((re.compile(r"\bzeta\b"), "\u03b6"), (re.compile(r"\btau\b"), "\u03c4"),
          (re.compile(r"<="), "\u2264"), (re.compile(r">="), "\u2265"))  # fmt: skip


def display_label(label: str) -> str:
    """``"PID (w0 = 2.092, zeta = 0.9)"`` -> ``"PID (w0 = 2.092, ζ = 0.9)"`` (figures, pages)."""
    for pattern, text in _WORDS:
        label = pattern.sub(text, label)
    return label


def format_number(value: float) -> str:
    """A value as the README writes it: ``1/160`` for ``0.00625``, else ``%g``."""
    if isinstance(value, (int, float)) and math.isfinite(value) and 0 < abs(value) < 1:
        inverse = 1.0 / abs(value)
        n = round(inverse)
        if n >= 2 and abs(inverse - n) <= 1e-9 * inverse:
            return f"{'-' if value < 0 else ''}1/{n}"
    return f"{value:g}"


#: Values written as fractions where the README writes them so (``R = 1/160``).
FRACTION_KEYS: frozenset[str] = frozenset({"R"})


def format_value(path: str, value: float) -> str:
    """``("controllers.LQ.R", 0.00625) -> "1/160"``; any other value as ``%g``."""
    if path.rpartition(".")[2].split("[")[0] in FRACTION_KEYS:
        return format_number(value)
    return f"{value:g}"


def _nice_ceil(x: float) -> float:
    """The smallest of 1, 1.5, 2, 2.5, 3, 4, 5, 6, 8 times a power of 10 that is >= ``x``."""
    if x <= 0:
        return 0.0
    power = 10.0 ** math.floor(math.log10(x))
    for step in (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0):
        if step * power >= x * (1 - 1e-12):
            return step * power
    return 10.0 * power  # pragma: no cover - the loop ends at 10


def action_window(t: Sequence[np.ndarray], values: Sequence[np.ndarray]) -> float | None:
    """Where the action ends [s], or ``None`` when it fills the run.

    For every run (``t[i]``, ``values[i]`` of shape ``(n, m)``), the last time a
    column is farther from its final value than :data:`ACTIVITY_FRACTION` of
    that column's range over all runs; the window is the latest of these,
    plus 20 %, rounded up to a round number. ``None`` when the window would
    cover more than :data:`ZOOM_FRACTION` of the longest run (a moving
    reference, noise), or when no value is finite.
    """
    finite = [np.where(np.isfinite(v), v, np.nan) for v in values]
    if not finite or not any(np.isfinite(v).any() for v in finite):
        return None
    stacked = np.concatenate([v.reshape(len(v), -1) for v in finite if v.size])
    with np.errstate(all="ignore"):
        span = np.nanmax(stacked, axis=0) - np.nanmin(stacked, axis=0)
    end = max(float(ti[-1]) for ti in t if len(ti))
    last = 0.0
    for ti, v in zip(t, finite, strict=True):
        v = v.reshape(len(v), -1)
        if len(ti) == 0 or not np.isfinite(v).any():
            continue
        if not np.isfinite(v[-1]).all():  # a run that diverged: its action is all of it
            return None
        with np.errstate(invalid="ignore"):
            moving = np.abs(v - v[-1]) > ACTIVITY_FRACTION * np.where(span > 0, span, np.inf)
        rows = np.flatnonzero(moving.any(axis=1))
        if rows.size:
            last = max(last, float(ti[min(rows[-1] + 1, len(ti) - 1)]))
    window = _nice_ceil(1.2 * last) if last > 0 else _nice_ceil(0.1 * end)
    return window if 0 < window <= ZOOM_FRACTION * end else None


def wrap_title(first: str, labels: Sequence[str], width: int = 100) -> str:
    """``first``, then the runs joined by `` vs ``, wrapped at ``width`` characters."""
    lines, line = [first], ""
    for k, label in enumerate(labels):
        piece = label if k == 0 else f" vs {label}"
        if line and len(line) + len(piece) > width:
            lines.append(line + " vs")
            piece = label
        line += piece
    if line:
        lines.append(line)
    return "\n".join(lines)


@dataclass(frozen=True)
class Layout:
    """Axes in a grid at fixed margins [inches], the title and a legend above them.

    Attributes:
        rows, cols: the grid; width_ratios: one per column; panel_height,
        width: sizes [in]; wspace: gap between columns [in]; title_lines,
        legend_rows: lines reserved above the grid for the title and the legend.
    """

    rows: int
    cols: int = 1
    width: float = 8.0
    panel_height: float = 2.2
    width_ratios: tuple[float, ...] = (1.0,)
    wspace: float = 0.25
    title_lines: int = 1
    legend_rows: int = 0
    left: float = 0.85
    right: float = 0.2
    bottom: float = 0.55
    hspace: float = 0.35
    line: float = 0.24  #: height of one line of the title or the legend [in]

    panel_titles: float = 0.25  #: room for the panels' own titles [in]

    @property
    def top(self) -> float:
        legend = self.line * self.legend_rows + 0.12 * (self.legend_rows > 0)
        return 0.12 + self.line * self.title_lines + legend + self.panel_titles

    @property
    def height(self) -> float:
        panels = self.rows * self.panel_height + (self.rows - 1) * self.hspace
        return self.top + self.bottom + panels

    def figure(self, title: str, *, sharex: str | bool = "col", sharey: str | bool = False):
        """A :class:`~matplotlib.figure.Figure` and its axes as ``axes[row][col]``."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(self.width, self.height))
        w, h = self.width, self.height
        grid = fig.subplots(
            self.rows, self.cols, sharex=sharex, sharey=sharey, squeeze=False,
            gridspec_kw={"width_ratios": list(self.width_ratios)},
        )  # fmt: skip
        usable = self.width - self.left - self.right - (self.cols - 1) * self.wspace
        mean_panel = usable / self.cols
        fig.subplots_adjust(
            left=self.left / w, right=1 - self.right / w, bottom=self.bottom / h,
            top=1 - self.top / h, hspace=self.hspace / self.panel_height,
            wspace=self.wspace / mean_panel,
        )  # fmt: skip
        fig.suptitle(title, y=1 - 0.08 / h, va="top", fontsize="medium")
        return fig, [list(row) for row in grid]

    def legend(self, fig: Figure, handles: list, labels: list[str], ncols: int) -> None:
        """One legend for the figure, centred between the title and the axes."""
        if not handles:
            return
        y = 1 - (0.12 + self.line * self.title_lines) / self.height
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, y), ncols=ncols,
                   fontsize="small", frameon=False, handlelength=3.0)  # fmt: skip


#: zlib level of the PNGs: 3 writes them in about half the time of the default 6, for
#: files about 10 % larger.
PNG_COMPRESS_LEVEL: int = 3


def png_bytes(fig: Figure, dpi: float) -> bytes:
    """``fig`` rendered by Agg as PNG bytes (no ``bbox_inches="tight"``: the margins are set).

    The pixels are Agg's, as ``savefig(format="png")`` writes them, with the same
    ``Software`` text and resolution; where every pixel is opaque (a figure's white
    background) the file holds them as RGB, without the alpha channel: a quarter
    less for zlib to compress, the same image.
    """
    import io

    import matplotlib
    from PIL import Image, PngImagePlugin

    raw = io.BytesIO()
    fig.savefig(raw, format="rgba", dpi=dpi)
    width = int(fig.get_figwidth() * dpi)
    data = raw.getbuffer()
    height = len(data) // (4 * width)
    image = Image.frombuffer("RGBA", (width, height), data, "raw", "RGBA", 0, 1)
    if image.getextrema()[3][0] == 255:
        image = image.convert("RGB")
    info = PngImagePlugin.PngInfo()
    info.add_text(
        "Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    )
    buffer = io.BytesIO()
    image.save(buffer, format="png", dpi=(dpi, dpi), pnginfo=info,
               compress_level=PNG_COMPRESS_LEVEL)  # fmt: skip
    return buffer.getvalue()


def panel_title(ax, text: str) -> None:
    """``text`` above the panel's top-left corner.

    Placed as an annotation: an axes title would make every draw measure the
    axis' tick labels to place it, a fifth of a figure's drawing time.
    """
    ax.annotate(text, (0.0, 1.0), xycoords="axes fraction", xytext=(0, 4),
                textcoords="offset points", ha="left", va="bottom", fontsize="small")  # fmt: skip


def legend_columns(labels: Sequence[str], width: float) -> int:
    """How many legend columns of these labels fit in ``width`` inches (at least 1)."""
    longest = max((len(label) for label in labels), default=1)
    per_entry = 0.6 + 0.075 * longest  # handle and text of "small" type [in]
    return max(1, min(len(labels), int(width // per_entry)))


def legend_rows(labels: Sequence[str], width: float) -> int:
    """Rows of the legend of :func:`legend_columns`."""
    return -(-len(labels) // legend_columns(labels, width)) if labels else 0


def axes_handles(axes: Sequence[Axes]) -> tuple[list, list[str]]:
    """The labelled artists of ``axes``, each label once, in order."""
    handles, labels = [], []
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    return handles, labels
