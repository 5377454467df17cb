"""The paper's Section 5 as data and files: the minimum-time bound, the JSON, the figures.

The comparison of Section 5 is MPC (``w0 = 3.5``, ``zeta = 0.9``) against LQ
(``R = 1/150``), i.e. the third row of each table, beside the constrained MPC
under ``|tau| <= 100 N m`` and the PID of David and Robles [24] on the same torque
budget (:data:`~twolink_pin.studies.paper.SECTION5_PID`), each settling time also
given as a ratio to the minimum-time maneuver under the same limit (:func:`section5_minimum_time`).
:func:`paper_files` makes, in memory, what ``twolink-pin reproduce --out DIR``
writes: ``fig3_end_effector.png`` ... ``fig7_errors.png`` (the constrained MPC
and the PID drawn beside the paper's two laws), ``mpc.csv``, ``lq.csv``, ``cmpc.csv``,
``pid.csv``,
``metrics.json`` (the scenario, Section 5 with the minimum-time bound, both
tables, ours and the paper's) and ``replay.html``.
"""

from __future__ import annotations

import json
from dataclasses import replace

from .comparison import Comparison, Run
from .min_time import MinimumTimeResult
from .paper import (
    Q0,
    Q_REF,
    SECTION5_R,
    SECTION5_TAU_MAX,
    SECTION5_W0,
    RowResult,
    lq_outer_loop,
    mpc_outer_loop,
    paper_robot,
)


def section5_minimum_time() -> MinimumTimeResult:
    """The minimum-time maneuver of Section 5 under the constrained MPC's budget."""
    from .min_time import minimum_time

    return minimum_time(paper_robot(), Q0, Q_REF, SECTION5_TAU_MAX)


def settling(run: Run) -> float | None:
    """When both joints have settled [s] (``None`` if one never does)."""
    times = run.metrics.settling_time
    return None if any(t is None for t in times) else max(times)


def section5_dict(section5: Comparison, bound: MinimumTimeResult) -> dict:
    """The JSON of Section 5: each run's metrics, the minimum time and each run's ratio to it."""
    runs = []
    for run in section5.runs:
        doc = run.to_dict()
        settle = settling(run) if run.ok else None
        doc["settling_over_minimum_time"] = None if settle is None else settle / bound.time
        runs.append(doc)
    return {
        "tau_max": SECTION5_TAU_MAX,
        "minimum_time": {"time": bound.time, "status": bound.status, "success": bound.success},
        "runs": runs,
    }


def paper_files(
    table1: list[RowResult],
    table2: list[RowResult],
    section5: Comparison,
    bound: MinimumTimeResult,
    speed: float = 1.0,
) -> dict[str, bytes]:
    """Every file of ``reproduce --out``, by name, in memory (nothing is written)."""
    from ..visualization.plots import render_paper_figures
    from ..visualization.replay import replay_page

    # Labels with the tunings ("MPC (w0 = 3.5, ζ = 0.9)", "LQ (R = 1/150)"): the
    # figures and the replay say which runs they show.
    mpc_run, lq_run, cmpc_run, pid_run = section5.runs
    mpc = mpc_run.trajectory.with_label(mpc_outer_loop(SECTION5_W0).label)
    lq = lq_run.trajectory.with_label(lq_outer_loop(SECTION5_R).label)
    cmpc = cmpc_run.trajectory
    pid = pid_run.trajectory.with_label(replace(pid_run.spec, label="").default_label())
    robot = section5.prepared.model
    doc = {
        "scenario": section5.scenario.to_dict(),
        "section5": section5_dict(section5, bound),
        "table1": [r.as_dict() for r in table1],
        "table2": [r.as_dict() for r in table2],
    }
    files = dict(render_paper_figures(mpc, lq, robot=robot, extra=[cmpc, pid]))
    files["mpc.csv"] = mpc.csv_bytes()
    files["lq.csv"] = lq.csv_bytes()
    files["cmpc.csv"] = cmpc.csv_bytes()
    files["pid.csv"] = pid.csv_bytes()
    files["metrics.json"] = (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode()
    files["replay.html"] = replay_page([mpc, lq, cmpc, pid], robot=robot, speed=speed).encode(
        "utf-8"
    )
    return files


__all__ = ["paper_files", "section5_dict", "section5_minimum_time", "settling"]
