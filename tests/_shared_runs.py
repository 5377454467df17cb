"""One simulation of a scenario per test process, shared by the tests that only read it.

Several tests check what a command makes of the same runs: ``compare paper.toml`` as a
table, as JSON and as a report folder; ``reproduce`` as a table, as JSON, as files.
Inside :func:`shared_runs`, the study runner's ``run_scenario`` (the one every command
and :mod:`twolink_pin.studies.paper` call, ``reproduce``'s Section 5 included) returns the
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


_ORIGINAL = runner.run_scenario


@contextmanager
def shared_runs() -> Iterator[None]:
    """While the block runs, equal scenarios are simulated once (see the module's text)."""
    saved = [(module, module.run_scenario) for module in _CALLERS]
    for module in _CALLERS:
        module.run_scenario = shared_run_scenario
    try:
        yield
    finally:
        for module, original in saved:
            module.run_scenario = original
