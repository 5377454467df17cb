"""Where a sweep's chunks run: this process, a local pool, or a Dask cluster.

Rows go in *chunks* of :data:`CHUNK_ROWS` consecutive rows of one controller
(:func:`chunk_rows`; a chunk never depends on the number of jobs, so 1 job,
2 jobs and a Dask cluster compute the same chunks and the same numbers):

- in this process (:func:`run_here`; malloc tuned as a pool process's while it runs);
- a local :class:`concurrent.futures.ProcessPoolExecutor` (:func:`run_pool`),
  the chunks handed out by their estimated cost, the longest first
  (:mod:`~twolink_pin.studies.sweep_schedule`; the same for Dask),
  started through a fork server; its processes ignore SIGINT, which the parent
  handles: on Ctrl-C it stops handing out chunks, waits for the chunks already
  running, hands them to ``finished`` and re-raises ``KeyboardInterrupt``; they
  keep freed memory for the next chunk (:data:`MALLOPT`), and the parent, which
  only waits, imports the figures' plotting library meanwhile (:func:`warm_imports`);
- a :class:`dask.distributed.Client` (:func:`connect`, :func:`run_dask`): each
  chunk is one task (``submit(..., pure=False)``); Dask retries a task whose
  worker died, and a task that failed for good comes back as failed rows.

Each executor calls ``finished(rows)`` once per chunk, in the order chunks end,
with stop signals held (:func:`~twolink_pin.interrupts.deferred`): a Ctrl-C that
lands while a chunk is being written is raised once it is written, so every chunk
computed is kept whole, and none is handed over twice.
The progress bar (:func:`progress`) is tqdm's on stderr when it is a terminal.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import shutil
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any

from ..exceptions import ParameterError, TwoLinkPinError
from ..interrupts import deferred
from .grid import GridRow
from .sweep_dask import SchedulerError, check_scheme, probe_scheduler
from .sweep_evaluation import ChunkTask, evaluate_chunk
from .sweep_results import failed_row
from .sweep_schedule import longest_first

#: Rows per chunk (one task of the pool or of Dask).
CHUNK_ROWS: int = 32
#: Seconds allowed to connect to a Dask scheduler given by address.
CONNECT_TIMEOUT: float = 5.0

#: What an executor hands each finished chunk's rows to.
Finished = Callable[[list], None]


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


def check_jobs(jobs: int | None) -> int:
    """The number of local processes (default: the number of cores).

    Raises:
        ParameterError: not a whole number >= 1.
    """
    if jobs is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError("--jobs", jobs, "a whole number >= 1 (local processes)")
    return jobs


def run_here(tasks: Sequence[ChunkTask], finished: Finished) -> None:
    """Every chunk in this process, in order, with malloc tuned as a pool process's
    (:data:`MALLOPT`) while they run, then set back to glibc's defaults
    (:data:`MALLOPT_DEFAULTS`): a 32-row batch of the paper's 5-s run takes 1.2-1.4x
    less CPU (5400 -> 35 minor page faults; measured 2026-12-17, load 6-7)."""
    _tune_malloc()
    try:
        for task in tasks:
            rows = evaluate_chunk(task)
            with deferred():
                finished(rows)
    finally:
        _tune_malloc(MALLOPT_DEFAULTS)


#: glibc's ``mallopt`` parameters (``malloc.h``) and the values a pool process sets:
#: freed memory is kept for the next chunk instead of being returned to the system
#: and faulted in again (a 32-row chunk of 5-s runs: 5000 minor page faults -> 50,
#: 15 % less CPU; measured 2026-12-17 on the project's 2-core machine). The
#: mmap threshold is glibc's largest (32 MB on 64 bits).
MALLOPT: tuple[tuple[int, int], ...] = ((-1, 256 << 20), (-3, 32 << 20))  # trim, mmap
#: glibc's documented defaults of the same parameters (128 kB each).
MALLOPT_DEFAULTS: tuple[tuple[int, int], ...] = ((-1, 128 << 10), (-3, 128 << 10))
#: Modules the parent imports while the pool runs (it only waits then): the
#: plotting library of the sweep's figures, about a second of start-up otherwise
#: paid after the last row.
WARM_IMPORTS: tuple[str, ...] = ("twolink_pin.visualization.sweep_plots", "matplotlib.figure",
                                 "matplotlib.backends.backend_agg")  # fmt: skip


#: Modules the pool's fork server imports before it forks the processes: what every
#: chunk runs (the lock-step batch too: each process imported it with its first
#: batched chunk, about 0.1 s of CPU of a 0.25-s chunk).
POOL_PRELOAD: tuple[str, ...] = (
    "twolink_pin.studies.sweep_evaluation",
    "twolink_pin.studies.runner",
    "twolink_pin.simulation.batch",
)


def _worker_start() -> None:
    """A pool process: SIGINT ignored (the parent handles it), malloc tuned (:data:`MALLOPT`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _tune_malloc()


def _tune_malloc(settings: Sequence[tuple[int, int]] = MALLOPT) -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        for param, value in settings:
            libc.mallopt(param, value)
    except (OSError, AttributeError):  # not glibc: its defaults stay
        pass


def warm_imports(modules: Sequence[str] = WARM_IMPORTS) -> threading.Thread:
    """Import ``modules`` in a daemon thread (what is missing or fails is left for later)."""

    def run() -> None:
        import importlib

        for name in modules:
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - the figures' own import reports it later
                return

    thread = threading.Thread(target=run, name="twolink-sweep-warm-imports", daemon=True)
    thread.start()
    return thread


def _pool_context():
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(POOL_PRELOAD))
        return context
    return multiprocessing.get_context("spawn")


