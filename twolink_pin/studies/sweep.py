"""Sweeps: every variant of a scenario that a grid makes, run in parallel, kept row by row.

``sweep(scenario, grid)`` runs each row of the grid (see
:mod:`twolink_pin.studies.grid`) through the study runner
(:func:`~twolink_pin.studies.runner.prepare` and
:func:`~twolink_pin.studies.runner.run_controller`, without end-effector
recording) and returns a :class:`~twolink_pin.studies.sweep_results.SweepResult`.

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

import concurrent.futures as cf
import hashlib
import json
import math
import multiprocessing
import os
import shutil
import signal
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from pathlib import Path
from typing import Any

from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import OutputPathError, ParameterError, ScenarioError, TwoLinkPinError
from .grid import Grid, GridRow, canonical_path, controller_of
from .scenario import Scenario, split_index, trusted
from .sweep_results import (
    SweepResult,
    SweepRow,
    failed_row,
    metric_columns,
    row_metrics,
)

#: Rows per chunk (one task of the pool or of Dask).
CHUNK_ROWS: int = 32
#: Fewest rows run as one lock-step batch (a lone row runs through ``simulate``).
MIN_BATCH_ROWS: int = 2
#: Files of a sweep's output folder.
RESULTS_CSV, MANIFEST, SUMMARY = "results.csv", "sweep.json", "summary.json"
#: Environment variable naming the row log (diagnostics, see the module docstring).
ROW_LOG_ENV = "TWOLINK_SWEEP_ROW_LOG"
#: Seconds allowed to connect to a Dask scheduler given by address.
CONNECT_TIMEOUT: float = 5.0
#: Version of the manifest format.
FORMAT = 1


class SchedulerError(TwoLinkPinError, ConnectionError):
    """The Dask scheduler cannot be reached (or Dask is not installed)."""


@dataclass(frozen=True)
class Invalid:
    """A grid value that :meth:`Scenario.replace` refused (why, in ``reason``)."""

    reason: str


@dataclass(frozen=True)
class ChunkTask:
    """What a worker needs to run one chunk (pickled to the worker).

    Attributes:
        scenario: the base scenario; rows: the chunk's rows.
        values: ``((axis path, grid value), (path by label, typed value or Invalid))``
            for every value the rows use (see :func:`validate_values`).
        metric_names: the metric columns.
        row_log: file to append computed row ids to, or ``None``.
        batch: run the rows that can share a lock-step batch together.
    """

    scenario: Scenario
    rows: tuple[GridRow, ...]
    values: tuple[tuple[tuple[str, Any], tuple[str, Any]], ...]
    metric_names: tuple[str, ...]
    row_log: str | None = None
    batch: bool = True


def validate_values(scenario: Scenario, grid: Grid) -> dict[tuple[str, Any], tuple[str, Any]]:
    """Each value of each axis checked once by :meth:`Scenario.replace`.

    Returns ``{(axis path, value): (path by label, typed value)}``, the typed value
    being what the scenario holds after ``replace`` (``1`` becomes ``1.0`` for a
    gain), or :class:`Invalid` with the reason. A row then sets its values
    directly (:func:`variant`), which costs microseconds where ``replace``
    costs about a millisecond (it validates the whole scenario again). The
    scenario's checks are per value, and a controller is checked again when it
    is built for the run, so a row made of valid values is a valid scenario.
    """
    out = {}
    for axis in grid.axes:
        path = canonical_path(axis.path, scenario)
        owner = controller_of(axis.path, scenario)
        spec = next(s for s in scenario.controllers if owner in (None, s.label))
        with trusted():
            base = scenario.with_controllers((spec,))
        for value in axis.values:
            try:
                # The variant's one controller by position: a label that follows the
                # tuning (the default one) changes with the value.
                typed: Any = _get_path(base.replace(path, value), path, only=True)
            except (ScenarioError, ControllerError) as error:
                typed = Invalid(str(error))
            out[(axis.path, value)] = (path, typed)
    return out


def _check_axes(scenario: Scenario, grid: Grid, checked: Mapping) -> None:
    """Refuse an axis whose every value the scenario refuses (a grid of invalid rows).

    Raises:
        ParameterError: naming the axis and the first reason, with the element
            paths when the value is a list (``reference.q0`` -> ``reference.q0[0]``).
    """
    for axis in grid.axes:
        typed = [checked[(axis.path, v)][1] for v in axis.values]
        if not all(isinstance(t, Invalid) for t in typed):
            continue
        reason = typed[0].reason
        elements = [p for p in scenario.numeric_paths() if p.startswith(axis.path + "[")]
        hint = f"; it is a list: vary one element ({', '.join(elements)})" if elements else ""
        raise ParameterError(
            f"--param {axis.path}", axis.text, f"values the scenario accepts ({reason}){hint}"
        )


def variant(base: Scenario, row: GridRow, values: Mapping) -> Scenario | Invalid:
    """The scenario of ``row``: its one controller, with the row's typed values set."""
    spec = next(s for s in base.controllers if s.label == row.controller)
    with trusted():  # each value was checked once by validate_values
        scenario = base.with_controllers((spec,))
        for key in row.values:
            path, typed = values[key]
            if isinstance(typed, Invalid):
                return typed
            scenario = _set_path(scenario, path, typed)
    return scenario


