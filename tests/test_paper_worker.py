"""reproduce's second process: the same files as one process, and no process left behind."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from twolink_pin import fast_paths
from twolink_pin.studies import paper_worker
from twolink_pin.studies.paper_outputs import paper_files
from twolink_pin.studies.paper_session import PaperSession

pytestmark = pytest.mark.skipif(not paper_worker.can_fork(), reason="no second process here")

#: Wall-clock statistics of the constrained MPC's QP solves: they differ between any two runs.
SOLVE_TIMES = ("median_solve_time", "max_solve_time")


def _without_solve_times(doc):
    if isinstance(doc, dict):
        return {k: _without_solve_times(v) for k, v in doc.items() if k not in SOLVE_TIMES}
    if isinstance(doc, list):
        return [_without_solve_times(v) for v in doc]
    return doc


def _files(worker: bool) -> tuple[dict[str, bytes], bool]:
    with PaperSession(figures=True, worker=worker) as session:
        used = session._worker is not None
        table1, table2 = session.table1(), session.table2()
        section5, bound = session.section5(), session.minimum_time()
        return paper_files(table1, table2, section5, bound, render=session.render), used


def _children() -> set[int]:
    """This process's children (Linux)."""
    path = f"/proc/{os.getpid()}/task/{os.getpid()}/children"
    with open(path) as f:
        return {int(pid) for pid in f.read().split()}


@pytest.fixture(scope="module")
def serial_files():
    files, used = _files(worker=False)
    assert not used
    return files


def _assert_same_files(files, serial_files):
    assert list(files) == list(serial_files)
    for name in files:
        if name == "metrics.json":
            docs = [_without_solve_times(json.loads(f[name])) for f in (files, serial_files)]
            assert docs[0] == docs[1]
        elif name != "replay.html":  # its Meshcat objects get fresh uuids each time
            assert files[name] == serial_files[name], name  # figures and CSVs: the same bytes


def test_worker_gives_the_files_of_one_process(serial_files):
    before = _children()
    files, used = _files(worker=True)
    assert used
    _assert_same_files(files, serial_files)
    assert _children() <= before  # the child is reaped


@pytest.fixture
def mpc_only():
    """A scenario of one cheap run (figures are faked): the worker's protocol alone."""
    from twolink_pin.studies.controller_specs import MPCSpec
    from twolink_pin.studies.paper import paper_scenario

    return paper_scenario((MPCSpec(label="MPC", w0=3.5, zeta=0.9),))


def _fake_figures(trajectories, robot):
    return {"figure.png": f"{len(trajectories)} runs, pid {os.getpid()}".encode()}


def _drawn_by(figures) -> int:
    return int(figures["figure.png"].split()[-1])


def test_worker_protocol_runs_then_figures(mpc_only, monkeypatch):
    from twolink_pin.studies import paper_outputs
    from twolink_pin.studies.runner import run_scenario

    monkeypatch.setattr(paper_outputs, "paper_figures", _fake_figures)
    with paper_worker.PaperWorker.start(mpc_only, figures=True) as worker:
        (run,) = worker.runs()
        ours = run_scenario(mpc_only).runs[0]
        for name in ("t", "q", "v", "tau", "v_cmd", "ee"):
            np.testing.assert_array_equal(
                getattr(run.trajectory, name), getattr(ours.trajectory, name)
            )
        assert run.metrics == ours.metrics
        child = worker.pid
        figures = worker.render([run.trajectory] * 4, None)()
    assert figures["figure.png"].startswith(b"4 runs")
    assert _drawn_by(figures) == child


def test_a_failing_worker_is_replaced_by_this_process(mpc_only, monkeypatch):
    from twolink_pin.studies import paper_outputs

    def fail(*args):
        raise RuntimeError("the child fails")

    monkeypatch.setattr(paper_worker, "_child", fail)
    monkeypatch.setattr(paper_outputs, "paper_figures", _fake_figures)
    with paper_worker.PaperWorker.start(mpc_only, figures=True) as worker:
        assert worker.runs() is None
        figures = worker.render([None] * 4, None)()
    assert _drawn_by(figures) == os.getpid()


def test_a_worker_killed_after_its_runs_is_replaced(mpc_only, monkeypatch):
    from twolink_pin.studies import paper_outputs

    monkeypatch.setattr(paper_outputs, "paper_figures", _fake_figures)
    with paper_worker.PaperWorker.start(mpc_only, figures=True) as worker:
        (run,) = worker.runs()
        os.kill(worker.pid, 9)
        figures = worker.render([run.trajectory] * 4, None)()
    assert _drawn_by(figures) == os.getpid()


def test_a_session_left_early_kills_its_worker():
    before = _children()
    with PaperSession(figures=True, worker=True) as session:
        assert session._worker is not None
        pid = session._worker.pid
        assert pid in _children()
    assert _children() <= before
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)


def test_no_worker_with_fast_paths_off():
    with fast_paths.disabled():
        assert not paper_worker.can_fork()
        with PaperSession(figures=False, worker=True) as session:
            assert session._worker is None


def test_no_child_made_means_every_step_here(mpc_only, monkeypatch):
    def no_fork():
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(os, "fork", no_fork)
    assert paper_worker.PaperWorker.start(mpc_only, figures=True) is None
