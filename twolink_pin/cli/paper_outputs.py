"""Files written by ``twolink-pin reproduce --out DIR``: Section 5 of the paper, seen.

The comparison of Section 5 is MPC (``w0 = 3.5``, ``zeta = 0.9``) against LQ
(``R = 1/150``), i.e. the third row of each table. Written files:
``fig3_end_effector.png`` ... ``fig7_errors.png``, ``mpc.csv``, ``lq.csv``,
``metrics.json`` (both tables, ours and the paper's) and ``replay.html``.
The nine files are written all or nothing (:func:`twolink_pin.outputs.write_outputs`).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..limits import check_speed
from ..outputs import write_outputs
from ..studies.paper import (
    SECTION5_R,
    SECTION5_W0,
    RowResult,
    lq_outer_loop,
    mpc_outer_loop,
    paper_robot,
)


def section5_rows(table1: list[RowResult], table2: list[RowResult]) -> tuple[RowResult, RowResult]:
    """The MPC and LQ rows compared in Section 5."""
    mpc = next(r for r in table1 if r.parameters["w0"] == SECTION5_W0)
    lq = next(r for r in table2 if abs(r.parameters["R"] - SECTION5_R) < 1e-12)
    return mpc, lq


def write_paper_outputs(
    out: Path, table1: list[RowResult], table2: list[RowResult], speed: float = 1.0
) -> list[Path]:
    """Write the figures, trajectories, metrics and replay; return the paths.

    Every file is made in memory first and only then written, all or nothing,
    by :func:`twolink_pin.outputs.write_outputs`: a failure leaves ``out`` as it
    was (files of an earlier run included).
    """
    from ..visualization.plots import render_paper_figures
    from ..visualization.replay import replay_page

    check_speed(speed, "--speed")
    mpc_row, lq_row = section5_rows(table1, table2)
    # Labels with the tunings ("MPC (w0 = 3.5, ζ = 0.9)", "LQ (R = 1/150)"): the
    # figures and the replay say which runs they show.
    mpc = mpc_row.trajectory.with_label(mpc_outer_loop(SECTION5_W0).label)
    lq = lq_row.trajectory.with_label(lq_outer_loop(SECTION5_R).label)
    robot = paper_robot()
    doc = {
        "scenario": {
            "gravity": robot.gravity,
            "q0": mpc.q[0].tolist(),
            "q_ref": mpc.q_ref[0].tolist(),
            "duration": mpc.duration,
            "settling_band": mpc_row.metrics.band,
        },
        "section5": {
            "mpc": {**mpc_row.parameters, "metrics": mpc_row.metrics.as_dict()},
            "lq": {**lq_row.parameters, "metrics": lq_row.metrics.as_dict()},
        },
        "table1": [r.as_dict() for r in table1],
        "table2": [r.as_dict() for r in table2],
    }
    files = dict(render_paper_figures(mpc, lq, robot=robot))
    files["mpc.csv"] = mpc.csv_bytes()
    files["lq.csv"] = lq.csv_bytes()
    files["metrics.json"] = (json.dumps(doc, indent=2) + "\n").encode()
    files["replay.html"] = replay_page([mpc, lq], robot=robot, speed=speed).encode("utf-8")
    return write_outputs({out / name: data for name, data in files.items()})