def _split(path: str) -> tuple[str | None, list[str]]:
    """``(controller label or None, attribute names)`` of a path by label."""
    if path.startswith("controllers."):
        label, _, key = path[len("controllers.") :].rpartition(".")
        return label, [key]
    return None, path.split(".")


def _get_path(scenario: Scenario, path: str, *, only: bool = False) -> Any:
    """The value at ``path``; ``only``: the scenario has one controller, the one addressed."""
    label, names = _split(path)
    node: Any = scenario
    if label is not None:
        if only:
            node = scenario.controllers[0]
        else:
            node = next(s for s in scenario.controllers if s.label == label)
    *head, last = names
    for name in head:
        node = getattr(node, name)
    key, index = split_index(last)
    value = getattr(node, key)
    return value if index is None else value[index]


def _set_field(node: Any, last: str, value: Any) -> Any:
    """``node`` with the field ``last`` (or one element of it, ``q0[1]``) set to ``value``."""
    key, index = split_index(last)
    if index is not None:
        held = list(getattr(node, key))
        held[index] = value
        value = tuple(held)
    return dc_replace(node, **{key: value})


def _set_path(scenario: Scenario, path: str, value: Any) -> Scenario:
    label, names = _split(path)
    if label is not None:
        specs = tuple(
            _set_field(s, names[0], value) if s.label == label else s for s in scenario.controllers
        )
        return scenario.with_controllers(specs)

    def set_in(node: Any, names: list[str]) -> Any:
        if len(names) == 1:
            return _set_field(node, names[0], value)
        return dc_replace(node, **{names[0]: set_in(getattr(node, names[0]), names[1:])})

    return set_in(scenario, names)


def evaluate_chunk(task: ChunkTask) -> list[SweepRow]:
    """Run every row of ``task``; never raises for a row (failures become rows).

    Rows that can share a lock-step batch (:func:`~twolink_pin.simulation.batch.batch_key`:
    same plant and controller models, computed torque around a linear outer
    loop, continuous control, a step reference, no noise or Coulomb friction;
    and the same duration, tolerances and band) run in one
    :func:`~twolink_pin.simulation.batch.simulate_batch` call; the others run
    one by one through :func:`~twolink_pin.studies.runner.run_controller`.
    """
    values = dict(task.values)
    done: dict[int, SweepRow] = {}
    groups: dict[tuple, list[_Ready]] = {}
    signatures: dict = {}
    for row in task.rows:
        ready = _prepare_row(task.scenario, row, values, task.metric_names, signatures)
        if isinstance(ready, SweepRow):
            done[row.id] = ready
        elif ready.group is None or not task.batch:
            done[row.id] = _run_single(ready, task.metric_names)
        else:
            groups.setdefault(ready.group, []).append(ready)
    for group in groups.values():
        if len(group) < MIN_BATCH_ROWS:
            done.update((r.row.id, _run_single(r, task.metric_names)) for r in group)
        else:
            done.update(_run_batch(group, task.metric_names))
    if task.row_log:
        line = "".join(f"{row.id}\n" for row in task.rows).encode()
        fd = os.open(task.row_log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)
        finally:
            os.close(fd)
    return [done[row.id] for row in task.rows]


