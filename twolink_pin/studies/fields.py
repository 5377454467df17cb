"""Typed readers for the values of a scenario table, with errors that name the key.

A scenario file is TOML, so its values arrive as ``int``, ``float``, ``str``,
``bool``, lists and tables. Each reader here takes one table (a ``dict``), the
key, and the :class:`Where` it sits at (the file and the dotted path so far),
checks the value and returns it typed, or raises
:class:`~twolink_pin.exceptions.ScenarioError` naming the file, the dotted key
and what was expected: ``paper.toml: controllers[1].R: expected a number > 0,
got -1``. Unknown keys are refused with a "did you mean" when one is close.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NamedTuple

from .. import input_paths
from ..exceptions import ScenarioError
from ..messages import printable, printable_utf8, shown
from ..numbers import MAX_MAGNITUDE, NumberSyntaxError, parse_number

#: A tuning: one value for every joint, or one per joint.
Tuning = float | tuple[float, ...]

_MISSING = object()
#: Items of a list quoted in a message.
_SHOWN_ITEMS: int = 6


class Where(NamedTuple):
    """Where a value sits: the file (or ``"<scenario>"``) and the dotted key so far.

    A named tuple (immutable, and cheap to make: every section makes one per key
    each time it is built).
    """

    source: str
    key: str = ""

    def child(self, name: str | int) -> Where:
        if isinstance(name, int):
            return Where(self.source, f"{self.key}[{name}]")
        return Where(self.source, f"{self.key}.{name}" if self.key else name)

    def error(self, reason: str) -> ScenarioError:
        return ScenarioError(self.source, self.key, reason)


def show(value: Any) -> str:
    """A value as a message shows it (TOML spelling: `true`, a quoted string, "a table").

    Strings are quoted by :func:`twolink_pin.messages.shown` (control characters
    escaped, long ones cut); a whole number of more than 20 digits is named by its
    length; lists are cut after a few items.
    """
    if isinstance(value, str):
        return shown(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, int) and abs(value) >= 10**20:
        return f"a {len(str(abs(value)))}-digit whole number"
    if isinstance(value, (list, tuple)):
        items = ", ".join(show(x) for x in value[:_SHOWN_ITEMS])
        more = ", ..." if len(value) > _SHOWN_ITEMS else ""
        return f"[{items}{more}]"
    return printable(value)


def check_keys(table: dict, allowed: Iterable[str], where: Where) -> None:
    """Refuse keys outside ``allowed``, suggesting the closest one."""
    allowed = tuple(allowed)
    for key in table:
        if key not in allowed:
            import difflib  # only for a message (start-up)

            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise where.child(key).error(
                f"unknown key{hint}; expected one of: {', '.join(sorted(allowed))}"
            )


def table(parent: dict, key: str, where: Where, *, required: bool = False) -> dict | None:
    """A sub-table (``[plant]``, ``friction = { ... }``), or ``None`` when absent."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        if required:
            raise where.child(key).error("missing (a table is required)")
        return None
    if not isinstance(value, dict):
        raise where.child(key).error(f"expected a table, got {show(value)}")
    return value


def to_number(value: Any, where: Where) -> float:
    """A finite number from an int, a float or a string such as ``"1/150"``."""
    if isinstance(value, bool):
        raise where.error(f"expected a number, got {show(value)}")
    if isinstance(value, int) and abs(value) > MAX_MAGNITUDE:  # float() may overflow
        raise where.error(f"expected a number of magnitude <= 1e15, got {show(value)}")
    if isinstance(value, (int, float)):
        number = float(value)
        if not math.isfinite(number):
            raise where.error(f"expected a finite number, got {show(value)}")
        return number
    if isinstance(value, str):
        try:
            return parse_number(value)
        except NumberSyntaxError as error:
            raise where.error(str(error)) from None
    raise where.error(f"expected a number, got {show(value)}")


