"""One simulation of a scenario per test process, shared by the tests that only read it.

Several tests check what a command makes of the same runs: ``compare paper.toml`` as a
table, as JSON and as a report folder; ``reproduce`` as a table, as JSON, as files.
Inside :func:`shared_runs`, the study runner's ``run_scenario`` (the one every command
and :mod:`twolink_pin.studies.paper` call) and ``reproduce``'s Section 5
(:meth:`~twolink_pin.studies.paper_session.PaperSession.section5`, the same runs as
:func:`~twolink_pin.studies.paper.section5_comparison`) return the
:class:`~twolink_pin.studies.comparison.Comparison` already made in this process for
an equal scenario with the fast paths in the same state; the first call runs it. A
``Comparison`` is frozen, so a reader cannot change what the next one reads.

Only for tests whose subject is what is done with the runs (printing, writing, the
command's messages): a test that compares two runs, or asks that a second run gives
what the first gave, must not use it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from twolink_pin import fast_paths
from twolink_pin.studies import paper, runner
from twolink_pin.studies.paper_session import PaperSession

#: The xdist group of the tests that run ``reproduce`` (or Section 5) and only read its
#: runs: one worker, so that Section 5 is simulated once in the whole run.
REPRODUCE_GROUP = pytest.mark.xdist_group("reproduce")
#: (scenario, fast paths on) and the comparison made for it, in this process.
_MADE: list[tuple[tuple[object, bool], object]] = []
#: The modules whose ``run_scenario`` the commands call.
_CALLERS = (runner, paper)


def _made_once(scenario, make):
    """The comparison made for ``scenario`` in this process, else ``make()``'s, kept."""
    key = (scenario, fast_paths.enabled())
    for made_key, comparison in _MADE:
        if made_key == key:
            return comparison
    comparison = make()
    _MADE.append((key, comparison))
    return comparison


def shared_run_scenario(scenario):
    """``runner.run_scenario(scenario)``, made once per equal scenario in this process."""
    return _made_once(scenario, lambda: _ORIGINAL(scenario))


def _made(scenario) -> bool:
    key = (scenario, fast_paths.enabled())
    return any(made_key == key for made_key, _ in _MADE)


def _shared_section5(session):
    """``PaperSession.section5``: Section 5's runs, made once per process (its scenario is
    always :func:`~twolink_pin.studies.paper.paper_scenario`)."""
    return _made_once(paper.paper_scenario(), lambda: _ORIGINAL_SECTION5(session))


def _session_init(session, *, figures: bool, worker: bool = True) -> None:
    """``PaperSession(...)``, without its second process once Section 5 is made: that
    process would simulate the PID again (and wait to hand it over) for nothing; the
    figures are then drawn here, the same bytes (``tests/test_paper_worker.py``)."""
    _ORIGINAL_INIT(session, figures=figures, worker=worker and not _made(paper.paper_scenario()))


_ORIGINAL = runner.run_scenario
_ORIGINAL_SECTION5 = PaperSession.section5
_ORIGINAL_INIT = PaperSession.__init__


@contextmanager
def shared_runs() -> Iterator[None]:
    """While the block runs, equal scenarios are simulated once (see the module's text)."""
    saved = [(module, module.run_scenario) for module in _CALLERS]
    for module in _CALLERS:
        module.run_scenario = shared_run_scenario
    PaperSession.section5, PaperSession.__init__ = _shared_section5, _session_init
    try:
        yield
    finally:
        PaperSession.section5, PaperSession.__init__ = _ORIGINAL_SECTION5, _ORIGINAL_INIT
        for module, original in saved:
            module.run_scenario = original