@dataclass(frozen=True, eq=False)
class _Ready:
    """A row made concrete: its scenario prepared, its controller built."""

    row: GridRow
    kind: str
    scenario: Scenario
    prepared: Any
    controller: Any
    group: tuple | None


def _prepare_row(
    base: Scenario, row: GridRow, values: Mapping, metric_names: Sequence[str], signatures: dict
) -> _Ready | SweepRow:
    from .runner import build_controller, prepare

    kind = next(s.kind for s in base.controllers if s.label == row.controller)
    try:
        scenario = variant(base, row, values)
        if isinstance(scenario, Invalid):
            return failed_row(row, kind, metric_names, "invalid", scenario.reason)
        prepared = prepare(scenario)
        prepared = dc_replace(prepared, options=dc_replace(prepared.options, record_ee=False))
        controller = build_controller(prepared, scenario.controllers[0])
        group = _batch_group(prepared, controller, signatures)
    except (ScenarioError, ControllerError) as error:
        return failed_row(row, kind, metric_names, "invalid", str(error))
    except Exception as error:  # noqa: BLE001 - a row's failure is data, not the sweep's end
        return failed_row(row, kind, metric_names, "failed", f"{type(error).__name__}: {error}")
    return _Ready(row, kind, scenario, prepared, controller, group)


def _batch_group(prepared, controller, signatures: dict) -> tuple | None:
    """What rows must share to run in one batch, or ``None`` for a row that runs alone.

    The models' fingerprints (:func:`~twolink_pin.simulation.batch.batch_key`'s
    key) are computed once per model object of the chunk (``signatures``).
    """
    from twolink_pin.controllers import ConstantReference

    from ..simulation.batch import batch_incompatibility, model_signature
    from ..simulation.plant import Plant

    if type(prepared.reference) is not ConstantReference:
        return None
    if batch_incompatibility(prepared.plant, controller, prepared.options) is not None:
        return None
    plant = prepared.plant.model if isinstance(prepared.plant, Plant) else prepared.plant
    key = []
    for robot in (plant, controller.model):
        if id(robot) not in signatures:
            signatures[id(robot)] = (robot, model_signature(robot))  # keeps the object alive
        key.append(signatures[id(robot)][1])
    o = prepared.options
    return (
        tuple(key), o.duration, o.output_dt, o.integrator,
        prepared.scenario.simulation.settling_band,
        prepared.metric_limits is None, prepared.torque_limits is None,
    )  # fmt: skip


def _run_single(ready: _Ready, metric_names: Sequence[str]) -> SweepRow:
    from .runner import run_controller

    row, kind = ready.row, ready.kind
    try:
        run = run_controller(ready.prepared, ready.scenario.controllers[0])
    except (ScenarioError, ControllerError) as error:
        return failed_row(row, kind, metric_names, "invalid", str(error))
    except Exception as error:  # noqa: BLE001
        return failed_row(row, kind, metric_names, "failed", f"{type(error).__name__}: {error}")
    if not run.ok:
        return failed_row(row, kind, metric_names, run.status, run.reason)
    final = [abs(float(e)) for e in run.trajectory.error[-1]]
    return _ok_row(ready, run.metrics, final, metric_names)


def _ok_row(ready: _Ready, metrics, final, metric_names: Sequence[str]) -> SweepRow:
    table = row_metrics(metrics, final)
    return SweepRow(
        ready.row.id, ready.row.controller, ready.kind, ready.row.values,
        tuple((name, table[name]) for name in metric_names),
    )  # fmt: skip


