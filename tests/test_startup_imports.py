"""Start-up: each command imports what it runs, and ``--help`` none of the simulation.

``twolink-pin --help`` and every subcommand's ``--help`` load no numpy, Pinocchio,
SciPy, Matplotlib, CasADi or Meshcat (checked in a fresh process, from its
``sys.modules``); a command builds only its own parser, and the light tables a
parser reads (robot names, the minimum-time defaults) agree with the modules
that hold the real thing.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from twolink_pin import cli

#: Libraries of the simulation, the figures and the replays.
HEAVY = ("pinocchio", "numpy", "scipy", "matplotlib", "casadi", "meshcat")

#: Runs the command line on ``sys.argv[1:]`` in this process, then prints the
#: modules loaded (as JSON) and the exit status.
LOADED_MODULES = """
import contextlib, io, runpy, sys
sys.argv = ["twolink-pin", *sys.argv[1:]]
status = 0
with contextlib.redirect_stdout(io.StringIO()) as out:
    try:
        runpy.run_module("twolink_pin.cli", run_name="__main__")
    except SystemExit as exit:
        status = exit.code
modules = sorted(sys.modules)
import json
print(json.dumps({"status": status, "modules": modules, "out": out.getvalue()}))
"""


def _loaded(*argv: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", LOADED_MODULES, *argv],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return json.loads(done.stdout.splitlines()[-1])


def _heavy(modules: list[str]) -> list[str]:
    return [m for m in modules if m.split(".")[0] in HEAVY]


@pytest.mark.parametrize("command", [(), *((name,) for name in cli.COMMANDS)])
def test_help_imports_none_of_the_simulation(command):
    done = _loaded(*command, "--help")
    assert done["status"] == 0
    assert "usage: twolink-pin" in done["out"]
    assert _heavy(done["modules"]) == [], f"twolink-pin {' '.join(command)} --help"


@pytest.mark.parametrize("command", list(cli.COMMANDS))
def test_a_command_builds_only_its_own_parser(command):
    modules = set(_loaded(command, "--help")["modules"])
    for other, (module, _) in cli.COMMANDS.items():
        loaded = f"twolink_pin.cli.{module}" in modules
        assert loaded == (other == command), (command, other)


def test_the_top_level_help_says_what_the_package_does_and_lists_every_command():
    out = _loaded("--help")["out"]
    flat = " ".join(out.split())
    assert " ".join(cli.DESCRIPTION.split()) in flat
    for name, (_, text) in cli.COMMANDS.items():
        assert name in out and " ".join(text.split()) in flat


def test_every_subcommand_help_line_is_the_one_listed():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == list(cli.COMMANDS)
    helps = {action.dest: action.help for action in sub._choices_actions}
    assert helps == {name: text for name, (_, text) in cli.COMMANDS.items()}


def test_the_parser_of_one_command_is_the_full_parser_s():
    full = cli.build_parser()
    sub = next(a for a in full._actions if a.dest == "command")
    for name in cli.COMMANDS:
        one = cli.build_parser(name)
        one_sub = next(a for a in one._actions if a.dest == "command")
        assert one_sub.choices[name].format_help() == sub.choices[name].format_help()


@pytest.mark.parametrize(
    ("argv", "command"),
    [
        (["simulate", "--duration", "1"], "simulate"),
        (["--version"], None),
        (["-h"], None),
        (["--", "min-time"], "min-time"),
        (["--help", "sweep"], "sweep"),
        ([], None),
    ],
)
def test_the_command_of_an_argument_list(argv, command):
    assert cli.command_of(argv) == command


def test_an_unknown_command_names_the_choices(capsys):
    assert cli.main(["simulat"]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith(cli.ERROR_PREFIX) and "simulate" in err and "min-time" in err


def test_robot_names_are_the_registry_s():
    from twolink_pin.models.robot_names import ROBOT_NAMES
    from twolink_pin.models.robots import ROBOTS, robot_names

    assert ROBOT_NAMES == tuple(ROBOTS) == robot_names()


def test_min_time_defaults_are_the_search_s():
    from twolink_pin.cli import min_time as command
    from twolink_pin.studies import min_time as search

    assert (command.DEFAULT_NODES, command.DEFAULT_SUBSTEPS) == (
        search.DEFAULT_NODES,
        search.DEFAULT_SUBSTEPS,
    )


def test_a_run_loads_no_other_command_and_no_figures():
    done = _loaded("simulate", "--duration", "0.01")
    assert done["status"] == 0
    modules = set(done["modules"])
    for other in ("reproduce", "compare", "min_time", "replay", "sweep", "urdf"):
        assert f"twolink_pin.cli.{other}" not in modules
    assert not {"scipy", "matplotlib", "casadi", "meshcat"} & {m.split(".")[0] for m in modules}
    # Only to write or read a file (the temporary names' OpenSSL, TOML, zip archives,
    # JSON) or to word a mistake (difflib's suggestions).
    assert not {"secrets", "hashlib", "tomllib", "zipfile", "json", "difflib"} & modules
    # Only where a file is written, copied or read, a help is shown on a terminal,
    # a value of a sweep is varied, a fraction is typed or a label is not ASCII.
    lazy = {"tempfile", "random", "shutil", "threading", "csv", "fractions", "unicodedata"}
    assert not lazy & modules
    assert "twolink_pin.studies.paths" not in modules


def test_stderr_is_captured_without_an_anonymous_memory_file(monkeypatch):
    """The URDF parser's diagnostics are read back the same from ``tempfile``'s file."""
    from twolink_pin.models import model_loading

    def write_and_read() -> str:
        with model_loading.captured_stderr() as captured:
            os.write(2, b"Error: urdfdom said no\n")
        return captured()

    assert write_and_read() == "Error: urdfdom said no\n"
    monkeypatch.delattr(os, "memfd_create", raising=False)
    assert write_and_read() == "Error: urdfdom said no\n"


def test_a_help_is_as_wide_as_the_terminal():
    """Building the parser reads no terminal width; the help shown still does."""

    def help_lines(columns: str) -> list[str]:
        done = subprocess.run(
            [sys.executable, "-m", "twolink_pin.cli", "simulate", "--help"],
            capture_output=True, text=True, check=True, timeout=120,
            env={**os.environ, "COLUMNS": columns},
        )  # fmt: skip
        return done.stdout.splitlines()

    narrow, wide = help_lines("50"), help_lines("120")
    assert len(narrow) > len(wide)
    assert 100 < max(len(line) for line in wide) <= 118  # argparse: the width less 2 columns


@pytest.mark.parametrize("label", ["MPC \x7f", "a\x00b", "tab\there", "line\u2028two", "\u200bx"])
def test_a_label_with_a_control_character_is_refused(label):
    from twolink_pin.exceptions import ScenarioError
    from twolink_pin.studies.fields import Where
    from twolink_pin.studies.scenario import _check_label

    with pytest.raises(ScenarioError, match="printable text"):
        _check_label(label, Where("<scenario>", "controllers[0].label"))


@pytest.mark.parametrize("label", ["MPC (w0 = 3.5)", "LQ ~ R = 1/150", "Θ₁ für ω₀ – 3.5"])
def test_a_printable_label_is_kept(label):
    from twolink_pin.studies.fields import Where
    from twolink_pin.studies.scenario import _check_label

    _check_label(label, Where("<scenario>", "controllers[0].label"))


@pytest.mark.parametrize(("call", "frozen"), [("main()", True), ("main(['--version'])", False)])
def test_only_the_program_s_own_run_freezes_its_objects_for_the_exit(call, frozen):
    code = (
        "import contextlib, gc, io, sys\n"
        "sys.argv = ['twolink-pin', '--version']\n"
        "from twolink_pin.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        status = {call}\n"
        "    except SystemExit as exit:\n"
        "        status = exit.code\n"
        "print(status, gc.get_freeze_count())\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    status, count = done.stdout.split()
    assert status == "0"
    assert (int(count) > 0) == frozen
