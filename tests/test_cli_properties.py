"""Property: whatever a user types, ``twolink-pin`` ends as the README promises.

For every subcommand, hypothesis (derandomized: the same examples every run) draws
command lines from the subcommand's own flags and from values a user may type by
mistake (fractions with two bars, digit separators, other scripts' digits, huge
numbers, control characters, bytes that are not UTF-8, a folder, ``/dev/null``, a
FIFO, a symbolic-link loop...) and runs each in-process. Every run must:

- exit with status 0, 2 or 130 (1 is only for an unwritable stdout, which these
  runs have);
- on status 2, write exactly one stderr line, starting ``twolink-pin: error:``,
  of printable characters (no escape sequence reaches the terminal), and no file;
- raise no warning (numpy's RuntimeWarnings included);
- leave no temporary file, in its folder or in the temporary folder.

Runs are kept short: ``simulate``'s duration is fixed at 20 ms (a drawn one is
overridden); ``reproduce`` and ``min-time``, whose valid runs take seconds (the
paper's tables, IPOPT), always get a number that must be refused, so what is
drawn for them is their argument checks; the ``--out`` of ``compare`` and
``reproduce`` (a report of figures and replays) is drawn among paths that are
no folder, refused before any work. Flags that start servers or
processes (``--live``, ``--port``, ``--jobs``, ``--scheduler``) are left out.
"""

from __future__ import annotations

import argparse
import functools
import io
import os
import tempfile
import warnings
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
from _cli import HIDDEN_WARNINGS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twolink_pin.cli import build_parser, main

#: Examples per subcommand (about 10-40 ms each here: most are refused before any work).
EXAMPLES: dict[str, int] = {
    "simulate": 250, "urdf": 250, "compare": 120, "replay": 200, "sweep": 100,
    "min-time": 150, "reproduce": 150,
}  # fmt: skip
#: Subcommands whose valid runs take seconds: each example holds a value to refuse.
SLOW: frozenset[str] = frozenset({"min-time", "reproduce"})
#: Flags left out: they start a server, worker processes or a connection.
LEFT_OUT: frozenset[str] = frozenset({"--live", "--port", "--jobs", "--scheduler", "--help"})
#: ``simulate``'s runs end at 20 ms whatever was drawn (the last --duration wins).
SHORT_RUN: tuple[str, ...] = ("--duration", "0.02")

#: Values that every reader must refuse, whatever the flag.
REFUSED: tuple[str, ...] = (
    "1/2/3", "1_0", "\u0661\u0665\u0660", "\uff11", "nan", "-inf", "1e400", "9" * 400,
    "1/0", "", " ", "x", "\x1b[31mred", "a\nb", "\udcff", "\x14", "1e999999999",
)  # fmt: skip
#: Values that some flags accept.
ACCEPTED: tuple[str, ...] = ("0", "1", "2", "0.5", "1/3", "-1", "3.5", "joint1", "ee", "ur5")


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, str]:
    """Files a user may name: good ones and every kind of bad one (absolute paths)."""
    folder = tmp_path_factory.mktemp("inputs")
    scenario = folder / "s.toml"
    scenario.write_text('[simulation]\nduration = 0.02\n[[controllers]]\nkind = "mpc"\n')
    deep = folder / "deep.toml"
    deep.write_text("gravity = " + "[" * 3000 + "]" * 3000 + "\n")
    noisy = folder / "noisy.toml"
    noisy.write_text(
        "[plant.noise]\nq_std = 0.01\nrate = 1e-12\n[simulation]\nduration = 0.02\n"
        '[[controllers]]\nkind = "lq"\n'
    )
    run_csv = folder / "run.csv"
    status = _run(folder, ["simulate", "--duration", "0.02", "--save", str(run_csv)])[0]
    assert status == 0
    urdf = folder / "arm.urdf"
    assert _run(folder, ["urdf", "--out", str(urdf)])[0] == 0
    fifo = folder / "pipe.csv"
    os.mkfifo(fifo)
    loop = folder / "loop.urdf"
    loop.symlink_to(loop)
    empty = folder / "empty"
    empty.mkdir()
    return {
        "scenario": str(scenario), "deep": str(deep), "noisy": str(noisy),
        "run": str(run_csv), "urdf": str(urdf), "folder": str(empty), "fifo": str(fifo),
        "loop": str(loop), "null": "/dev/null", "zero": "/dev/zero",
        "missing": str(folder / "none.toml"), "newline": str(folder / "a\nb.csv"),
    }  # fmt: skip


