"""Signals that stop a command: SIGINT (Ctrl-C), SIGTERM and SIGHUP.

While :func:`stop_signals_raise` is active (the ``twolink-pin`` command runs
inside it), each of the three raises :class:`Interrupted`, a
``KeyboardInterrupt``, so that every ``finally`` and ``with`` block cleans up
the same way whichever signal came, and the command exits with ``128 + signum``
(130 for Ctrl-C) and no traceback.

Some libraries catch ``BaseException`` around their imports (trimesh, pulled in
by ``pinocchio.visualize`` and yourdfpy, does), which would swallow a Ctrl-C
that lands there. Such imports run inside :func:`deferred`: a signal that
arrives during the block is raised when the block ends (a signal that came
before the block is not raised again: a handler of the first Ctrl-C may hold
signals while it cleans up). :func:`check` raises a
signal that was delivered but swallowed all the same.

This module imports nothing heavy, so that the command line can install its
handlers before it imports numpy, scipy or Pinocchio.
"""

from __future__ import annotations

import signal

__all__ = [
    "STOP_SIGNALS",
    "Interrupted",
    "check",
    "deferred",
    "handled",
    "stop_signals_raise",
]

#: The signals that stop a command.
STOP_SIGNALS: tuple[int, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


class Interrupted(KeyboardInterrupt):
    """A signal (SIGINT, SIGTERM, SIGHUP) stopped the command.

    Attributes:
        signum: the signal number.
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_status(self) -> int:
        """The shell's convention: 128 + the signal number (130 for Ctrl-C)."""
        return 128 + self.signum


class _State:
    pending: int | None = None  # delivered and not yet handled by the command line
    arrived: int = 0  # stop signals delivered so far
    deferring: int = 0  # depth of deferred() blocks


_state = _State()


def _handler(signum: int, frame: object) -> None:
    _state.pending = signum
    _state.arrived += 1
    if not _state.deferring:
        raise Interrupted(signum)


def pending() -> int | None:
    """The stop signal that arrived and was not handled yet, or None."""
    return _state.pending


def handled() -> None:
    """Forget the stop signal that arrived: the command has reported it and ends with its status.

    For a command that catches the :class:`Interrupted` itself, says so in its own
    one line and returns ``128 + signum``; the command line then adds nothing.
    """
    _state.pending = None


def check() -> None:
    """Raise :class:`Interrupted` if a stop signal arrived and was not handled yet.

    Call it after code that may have swallowed the exception (a library that
    catches ``BaseException``).
    """
    if _state.pending is not None:
        raise Interrupted(_state.pending)


class deferred:  # noqa: N801 - used like a function: ``with deferred():``
    """Hold stop signals during the block and raise one that arrived meanwhile at its end.

    Blocks nest: the outermost one raises. A block that ends with an exception
    lets that exception go on (the signal stays pending for :func:`check`).
    """

    def __enter__(self) -> None:
        if not _state.deferring:
            self._arrived_before = _state.arrived
        _state.deferring += 1

    def __exit__(self, *exc: object) -> None:
        _state.deferring -= 1
        if _state.deferring or exc[0] is not None:
            return
        if _state.arrived != self._arrived_before and _state.pending is not None:
            raise Interrupted(_state.pending)


class stop_signals_raise:  # noqa: N801 - used like a function: ``with stop_signals_raise():``
    """Make SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` during the block.

    Signals ignored before (``nohup``, a background job) stay ignored; the
    previous handlers come back at the end. Outside the main thread it does
    nothing (Python runs signal handlers in the main thread only).
    """

    def __enter__(self) -> None:
        self._previous: dict[int, object] = {}
        _state.pending = None
        for signum in STOP_SIGNALS:
            try:
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, _handler)
            except ValueError:  # not the main thread
                break

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)  # type: ignore[arg-type]
        _state.pending = None
