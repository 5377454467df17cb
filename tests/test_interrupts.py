"""Stop signals held by ``interrupts.deferred``, and the sweep executors that hand chunks over so.

A Ctrl-C that lands while a sweep writes a finished chunk must not cut the chunk:
every chunk a worker computed is kept whole, and none is handed over twice. The
signals here are real (``os.kill`` to this process) under the command line's handlers.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time

import pytest
from _signals import ctrl_c_raises

from twolink_pin import interrupts
from twolink_pin.studies import sweep_executors

#: Rows in each fake chunk, handed over one at a time so that a cut chunk shows.
ROWS_PER_CHUNK = 4
#: Seconds a fake worker takes for a chunk (long enough that two run when the signal lands).
CHUNK_SECONDS = 0.05


def _fake_chunk(task: int) -> list[tuple[int, int]]:
    time.sleep(CHUNK_SECONDS)
    return [(task, k) for k in range(ROWS_PER_CHUNK)]


def _ctrl_c() -> None:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.01)  # the handler runs here, between two bytecodes


def test_a_signal_in_a_deferred_block_is_raised_at_its_end():
    reached = []
    with ctrl_c_raises(), interrupts.stop_signals_raise():
        with pytest.raises(interrupts.Interrupted) as caught:
            with interrupts.deferred():
                _ctrl_c()
                reached.append("after the signal")
                with interrupts.deferred():  # the inner block of two does not raise
                    pass
                reached.append("after the inner block")
        assert caught.value.exit_status == 130
    assert reached == ["after the signal", "after the inner block"]


def test_a_signal_before_a_deferred_block_is_not_raised_again():
    """The cleanup after a first Ctrl-C may hold signals; only a second Ctrl-C stops it."""
    with ctrl_c_raises(), interrupts.stop_signals_raise():
        with pytest.raises(interrupts.Interrupted):
            _ctrl_c()
        assert interrupts.pending() == signal.SIGINT
        with interrupts.deferred():
            pass  # no signal came during the block: nothing is raised
        with pytest.raises(interrupts.Interrupted):
            with interrupts.deferred():
                _ctrl_c()


def _interrupt_in_the_first_chunk(run) -> list[tuple[int, int]]:
    """Run ``run(tasks, finished)`` with a Ctrl-C after the first row of the first chunk."""
    got: list[tuple[int, int]] = []

    def finished(rows):
        for row in rows:
            got.append(row)
            if len(got) == 1:
                _ctrl_c()

    with ctrl_c_raises(), interrupts.stop_signals_raise():
        with pytest.raises(interrupts.Interrupted):
            run(list(range(8)), finished)
    return got


def _assert_whole_chunks_once(got: list[tuple[int, int]]) -> None:
    assert len(got) == len(set(got)), "a row was handed over twice"
    chunks = {task for task, _ in got}
    assert len(got) == ROWS_PER_CHUNK * len(chunks), f"a chunk was cut: {got}"
    assert len(chunks) < 8, "the sweep went on after Ctrl-C"


def test_run_here_keeps_the_chunk_it_was_writing(monkeypatch):
    monkeypatch.setattr(sweep_executors, "evaluate_chunk", _fake_chunk)
    monkeypatch.setattr(sweep_executors, "_tune_malloc", lambda *a: None)
    got = _interrupt_in_the_first_chunk(sweep_executors.run_here)
    assert {task for task, _ in got} == {0}
    _assert_whole_chunks_once(got)


def test_run_pool_keeps_every_chunk_computed_once(monkeypatch):
    """The chunk being written and the chunks still running are all kept, each once."""
    monkeypatch.setattr(sweep_executors, "evaluate_chunk", _fake_chunk)
    monkeypatch.setattr(sweep_executors, "longest_first", lambda tasks: list(range(len(tasks))))
    monkeypatch.setattr(sweep_executors, "warm_imports", lambda *a: None)
    fork = multiprocessing.get_context("fork")
    monkeypatch.setattr(sweep_executors, "_pool_context", lambda: fork)

    got = _interrupt_in_the_first_chunk(lambda tasks, fin: sweep_executors.run_pool(2, tasks, fin))
    _assert_whole_chunks_once(got)
    assert len({task for task, _ in got}) >= 2  # the other process's chunk was waited for