@functools.cache
def _flags(command: str) -> tuple[tuple[str, object, tuple | None, bool], ...]:
    """``(flag, nargs, choices, numeric)`` of every drawn flag of ``command``."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for action in sub.choices[command]._actions:
        if action.option_strings and action.option_strings[-1] not in LEFT_OUT:
            choices = tuple(action.choices) if action.choices else None
            numeric = action.type not in (None, str, Path) and choices is None
            out.append((action.option_strings[-1], action.nargs, choices, numeric))
    return tuple(out)


def _run(cwd: Path, argv: list[str]) -> tuple[int, str, str, list]:
    """``(status, stdout, stderr, warnings)`` of ``twolink-pin *argv`` run in ``cwd``."""
    out, err = io.StringIO(), io.StringIO()
    before = os.getcwd()
    os.chdir(cwd)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with redirect_stdout(out), redirect_stderr(err):
                try:
                    status = main(argv)
                except SystemExit as exit_:  # --version
                    status = exit_.code if isinstance(exit_.code, int) else 0
    finally:
        os.chdir(before)
    shown = [w for w in caught if not issubclass(w.category, HIDDEN_WARNINGS)]
    return status, out.getvalue(), err.getvalue(), shown


def _values(inputs: dict[str, str]) -> st.SearchStrategy[str]:
    return st.sampled_from(REFUSED + ACCEPTED + tuple(inputs.values()))


@st.composite
def command_lines(draw, command: str, inputs: dict[str, str]) -> list[str]:
    """A command line of ``command``: its positional inputs, then drawn flags and values."""
    values = _values(inputs)
    argv = [command]
    if command in ("compare", "sweep"):
        argv.append(draw(st.sampled_from([inputs["scenario"]] * 3 + list(inputs.values()))))
    if command == "replay":
        argv.append(draw(st.sampled_from([inputs["run"]] * 3 + list(inputs.values()))))
        argv += ["--html", "r.html"]
    if command == "sweep":
        argv += ["--out", "out", "--no-plots"]
    flags = _flags(command)
    tokens: list[list[str]] = []
    for flag, nargs, choices, _ in draw(st.lists(st.sampled_from(flags), max_size=4)):
        if nargs == 0:
            tokens.append([flag])
            continue
        pool = st.sampled_from(choices) | values if choices else values
        if command == "sweep" and flag == "--param":
            pool = st.sampled_from(PARAMS) | values
        if flag == "--out" and command in REPORTS:
            pool = st.sampled_from([inputs[k] for k in BAD_FOLDERS] + ["/no/such/folder", ""])
        count = draw(st.integers(1, 3)) if nargs == "+" else 1
        tokens.append([flag, *(str(draw(pool)) for _ in range(count))])
    if command in SLOW:  # a number to refuse: the run stops at its arguments
        flag = draw(st.sampled_from([f for f, _, _, numeric in flags if numeric]))
        tokens.insert(draw(st.integers(0, len(tokens))), [flag, draw(st.sampled_from(REFUSED))])
    argv += [t for group in tokens for t in group]
    if command == "simulate":
        argv += SHORT_RUN
    return argv


#: Commands whose ``--out`` report (figures, replays) takes seconds to draw: their
#: ``--out`` is drawn among folders that must be refused before any work.
REPORTS: frozenset[str] = frozenset({"compare", "reproduce"})
#: Inputs that are no folder to write a report into.
BAD_FOLDERS: tuple[str, ...] = ("scenario", "fifo", "null", "zero", "loop", "run")

#: ``--param`` values of a sweep: good, bad and too large.
PARAMS: tuple[str, ...] = (
    "controllers.mpc.w0=1,2", "controllers.mpc.w0=1/2/3", "controllers.mpc.w0=1_0",
    "controllers.MPC.label=1", "plant.payload=0:1:0.5", "plant.payload=0:1:0",
    "plant.payload=0:1e6:1e-6", "plant.noise.rate=1e-12", "=", "x", "plant.payload=",
    "controllers.mpc.w0=1:1000", "plant.mass_scale=1:1000",
)  # fmt: skip


def check_run(cwd: Path, argv: list[str]) -> None:
    """The property of the module docstring for one command line."""
    cwd.mkdir()
    temp = Path(tempfile.gettempdir())
    status, out, err, shown = _run(cwd, argv)
    assert status in (0, 2, 130), (argv, status, err)
    assert not shown, (argv, [str(w.message) for w in shown])
    assert "Traceback" not in err, (argv, err)
    left = sorted(p.name for p in cwd.rglob("*"))
    assert not [n for n in left if n.startswith(".") or "tmp" in n.lower()], (argv, left)
    # multiprocessing's own folder (pymp-*, made by a sweep's executor) is removed when
    # the interpreter exits, as a command's process does: not a file the command left.
    temps = [p.name for p in temp.iterdir() if not p.name.startswith("pymp-")]
    assert not temps, (argv, temps)
    if status == 2:
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("twolink-pin: error: "), (argv, err)
        assert lines[0].isprintable(), (argv, lines[0])
        assert not left, (argv, left)  # all or nothing


@pytest.mark.parametrize("command", sorted(EXAMPLES))
def test_every_command_line_ends_as_documented(command, inputs, tmp_path, monkeypatch):
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    counter = iter(range(10**6))

    @settings(
        max_examples=EXAMPLES[command],
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(argv=command_lines(command, inputs))
    def property_holds(argv):
        check_run(tmp_path / f"run{next(counter)}", argv)

    property_holds()
