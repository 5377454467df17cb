"""Helpers shared by the CLI tests: run ``twolink-pin`` in-process and check user errors."""

from __future__ import annotations

import signal
import tracemalloc
from contextlib import contextmanager

from twolink_pin.cli import main


def run(capsys, *argv):
    """``(exit status, stdout, stderr)`` of ``twolink-pin *argv``."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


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
    proves it by finishing well inside the bound.
    """

    def expired(signum, frame):
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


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
