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
    assert 0.42 <= doc["time"] <= 0.45  # the paper's maneuver: 0.4363 s
    assert doc["tau_max"] == [100.0, 100.0]
    assert max(abs(t) for row in doc["tau"] for t in row) <= 100.0 + 1e-9


def test_table_names_the_time(run):
    status, out, err = run(
        "min-time", "--gravity", "10", "--nodes", "20", "--substeps", "2"
    )  # the bundled URDF's effort limits: 100 N m
    assert status == 0, err
    assert "minimum time:" in out and "torque limits: [100, 100] N m" in out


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
