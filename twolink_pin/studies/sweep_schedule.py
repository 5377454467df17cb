"""The order in which a sweep hands out its chunks: the longest first.

A pool of ``N`` processes (or a Dask cluster) ends when its last chunk ends. A
chunk whose rows run on the zero-order-hold path (a constrained MPC, a PID or
any controller that keeps state, every ``dt`` of its own or at the scenario's
control rate; a noisy plant) costs seconds, where a chunk of 32 rows that share
a lock-step batch costs a fraction of one: handed out last, such a chunk runs
alone while the other processes wait. So chunks are handed out by their
estimated cost, the largest first (the classic longest-processing-time rule,
within 4/3 of the best makespan), and what they compute does not change: the
chunks are the same and the results are gathered by row id.

The estimate (:func:`chunk_seconds`) needs only the base scenario and the rows'
controllers, never a model: per row, the control periods it runs times what
one costs (:data:`SAMPLED_PERIOD_SECONDS`, plus the constrained MPC's QP step
from :func:`~twolink_pin.controllers.constrained_mpc_cost.qp_step_seconds`),
else its simulated seconds times :data:`CONTINUOUS_ROW_SECONDS_PER_S`; plus
:data:`ROW_SECONDS` for making each row's scenario. The constants were measured
on the project's 2-core machine (2026-12-17, load 1-2, the paper's arm); only
their ratios matter, and a wrong one only orders two chunks the other way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .sweep_evaluation import ChunkTask
from .sweep_results import JOINT_METRICS

#: One zero-order-hold control period of a controller evaluated by ``simulate``
#: (the law, the integrator across the period, the bookkeeping) [s].
SAMPLED_PERIOD_SECONDS: float = 1.5e-4
#: A row evaluated continuously (batched or alone) per simulated second [s/s]:
#: a 5-s run of the paper's arm in a 32-row batch, 3 ms.
CONTINUOUS_ROW_SECONDS_PER_S: float = 6e-4
#: Making one row's scenario, its checks and its controller [s].
ROW_SECONDS: float = 1e-3


def row_seconds(task: ChunkTask, controller: str, nv: int) -> float:
    """Estimated wall time of one row of ``controller`` (a label) in ``task`` [s]."""
    from .cmpc_spec import CMPCSpec

    scenario = task.scenario
    spec = next(s for s in scenario.controllers if s.label == controller)
    sim, noise = scenario.simulation, scenario.plant.noise
    duration = sim.duration
    rate = sim.control_rate if sim.control_rate > 0 else None
    own = spec.own_period()
    if rate is None and own is not None:
        rate = 1.0 / own[1]
    if rate is None and noise.active:
        rate = noise.rate
    if rate is None:
        return ROW_SECONDS + duration * CONTINUOUS_ROW_SECONDS_PER_S
    per_period = SAMPLED_PERIOD_SECONDS
    if isinstance(spec, CMPCSpec):
        from twolink_pin.controllers.constrained_mpc_cost import qp_step_seconds

        per_period += qp_step_seconds(spec.settings().horizon, nv)
    return ROW_SECONDS + max(1.0, math.ceil(duration * rate)) * per_period


def chunk_seconds(task: ChunkTask) -> float:
    """Estimated wall time of a chunk [s]: the sum of its rows' (:func:`row_seconds`)."""
    nv = max(1, sum(name.startswith(f"{JOINT_METRICS[0]}_") for name in task.metric_names))
    per: dict[str, float] = {}
    total = 0.0
    for row in task.rows:
        if row.controller not in per:
            per[row.controller] = row_seconds(task, row.controller, nv)
        total += per[row.controller]
    return total


def longest_first(tasks: Sequence[ChunkTask]) -> list[int]:
    """Indices of ``tasks`` by estimated cost, the largest first (ties: in grid order)."""
    costs = [chunk_seconds(task) for task in tasks]
    return sorted(range(len(tasks)), key=lambda k: (-costs[k], k))


__all__ = [
    "CONTINUOUS_ROW_SECONDS_PER_S",
    "ROW_SECONDS",
    "SAMPLED_PERIOD_SECONDS",
    "chunk_seconds",
    "longest_first",
    "row_seconds",
]
