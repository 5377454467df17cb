"""Progress of one long run: the simulator's hook and a terminal bar for it.

A run reports how far it has got through a callback ``progress(t_done, t_end)``
(simulated time done and the run's duration, both [s]). The simulator wraps the
callback in a :class:`RunProgress`, which calls it with strictly increasing
``t_done`` at most once every :data:`REPORT_INTERVAL` seconds of wall time, and
once more with ``t_done == t_end`` when the run has finished. Without a
callback the simulator does no work for it at all.

:func:`terminal_progress` makes the callback a command line passes: a tqdm bar
on stderr when stderr is a terminal, shown only once the run has taken
:data:`SHOW_AFTER` seconds (a short run draws nothing) and cleared when it
ends; in a pipe it draws nothing, as the sweep's and ``reproduce``'s bars.
:func:`terminal_steps` is the same for a phase of named steps (a sweep's checks).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

#: ``progress(t_done, t_end)``: simulated time done and the run's duration [s].
ProgressCallback = Callable[[float, float], None]

#: Least wall time [s] between two calls of a run's progress callback.
REPORT_INTERVAL = 0.1

#: Wall time [s] a run must have taken before :func:`terminal_progress` draws its bar.
SHOW_AFTER = 1.0


class RunProgress:
    """The simulator's side of a progress callback: throttled, increasing, finished once.

    Args:
        callback: ``progress(t_done, t_end)``.
        t_end: the run's duration [s].
        interval: least wall time [s] between two calls before the end
            (default :data:`REPORT_INTERVAL`, read when the run starts).
    """

    __slots__ = ("_callback", "_last", "_next", "interval", "t_end")

    def __init__(
        self, callback: ProgressCallback, t_end: float, interval: float | None = None
    ) -> None:
        self._callback = callback
        self.t_end = float(t_end)
        self.interval = float(REPORT_INTERVAL if interval is None else interval)
        self._last = -1.0
        self._next = 0.0

    def __call__(self, t: float) -> None:
        """The run has reached simulated time ``t`` [s] (called once a period or a stage)."""
        if t <= self._last or t >= self.t_end:
            return
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + self.interval
        self._last = t
        self._callback(t, self.t_end)

    def finish(self) -> None:
        """The run has ended: the callback's last call, ``(t_end, t_end)``."""
        self._last = self.t_end
        self._callback(self.t_end, self.t_end)


