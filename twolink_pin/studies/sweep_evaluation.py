"""A sweep's chunk evaluated: each row's scenario made, prepared, run alone or batched.

:func:`evaluate_chunk` runs every row of a :class:`ChunkTask` and never raises
for a row: a row whose values are refused is ``invalid``, one whose run
diverges ``diverged``, one that raises ``failed``, each with its reason.

**Environments.** The rows of a chunk run one controller, and most differ only
in its tuning: the plant, the reference, ``q0`` and the options (what
:func:`~twolink_pin.studies.runner.prepare` makes) depend only on the row's
values outside ``controllers``. They are prepared once per distinct set of
those values (the first row of each through ``prepare`` itself); each further
row gets them with its own scenario, after the runner's checks of its
controller (per-joint sizes, integrator steps, QP size).

**Batches.** Rows that can share a lock-step batch
(:func:`~twolink_pin.simulation.batch.batch_incompatibility` finds nothing:
computed torque around a linear outer loop, continuous control, a step
reference, no noise or Coulomb friction; and the same models, duration,
tolerances and band) go from their scenario to arrays -- gains, targets,
``q0``, torque limits, viscous friction -- and run in one
:func:`~twolink_pin.simulation.batch.simulate_batch` call; the others run one
by one through :func:`~twolink_pin.studies.runner.run_controller`. A row that the
compiled closed loop runs (:func:`~twolink_pin.simulation.loop_kernel.compiled_run`:
a constant reference, no torque limit, a rigid plant, a C compiler) runs alone,
in C, instead: 1.3x less CPU a row than its share of the batch (the paper's MPC
rows, 5 s, measured 2026-12-17 at load ~1.2: 5.0 against 6.6-6.9 ms).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from typing import Any

from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import ScenarioError
from . import paths
from .grid import GridRow
from .scenario import Scenario
from .sweep_results import SweepRow, failed_row, row_metrics
from .sweep_variants import Invalid, Variants

#: Fewest rows run as one lock-step batch (a lone row runs through ``simulate``).
MIN_BATCH_ROWS: int = 2
#: Environment variable naming the row log: every process appends the ids of the
#: rows it computed to that file, one per line, when it finishes a chunk (diagnostics).
ROW_LOG_ENV = "TWOLINK_SWEEP_ROW_LOG"


@dataclass(frozen=True)
class ChunkTask:
    """What a worker needs to run one chunk (pickled to the worker).

    Attributes:
        scenario: the base scenario; rows: the chunk's rows.
        values: ``((axis path, grid value), (path by label, typed value, Invalid or
            Unchecked))`` for every value the rows use (see
            :func:`~twolink_pin.studies.sweep_variants.validate_values`).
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


@dataclass(frozen=True, eq=False)
class _Ready:
    """A row made concrete: its scenario prepared, its controller built."""

    row: GridRow
    kind: str
    scenario: Scenario
    prepared: Any
    controller: Any
    group: tuple | None


class _Chunk:
    """What the rows of one chunk share: prepared environments, model fingerprints."""

    def __init__(self, task: ChunkTask) -> None:
        self.task = task
        self.values = dict(task.values)
        self.variants = Variants(task.scenario, self.values)
        self.environments: dict[tuple, Any] = {}
        self.signatures: dict[int, tuple] = {}


def evaluate_chunk(task: ChunkTask) -> list[SweepRow]:
    """Run every row of ``task``; never raises for a row (failures become rows)."""
    chunk = _Chunk(task)
    names = task.metric_names
    done: dict[int, SweepRow] = {}
    groups: dict[tuple, list[_Ready]] = {}
    for row in task.rows:
        ready = _ready(chunk, row)
        if isinstance(ready, SweepRow):
            done[row.id] = ready
        elif ready.group is None or not task.batch:
            done[row.id] = _run_single(ready, names)
        else:
            groups.setdefault(ready.group, []).append(ready)
    for group in groups.values():
        if len(group) < MIN_BATCH_ROWS:
            done.update((r.row.id, _run_single(r, names)) for r in group)
        else:
            done.update(_run_batch(group, names))
    if task.row_log:
        _log_rows(task.row_log, task.rows)
    return [done[row.id] for row in task.rows]


def _log_rows(path: str, rows: Sequence[GridRow]) -> None:
    line = "".join(f"{row.id}\n" for row in rows).encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
    finally:
        os.close(fd)


def _ready(chunk: _Chunk, row: GridRow) -> _Ready | SweepRow:
    """The row's scenario, its prepared environment and its controller, or a failed row."""
    from .runner import build_controller

    base, names = chunk.task.scenario, chunk.task.metric_names
    kind = next(s.kind for s in base.controllers if s.label == row.controller)
    try:
        scenario = chunk.variants.variant(row)
        if isinstance(scenario, Invalid):
            return failed_row(row, kind, names, "invalid", scenario.reason)
        prepared = _environment(chunk, row, scenario)
        controller = build_controller(prepared, scenario.controllers[0])
        group = _batch_group(prepared, controller, chunk.signatures)
    except (ScenarioError, ControllerError) as error:
        return failed_row(row, kind, names, "invalid", str(error))
    except Exception as error:  # noqa: BLE001 - a row's failure is data, not the sweep's end
        return failed_row(row, kind, names, "failed", f"{type(error).__name__}: {error}")
    return _Ready(row, kind, scenario, prepared, controller, group)


def _environment(chunk: _Chunk, row: GridRow, scenario: Scenario) -> Any:
    """The prepared plant, reference, ``q0`` and options of the row, made once per chunk.

    Raises:
        ScenarioError: the row's scenario does not run (the runner's checks).
    """
    from . import runner
    from .run_costs import check_run_costs

    key = tuple((p, v) for p, v in row.values if paths.parse(p).controller is None)
    shared = chunk.environments.get(key)
    if shared is None:
        prepared = runner.prepare(scenario)
        prepared = dc_replace(prepared, options=dc_replace(prepared.options, record_ee=False))
        chunk.environments[key] = prepared
        return prepared
    check_run_costs(scenario, shared.model, shared.names)  # what prepare() bounds of a run
    return dc_replace(shared, scenario=scenario)


def _batch_group(prepared, controller, signatures: dict) -> tuple | None:
    """What rows must share to run in one batch, or ``None`` for a row that runs alone.

    The models' fingerprints (:func:`~twolink_pin.simulation.batch.batch_key`'s
    key) are computed once per model object of the chunk (``signatures``).
    """
    from twolink_pin.controllers import ConstantReference

    from ..simulation.batch import batch_incompatibility, model_signature
    from ..simulation.loop_kernel import compiled_run

    if type(prepared.reference) is not ConstantReference:
        return None
    if batch_incompatibility(prepared.plant, controller, prepared.options) is not None:
        return None
    if compiled_run(prepared.plant, controller, prepared.reference, prepared.torque_limits):
        return None  # it runs alone, compiled
    key = []
    for robot in (prepared.plant.model, controller.model):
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
        run = run_controller(ready.prepared, ready.scenario.controllers[0], ready.controller)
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

    first = group[0].prepared
    robot = first.plant.model
    nv = robot.nv

    def stacked(values: list) -> Any:
        return None if values[0] is None else np.array([np.broadcast_to(v, (nv,)) for v in values])

    viscous = []
    for ready in group:
        friction = ready.prepared.plant.friction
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
            samples=False,  # a row keeps its metrics and final error, not its samples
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
        final = np.abs(result.final_error[i]).tolist()
        out[ready.row.id] = _ok_row(ready, result.step_metrics(i), final, metric_names)
    return out
