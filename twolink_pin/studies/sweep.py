"""Sweeps: every variant of a scenario that a grid makes, run in parallel, kept row by row.

``sweep(scenario, grid)`` runs each row of the grid (see
:mod:`twolink_pin.studies.grid`) through the study runner (its plant,
reference and options made by :func:`~twolink_pin.studies.runner.prepare` once
per chunk and set of non-controller values, then one lock-step batch or
:func:`~twolink_pin.studies.runner.run_controller`, without end-effector
recording) and returns a :class:`~twolink_pin.studies.sweep_results.SweepResult`.
It orchestrates four parts: :mod:`~twolink_pin.studies.sweep_variants` (the grid
on the scenario, each value checked once, each row's scenario),
:mod:`~twolink_pin.studies.sweep_evaluation` (a chunk's rows prepared, batched
and run), :mod:`~twolink_pin.studies.sweep_executors` (this process, a pool or
Dask; signals, progress) and :mod:`~twolink_pin.studies.sweep_store` (the output
folder, resume, the bound on the rows held in memory).

**Where rows run.** Rows go in *chunks* of :data:`CHUNK_ROWS` consecutive rows
of one controller (a chunk never depends on the number of jobs, so 1 job,
2 jobs and a Dask cluster compute the same chunks and the same numbers):

- ``jobs=1``: in this process;
- ``jobs=N`` (default: the number of cores): a local
  :class:`concurrent.futures.ProcessPoolExecutor` of ``N`` processes (started
  through a fork server; they ignore SIGINT, which the parent handles);
- ``client=``: a :class:`dask.distributed.Client` or a scheduler address
  (``tcp://HOST:PORT``). Each chunk is one task (``submit(..., pure=False)``);
  Dask retries a task whose worker died. Dask is an optional extra
  (``pip install "twolink-pin[dask]"``); workers need twolink-pin installed
  and the scenario's URDF files at the same paths.

A row whose run diverges, whose values are refused, or that raises, is a row
with its ``status`` and ``reason``; a chunk that fails as a whole in our code
(or whose Dask task failed for good) comes back as failed rows. Nothing ends
the sweep but an interruption.

**Files** (with ``out=DIR``): ``sweep.json`` (the manifest: scenario, grid,
chunk size, columns and their hash, the sweep's identity), then
``results.csv``, to which each finished chunk is appended in one ``write`` and
``fsync``'d, so an interrupted sweep keeps every chunk it finished. At the end
``results.csv`` is rewritten sorted by row id (atomically), and
``summary.json`` written. ``resume=True`` reads the rows already there (a chunk
found incomplete -- a write cut by a crash -- is dropped and run again), runs
only the missing chunks, and ends with the same ``results.csv``, byte for
byte, as an uninterrupted sweep. A folder holding another sweep's files is
refused unless ``force=True``; one holding this sweep's files needs
``resume=True`` (or ``force=True`` to start again).

On SIGINT (Ctrl-C) the parent stops handing out chunks, waits for the chunks
already running, writes them, and re-raises ``KeyboardInterrupt``.

``TWOLINK_SWEEP_ROW_LOG=FILE`` (diagnostics): every process appends the ids of
the rows it computed to ``FILE``, one per line, when it finishes a chunk.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Sequence
from dataclasses import replace as dc_replace
from pathlib import Path
from typing import Any

from ..progress import terminal_steps
from .grid import Grid
from .scenario import Scenario
from .sweep_evaluation import MIN_BATCH_ROWS, ROW_LOG_ENV, ChunkTask, evaluate_chunk
from .sweep_executors import (
    CHUNK_ROWS,
    CONNECT_TIMEOUT,
    SchedulerError,
    check_jobs,
    chunk_rows,
    connect,
    prestart_pool,
    run_dask,
    run_here,
    run_pool,
)
from .sweep_executors import progress as progress_bar
from .sweep_results import SweepResult, SweepRow, metric_columns
from .sweep_store import (
    FORMAT,
    MANIFEST,
    RESULTS_CSV,
    SUMMARY,
    Store,
    check_sweep_rows,
    scenario_inputs,
    sweep_identity,
)
from .sweep_variants import Invalid, as_grid, check_axes, validate_values, variant

#: The steps of a sweep's checks before its first row runs, as its one-line bar names them.
CHECK_STEPS: tuple[str, ...] = (
    "the base scenario",
    "rows and chunks",
    "values",
    "output folder",
    "tasks",
)

#: Rows from which a sweep's checks show their one-line bar on a terminal: they take
#: about 25 us a row (357,000 rows: 9 s on the 2-core machine under load), so from
#: 50,000 rows they take a second or more.
CHECK_BAR_ROWS: int = 50_000


# ------------------------------------------------------------------ the sweep
def sweep(
    scenario: Scenario,
    grid: Grid | Sequence[str] | None = None,
    *,
    jobs: int | None = None,
    client: Any = None,
    out: str | Path | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool | None = None,
    yes: bool = False,
    batch: bool = True,
) -> SweepResult:
    """Run every row of ``grid`` on ``scenario`` (see the module docstring).

    Args:
        scenario: the base scenario; each row runs one of its controllers.
        grid: a :class:`Grid` or ``--param`` texts, merged over the scenario's
            ``[sweep]`` table.
        jobs: local processes (default: the number of cores; 1: this process).
        client: a ``dask.distributed.Client`` or a scheduler address; then
            ``jobs`` is ignored.
        out: folder for ``sweep.json``, ``results.csv`` and ``summary.json``.
        resume: keep the rows already in ``out`` (same sweep) and run the rest.
        force: replace another sweep's files in ``out``.
        progress: show a progress bar on stderr (default: when stderr is a terminal).
        yes: allow more than :data:`~twolink_pin.studies.grid.MAX_ROWS` rows.
        batch: run rows that can share a lock-step batch together (``False``:
            every row through ``simulate``, one at a time).

    Raises:
        ParameterError: a bad grid or ``jobs``.
        OutputPathError: ``out`` cannot be used (another sweep's results, a file
            it writes is one of its inputs even with ``force``...).
        SchedulerError: the Dask scheduler cannot be reached.
        ScenarioError, UrdfError: the base scenario itself does not run.
    """
    started = time.perf_counter()
    from .grid import MAX_ROWS
    from .runner import prepare

    jobs = check_jobs(jobs)
    grid = as_grid(grid, scenario)
    total = grid.count(scenario)
    if total > MAX_ROWS and not yes:
        grid.plan(scenario, yes=False)  # raises: more than MAX_ROWS rows without yes
    prestart_pool(jobs, client)  # the pool's fork server imports while the scenario is prepared
    checking = terminal_steps(
        f"sweep: checking {total} rows", len(CHECK_STEPS) - (out is None),
        enabled=False if progress is False or total < CHECK_BAR_ROWS else None,
    )  # fmt: skip
    own_client = False
    try:
        checking.step(CHECK_STEPS[0])
        nv = prepare(scenario).model.nv  # the base scenario must run at all: fail fast
        names = metric_columns(nv)
        check_sweep_rows(total, len(names))  # before the rows are made, even with yes
        checking.step(CHECK_STEPS[1])
        rows = grid.plan(scenario, yes=yes)
        kinds = {spec.label: spec.kind for spec in scenario.controllers}
        chunks = chunk_rows(rows)
        identity = sweep_identity(scenario, grid, CHUNK_ROWS, names)
        template = SweepResult(grid, grid.paths, names, ())
        checking.step(CHECK_STEPS[2])
        checked = validate_values(scenario, grid)
        check_axes(scenario, grid, checked)
        own_client, client = connect(client)
        store = None
        done: dict[int, SweepRow] = {}
        if out is not None:
            checking.step(CHECK_STEPS[3])
            store = Store(Path(out), identity, template, CHUNK_ROWS, scenario_inputs(scenario))
            done = store.open(scenario, grid, resume=resume, force=force, kinds=kinds,
                              rows=rows, chunks=chunks)  # fmt: skip
        checking.step(CHECK_STEPS[4])
        todo = [c for c in chunks if not all(r.id in done for r in c)]
        log = os.environ.get(ROW_LOG_ENV) or None
        tasks = [ChunkTask(scenario, c, _chunk_values(c, checked), names, log, batch) for c in todo]
    except BaseException:
        checking.close()
        if own_client:
            client.close()
        raise
    checking.close()
    try:
        results: dict[int, SweepRow] = dict(done)
        bar = progress_bar(len(rows), len(done), progress)
        t_run = time.perf_counter()

        def finished(chunk_rows_: list[SweepRow]) -> None:
            if store is not None:
                store.append(chunk_rows_)
            for r in chunk_rows_:
                results[r.id] = r
            bar.update(len(chunk_rows_))

        try:
            if client is not None:
                run_dask(client, tasks, finished, identity)
            elif jobs == 1 or len(tasks) <= 1:
                run_here(tasks, finished)
            else:
                run_pool(min(jobs, len(tasks)), tasks, finished)
        finally:
            bar.close()
        run_time = time.perf_counter() - t_run
    finally:
        if own_client:
            client.close()
    computed = len(results) - len(done)
    result = dc_replace(
        template,
        rows=tuple(results[r.id] for r in rows),
        computed=computed,
        reused=len(done),
        elapsed=time.perf_counter() - started,
        extra={"run_time": run_time, "jobs": jobs if client is None else None},
    )
    if store is not None:
        store.finish(result)
    return result


def _chunk_values(chunk: Sequence[Any], checked: dict) -> tuple:
    """The ``(axis path, value) -> checked value`` items a chunk's rows use, in first use order."""
    keys = dict.fromkeys(itertools.chain.from_iterable(r.values for r in chunk))
    return tuple((k, checked[k]) for k in keys)


__all__ = [
    "CHUNK_ROWS",
    "CONNECT_TIMEOUT",
    "FORMAT",
    "MANIFEST",
    "MIN_BATCH_ROWS",
    "RESULTS_CSV",
    "ROW_LOG_ENV",
    "SUMMARY",
    "ChunkTask",
    "Invalid",
    "SchedulerError",
    "SweepResult",
    "SweepRow",
    "as_grid",
    "chunk_rows",
    "evaluate_chunk",
    "sweep",
    "sweep_identity",
    "validate_values",
    "variant",
]