def _check_range(
    number: float,
    where: Where,
    *,
    minimum: float | None,
    above: float | None,
    maximum: float | None,
) -> float:
    if above is not None and not number > above:
        raise where.error(f"expected a number > {above:g}, got {number:g}")
    if minimum is not None and number < minimum:
        raise where.error(f"expected a number >= {minimum:g}, got {number:g}")
    if maximum is not None and number > maximum:
        raise where.error(f"expected a number <= {maximum:g}, got {number:g}")
    return number


def number(
    parent: dict,
    key: str,
    where: Where,
    default: Any = _MISSING,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
) -> Any:
    """A finite number in range (``above``: strict lower bound), or ``default`` when absent."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        if default is _MISSING:
            raise where.child(key).error("missing (a number is required)")
        return default
    return as_number(value, where.child(key), minimum=minimum, above=above, maximum=maximum)


def as_number(
    value: Any,
    where: Where,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
) -> float:
    """``value`` as a finite float in range (``above``: strict lower bound)."""
    return _check_range(
        to_number(value, where), where, minimum=minimum, above=above, maximum=maximum
    )


def integer(
    parent: dict, key: str, where: Where, default: int, *, minimum: int = 0,
    maximum: int | None = None,
) -> int:  # fmt: skip
    """A whole number in ``[minimum, maximum]`` (floats with an integral value are accepted)."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return default
    return as_integer(value, where.child(key), minimum=minimum, maximum=maximum)


def as_integer(value: Any, w: Where, *, minimum: int = 0, maximum: int | None = None) -> int:
    """``value`` as an int in ``[minimum, maximum]`` (a float with an integral value too)."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise w.error(f"expected a whole number, got {show(value)}")
    if value < minimum:
        raise w.error(f"expected a whole number >= {minimum}, got {show(value)}")
    if maximum is not None and value > maximum:
        raise w.error(f"expected a whole number <= {maximum}, got {show(value)}")
    return value


def tuning(
    parent: dict,
    key: str,
    where: Where,
    default: Any = None,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
) -> Tuning | None:
    """One number (every joint) or a list of numbers (one per joint)."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return default
    return as_tuning(value, where.child(key), minimum=minimum, above=above, maximum=maximum)


def as_tuning(
    value: Any,
    w: Where,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
) -> Tuning:
    """``value`` as one number (every joint) or a tuple of numbers (one per joint)."""
    if isinstance(value, (list, tuple)):
        if not value:
            raise w.error("expected a number or a non-empty list of numbers, got []")
        return tuple(
            _check_range(to_number(x, w.child(i)), w.child(i), minimum=minimum, above=above,
                         maximum=maximum)
            for i, x in enumerate(value)
        )  # fmt: skip
    return _check_range(to_number(value, w), w, minimum=minimum, above=above, maximum=maximum)


def vector(
    parent: dict, key: str, where: Where, *, bound: float | None = None
) -> tuple[float, ...] | None:
    """A list of numbers (joint values, each of magnitude <= ``bound``), or ``None``."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return None
    return as_vector(value, where.child(key), bound=bound)


def as_vector(value: Any, w: Where, *, bound: float | None = None) -> tuple[float, ...]:
    """``value`` as a tuple of numbers, each of magnitude <= ``bound``."""
    if not isinstance(value, (list, tuple)) or not value:
        raise w.error(f"expected a non-empty list of numbers, got {show(value)}")
    low = None if bound is None else -bound
    return tuple(
        _check_range(to_number(x, w.child(i)), w.child(i), minimum=low, above=None, maximum=bound)
        for i, x in enumerate(value)
    )


def text(
    parent: dict,
    key: str,
    where: Where,
    default: Any = None,
    *,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A non-empty string (one of ``choices`` if given), or ``default`` when absent."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return default
    return as_text(value, where.child(key), choices=choices)


def as_text(value: Any, w: Where, *, choices: tuple[str, ...] | None = None) -> str:
    """``value`` as a non-empty string of UTF-8 text (one of ``choices`` if given).

    A command-line argument with bytes that are not UTF-8 arrives as surrogates
    (``'\\udcff'``), which no file, URDF or library can hold: refused here.
    """
    if not isinstance(value, str) or not value.strip():
        raise w.error(f"expected a non-empty string, got {show(value)}")
    if not _encodes(value):
        raise w.error(f"expected UTF-8 text, got {show(value)} (bytes that are not UTF-8)")
    if choices is not None and value not in choices:
        import difflib  # only for a message (start-up)

        close = difflib.get_close_matches(value, choices, n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise w.error(f"expected one of {', '.join(choices)}, got {show(value)}{hint}")
    return value


def as_name(value: Any, w: Where) -> str:
    """``value`` as a name (a robot, a joint, a frame): printable UTF-8 text, no control
    character (a URDF cannot hold one, so no joint or frame has one)."""
    text = as_text(value, w)
    if not printable_utf8(text):
        raise w.error(f"expected a name of printable text, got {show(text)}")
    return text


def _encodes(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def flag(parent: dict, key: str, where: Where, default: bool) -> bool:
    """``true`` or ``false``."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return default
    return as_flag(value, where.child(key))


