"""The README stays true: its commands, every Python block, its usage lines and quoted outputs.

- the test command is the one ``.ci/run`` runs;
- every ```python block runs as pasted, alone, in an empty temporary folder
  (headless: ``MPLBACKEND=Agg``), unless the line before it is
  :data:`SKIP_MARKER` (for a block that waits on a live server or a person);
  a ``print(...)  # value`` line must print that value (numbers to the digits shown);
- the usage lines of "Using it" name exactly the options of each subcommand's
  ``--help`` (and their choices), and every ``twolink-pin`` command anywhere in
  the README uses only options its subcommand has.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: An HTML comment on the line before a ```python block: the block is not run by the tests.
SKIP_MARKER = "<!-- readme-test: skip -->"


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.+?)\n```", text, flags=re.S)


def test_readme_opens_with_the_two_commands():
    main, tests = readme_commands()[:2]
    assert main.startswith("python3 -m venv .venv") and "twolink-pin reproduce" in main
    assert tests.startswith("python3 -m venv .venv") and "pytest" in tests


def test_ci_runs_the_readme_test_command():
    """``.ci/run`` holds the README's command and runs both of its halves (install, suite)."""
    tests = readme_commands()[1]
    script = (ROOT / ".ci" / "run").read_text()
    assert f"README_TESTS='{tests}'" in script
    assert 'eval "$README_INSTALL"' in script and 'eval "$README_SUITE"' in script


def test_readme_results_table_is_what_reproduce_computes():
    from twolink_pin.studies.paper import reproduce_table1, reproduce_table2

    text = (ROOT / "README.md").read_text()
    rows = [ln for ln in text.splitlines() if ln.startswith(("| MPC w0", "| LQ R"))]
    results = reproduce_table1() + reproduce_table2()
    assert len(rows) == len(results) == 8
    for line, result in zip(rows, results):
        cells = [c.strip() for c in line.strip("|").split("|")][1:]
        m, p = result.metrics, result.paper
        expected = []
        for key, scale in (
            ("tau_min", 1),
            ("tau_max", 1),
            ("settling_time", 1),
            ("overshoot", 100),
        ):
            for j in range(2):
                expected.append(
                    f"{getattr(m, key)[j] * scale:.2f} ({getattr(p, key)[j] * scale:.2f})"
                )
        assert cells == expected, line


# ------------------------------------------------------------- Python blocks
def python_blocks() -> list[tuple[int, str, bool]]:
    """``(line number, code, skipped)`` of every ```python block of the README."""
    text = (ROOT / "README.md").read_text()
    blocks = []
    for match in re.finditer(r"```python\n(.*?)\n```", text, flags=re.S):
        line = text.count("\n", 0, match.start()) + 1
        before = text[: match.start()].rstrip("\n").rsplit("\n", 1)[-1].strip()
        blocks.append((line, match.group(1), before == SKIP_MARKER))
    return blocks


_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def quoted_outputs(code: str) -> list[tuple[int, str | None]]:
    """For each ``print(`` statement in order: ``(index, quoted value or None)``."""
    out = []
    for line in code.splitlines():
        stripped = line.strip()
        if stripped.startswith("print("):
            quoted = stripped.split("  # ", 1)[1] if "  # " in stripped else None
            out.append((len(out), quoted))
    return out


def matches_quote(printed: str, quoted: str) -> bool:
    """The same text, each number of ``printed`` rounded to the decimals ``quoted`` shows."""
    if _NUMBER.split(printed) != _NUMBER.split(quoted):
        return False
    got, want = _NUMBER.findall(printed), _NUMBER.findall(quoted)
    for g, w in zip(got, want, strict=True):
        decimals = len(w.split(".")[1]) if "." in w and "e" not in w else 0
        if round(float(g), decimals) != float(w):
            return False
    return True


def test_the_readme_has_python_blocks_and_the_marker_is_known():
    blocks = python_blocks()
    assert len(blocks) >= 2
    text = (ROOT / "README.md").read_text()
    for line in text.splitlines():
        if "readme-test" in line:
            assert line.strip() == SKIP_MARKER, line


@pytest.mark.parametrize("block", python_blocks(), ids=lambda b: f"README.md:{b[0]}")
def test_every_python_block_runs_as_pasted(block, tmp_path, monkeypatch):
    line, code, skipped = block
    if skipped:
        pytest.skip(f"README.md:{line} is marked {SKIP_MARKER}")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code, f"README.md:{line}", "exec"), {"__name__": "__readme__"})
    lines = printed.getvalue().splitlines()
    prints = quoted_outputs(code)
    assert len(lines) == len(prints), (lines, prints)  # one line per print, in order
    for index, quoted in prints:
        if quoted is not None:
            assert matches_quote(lines[index], quoted), (lines[index], quoted)


