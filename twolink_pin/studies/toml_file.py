"""The one reader of a scenario's TOML text: bounded before and after :mod:`tomllib` parses it.

:func:`read_toml` returns the tables of a file, or raises
:class:`~twolink_pin.exceptions.ScenarioError` naming the file and what is
wrong, in one line, for everything a file can hold:

- what is not a readable file (:func:`twolink_pin.input_paths.file_problem`:
  a folder, a FIFO, ``/dev/zero``...), a file above :data:`MAX_SCENARIO_BYTES`,
  text that is not UTF-8;
- text that is not TOML (tomllib's message, its line and column);
- values nested deeper than :data:`MAX_NESTING` tables or lists
  (``gravity = [[[[...]]]]``): tomllib recurses once a level and would stop
  with a ``RecursionError`` after about a thousand; the readers of the tables
  recurse too, so the depth is bounded here, once;
- whole numbers of more than 4300 digits, which Python refuses to convert (the
  readers refuse any number above 1e15 by its size,
  :func:`twolink_pin.studies.fields.to_number`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import input_paths
from ..exceptions import ScenarioError

#: Largest scenario file read [bytes].
MAX_SCENARIO_BYTES: int = 1_000_000
#: Deepest nesting of tables and lists in a scenario (the README's files use 3).
MAX_NESTING: int = 32


def read_toml(path: str | Path) -> dict[str, Any]:
    """The tables of the TOML file ``path`` (see the module docstring for what is refused).

    Raises:
        ScenarioError: naming the file, with what was expected.
    """
    path = Path(path)
    problem = input_paths.file_problem(path)
    if problem is not None:
        raise ScenarioError(path, "", problem)
    size = path.stat().st_size
    if size > MAX_SCENARIO_BYTES:
        raise ScenarioError(
            path.name, "", f"{size} bytes: a scenario file is at most {MAX_SCENARIO_BYTES} bytes"
        )
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise ScenarioError(path.name, "", f"cannot read it ({error.strerror or error})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ScenarioError(path.name, "", "not a text file (expected UTF-8 TOML)") from None
    return parse_toml(text, path.name)


def parse_toml(text: str, name: str) -> dict[str, Any]:
    """The tables of TOML ``text`` (``name``: the file, for messages).

    Raises:
        ScenarioError: not TOML, nested deeper than :data:`MAX_NESTING`, or a whole
            number of more than 4300 digits.
    """
    import tomllib  # ~6 ms at start-up: only to read a file

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(name, "", f"not valid TOML: {error}") from None
    except RecursionError:
        raise ScenarioError(name, "", _too_deep()) from None
    except ValueError as error:  # int(): "Exceeds the limit (4300 digits) ..."
        if "digits" not in str(error):
            raise
        raise ScenarioError(
            name, "", "not valid TOML here: a whole number of more than 4300 digits"
        ) from None
    if nesting(data) > MAX_NESTING:
        raise ScenarioError(name, "", _too_deep())
    return data


def nesting(value: Any) -> int:
    """How deep tables and lists nest in ``value`` (a number: 0; ``[1]``: 1), without recursion.

    Stops counting a little past :data:`MAX_NESTING`.
    """
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        depth += 1
        deepest = max(deepest, depth)
        if depth > MAX_NESTING:
            return depth
        stack.extend((child, depth) for child in children)
    return deepest


def _too_deep() -> str:
    return f"tables and lists nested deeper than {MAX_NESTING} levels (expected a scenario)"


__all__ = ["MAX_NESTING", "MAX_SCENARIO_BYTES", "nesting", "parse_toml", "read_toml"]