def _run_batch(group: list[_Ready], metric_names: Sequence[str]) -> dict[int, SweepRow]:
    """One :func:`simulate_batch` call for rows that share their models and options."""
    import numpy as np

    from ..simulation.batch import simulate_batch, stack_gains
    from ..simulation.plant import Plant

    first = group[0].prepared
    robot = first.plant.model if isinstance(first.plant, Plant) else first.plant
    nv = robot.nv

    def stacked(values: list) -> Any:
        return None if values[0] is None else np.array([np.broadcast_to(v, (nv,)) for v in values])

    viscous = []
    for ready in group:
        plant = ready.prepared.plant
        friction = plant.friction if isinstance(plant, Plant) else None
        viscous.append(np.zeros(nv) if friction is None else friction.per_joint(nv)[0])
    try:
        result = simulate_batch(
            robot,
            stack_gains([r.controller for r in group], nv),
            np.array([r.prepared.reference.q for r in group]),
            np.array([r.prepared.q0 for r in group]),
            options=dc_replace(first.options, torque_limits=None),
            model=first.model,
            torque_limits=stacked([r.prepared.torque_limits for r in group]),
            viscous=np.array(viscous) if np.any(viscous) else None,
            band=first.scenario.simulation.settling_band,
            metric_limits=stacked([r.prepared.metric_limits for r in group]),
        )
    except Exception as error:  # noqa: BLE001 - the whole batch failed: every row says why
        reason = f"{type(error).__name__}: {error}"
        return {r.row.id: failed_row(r.row, r.kind, metric_names, "failed", reason) for r in group}
    out = {}
    for i, ready in enumerate(group):
        if result.status[i] != "ok":
            out[ready.row.id] = failed_row(
                ready.row, ready.kind, metric_names, "diverged", result.message(i)
            )
            continue
        final = np.abs(result.error[i, -1]).tolist()
        out[ready.row.id] = _ok_row(ready, result.step_metrics(i), final, metric_names)
    return out


# ------------------------------------------------------------------ grid
def as_grid(grid: Grid | Sequence[str] | None, scenario: Scenario) -> Grid:
    """A :class:`Grid`: the scenario's ``[sweep]`` table merged with ``grid``.

    ``grid`` may be a :class:`Grid`, ``--param`` texts, or ``None`` (the table
    only); an axis of ``grid`` replaces the table's axis of the same path.
    """
    table = Grid.from_table(dict(scenario.sweep)) if scenario.sweep else None
    if grid is None or (not isinstance(grid, Grid) and len(grid) == 0):
        if table is None:
            return Grid(())  # refused: an empty grid
        return table
    extra = grid if isinstance(grid, Grid) else Grid.parse(list(grid))
    return table.merged(extra) if table is not None else extra


def chunk_rows(rows: Sequence[GridRow], size: int = CHUNK_ROWS) -> list[tuple[GridRow, ...]]:
    """Consecutive rows of one controller, ``size`` at most per chunk."""
    chunks: list[tuple[GridRow, ...]] = []
    current: list[GridRow] = []
    for row in rows:
        if current and (len(current) == size or current[-1].controller != row.controller):
            chunks.append(tuple(current))
            current = []
        current.append(row)
    if current:
        chunks.append(tuple(current))
    return chunks


