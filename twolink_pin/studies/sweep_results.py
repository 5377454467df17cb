"""The table a sweep makes: one typed row per variant, its CSV form, its Pareto fronts.

Columns of ``results.csv``, in order:

- ``row`` (the grid's row number), ``controller`` (label), ``kind``;
- the grid values, one column per axis (empty where the axis does not apply
  to the row: an MPC tuning on an LQ row);
- every metric of :class:`~twolink_pin.simulation.metrics.StepMetrics` per joint,
  ``<metric>_<j>`` for joints ``j = 1..nv`` (``tau_min_1``, ``settling_time_2``...),
  plus ``final_error_<j> = |e_j(T)|`` [rad], the error left at the end of the
  run (the steady-state error when the run is long enough);
- the row's summary over its joints: ``peak_torque = max_j max_t |tau_j|``
  [N m], ``settling_time = max_j t_j`` [s], ``overshoot = max_j`` [rad],
  ``steady_state_error = max_j |e_j(T)|`` [rad];
- ``status`` and ``reason``.

``status`` is ``ok`` (the run reached its end), ``diverged`` (the closed loop
left the simulator's bounds: :class:`~twolink_pin.exceptions.SimulationDiverged`),
``invalid`` (the variant's values were refused, e.g. ``zeta <= sqrt(2)/2`` for
the MPC) or ``failed`` (any other error; ``reason`` names it). A settling time
of a run that never settles is ``inf``; a metric that does not exist (a failed
row, no torque limit for ``peak_torque_fraction``) is empty. Floats are
written with ``repr`` (shortest round-trip form), so a table read back and
written again is byte-identical.
"""

from __future__ import annotations

import csv
import functools
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ParameterError
from .grid import Grid, GridRow, Value
from .pareto import pareto_front

#: Metrics recorded per joint, in column order.
JOINT_METRICS: tuple[str, ...] = (
    "tau_min",
    "tau_max",
    "settling_time",
    "overshoot",
    "overshoot_pct_of_step",
    "max_error",
    "rms_error",
    "iae",
    "ise",
    "effort",
    "work",
    "peak_torque_fraction",
    "final_error",
)
#: The row's summary over its joints.
ROW_METRICS: tuple[str, ...] = ("peak_torque", "settling_time", "overshoot", "steady_state_error")
#: Row statuses.
STATUSES: tuple[str, ...] = ("ok", "diverged", "invalid", "failed")


def metric_columns(nv: int) -> tuple[str, ...]:
    """The metric columns for a robot with ``nv`` joints."""
    per_joint = tuple(f"{m}_{j}" for m in JOINT_METRICS for j in range(1, nv + 1))
    return per_joint + ROW_METRICS


def row_metrics(metrics, final_error: Sequence[float]) -> dict[str, float]:
    """The metric columns of one run from its ``StepMetrics`` and ``|e(T)|`` per joint.

    ``None`` becomes ``inf`` for a settling time (never settled) and NaN otherwise.
    """
    out: dict[str, float] = {}
    for name in JOINT_METRICS:
        values = final_error if name == "final_error" else getattr(metrics, name)
        for j, v in enumerate(values, start=1):
            if v is None:
                v = math.inf if name == "settling_time" else math.nan
            out[f"{name}_{j}"] = float(v)
    nv = len(final_error)
    peaks = [max(abs(out[f"tau_min_{j}"]), abs(out[f"tau_max_{j}"])) for j in range(1, nv + 1)]
    out["peak_torque"] = max(peaks)
    out["settling_time"] = max(out[f"settling_time_{j}"] for j in range(1, nv + 1))
    out["overshoot"] = max(out[f"overshoot_{j}"] for j in range(1, nv + 1))
    out["steady_state_error"] = max(abs(float(e)) for e in final_error)
    return out


@dataclass(frozen=True)
class SweepRow:
    """One row of a sweep.

    Attributes:
        id: the grid's row number.
        controller: label of the controller; kind: its kind (``mpc``, ``lq``...).
        values: ``(path, value)`` of the axes that apply to the row.
        metrics: ``(column, value)`` for every metric column (NaN when absent).
        status: one of :data:`STATUSES`; reason: why, when not ``ok``.
    """

    id: int
    controller: str
    kind: str
    values: tuple[tuple[str, Value], ...]
    metrics: tuple[tuple[str, float], ...]
    status: str = "ok"
    reason: str = ""

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ParameterError("status", self.status, f"one of {', '.join(STATUSES)}")

    def __getitem__(self, name: str) -> Value | float | str | None:
        """A column by name: ``row["peak_torque"]``, ``row["controllers.mpc.w0"]``."""
        if name == "row":
            return self.id
        if name in ("controller", "kind", "status", "reason"):
            return getattr(self, name)
        return self._columns.get(name)

    @functools.cached_property
    def _columns(self) -> dict[str, Value | float]:
        """The metrics, then the values, by name (the first of a name wins), made once."""
        out: dict[str, Value | float] = {}
        for key, value in (*self.metrics, *self.values):
            out.setdefault(key, value)
        return out

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_columns", None)  # made again where it is read
        return state

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def failed_row(row: GridRow, kind: str, columns: Sequence[str], status: str, reason: str):
    """A row without metrics (every metric NaN)."""
    reason = " ".join(str(reason).split())
    return SweepRow(
        row.id, row.controller, kind, row.values, tuple((c, math.nan) for c in columns),
        status, reason,
    )  # fmt: skip


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return repr(value)
    return str(value)