def test_quotes_are_compared_to_the_digits_shown():
    assert matches_quote("[1.38554, 1.38549]", "[1.3855, 1.3855]")
    assert not matches_quote("[1.38554, 1.3857]", "[1.3855, 1.3855]")
    assert matches_quote("MPC (w0 = 3.5, \u03b6 = 0.9)", "MPC (w0 = 3.5, \u03b6 = 0.9)")
    assert not matches_quote("LQ (R = 1/100)", "LQ (R = 1/150)")


# ---------------------------------------------------------------- usage lines
def usage_entries() -> dict[str, str]:
    """The usage block of "Using it": ``{subcommand ("" for the top level): its text}``."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Using it\n\n```bash\n(.+?)\n```", text, flags=re.S).group(1)
    entries: dict[str, str] = {}
    name = None
    for line in block.splitlines():
        if line.startswith("twolink-pin"):
            words = line.split()
            name = "" if len(words) < 2 or words[1].startswith("-") else words[1]
            assert name not in entries, f"two usage entries for {name!r}"
            entries[name] = line
        else:
            assert name is not None and line.startswith(" "), line
            entries[name] += " " + line.strip()
    return entries


def parser_options() -> dict[str, dict[str, tuple | None]]:
    """``{subcommand: {--option: choices or None}}`` from the CLI's own parser."""
    from twolink_pin.cli import build_parser

    def options(parser):
        return {
            s: (tuple(a.choices) if a.choices is not None else None)
            for a in parser._actions
            for s in a.option_strings
            if s.startswith("--") and s != "--help"
        }

    top = build_parser()
    commands = next(a for a in top._actions if a.dest == "command").choices
    return {"": options(top), **{name: options(p) for name, p in commands.items()}}


_OPTION = re.compile(r"(?<![\w-])(--[A-Za-z][A-Za-z0-9-]*)")


def test_usage_lines_name_every_option_of_every_subcommand():
    entries, parsers = usage_entries(), parser_options()
    assert sorted(entries) == sorted(parsers), "a subcommand is missing from README's usage"
    for name, text in entries.items():
        documented = set(_OPTION.findall(text))
        actual = set(parsers[name])
        assert documented == actual, (
            f"twolink-pin {name}: README lacks {sorted(actual - documented)}, "
            f"--help lacks {sorted(documented - actual)}"
        )


def test_usage_lines_give_the_choices_of_each_option():
    entries, parsers = usage_entries(), parser_options()
    for name, text in entries.items():
        for option, choices in re.findall(
            r"(--[a-z][a-z0-9-]*) ([a-z0-9_]+(?:\|[a-z0-9_]+)+)", text
        ):
            assert set(choices.split("|")) == set(parsers[name][option] or ()), (name, option)
        for option, choices in parsers[name].items():
            if choices is not None:
                assert f"{option} {'|'.join(choices)}" in text, (name, option, choices)


def readme_commands_anywhere() -> list[tuple[str, str]]:
    """``(subcommand, the rest of the command)`` for every ``twolink-pin X ...`` in code:
    fenced blocks and inline spans (a command ends at ``&&``, `` | ``, ``;`` or a comment)."""
    text = (ROOT / "README.md").read_text()
    parts = text.split("```")
    code = [p for i, p in enumerate(parts) if i % 2 == 1]
    code += [
        span for i, p in enumerate(parts) if i % 2 == 0 for span in re.findall(r"`([^`]+)`", p)
    ]
    commands = []
    for snippet in code:
        for line in snippet.splitlines():
            for piece in re.split(r"&&| \| |;|  #", line):
                for match in re.finditer(r"twolink-pin ([a-z][a-z-]*)(.*)", piece):
                    commands.append((match.group(1), match.group(2)))
    return commands


def test_every_readme_command_uses_options_its_subcommand_has():
    parsers = parser_options()
    commands = readme_commands_anywhere()
    assert len(commands) > 20
    for name, rest in commands:
        assert name in parsers, f"README runs an unknown subcommand: twolink-pin {name}"
        unknown = set(_OPTION.findall(rest)) - set(parsers[name])
        assert not unknown, f"twolink-pin {name}{rest}: no such option {sorted(unknown)}"


def test_every_test_the_readme_names_exists():
    """Every ``tests/FILE.py::test_name`` in the README is a test function of that file."""
    text = (ROOT / "README.md").read_text()
    named = re.findall(r"tests/(\w+\.py)::(test_\w+)", text)
    assert named, "the README names no test"
    for file, name in named:
        source = (ROOT / "tests" / file).read_text()
        assert re.search(rf"^def {name}\(", source, flags=re.M), f"{file}::{name}"