class _ShownBar:
    """A tqdm bar on the screen (``_bar``), or none: whether it shows, and clearing it."""

    _bar: Any = None

    @property
    def shown(self) -> bool:
        """Whether the bar is on the screen now."""
        return self._bar is not None

    def close(self) -> None:
        """Clear the bar, if drawn (also when the work failed); idempotent."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class TerminalProgress(_ShownBar):
    """A progress callback drawing a tqdm bar of simulated seconds (see :func:`terminal_progress`).

    Attributes:
        desc: the bar's label (the command's name).
        enabled: whether a bar may be drawn at all (the stream is a terminal).
        show_after: wall time [s] from creation before the bar is drawn.
    """

    def __init__(self, desc: str, stream: TextIO, enabled: bool, show_after: float) -> None:
        self.desc = desc
        self.enabled = enabled
        self.show_after = float(show_after)
        self._stream = stream
        self._started = time.monotonic()
        self._bar: Any = None

    def __call__(self, t_done: float, t_end: float) -> None:
        if self._bar is None:
            if not self.enabled or t_done >= t_end:
                return
            if time.monotonic() - self._started < self.show_after:
                return
            self._bar = _tqdm_bar(self.desc, t_end, self._stream)
            # Its elapsed time counts from the run's start, not from the bar's.
            self._bar.start_t -= time.monotonic() - self._started
        self._bar.n = min(t_done, t_end)
        self._bar.refresh()
        if t_done >= t_end:
            self.close()

    def close(self) -> None:
        """Clear the bar, if drawn (also when the run failed); idempotent."""
        super().close()
        self.enabled = False  # a finished run draws no second bar


def terminal_progress(
    desc: str,
    *,
    enabled: bool | None = None,
    stream: TextIO | None = None,
    show_after: float = SHOW_AFTER,
) -> TerminalProgress:
    """The progress callback of one run for a command line.

    Args:
        desc: the bar's label (``"simulate"``).
        enabled: ``False`` (``--quiet``): never a bar; ``None``: when ``stream``
            is a terminal (``stream.isatty()``); ``True``: on any stream.
        stream: where the bar is drawn (default ``sys.stderr``).
        show_after: wall time [s] the run must have taken before the bar is drawn.

    Pass it as ``progress=`` to
    :func:`~twolink_pin.studies.runner.run_controller` (or
    :func:`~twolink_pin.simulation.simulator.simulate`).
    """
    stream = sys.stderr if stream is None else stream
    enabled = _drawable(stream) if enabled is None else enabled
    return TerminalProgress(desc, stream, enabled, show_after)


class StepProgress(_ShownBar):
    """A one-line bar of a phase made of named steps (``desc (rows): 2/5 ...``), or nothing.

    :meth:`step` names the step that starts; :meth:`close` clears the line.
    """

    def __init__(self, bar: Any, desc: str = "") -> None:
        self._bar = bar
        self._desc = desc
        self._steps = 0

    def step(self, name: str) -> None:
        """The previous step is done and ``name`` starts."""
        if self._bar is None:
            return
        self._bar.set_description_str(f"{self._desc} ({name})", refresh=False)
        self._bar.n = self._steps
        self._bar.refresh()  # every step drawn (update() skips those within 0.1 s)
        self._steps += 1


def terminal_steps(
    desc: str, steps: int, *, enabled: bool | None = None, stream: TextIO | None = None
) -> StepProgress:
    """A one-line bar of ``steps`` named steps on a terminal (see :func:`terminal_progress`
    for ``enabled`` and ``stream``); in a pipe, a :class:`StepProgress` that draws nothing."""
    stream = sys.stderr if stream is None else stream
    enabled = _drawable(stream) if enabled is None else enabled
    if not enabled:
        return StepProgress(None)
    import shutil

    import tqdm

    tqdm.tqdm.monitor_interval = 0
    size = shutil.get_terminal_size((80, 24))
    bar = tqdm.tqdm(
        total=steps, file=stream, desc=desc, leave=False, ncols=min(size.columns, 100),
        nrows=size.lines, bar_format="{desc}: {n}/{total} {bar} {elapsed}",
    )  # fmt: skip
    return StepProgress(bar, desc)


def _drawable(stream: TextIO) -> bool:
    """Whether a bar may be drawn on ``stream``: it is a terminal (``stream.isatty()``)."""
    isatty = getattr(stream, "isatty", None)
    return bool(isatty()) if callable(isatty) else False


def _tqdm_bar(desc: str, total: float, stream: TextIO) -> Any:
    import shutil

    import tqdm

    tqdm.tqdm.monitor_interval = 0  # no monitor thread
    # A terminal that reports no size (a fresh pseudo-terminal says 0 x 0, which tqdm
    # takes for "no room" and then draws nothing) gets 80 x 24.
    size = shutil.get_terminal_size((80, 24))
    return tqdm.tqdm(
        total=total, file=stream, desc=desc, leave=False, ncols=min(size.columns, 100),
        nrows=size.lines,
        bar_format="{desc}: {n:.1f}/{total:g} s simulated {bar} {elapsed}<{remaining}",
    )  # fmt: skip


__all__ = [
    "REPORT_INTERVAL",
    "SHOW_AFTER",
    "ProgressCallback",
    "RunProgress",
    "StepProgress",
    "TerminalProgress",
    "terminal_progress",
    "terminal_steps",
]
