"""Helpers shared by the CLI tests: run ``twolink-pin`` in-process and check user errors."""

from __future__ import annotations

import io
import signal
import time
import tracemalloc
import warnings
from contextlib import contextmanager, redirect_stderr, redirect_stdout

from twolink_pin.cli import main

#: Warnings that Python's default filters never show a user of the command.
HIDDEN_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


def run(capsys, *argv):
    """``(exit status, stdout, stderr)`` of ``twolink-pin *argv``."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def run_as_user(capfd, *argv):
    """``(exit status, stdout, stderr)`` of ``twolink-pin *argv`` run in-process, the
    streams as a user's terminal shows them: ``capfd`` also holds what C libraries
    write to file descriptors 1 and 2 (urdfdom does), and every warning that Python's
    default filters would print (each time it is raised, not once per place) follows
    what was written on stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        status = main([str(a) for a in argv])
    out, err = capfd.readouterr()
    for w in caught:
        if not issubclass(w.category, HIDDEN_WARNINGS):
            err += warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line)
    return status, out, err


def run_quietly(*argv) -> tuple[int, str, str]:
    """``(exit status, stdout, stderr)`` of ``twolink-pin *argv`` run in-process, for
    fixtures that cannot take ``capsys`` (module or session scope)."""
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main([str(a) for a in argv])
    return status, out.getvalue(), err.getvalue()


def assert_user_error(status, err, *fragments):
    """Exit status 2 and exactly one stderr line, containing every fragment, no traceback."""
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("twolink-pin"), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@contextmanager
def deadline(seconds: float):
    """Fail the test (instead of hanging) when the block runs longer than ``seconds``.

    SIGALRM on the main thread: a check that should refuse before any work
    proves it by finishing well inside the bound. The timer already running
    (the run's per-test timeout, ``timeout_method = "signal"``) is kept: it
    fires first when it is the sooner, and runs on after the block for what
    was left of it.
    """
    start = time.monotonic()
    outer_left = signal.getitimer(signal.ITIMER_REAL)[0]
    outer_first = 0 < outer_left <= seconds
    fired = []

    def expired(signum, frame):
        fired.append(signum)
        if outer_first and callable(previous):
            previous(signum, frame)  # the per-test timeout came first
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, outer_left if outer_first else seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if outer_left > 0 and not (outer_first and fired):
            left = outer_left - (time.monotonic() - start)
            signal.setitimer(signal.ITIMER_REAL, max(left, 1e-3))


@contextmanager
def peak_traced_bytes():
    """Measure the peak of Python/numpy allocations in the block: ``with ... as peak: ...``;
    then ``peak()`` is the peak [bytes] (numpy arrays are traced by ``tracemalloc``)."""
    tracemalloc.start()
    result = {"peak": 0}
    try:
        yield lambda: result["peak"]
    finally:
        result["peak"] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
