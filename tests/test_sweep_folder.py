"""A sweep's output folder: never an input destroyed, a clear line for what is wrong in it,
a tampered results.csv resumed to the same file, and one line on Ctrl-C."""

from __future__ import annotations

import os

import pytest
from _cli import assert_user_error

from twolink_pin import cli, interrupts
from twolink_pin.cli import sweep as cli_sweep

SCENARIO = (
    '[robot]\nname = "two_link"\ngravity = 10.0\n[simulation]\nduration = 0.3\n'
    '[[controllers]]\nlabel = "MPC"\nkind = "mpc"\nw0 = 3.5\nzeta = 0.9\n'
)
GRID = ("--param", "controllers.MPC.w0=2,3", "--no-plots")


def run(capsys, *argv):
    status = cli.main(["sweep", *map(str, argv)])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def finished(tmp_path, capsys):
    """A folder holding a finished sweep of the scenario ``s.toml`` beside it."""
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "out"
    status, _, err = run(capsys, scenario, *GRID, "--out", out, "--jobs", "1")
    assert status == 0, err
    return scenario, out


@pytest.mark.parametrize("name", ["summary.json", "results.csv", "sweep.json", "pareto.png"])
@pytest.mark.parametrize("flags", [(), ("--force",), ("--resume",)])
def test_a_sweep_never_overwrites_the_scenario_it_reads(finished, capsys, name, flags):
    """Even with --force: the file it would replace is its own input."""
    _, out = finished
    scenario = out / name
    scenario.write_text(SCENARIO)  # the scenario kept (or copied) inside the results folder
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    status, stdout, err = run(capsys, scenario, *GRID, "--out", out, "--jobs", "1", *flags)
    assert_user_error(status, err, str(out / name), "input of this command")
    assert stdout == ""
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_symlink_to_the_scenario_is_the_scenario(finished, capsys):
    scenario, out = finished
    (out / "summary.json").unlink()
    os.symlink(scenario, out / "summary.json")
    status, _, err = run(capsys, scenario, *GRID, "--out", out, "--force", "--jobs", "1")
    assert_user_error(status, err, "summary.json", "input of this command")
    assert scenario.read_text() == SCENARIO


def test_results_csv_that_is_a_folder_is_named(finished, capsys):
    scenario, out = finished
    (out / "results.csv").unlink()
    (out / "results.csv").mkdir()
    for flags in ((), ("--force",), ("--resume",)):
        status, _, err = run(capsys, scenario, *GRID, "--out", out, *flags)
        assert_user_error(status, err, str(out / "results.csv"), "is a folder")
        assert "another sweep" not in err


@pytest.mark.parametrize(
    ("text", "fragment"),
    [(b"{", "not valid JSON"), (b"\xff\xfe", "not UTF-8"), (b"[1, 2]", "no sweep identity")],
)
def test_a_manifest_that_is_no_manifest_is_named(finished, capsys, text, fragment):
    scenario, out = finished
    (out / "sweep.json").write_bytes(text)
    status, _, err = run(capsys, scenario, *GRID, "--out", out, "--resume")
    assert_user_error(status, err, "sweep.json", "not a sweep's manifest", fragment, "--force")
    assert "another sweep" not in err
    status, _, err = run(capsys, scenario, *GRID, "--out", out, "--force", "--jobs", "1")
    assert status == 0, err


def test_results_without_a_manifest_are_named(finished, capsys):
    scenario, out = finished
    (out / "sweep.json").unlink()
    status, _, err = run(capsys, scenario, *GRID, "--out", out, "--resume")
    assert_user_error(status, err, "results.csv without the sweep.json", "--force")


@pytest.mark.parametrize(
    "damage",
    [
        lambda data: os.urandom(4096),  # nothing of it is a row
        lambda data: data[:60] + b"\xff\xfe\x80" + data[60:],  # the header torn
        lambda data: data + b"\xc3\x28garbage\n",  # a line that is not UTF-8 at the end
        lambda data: data.replace(b"\n", b"\n\x80", 2),  # rows that are not UTF-8
    ],
)
def test_resume_after_bytes_that_are_not_text_ends_with_the_same_file(finished, capsys, damage):
    scenario, out = finished
    whole = (out / "results.csv").read_bytes()
    (out / "results.csv").write_bytes(damage(whole))
    status, stdout, err = run(capsys, scenario, *GRID, "--out", out, "--resume", "--jobs", "1")
    assert status == 0, err
    assert (out / "results.csv").read_bytes() == whole


def test_an_interrupted_sweep_says_one_line(finished, capsys, monkeypatch):
    """The rows kept and how to finish, in the one line; 130; the command line adds none."""
    scenario, out = finished

    def interrupted(*args, **kwargs):
        interrupts._state.pending = 2  # as the command line's SIGINT handler records it
        raise interrupts.Interrupted(2)

    monkeypatch.setattr("twolink_pin.studies.sweep.sweep", interrupted)
    status, stdout, err = run(capsys, scenario, *GRID, "--out", out, "--force")
    assert status == 130
    assert err.splitlines() == [
        f"twolink-pin: interrupted: 2 rows kept in {out / 'results.csv'}; "
        "run the same command with --resume to finish"
    ]
    assert stdout == ""
    assert cli_sweep.interrupted(KeyboardInterrupt(), out / "none.csv") == 130
    assert capsys.readouterr().err == "twolink-pin: interrupted\n"
