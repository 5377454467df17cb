"""A second process for ``reproduce``: Section 5's longest run, then Figures 3-7.

``reproduce`` simulates Tables 1 and 2 and Section 5's four controllers and,
with ``--out``, renders Figures 3-7 from Section 5's runs. The PID's 10,000
sampled periods and the constrained MPC's 1000 QP steps are most of the
simulated work, and the figures (with matplotlib's import) most of the rest;
none of them needs another's result until the files are made. On a machine
with two cores or more, :meth:`PaperWorker.start` forks the process as soon
as the modules of a run are imported. The child:

1. simulates the scenario it is given (Section 5 with the PID alone:
   :func:`~twolink_pin.studies.runner.run_scenario`) and sends its runs back,
   while the parent simulates the tables and the other controllers;
2. with figures wanted, imports matplotlib and the figures' modules while
   the parent finishes, then renders Figures 3-7 from the trajectories the
   parent sends (:func:`~twolink_pin.studies.paper_outputs.paper_figures` of
   all four runs, labelled) while the parent makes the CSVs, the JSON and the
   replay.

The child runs the parent's code on a copy of the parent's data, so its runs
and figures are the bits the parent would compute (tested: a run depends on
its scenario's robot, plant, reference and simulation, not on the other
controllers beside it). Any failure in it
(an error, a crash, a message that does not come) makes the parent do that
work itself, so results and error messages are the plain path's. The child
ends silently on SIGINT, SIGTERM and SIGHUP (the parent reports them), and
ends when the parent's end of the pipe closes; the parent kills and reaps it
when it stops early. Like every fast path it is off with
``TWOLINK_PIN_FAST_PATHS=0`` (:mod:`twolink_pin.fast_paths`), and it is not
used where ``os.fork`` is not Linux's or the process may use one core only.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
from collections.abc import Sequence
from typing import BinaryIO

from .. import fast_paths
from ..interrupts import STOP_SIGNALS

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot_model import RobotModel
    from ..simulation.trajectory import Trajectory
    from .comparison import Run
    from .scenario import Scenario

__all__ = ["PaperWorker", "can_fork"]


def can_fork() -> bool:
    """True where a second process can run beside this one: Linux, two cores or more,
    fast paths on."""
    if not fast_paths.enabled() or not sys.platform.startswith("linux"):
        return False
    return len(os.sched_getaffinity(0)) >= 2


def _send(stream: BinaryIO, message: object) -> None:
    pickle.dump(message, stream, protocol=pickle.HIGHEST_PROTOCOL)
    stream.flush()


def _child(scenario: Scenario, figures: bool, inbox: BinaryIO, outbox: BinaryIO) -> None:
    """What the forked process does (its exceptions end it; the parent then does the work)."""
    from .runner import run_scenario

    comparison = run_scenario(scenario)
    _send(outbox, ("runs", comparison.runs))
    if not figures:
        return
    from .paper_outputs import import_figure_modules, paper_figures

    import_figure_modules()  # while the parent finishes its runs
    trajectories = pickle.load(inbox)
    _send(outbox, ("figures", paper_figures(trajectories, comparison.prepared.model)))


class PaperWorker:
    """The forked child of :meth:`start`: :meth:`runs`, then :meth:`render`.

    :meth:`runs` returns ``None`` when the child failed (the caller then runs
    them itself); :meth:`render` draws the figures here when it did.
    """

    def __init__(self, pid: int, to_child: BinaryIO, from_child: BinaryIO, figures: bool):
        self.pid = pid
        self._to_child: BinaryIO | None = to_child
        self._from_child: BinaryIO | None = from_child
        self._figures = figures
        self._broken = False

    @classmethod
    def start(cls, scenario: Scenario, *, figures: bool) -> PaperWorker | None:
        """Fork a child that simulates ``scenario`` and, with ``figures``, then renders
        Figures 3-7; ``None`` where :func:`can_fork` says no or no child can be made."""
        if not can_fork():
            return None
        for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
            try:
                stream.flush()
            except (OSError, ValueError):  # pragma: no cover - a closed stream
                pass
        fds: list[int] = []
        try:
            fds.extend(os.pipe())
            fds.extend(os.pipe())
            pid = os.fork()
        except OSError:  # no descriptor, process or memory left: every step runs here
            for fd in fds:
                os.close(fd)
            return None
        down_read, down_write, up_read, up_write = fds
        if pid == 0:  # pragma: no cover - the child's lines run in the child only
            status = 1
            try:
                for number in STOP_SIGNALS:
                    signal.signal(number, signal.SIG_DFL)
                os.close(down_write)
                os.close(up_read)
                with os.fdopen(down_read, "rb") as inbox, os.fdopen(up_write, "wb") as outbox:
                    _child(scenario, figures, inbox, outbox)
                status = 0
            except BaseException:  # noqa: BLE001 - the parent does the work instead
                pass
            finally:
                os._exit(status)
        os.close(down_read)
        os.close(up_write)
        return cls(pid, os.fdopen(down_write, "wb"), os.fdopen(up_read, "rb"), figures)

    def _receive(self, kind: str) -> object | None:
        if self._broken or self._from_child is None:
            return None
        try:
            message = pickle.load(self._from_child)
        except Exception:  # noqa: BLE001 - EOF, a crash, a partial message
            message = None
        if not (isinstance(message, tuple) and len(message) == 2 and message[0] == kind):
            self._broken = True
            return None
        return message[1]

    def runs(self) -> tuple[Run, ...] | None:
        """The child's runs, in the order of its scenario's controllers; ``None`` if it
        failed."""
        runs = self._receive("runs")
        return runs if isinstance(runs, tuple) else None

    def render(self, trajectories: Sequence[Trajectory], robot: RobotModel):
        """A :data:`~twolink_pin.studies.paper_outputs.FigureRenderer`: the trajectories
        are sent to the child now; what it returns gives the PNGs, drawn here instead
        if the child failed."""
        from .paper_outputs import paper_figures

        sent = False
        if not self._broken and self._to_child is not None and self._figures:
            try:
                _send(self._to_child, list(trajectories))
                sent = True
            except Exception:  # noqa: BLE001 - the child is gone
                self._broken = True

        def figures() -> dict[str, bytes]:
            drawn = self._receive("figures") if sent else None
            if isinstance(drawn, dict):
                return drawn
            return paper_figures(trajectories, robot)

        return figures

    def close(self) -> None:
        """End the child (killed if still running) and reap it; safe to call twice."""
        for stream in (self._to_child, self._from_child):
            if stream is not None:
                try:
                    stream.close()
                except OSError:  # pragma: no cover - a broken pipe on close
                    pass
        self._to_child = self._from_child = None
        if self.pid:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:  # pragma: no cover - already reaped
                pass
            try:
                os.waitpid(self.pid, 0)
            except ChildProcessError:  # pragma: no cover - already reaped
                pass
            self.pid = 0

    def __enter__(self) -> PaperWorker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