def prestart_pool(jobs: int, client: Any = None) -> None:
    """Start the pool's fork server now (``jobs > 1``, no Dask client), so that it
    imports the modules its processes need (about a second) while this process
    checks the grid and prepares the scenario; :func:`run_pool` then forks from it."""
    if client is not None or jobs <= 1:
        return
    if _pool_context().get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def run_pool(jobs: int, tasks: Sequence[ChunkTask], finished: Finished) -> None:
    """Every chunk on ``jobs`` local processes (see the module docstring for Ctrl-C).

    Raises:
        TwoLinkPinError: a worker process died (the rows finished so far are kept).
    """
    pool = cf.ProcessPoolExecutor(jobs, mp_context=_pool_context(), initializer=_worker_start)
    futures = [pool.submit(evaluate_chunk, tasks[k]) for k in longest_first(tasks)]
    warm_imports()
    handled: set[int] = set()
    try:
        for future in cf.as_completed(futures):
            rows = future.result()
            with deferred():  # a chunk is handed over and marked as one step
                finished(rows)
                handled.add(id(future))
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        for future in futures:  # the chunks already running: wait for them and keep them
            if id(future) in handled or future.cancelled():
                continue
            try:
                rows = future.result()
            except cf.CancelledError:
                continue
            with deferred():
                finished(rows)
                handled.add(id(future))
        raise
    except cf.process.BrokenProcessPool as error:
        raise TwoLinkPinError(
            f"a sweep worker process died ({error}); the rows finished so far are kept: "
            "run again with --resume"
        ) from None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def connect(client: Any) -> tuple[bool, Any]:
    """``(we opened it, client)`` for a client, an address or ``None``.

    An address is checked before a client is made of it
    (:mod:`~twolink_pin.studies.sweep_dask`: its scheme, then Dask's handshake and
    the scheduler's identity within :data:`CONNECT_TIMEOUT` seconds).

    Raises:
        SchedulerError: Dask is not installed, the address is not a scheduler's,
            or it does not answer in :data:`CONNECT_TIMEOUT` seconds.
    """
    if client is None or not isinstance(client, str):
        return False, client
    check_scheme(client)
    try:
        from distributed import Client
    except ImportError:
        raise SchedulerError(
            f"--scheduler {client}: Dask is not installed (pip install 'twolink-pin[dask]')"
        ) from None
    probe_scheduler(client, CONNECT_TIMEOUT)
    try:
        return True, Client(client, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise SchedulerError(
            f"--scheduler {client}: cannot reach the scheduler: {reason}"
        ) from None


def run_dask(client: Any, tasks: Sequence[ChunkTask], finished: Finished, identity: str) -> None:
    """Every chunk as one Dask task; a task that failed for good gives failed rows."""
    from distributed import as_completed

    order = longest_first(tasks)
    futures = [
        client.submit(
            evaluate_chunk, tasks[k], pure=False, key=f"twolink-sweep-{identity[:12]}-{k}",
            priority=len(order) - rank,  # the longest first (Dask runs high priorities first)
        )
        for rank, k in enumerate(order)
    ]  # fmt: skip
    warm_imports()
    by_key = {f.key: tasks[k] for f, k in zip(futures, order)}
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
            with deferred():
                finished(rows)
    except KeyboardInterrupt:
        client.cancel(futures)
        raise


def progress(total: int, initial: int, enabled: bool | None):
    """A progress bar on stderr (default: when stderr is a terminal), or one that shows nothing."""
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
