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
from collections.abc import Callable, Sequence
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

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot_model import RobotModel
    from ..simulation.trajectory import Trajectory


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


def paper_trajectories(section5: Comparison) -> list[Trajectory]:
    """Section 5's runs as Figures 3-7 and the replay draw them: MPC, LQ, constrained MPC, PID.

    Labels with the tunings (``"MPC (w0 = 3.5, ζ = 0.9)"``, ``"LQ (R = 1/150)"``):
    the figures and the replay say which runs they show.
    """
    mpc_run, lq_run, cmpc_run, pid_run = section5.runs
    return [
        mpc_run.trajectory.with_label(mpc_outer_loop(SECTION5_W0).label),
        lq_run.trajectory.with_label(lq_outer_loop(SECTION5_R).label),
        cmpc_run.trajectory,
        pid_run.trajectory.with_label(replace(pid_run.spec, label="").default_label()),
    ]


def import_figure_modules() -> None:
    """Import what :func:`paper_figures` draws with (matplotlib, its Agg canvas)."""
    import matplotlib.backends.backend_agg  # noqa: F401 - savefig's canvas
    import matplotlib.figure  # noqa: F401

    from ..visualization import plots  # noqa: F401


def paper_figures(trajectories: Sequence[Trajectory], robot: RobotModel) -> dict[str, bytes]:
    """Figures 3-7 of :func:`paper_trajectories`'s runs, PNG bytes by file name."""
    from ..visualization.plots import render_paper_figures

    mpc, lq, *extra = trajectories
    return dict(render_paper_figures(mpc, lq, robot=robot, extra=extra))


#: How :func:`paper_files` gets its figures: called with the trajectories and the robot
#: when the other files are still to be made, it returns what gives the PNGs once they are.
FigureRenderer = Callable[["Sequence[Trajectory]", "RobotModel"], Callable[[], dict[str, bytes]]]


def render_here(trajectories: Sequence[Trajectory], robot: RobotModel):
    """:data:`FigureRenderer` in this process: the figures drawn when they are asked for."""
    return lambda: paper_figures(trajectories, robot)


def paper_files(
    table1: list[RowResult],
    table2: list[RowResult],
    section5: Comparison,
    bound: MinimumTimeResult,
    speed: float = 1.0,
    render: FigureRenderer = render_here,
) -> dict[str, bytes]:
    """Every file of ``reproduce --out``, by name, in memory (nothing is written).

    ``render`` gets the figures: it is handed the trajectories before the
    CSVs, the JSON and the replay are made, and its answer is read after them
    (:class:`~twolink_pin.studies.paper_worker.PaperWorker` draws them meanwhile
    in a second process).
    """
    from ..visualization.replay import replay_page

    trajectories = paper_trajectories(section5)
    mpc, lq, cmpc, pid = trajectories
    robot = section5.prepared.model
    figures = render(trajectories, robot)
    doc = {
        "scenario": section5.scenario.to_dict(),
        "section5": section5_dict(section5, bound),
        "table1": [r.as_dict() for r in table1],
        "table2": [r.as_dict() for r in table2],
    }
    files = {
        "mpc.csv": mpc.csv_bytes(),
        "lq.csv": lq.csv_bytes(),
        "cmpc.csv": cmpc.csv_bytes(),
        "pid.csv": pid.csv_bytes(),
        "metrics.json": (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode(),
        "replay.html": replay_page(trajectories, robot=robot, speed=speed).encode("utf-8"),
    }
    return {**figures(), **files}


__all__ = [
    "FigureRenderer",
    "import_figure_modules",
    "paper_figures",
    "paper_files",
    "paper_trajectories",
    "render_here",
    "section5_dict",
    "section5_minimum_time",
    "settling",
]