def as_flag(value: Any, w: Where) -> bool:
    """``value`` as ``true`` or ``false``."""
    if not isinstance(value, bool):
        raise w.error(f"expected true or false, got {show(value)}")
    return value


def names(parent: dict, key: str, where: Where) -> tuple[str, ...]:
    """A list of names (joint names)."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return ()
    return as_names(value, where.child(key))


def as_names(value: Any, w: Where) -> tuple[str, ...]:
    """``value`` (a list of names) as a tuple of names (:func:`as_name`).

    One string is refused, not taken for a list of one: ``lock = "joint1"`` is
    most likely ``lock = ["joint1"]``, and the message says so.
    """
    if isinstance(value, str):
        raise w.error(f'expected a list of names (["{printable(value)}"]), got {show(value)}')
    if not isinstance(value, (list, tuple)) or not all(isinstance(x, str) and x for x in value):
        raise w.error(f"expected a list of names, got {show(value)}")
    return tuple(as_name(x, w.child(i)) for i, x in enumerate(value))


def path(
    parent: dict, key: str, where: Where, base: Path | None, *, folder: bool = False
) -> Path | None:
    """A file (or folder) path, relative to the scenario file's folder; it must exist."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return None
    return _resolve(value, where.child(key), base, folder)


def as_path(value: Any, w: Where, *, folder: bool = False) -> Path:
    """``value`` (a string or a path) as an existing file (or folder), resolved."""
    return _resolve(value, w, None, folder)


def _resolve(value: Any, w: Where, base: Path | None, folder: bool) -> Path:
    if isinstance(value, Path):
        value = str(value)
    if not isinstance(value, str) or not value:
        raise w.error(f"expected a path (a string), got {show(value)}")
    path = Path(value).expanduser()
    if not path.is_absolute() and base is not None:
        path = base / path
    resolved = input_paths.resolved(path)
    problem = (input_paths.folder_problem if folder else input_paths.file_problem)(resolved)
    if problem is not None:
        raise w.error(f"{problem}: {resolved}")
    return resolved


def paths(parent: dict, key: str, where: Where, base: Path | None) -> tuple[Path, ...]:
    """A list of folders (``package_dirs``), each relative to the scenario file."""
    value = parent.get(key, _MISSING)
    if value is _MISSING:
        return ()
    return _folders(value, where.child(key), base)


def as_paths(value: Any, w: Where) -> tuple[Path, ...]:
    """``value`` (a folder or a list of folders) as a tuple of existing folders, resolved."""
    return _folders(value, w, None)


def _folders(value: Any, w: Where, base: Path | None) -> tuple[Path, ...]:
    items = [value] if isinstance(value, (str, Path)) else value
    if not isinstance(items, (list, tuple)):
        raise w.error(f"expected a list of folders, got {show(value)}")
    return tuple(_resolve(item, w.child(i), base, True) for i, item in enumerate(items))
