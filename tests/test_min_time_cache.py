"""Stored minimum-time solutions: the one that reproduce asks for is found, equals a fresh solve,
and is used only for its very problem, after it has been replayed and checked here."""

from __future__ import annotations

import json

import numpy as np
import pytest

from twolink_pin import fast_paths
from twolink_pin.studies import min_time_cache
from twolink_pin.studies.min_time import bundled_problems, minimum_time
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot
from twolink_pin.studies.paper_outputs import section5_minimum_time

#: A stored solution against the fresh solve on this machine: IPOPT is deterministic
#: here, another machine's last bits differ.
TIME_RTOL = 1e-9
TAU_ATOL = 1e-6  # N m
#: The replayed states against the solver's nodes (its constraint tolerance).
STATE_ATOL = 1e-7


@pytest.fixture(scope="module")
def fresh():
    return minimum_time(paper_robot(), Q0, Q_REF, 100.0, cache=False)


def test_reproduce_gets_the_stored_solution_without_casadi():
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from twolink_pin.studies.paper_outputs import section5_minimum_time\n"
        "r = section5_minimum_time()\n"
        "print(r.cached, r.success, 'casadi' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True", "False"], out.stderr


def test_the_stored_solution_equals_a_fresh_solve(fresh):
    """Never stale: the stored entry is the answer of today's code for its problem. If this
    fails, the code changed the answer: run python -m twolink_pin.studies.min_time
    --write-solutions."""
    stored = section5_minimum_time()
    assert stored.cached and not fresh.cached
    assert stored.time == pytest.approx(fresh.time, rel=TIME_RTOL)
    np.testing.assert_allclose(stored.tau, fresh.tau, rtol=0, atol=TAU_ATOL)
    np.testing.assert_allclose(stored.q, fresh.q, rtol=0, atol=STATE_ATOL)
    np.testing.assert_allclose(stored.v, fresh.v, rtol=0, atol=STATE_ATOL)
    assert [(s.label, s.status, s.iterations) for s in stored.starts] == [
        (s.label, s.status, s.iterations) for s in fresh.starts
    ]
    np.testing.assert_allclose(
        [s.time for s in stored.starts], [s.time for s in fresh.starts], rtol=TIME_RTOL
    )
    assert (stored.status, stored.success, stored.iterations) == (
        fresh.status,
        fresh.success,
        fresh.iterations,
    )


def test_every_bundled_problem_has_its_solution():
    from twolink_pin.studies import min_time_solutions

    stored = json.loads(min_time_solutions.SOLUTIONS_JSON)
    assert len(stored) == len(bundled_problems())
    for robot, q0, q_target, tau_max in bundled_problems():
        assert minimum_time(robot, q0, q_target, tau_max).cached


@pytest.mark.parametrize(
    "change",
    [
        {"tau_max": 100.0 * (1 + 1e-15)},
        {"q_target": [np.pi / 2, -np.pi / 2 + 1e-15]},
        {"gravity": 9.81},
        {"nodes": 199},
        {"tol": 1e-9},
        {"max_iter": 150},
        {"initial_time": 0.5},
    ],
)
def test_any_change_of_the_problem_misses(change, monkeypatch):
    """The key covers every input; a miss solves (here: the solve is replaced by a marker)."""
    from twolink_pin.studies import min_time

    monkeypatch.setattr(min_time, "_search", lambda *args: "solved")
    args = {"tau_max": 100.0, "q_target": Q_REF}
    kwargs = {k: v for k, v in change.items() if k not in ("tau_max", "q_target", "gravity")}
    args.update({k: v for k, v in change.items() if k in ("tau_max", "q_target")})
    robot = paper_robot()
    if "gravity" in change:
        from twolink_pin.models import robots

        robot = robots.load_robot("two_link", gravity=change["gravity"])
    assert minimum_time(robot, Q0, args["q_target"], args["tau_max"], **kwargs) == "solved"
    assert minimum_time(paper_robot(), Q0, Q_REF, 100.0).cached  # the unchanged problem hits


def test_the_source_of_the_solver_is_in_the_key(monkeypatch, tmp_path):
    robot = paper_robot()
    settings = {"nodes": 200}
    key = min_time_cache.problem_key(robot, Q0, Q_REF, [100.0, 100.0], settings)
    edited = tmp_path / "studies"
    edited.mkdir()
    for name in min_time_cache.SOURCES:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes((min_time_cache._PACKAGE / name).read_bytes())
    monkeypatch.setattr(min_time_cache, "_PACKAGE", tmp_path)
    assert min_time_cache.problem_key(robot, Q0, Q_REF, [100.0, 100.0], settings) == key
    (tmp_path / "studies/min_time.py").write_text("# another solver\n", encoding="utf-8")
    assert min_time_cache.problem_key(robot, Q0, Q_REF, [100.0, 100.0], settings) != key


def test_a_stored_solution_that_does_not_land_is_not_used(monkeypatch):
    from twolink_pin.studies import min_time, min_time_solutions

    doc = json.loads(min_time_solutions.SOLUTIONS_JSON)
    for entry in doc.values():
        entry["tau"][100][0] *= 0.99  # one interval's torque 1 % off: lands ~1e-4 rad away
    monkeypatch.setattr(min_time_solutions, "SOLUTIONS_JSON", json.dumps(doc))
    monkeypatch.setattr(min_time, "_search", lambda *args: "solved")
    assert minimum_time(paper_robot(), Q0, Q_REF, 100.0) == "solved"


def test_no_stored_solution_without_the_fast_paths(monkeypatch):
    from twolink_pin.studies import min_time

    monkeypatch.setattr(min_time, "_search", lambda *args: "solved")
    with fast_paths.disabled():
        assert minimum_time(paper_robot(), Q0, Q_REF, 100.0) == "solved"
    assert minimum_time(paper_robot(), Q0, Q_REF, 100.0, cache=False) == "solved"