def sweep_identity(scenario: Scenario, grid: Grid, chunk: int, columns: Sequence[str]) -> str:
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
        OutputPathError: ``out`` cannot be used (another sweep's results...).
        SchedulerError: the Dask scheduler cannot be reached.
        ScenarioError, UrdfError: the base scenario itself does not run.
    """
    started = time.perf_counter()
    from ..limits import check_sweep_rows
    from .grid import MAX_ROWS
    from .runner import prepare

    jobs = _jobs(jobs)
    grid = as_grid(grid, scenario)
    total = grid.count(scenario)
    if total > MAX_ROWS and not yes:
        grid.plan(scenario, yes=False)  # raises: more than MAX_ROWS rows without yes
    nv = prepare(scenario).model.nv  # the base scenario must run at all: fail fast
    names = metric_columns(nv)
    check_sweep_rows(total, len(names))  # before the rows are made, even with yes
    rows = grid.plan(scenario, yes=yes)
    kinds = {spec.label: spec.kind for spec in scenario.controllers}
    chunks = chunk_rows(rows)
    identity = sweep_identity(scenario, grid, CHUNK_ROWS, names)
    template = SweepResult(grid, grid.paths, names, ())
    checked = validate_values(scenario, grid)
    _check_axes(scenario, grid, checked)
    own_client, client = _connect(client)
    try:
        store = None
        done: dict[int, SweepRow] = {}
        if out is not None:
            store = _Store(Path(out), identity, template)
            done = store.open(scenario, grid, len(rows), resume=resume, force=force, kinds=kinds,
                              rows=rows, chunks=chunks)  # fmt: skip
        todo = [c for c in chunks if not all(r.id in done for r in c)]
        log = os.environ.get(ROW_LOG_ENV) or None
        tasks = [
            ChunkTask(scenario, c, tuple({k: checked[k] for r in c for k in r.values}.items()),
                      names, log, batch)
            for c in todo
        ]  # fmt: skip
        results: dict[int, SweepRow] = dict(done)
        bar = _progress(len(rows), len(done), progress)
        t_run = time.perf_counter()

        def finished(chunk_rows_: list[SweepRow]) -> None:
            if store is not None:
                store.append(chunk_rows_)
            for r in chunk_rows_:
                results[r.id] = r
            bar.update(len(chunk_rows_))

        try:
            if client is not None:
                _run_dask(client, tasks, finished, identity)
            elif jobs == 1 or len(tasks) <= 1:
                for task in tasks:
                    finished(evaluate_chunk(task))
            else:
                _run_pool(min(jobs, len(tasks)), tasks, finished)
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


def _jobs(jobs: int | None) -> int:
    if jobs is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError("--jobs", jobs, "a whole number >= 1 (local processes)")
    return jobs


def _progress(total: int, initial: int, enabled: bool | None):
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return _NoBar()
    import tqdm

    tqdm.tqdm.monitor_interval = 0  # no monitor thread (the pool forks from a server anyway)
    # A terminal that reports no size (a fresh pseudo-terminal says 0 x 0, which
    # tqdm takes for "no room") gets 80 x 24.
    size = shutil.get_terminal_size((80, 24))
    return tqdm.tqdm(
        total=total, initial=initial, file=sys.stderr, unit="run", desc="sweep",
        ncols=min(size.columns, 120), nrows=size.lines, smoothing=0.1,
    )  # fmt: skip


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


# ------------------------------------------------------------------ executors
def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool_context():
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["twolink_pin.studies.sweep", "twolink_pin.studies.runner"])
        return context
    return multiprocessing.get_context("spawn")


def _run_pool(jobs: int, tasks: list[ChunkTask], finished: Callable) -> None:
    pool = cf.ProcessPoolExecutor(jobs, mp_context=_pool_context(), initializer=_ignore_sigint)
    futures = [pool.submit(evaluate_chunk, task) for task in tasks]
    handled: set[int] = set()
    try:
        for future in cf.as_completed(futures):
            handled.add(id(future))
            finished(future.result())
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        for future in futures:  # the chunks already running: wait for them and keep them
            if id(future) in handled or future.cancelled():
                continue
            try:
                finished(future.result())
            except cf.CancelledError:
                pass
        raise
    except cf.process.BrokenProcessPool as error:
        raise TwoLinkPinError(
            f"a sweep worker process died ({error}); the rows finished so far are kept: "
            "run again with --resume"
        ) from None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _connect(client: Any) -> tuple[bool, Any]:
    """``(we opened it, client)`` for a client, an address or ``None``."""
    if client is None or not isinstance(client, str):
        return False, client
    try:
        from distributed import Client
    except ImportError:
        raise SchedulerError(
            f"--scheduler {client}: Dask is not installed (pip install 'twolink-pin[dask]')"
        ) from None
    try:
        return True, Client(client, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise SchedulerError(
            f"--scheduler {client}: cannot reach the scheduler: {reason}"
        ) from None


def _run_dask(client: Any, tasks: list[ChunkTask], finished: Callable, identity: str) -> None:
    from distributed import as_completed

    futures = [
        client.submit(evaluate_chunk, task, pure=False, key=f"twolink-sweep-{identity[:12]}-{k}")
        for k, task in enumerate(tasks)
    ]
    by_key = {f.key: t for f, t in zip(futures, tasks)}
    try:
        for future in as_completed(futures, loop=client.loop):
            try:
                rows = future.result()
            except Exception as error:  # noqa: BLE001 - the task failed for good
                task = by_key[future.key]
                reason = f"Dask task failed: {type(error).__name__}: {error}"
                kinds = {s.label: s.kind for s in task.scenario.controllers}
                rows = [
                    failed_row(r, kinds[r.controller], task.metric_names, "failed", reason)
                    for r in task.rows
                ]
            finished(rows)
    except KeyboardInterrupt:
        client.cancel(futures)
        raise


# ------------------------------------------------------------------ files
class _Store:
    """``sweep.json`` and ``results.csv`` of one output folder."""

    def __init__(self, folder: Path, identity: str, template: SweepResult) -> None:
        self.folder = folder
        self.identity = identity
        self.template = template
        self.results = folder / RESULTS_CSV
        self.manifest = folder / MANIFEST

    def open(self, scenario, grid, n_rows, *, resume, force, kinds, rows, chunks) -> dict:
        """Check the folder, and return the rows already done (``resume``)."""
        from ..outputs import prepare_output_dir, write_outputs

        prepare_output_dir(self.folder)
        held = self.manifest.exists() or self.results.exists()
        same = held and self._same_sweep()
        if held and not force:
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
        done: dict[int, SweepRow] = {}
        if held and same and resume and not force:
            done = self._read_done(kinds, rows, chunks)
        else:
            doc = {
                "format": FORMAT,
                "identity": self.identity,
                "source": str(scenario.source) if scenario.source else None,
                "rows": n_rows,
                "chunk_rows": CHUNK_ROWS,
                "grid": grid.to_dict(),
                "columns": list(self.template.columns),
                "scenario": scenario.to_dict(),
            }
            manifest = json.dumps(doc, indent=2, default=str).encode() + b"\n"
            write_outputs({self.manifest: manifest, self.results: self.template.csv_header()
                           .encode()})  # fmt: skip
        return done

    def _same_sweep(self) -> bool:
        try:
            doc = json.loads(self.manifest.read_text())
        except (OSError, ValueError):
            return False
        return isinstance(doc, dict) and doc.get("identity") == self.identity

    def _read_done(self, kinds, rows: Sequence[GridRow], chunks) -> dict[int, SweepRow]:
        """Complete chunks already in ``results.csv``; the file is rewritten without the rest."""
        import csv

        from ..outputs import write_outputs

        try:
            text = self.results.read_text()
        except FileNotFoundError:
            text = ""
        lines = text.splitlines(keepends=True)
        header = self.template.csv_header()
        columns = self.template.columns
        found: dict[int, SweepRow] = {}
        if lines and lines[0] == header:
            for cells in csv.reader(line for line in lines[1:] if line.endswith("\n")):
                row = _parse_row(cells, columns, rows, kinds, self.template.metric_names)
                if row is not None and row.id not in found:
                    found[row.id] = row
        done = {}
        for chunk in chunks:
            if all(r.id in found for r in chunk):
                done.update((r.id, found[r.id]) for r in chunk)
        kept = [done[r.id] for r in rows if r.id in done]
        body = header + self.template.csv_lines(kept)
        if body != text:
            write_outputs({self.results: body.encode()})
        return done

    def append(self, rows: Sequence[SweepRow]) -> None:
        data = self.template.csv_lines(rows).encode()
        fd = os.open(self.results, os.O_WRONLY | os.O_APPEND)
        try:
            written = os.write(fd, data)
            while written < len(data):
                written += os.write(fd, data[written:])
            os.fsync(fd)
        finally:
            os.close(fd)

    def finish(self, result: SweepResult) -> None:
        from ..outputs import write_outputs
        from .sweep_report import summarize

        summary = json.dumps(summarize(result), indent=2, allow_nan=False) + "\n"
        write_outputs({self.results: result.to_csv().encode(), self.folder / SUMMARY:
                       summary.encode()})  # fmt: skip


def _parse_row(cells, columns, rows, kinds, metric_names) -> SweepRow | None:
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
    if status not in ("ok", "diverged", "invalid", "failed"):
        return None
    return SweepRow(index, grid_row.controller, kinds[grid_row.controller], grid_row.values,
                    metrics, status, record["reason"])  # fmt: skip
