"""A sweep's output folder: the manifest, the rows appended as chunks finish, resume.

Files: ``sweep.json`` (the manifest: scenario, grid, chunk size, columns and
the sweep's identity, :func:`sweep_identity`), then ``results.csv``, to which
each finished chunk is appended in one ``write`` and ``fsync``'d, so an
interrupted sweep keeps every chunk it finished. At the end ``results.csv`` is
rewritten sorted by row id (atomically), and ``summary.json`` written. On
resume the rows already there are read back (:func:`parse_row`); a chunk found
incomplete (a write cut by a crash) is dropped and run again.

The rows of a sweep are held in memory until the end: :func:`check_sweep_rows`
refuses a table estimated above :data:`MAX_SWEEP_BYTES` before any row is made.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import OutputPathError, ParameterError
from ..limits import format_bytes
from .grid import Grid, GridRow
from .sweep_results import SweepResult, SweepRow

#: Files of a sweep's output folder.
RESULTS_CSV, MANIFEST, SUMMARY = "results.csv", "sweep.json", "summary.json"
#: The figures a sweep may write beside them (:func:`~.sweep_report.render_figures`).
FIGURES: tuple[str, ...] = ("pareto.png", "robustness.png")
#: Every file a sweep may write in its folder.
OUTPUT_FILES: tuple[str, ...] = (MANIFEST, RESULTS_CSV, SUMMARY, *FIGURES)
#: Version of the manifest format.
FORMAT = 1
#: Bytes of one sweep row in memory, ``a + b m`` for ``m`` metric columns: its grid
#: row, its typed row and its share of the final ``results.csv`` text. Measured with
#: ``tracemalloc`` on the rows alone: 2.0 kB (17 columns, 1 joint), 3.2 kB (30, 2
#: joints), 8.9 kB (95, 7 joints), i.e. 540 + 88 m; rounded up for the CSV text.
SWEEP_ROW_BYTES: tuple[int, int] = (800, 110)
#: Largest table of sweep rows held in memory [bytes].
MAX_SWEEP_BYTES: int = 8 * 10**9
#: Statuses a row of ``results.csv`` may have.
STATUSES: tuple[str, ...] = ("ok", "diverged", "invalid", "failed")


def check_sweep_rows(rows: int, metrics: int, *, name: str = "--param") -> int:
    """Refuse a sweep whose table of rows would need more than :data:`MAX_SWEEP_BYTES`.

    Every row of a sweep is held in memory (:data:`SWEEP_ROW_BYTES` each, ``metrics``
    metric columns). Returns the estimate [bytes].

    Raises:
        ParameterError: named ``name``, with the most rows that fit.
    """
    a, b = SWEEP_ROW_BYTES
    per_row = a + b * int(metrics)
    need = int(rows) * per_row
    if need <= MAX_SWEEP_BYTES:
        return need
    raise ParameterError(
        name,
        f"{rows} rows",
        f"at most {format_bytes(MAX_SWEEP_BYTES)} of rows in memory: {rows} rows of "
        f"{metrics} metric columns need ~{format_bytes(need)}; at most "
        f"{MAX_SWEEP_BYTES // per_row} rows (a coarser grid, or several sweeps)",
    )


def sweep_identity(scenario: Any, grid: Grid, chunk: int, columns: Sequence[str]) -> str:
    """SHA-256 of what fixes a sweep's rows: the scenario, the grid, the chunking, the columns."""
    doc = {
        "format": FORMAT,
        "scenario": scenario.to_dict(),
        "grid": grid.to_dict(),
        "chunk_rows": chunk,
        "columns": list(columns),
    }
    text = json.dumps(doc, sort_keys=True, default=str, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def scenario_inputs(scenario: Any) -> tuple[Path, ...]:
    """The files a sweep of ``scenario`` reads: the scenario file and the URDFs it names."""
    paths = [scenario.source, scenario.robot.urdf, scenario.plant.urdf]
    return tuple(Path(p) for p in paths if p is not None)


class Store:
    """``sweep.json`` and ``results.csv`` of one output folder."""

    def __init__(
        self,
        folder: Path,
        identity: str,
        template: SweepResult,
        chunk: int,
        inputs: Sequence[Path] = (),
    ) -> None:
        self.folder = folder
        self.identity = identity
        self.template = template
        self.chunk = chunk
        self.results = folder / RESULTS_CSV
        self.manifest = folder / MANIFEST
        self._lines: dict[int, str] = {}  # each appended row's line, by row id
        #: The sweep's input files (its scenario, the URDFs it names): no output may be one.
        self.inputs = tuple(Path(p) for p in inputs)

    def open(
        self,
        scenario: Any,
        grid: Grid,
        *,
        resume: bool,
        force: bool,
        kinds: Mapping[str, str],
        rows: Sequence[GridRow],
        chunks: Sequence[tuple[GridRow, ...]],
    ) -> dict[int, SweepRow]:
        """Check the folder, and return the rows already done (``resume``).

        Raises:
            OutputPathError: one of the files it writes is one of its inputs
                (even with ``force``: the input would be destroyed) or is not a
                regular file (:meth:`check_outputs`); the folder holds another
                sweep's files, or a ``sweep.json`` that is no sweep's manifest
                (without ``force``), or this sweep's files without ``resume``.
        """
        from ..outputs import prepare_output_dir, write_outputs

        prepare_output_dir(self.folder)
        self.check_outputs()
        held = self.manifest.exists() or self.results.exists()
        manifest, problem = self._manifest() if self.manifest.exists() else (None, None)
        same = isinstance(manifest, dict) and manifest.get("identity") == self.identity
        if held and not force:
            if problem is not None:
                raise OutputPathError(
                    self.manifest,
                    f"--out holds a {MANIFEST} that is not a sweep's manifest ({problem}): "
                    "use another folder, or --force to replace it",
                )
            if not self.manifest.exists():
                raise OutputPathError(
                    self.folder,
                    f"--out holds a {RESULTS_CSV} without the {MANIFEST} that says which sweep "
                    "made it: use another folder, or --force to replace it",
                )
            if not same:
                raise OutputPathError(
                    self.folder,
                    "--out holds another sweep's results (its scenario or grid differ): "
                    "use another folder, or --force to replace them",
                )
            if not resume:
                raise OutputPathError(
                    self.folder,
                    "--out holds this sweep's results: --resume to finish it, or --force to "
                    "start again",
                )
        if held and same and resume and not force:
            return self._read_done(kinds, rows, chunks)
        doc = {
            "format": FORMAT,
            "identity": self.identity,
            "source": str(scenario.source) if scenario.source else None,
            "rows": len(rows),
            "chunk_rows": self.chunk,
            "grid": grid.to_dict(),
            "columns": list(self.template.columns),
            "scenario": scenario.to_dict(),
        }
        manifest = json.dumps(doc, indent=2, default=str).encode() + b"\n"
        header = self.template.csv_header().encode()
        write_outputs({self.manifest: manifest, self.results: header}, inputs=self.inputs)
        return {}

    def check_outputs(self) -> None:
        """Check every file the sweep may write in its folder, before any row runs.

        Each must be a regular file or absent, and none of the sweep's inputs,
        whatever ``force`` and ``resume`` say: ``--force`` replaces another sweep's
        results, never the scenario or a URDF that this sweep reads.

        Raises:
            OutputPathError: naming the file (and the input it would destroy).
        """
        from ..outputs import check_output_path

        for name in OUTPUT_FILES:
            check_output_path(self.folder / name, suffixes=(), inputs=self.inputs)

    def _manifest(self) -> tuple[Any, str | None]:
        """``sweep.json`` read back, or ``(None, what is wrong with it)``."""
        try:
            text = self.manifest.read_bytes().decode("utf-8")
        except OSError as error:
            return None, f"it cannot be read: {error.strerror or error}"
        except UnicodeDecodeError:
            return None, "it is not UTF-8 text"
        try:
            doc = json.loads(text)
        except ValueError as error:
            return None, f"it is not valid JSON: {error}"
        if not isinstance(doc, dict) or "identity" not in doc:
            return None, "it has no sweep identity"
        return doc, None

    def _read_done(self, kinds, rows: Sequence[GridRow], chunks) -> dict[int, SweepRow]:
        """Complete chunks already in ``results.csv``; the file is rewritten without the rest."""
        import csv

        from ..outputs import write_outputs

        try:
            data = self.results.read_bytes()
        except FileNotFoundError:
            data = b""
        # Bytes that are not UTF-8 (a tampered or foreign file) make their line no row:
        # it is dropped and its chunk run again, like any line that does not parse.
        lines = [_text_line(line) for line in data.splitlines(keepends=True)]
        header = self.template.csv_header()
        columns = self.template.columns
        found: dict[int, SweepRow] = {}
        if lines and lines[0] == header:
            complete = (line for line in lines[1:] if line is not None and line.endswith("\n"))
            for cells in csv.reader(complete):
                row = parse_row(cells, columns, rows, kinds, self.template.metric_names)
                if row is not None and row.id not in found:
                    found[row.id] = row
        done = {}
        for chunk in chunks:
            if all(r.id in found for r in chunk):
                done.update((r.id, found[r.id]) for r in chunk)
        kept = [done[r.id] for r in rows if r.id in done]
        body = (header + self.template.csv_lines(kept)).encode()
        if body != data:
            write_outputs({self.results: body}, inputs=self.inputs)
        return done

    def append(self, rows: Sequence[SweepRow]) -> None:
        """Append finished rows to ``results.csv`` in one ``write``, then ``fsync``.

        Each row's line is kept for :meth:`finish` (the sorted file is made of them)."""
        lines = self.template.csv_row_lines(rows)
        for row, line in zip(rows, lines):
            self._lines[row.id] = line
        data = "".join(lines).encode()
        fd = os.open(self.results, os.O_WRONLY | os.O_APPEND)
        try:
            written = os.write(fd, data)
            while written < len(data):
                written += os.write(fd, data[written:])
            os.fsync(fd)
        finally:
            os.close(fd)

    def finish(self, result: SweepResult) -> None:
        """``results.csv`` sorted by row and ``summary.json``, written together."""
        from ..outputs import write_outputs
        from .sweep_report import summarize

        summary = json.dumps(summarize(result), indent=2, allow_nan=False) + "\n"
        rows = result.rows
        missing = [r for r in rows if r.id not in self._lines]  # read back by a resume
        made = dict(zip((r.id for r in missing), result.csv_row_lines(missing)))
        text = result.csv_header() + "".join(self._lines.get(r.id) or made[r.id] for r in rows)
        write_outputs({self.results: text.encode(), self.folder / SUMMARY:
                       summary.encode()}, inputs=self.inputs)  # fmt: skip


def _text_line(line: bytes) -> str | None:
    """A line of ``results.csv`` as text, or ``None`` when it is not UTF-8."""
    try:
        return line.decode("utf-8")
    except UnicodeDecodeError:
        return None


def parse_row(cells, columns, rows, kinds, metric_names) -> SweepRow | None:
    """A row of ``results.csv`` back as a :class:`SweepRow`, or ``None`` if it is not one."""
    if len(cells) != len(columns):
        return None
    record = dict(zip(columns, cells))
    try:
        index = int(record["row"])
        metrics = tuple((m, float(record[m]) if record[m] else math.nan) for m in metric_names)
    except ValueError:
        return None
    if not 0 <= index < len(rows) or rows[index].controller != record["controller"]:
        return None
    grid_row = rows[index]
    status = record["status"]
    if status not in STATUSES:
        return None
    return SweepRow(index, grid_row.controller, kinds[grid_row.controller], grid_row.values,
                    metrics, status, record["reason"])  # fmt: skip
