"""Shared fixtures, and how the suite's tests are spread over pytest-xdist's workers.

**Distribution** (``--dist loadgroup --no-loadscope-reorder``, see pyproject.toml): every
test belongs to a group, and a group runs on one worker. A test's group is its file,
so that a file's module fixtures (a reproduce run, a sweep, a browser page) are made
once, unless the test names its own group with ``@pytest.mark.xdist_group(NAME)``: a
heavy test with nothing to share (one example scenario's report, a benchmark script in a
process) runs in a group of its own, on whichever worker is free. Groups are handed out
in the order the workers collect them, which :func:`pytest_collection_modifyitems` sets:
the groups holding tests marked ``slow`` first (those with the most slow tests first),
then the others from the largest, so that what is left at the end of a run is short
and no worker waits long for the other.

**Workers** (``-n auto``): one more than the cores this process may use
(:func:`pytest_xdist_auto_num_workers`). Many tests wait on a child process, a browser
or a server, and a third worker fills that time: on this project's 2-core machine,
at load ~1, the whole suite took 262 s with three workers against 292 s with two
(1939 tests, one run each, one after the other).
"""

from __future__ import annotations

import pytest

from twolink_pin import PAPER_GRAVITY, load_two_link


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: the usable cores plus one (see the module's text)."""
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (cores or 1) + 1


@pytest.fixture(scope="session")
def paper_arm():
    """The bundled two-link arm with the paper's gravity (10 m/s^2)."""
    return load_two_link(gravity=PAPER_GRAVITY)


@pytest.fixture
def one_run_per_scenario():
    """For a test that only reads what is done with its runs: every scenario it runs that
    this process already ran (same scenario, same fast-path state) is not simulated again
    (``tests/_shared_runs.py``)."""
    from _shared_runs import shared_runs

    with shared_runs():
        yield


def group_of(item: pytest.Item) -> str:
    """The xdist group of a test: the one it names, else its file."""
    mark = item.get_closest_marker("xdist_group")
    if mark is not None:
        return str(mark.args[0] if mark.args else mark.kwargs.get("name", "default"))
    return item.nodeid.split("::", 1)[0]


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Put each test without a group of its own in its file's group; on an xdist worker,
    order the groups heaviest first (every worker collects the same order)."""
    groups: dict[str, list[pytest.Item]] = {}
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(group_of(item)))
        groups.setdefault(group_of(item), []).append(item)
    if not hasattr(config, "workerinput"):
        return  # one process (-n 0): the order of the files

    def weight(members: list[pytest.Item]) -> tuple[int, int]:
        slow = sum(item.get_closest_marker("slow") is not None for item in members)
        return (-slow, -len(members))

    ordered = sorted(groups.values(), key=weight)  # stable: ties keep the files' order
    items[:] = [item for members in ordered for item in members]
