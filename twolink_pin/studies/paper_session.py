"""``reproduce``'s steps, with Section 5's PID and the figures in a second process.

:class:`PaperSession` is what ``twolink-pin reproduce`` runs, step by step
(its progress bar names each): Table 1, Table 2, Section 5, the minimum time
and, with ``--out``, the files. Entered, it starts a
:class:`~twolink_pin.studies.paper_worker.PaperWorker` that simulates the
PID (:data:`~twolink_pin.studies.paper.SECTION5_PID`, the longest run beside
the constrained MPC) while this process simulates the
tables and the other controllers, and then, with figures wanted, renders
Figures 3-7 (:meth:`PaperSession.render`) while this process makes the other
files. Without a worker (one core, fast paths off, not Linux) every step
runs here as :mod:`twolink_pin.studies.paper` runs it; where the child fails,
its share is done here. The results are the same bits either way
(``tests/test_paper_worker.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

from .comparison import Comparison, Run
from .paper import (
    SECTION5_CONTROLLERS,
    SECTION5_PID,
    RowResult,
    paper_scenario,
    reproduce_table1,
    reproduce_table2,
    section5_comparison,
)
from .paper_outputs import render_here, section5_minimum_time
from .paper_worker import PaperWorker
from .runner import prepare, run_controller

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot_model import RobotModel
    from ..simulation.trajectory import Trajectory
    from .min_time import MinimumTimeResult

__all__ = ["WORKER_RUNS", "PaperSession"]

#: Section 5's controllers simulated by the worker (their indices): the PID.
WORKER_RUNS: tuple[int, ...] = (SECTION5_CONTROLLERS.index(SECTION5_PID),)


class PaperSession:
    """Tables 1 and 2, Section 5, its minimum time and its figures (a context manager).

    Args:
        figures: Figures 3-7 will be asked for (:meth:`render`).
        worker: use a second process where one can run (``False``: every step here).
    """

    def __init__(self, *, figures: bool, worker: bool = True):
        self._figures = figures
        self._use_worker = worker
        self._worker: PaperWorker | None = None

    def __enter__(self) -> PaperSession:
        if self._use_worker:
            theirs = paper_scenario(tuple(SECTION5_CONTROLLERS[k] for k in WORKER_RUNS))
            self._worker = PaperWorker.start(theirs, figures=self._figures)
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """End the worker, if any (killed if it still runs)."""
        if self._worker is not None:
            self._worker.close()
            self._worker = None

    def table1(self) -> list[RowResult]:
        return reproduce_table1()

    def table2(self) -> list[RowResult]:
        return reproduce_table2()

    def section5(self) -> Comparison:
        """Section 5's four runs: :func:`~twolink_pin.studies.paper.section5_comparison`'s,
        the worker's share simulated by the worker."""
        if self._worker is None:
            return section5_comparison()
        prepared = prepare(paper_scenario())
        specs = prepared.scenario.controllers
        here = [k for k in range(len(specs)) if k not in WORKER_RUNS]
        runs: dict[int, Run] = {k: run_controller(prepared, specs[k]) for k in here}
        theirs = self._worker.runs()
        if theirs is not None and len(theirs) == len(WORKER_RUNS):
            runs.update(zip(WORKER_RUNS, theirs, strict=True))
        else:  # the worker failed: its share is simulated here
            runs.update({k: run_controller(prepared, specs[k]) for k in WORKER_RUNS})
        return Comparison(prepared.scenario, prepared, tuple(runs[k] for k in range(len(specs))))

    def minimum_time(self) -> MinimumTimeResult:
        return section5_minimum_time()

    def render(self, trajectories: Sequence[Trajectory], robot: RobotModel):
        """A :data:`~twolink_pin.studies.paper_outputs.FigureRenderer`: the worker's, else
        this process's."""
        if self._worker is not None and self._figures:
            return self._worker.render(trajectories, robot)
        return render_here(trajectories, robot)
