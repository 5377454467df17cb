"""``twolink-pin min-time``: the bound from the command line, and its user errors."""

from __future__ import annotations

import json

import pytest
from _cli import assert_user_error

from twolink_pin import cli
from twolink_pin.cli.min_time import add_min_time


@pytest.fixture
def run(monkeypatch, capsys):
    """``(status, stdout, stderr)`` of ``twolink-pin *argv``, with min-time registered."""
    build = cli.build_parser

    def build_with_min_time():
        parser = build()
        sub = parser._subparsers._group_actions[0]
        if "min-time" not in sub.choices:
            add_min_time(sub)
        return parser

    monkeypatch.setattr(cli, "build_parser", build_with_min_time)

    def invoke(*argv):
        status = cli.main(list(argv))
        out, err = capsys.readouterr()
        return status, out, err

    return invoke


def test_paper_bound_as_json(run):
    status, out, err = run(
        "min-time", "--gravity", "10", "--tau-max", "100", "--nodes", "30", "--format", "json"
    )
    assert status == 0, err
    doc = json.loads(out)
    assert doc["success"] and doc["nodes"] == 30
    assert 0.42 <= doc["time"] <= 0.45  # the paper's maneuver: 0.4358 s on 200 intervals
    assert doc["bound"].startswith("upper bound") and doc["cached"] is False
    assert len(doc["starts"]) == 4 and all(s["nodes"] == 30 for s in doc["starts"])
    assert doc["spread"] == pytest.approx(
        max(s["time"] for s in doc["starts"]) - min(s["time"] for s in doc["starts"])
    )
    assert doc["tau_max"] == [100.0, 100.0]
    assert max(abs(t) for row in doc["tau"] for t in row) <= 100.0 + 1e-9


def test_table_names_the_time(run):
    status, out, err = run(
        "min-time", "--gravity", "10", "--nodes", "20", "--substeps", "2"
    )  # the bundled URDF's effort limits: 100 N m
    assert status == 0, err
    assert "minimum time:" in out and "torque limits: [100, 100] N m" in out
    assert "an upper bound: the best local optimum found" in out
    assert "starts: 4 of 4 converged on 20 x 2" in out


def test_the_paper_bound_is_the_stored_solution_unless_asked(run, monkeypatch):
    argv = ("min-time", "--gravity", "10", "--tau-max", "100")
    status, out, err = run(*argv)
    assert status == 0, err
    assert "minimum time: 0.4358 s" in out and "a stored solution of this problem" in out
    assert "starts: 4 of 4 converged on 40 x 1" in out
    monkeypatch.setenv("TWOLINK_PIN_FAST_PATHS", "0")  # the stored solutions are a fast path
    status, out, err = run(*argv, "--format", "json")
    assert status == 0, err
    doc = json.loads(out)
    assert doc["cached"] is False and doc["time"] == pytest.approx(0.435845, abs=2e-6)


def test_no_start_converging_is_exit_2_with_one_line(run):
    """1 N m cannot hold the arm against gravity: no maneuver, so no bound and no table."""
    status, out, err = run("min-time", "--gravity", "10", "--tau-max", "1", "--nodes", "10")
    assert_user_error(status, err, "IPOPT converged from none of the 4 starts", "no bound")
    assert out == ""


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (("--tau-max", "0"), ("--tau-max", "expected a number > 0")),
        (("--tau-max", "1", "2", "3"), ("--tau-max has 3 values", "1 (all joints) or 2")),
        (("--nodes", "1"), ("--nodes 1", ">= 2")),
        (("--substeps", "0"), ("--substeps 0", ">= 1")),
        (("--q0", "0", "0", "0"), ("q0",)),
        (("--robot", "double_pendulum_continuous"), ("continuous joints",)),
    ],
)
def test_user_errors_are_one_line(run, argv, fragments):
    status, out, err = run("min-time", *argv)
    assert_user_error(status, err, *fragments)
    assert out == ""
