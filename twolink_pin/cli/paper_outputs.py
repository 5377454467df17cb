"""Files written by ``twolink-pin reproduce --out DIR``: Section 5 of the paper, seen.

The comparison of Section 5 is MPC (``w0 = 3.5``, ``zeta = 0.9``) against LQ
(``R = 1/150``), i.e. the third row of each table. Written files:
``fig3_end_effector.png`` ... ``fig7_errors.png`` (with the constrained MPC
drawn beside the paper's two laws), ``mpc.csv``, ``lq.csv``, ``cmpc.csv``,
``metrics.json`` (the scenario, Section 5 with the minimum-time bound, both
tables, ours and the paper's) and ``replay.html``.
The nine files are written all or nothing (:func:`twolink_pin.outputs.write_outputs`).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..limits import check_speed
from ..outputs import write_outputs
from ..studies.comparison import Comparison
from ..studies.min_time import MinimumTimeResult
from ..studies.paper import SECTION5_R, SECTION5_W0, RowResult, lq_outer_loop, mpc_outer_loop


def write_paper_outputs(
    out: Path,
    table1: list[RowResult],
    table2: list[RowResult],
    section5: Comparison,
    bound: MinimumTimeResult,
    speed: float = 1.0,
) -> list[Path]:
    """Write the figures, trajectories, metrics and replay; return the paths.

    Every file is made in memory first and only then written, all or nothing,
    by :func:`twolink_pin.outputs.write_outputs`: a failure leaves ``out`` as it
    was (files of an earlier run included).
    """
    from ..visualization.plots import render_paper_figures
    from ..visualization.replay import replay_page
    from .reproduce import section5_dict

    check_speed(speed, "--speed")
    # Labels with the tunings ("MPC (w0 = 3.5, ζ = 0.9)", "LQ (R = 1/150)"): the
    # figures and the replay say which runs they show.
    mpc_run, lq_run, cmpc_run = section5.runs
    mpc = mpc_run.trajectory.with_label(mpc_outer_loop(SECTION5_W0).label)
    lq = lq_run.trajectory.with_label(lq_outer_loop(SECTION5_R).label)
    cmpc = cmpc_run.trajectory
    robot = section5.prepared.model
    doc = {
        "scenario": section5.scenario.to_dict(),
        "section5": section5_dict(section5, bound),
        "table1": [r.as_dict() for r in table1],
        "table2": [r.as_dict() for r in table2],
    }
    files = dict(render_paper_figures(mpc, lq, robot=robot, extra=[cmpc]))
    files["mpc.csv"] = mpc.csv_bytes()
    files["lq.csv"] = lq.csv_bytes()
    files["cmpc.csv"] = cmpc.csv_bytes()
    files["metrics.json"] = (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode()
    files["replay.html"] = replay_page([mpc, lq, cmpc], robot=robot, speed=speed).encode("utf-8")
    return write_outputs({out / name: data for name, data in files.items()})