@dataclass(frozen=True)
class SweepResult:
    """The rows of a sweep, sorted by row id.

    Attributes:
        grid: the grid that made them.
        axes: the grid's paths (the value columns).
        metric_names: the metric columns.
        rows: one :class:`SweepRow` per grid row, by id.
        computed: rows run by this call; reused: rows read back (``resume``).
        elapsed: wall time of this call [s].
    """

    grid: Grid
    axes: tuple[str, ...]
    metric_names: tuple[str, ...]
    rows: tuple[SweepRow, ...]
    computed: int = 0
    reused: int = 0
    elapsed: float = 0.0
    extra: Mapping[str, object] = field(default_factory=dict, compare=False)

    @property
    def columns(self) -> tuple[str, ...]:
        """Every column of ``results.csv``, in order."""
        return ("row", "controller", "kind", *self.axes, *self.metric_names, "status", "reason")

    def __len__(self) -> int:
        return len(self.rows)

    def csv_header(self) -> str:
        return format_csv_rows([self.columns])

    def csv_lines(self, rows: Sequence[SweepRow] | None = None) -> str:
        """The CSV lines of ``rows`` (default: all), without the header."""
        return format_csv_rows([self.cells(r) for r in (self.rows if rows is None else rows)])

    def csv_row_lines(self, rows: Sequence[SweepRow]) -> list[str]:
        """Each row's line of :meth:`csv_lines` (``"".join`` of them is its text)."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        lines = []
        for row in rows:
            writer.writerow(self.cells(row))
            lines.append(buffer.getvalue())
            buffer.seek(0)
            buffer.truncate()
        return lines

    def cells(self, row: SweepRow) -> list[str]:
        values = dict(row.values)
        names = self.metric_names
        if len(row.metrics) == len(names) and all(
            key == name for (key, _), name in zip(row.metrics, names)
        ):  # the usual case: the row holds the columns, in order
            metric_cells = [_cell(value) for _, value in row.metrics]
        else:
            metrics = dict(row.metrics)
            metric_cells = [_cell(metrics.get(m)) for m in names]
        return [
            str(row.id), row.controller, row.kind,
            *(_cell(values.get(a)) for a in self.axes),
            *metric_cells,
            row.status, row.reason,
        ]  # fmt: skip

    def to_csv(self, path=None) -> str:
        """The table as CSV text (what ``results.csv`` holds); also written to ``path`` if given."""
        text = self.csv_header() + self.csv_lines()
        if path is not None:
            from pathlib import Path

            from ..outputs import write_outputs

            write_outputs({Path(path): text.encode()})
        return text

    def column(self, name: str, rows: Sequence[SweepRow] | None = None) -> NDArray[np.float64]:
        """One numeric column as floats (NaN where empty)."""
        out = []
        for r in self.rows if rows is None else rows:
            v = r[name]
            out.append(math.nan if v is None or isinstance(v, str) else float(v))
        return np.asarray(out, dtype=float)

    def where(self, **conditions) -> tuple[SweepRow, ...]:
        """The rows whose columns equal the given values (``where(controller="MPC")``)."""
        return tuple(r for r in self.rows if all(r[k] == v for k, v in conditions.items()))

    def status_counts(self) -> dict[str, int]:
        counts = {s: 0 for s in STATUSES}
        for r in self.rows:
            counts[r.status] += 1
        return counts

    def pareto(
        self, x: str = "peak_torque", y: str = "settling_time", by: str | None = "controller"
    ) -> dict[str, tuple[SweepRow, ...]]:
        """The Pareto front of ``ok`` rows minimizing ``x`` and ``y``, per value of ``by``.

        Returns:
            ``{group: rows on the front, by increasing x}`` (one group ``""`` when
            ``by`` is ``None``), groups in the order they first appear.
        """
        groups: dict[str, list[SweepRow]] = {}
        for r in self.rows:
            if r.ok:
                groups.setdefault("" if by is None else str(r[by]), []).append(r)
        fronts = {}
        for key, rows in groups.items():
            idx = pareto_front(self.column(x, rows), self.column(y, rows))
            fronts[key] = tuple(rows[i] for i in idx)
        return fronts


def format_csv_rows(rows: Sequence[Sequence[str]]) -> str:
    """CSV text (``\\n`` line ends, minimal quoting)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerows(rows)
    return buffer.getvalue()
