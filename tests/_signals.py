"""Signal dispositions for the tests that send SIGINT, SIGTERM or SIGHUP.

A process started with a signal ignored (``nohup``, a background job of a
script, some CI runners) passes the ignored disposition on to every child it
starts, and ``twolink-pin`` keeps an ignored signal ignored, as a user who ran
it under ``nohup`` asked. A test that presses Ctrl-C would then wait on a
command that never hears it, and fail. So the tests state the disposition they
need instead of inheriting the test runner's:

- a child that a test signals starts with the default disposition of the stop
  signals (``preexec_fn=``:data:`STOP_SIGNAL_DEFAULTS`), which is what a shell
  gives a command started from a terminal;
- an in-process test that needs Ctrl-C to raise ``KeyboardInterrupt`` installs
  Python's own handler for the block (:func:`ctrl_c_raises`), or is skipped,
  with the reason, where it cannot (outside the main thread).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

#: The signals that stop a ``twolink-pin`` command.
STOP_SIGNALS: tuple[int, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


def ignored(signum: int) -> bool:
    """Whether this process ignores ``signum`` (its children would inherit that)."""
    return signal.getsignal(signum) is signal.SIG_IGN


def _default_stop_signals() -> None:
    # Runs in the child, between fork and exec.
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_DFL)


#: ``preexec_fn`` of a child that a test signals: SIGINT, SIGTERM and SIGHUP
#: start with their default disposition, even where this process ignores them.
STOP_SIGNAL_DEFAULTS = _default_stop_signals


@contextmanager
def ctrl_c_raises() -> Iterator[None]:
    """Make SIGINT raise ``KeyboardInterrupt`` in this process during the block.

    ``_thread.interrupt_main()`` does nothing while SIGINT is ignored, so a
    test that relies on it would wait forever under ``nohup``. Skips, with the
    reason, outside the main thread (only the main thread can set a handler).
    """
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("a SIGINT handler can only be installed from the main thread")
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
