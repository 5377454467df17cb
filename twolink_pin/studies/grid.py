"""The grid of a sweep: which numeric values of a scenario vary, and the rows they make.

An **axis** is one dotted path of the scenario (``twolink_pin.controllers.mpc.w0``,
``plant.payload``, ``plant.noise.seed``) and the values it takes, written as

- ``path=a:b:step``: ``a, a + step, ...`` up to ``b`` *inclusive* when ``b``
  lies on the grid within :data:`RANGE_TOLERANCE` steps (``1:8:0.25`` has 29
  values); ``path=a:b`` steps by 1. The step must be non-zero and point from
  ``a`` to ``b``. The values are computed in exact rational arithmetic from the
  typed decimals (``0:0.3:0.1`` gives 0.3, not 0.30000000000000004);
- ``path=a,b,c``: the listed values (``1/150`` style fractions accepted);
- ``path=a``: one value.

Values written as whole numbers only (``1:50``) are kept as ``int`` (a seed).
The same axes can sit in a scenario's ``[sweep]`` table (:meth:`Grid.from_table`),
each key a dotted path and each value a number, a list or one of the strings above.

**Rows.** The grid is a product, with one design decision: an axis that
addresses a controller (``controllers.<label or kind>.<field>``) varies *only
that controller*. For each controller of the scenario, in the scenario's
order, the rows are the product of its own axes and of the axes that address
no controller (the plant, the reference, the simulation), the last axis
varying fastest. So a 29 x 4 MPC grid beside an LQ controller gives 116 MPC
rows and 1 LQ row (not 116 identical LQ runs), and ``plant.payload=0:1:0.1``
multiplies both. Rows are numbered from 0 in that order, so the same scenario
and grid always number the same rows alike (what ``--resume`` relies on).

A grid of more than :data:`MAX_ROWS` rows is refused unless ``yes=True``
(``--yes``). A path that is not a numeric value of the scenario is refused with
the close ones (``difflib``) from ``Scenario.numeric_paths()``.
"""

from __future__ import annotations

import difflib
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from ..exceptions import ParameterError
from . import paths
from .axis_values import MAX_AXIS_VALUES, RANGE_TOLERANCE, Value, ValueRange, parse_values

#: Rows above which a sweep needs ``yes=True`` (``--yes``).
MAX_ROWS: int = 1_000_000


class ScenarioLike(Protocol):
    """What the grid needs of a :class:`~twolink_pin.studies.scenario.Scenario`."""

    controllers: tuple[Any, ...]

    def numeric_paths(self) -> Iterable[str]: ...


@dataclass(frozen=True)
class Axis:
    """One varied value of the scenario.

    Attributes:
        path: dotted path (``twolink_pin.controllers.mpc.w0``).
        values: the values it takes, in order (at least one, no repeats): a tuple,
            or a :class:`ValueRange` (distinct and finite by construction).
        text: how the values were written (``1:8:0.25``), for messages.
    """

    path: str
    values: Sequence[Value]
    text: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.path, str) or not self.path.strip():
            raise ParameterError("--param", self.path, "a dotted path such as controllers.mpc.w0")
        if isinstance(self.values, ValueRange):
            if not len(self.values):
                raise ParameterError(f"--param {self.path}", self.text, "at least one value")
            return
        object.__setattr__(self, "values", tuple(self.values))
        if not self.values:
            raise ParameterError(f"--param {self.path}", self.text, "at least one value")
        if len(set(self.values)) != len(self.values):
            seen: set = set()
            dup = next(v for v in self.values if v in seen or seen.add(v))
            raise ParameterError(
                f"--param {self.path}", self.text, f"each value once ({dup} twice)"
            )
        for v in self.values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"--param {self.path}", v, "finite numbers")

    @classmethod
    def parse(cls, text: str) -> Axis:
        """``path=a:b:step``, ``path=a:b``, ``path=a,b,c`` or ``path=a``."""
        path, sep, spec = text.partition("=")
        path = path.strip()
        if not sep or not path:
            raise ParameterError(
                "--param",
                text,
                "PATH=VALUES, e.g. controllers.mpc.w0=1:8:0.25 or plant.payload=0,0.5",
            )
        return cls(path, parse_values(spec, f"--param {path}"), spec.strip())

    def __len__(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class GridRow:
    """One variant of the scenario.

    Attributes:
        id: the row number (0-based, see the module docstring).
        controller: label of the one controller this row runs.
        values: ``(path, value)`` for every axis that applies to this row.
    """

    id: int
    controller: str
    values: tuple[tuple[str, Value], ...]

    def value(self, path: str) -> Value | None:
        """The row's value on ``path`` (``None`` if that axis does not apply to it)."""
        for p, v in self.values:
            if p == path:
                return v
        return None


@dataclass(frozen=True)
class Grid:
    """The axes of a sweep (see the module docstring for how they make rows)."""

    axes: tuple[Axis, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "axes", tuple(self.axes))
        if not self.axes:
            raise ParameterError(
                "--param", "(none)", "at least one axis: --param PATH=VALUES or a [sweep] table"
            )
        seen: set[str] = set()
        for axis in self.axes:
            if axis.path in seen:
                raise ParameterError(f"--param {axis.path}", axis.text, "each path once")
            seen.add(axis.path)

    @classmethod
    def parse(cls, texts: Sequence[str]) -> Grid:
        """A grid from ``--param`` texts (``path=a:b:step`` ...)."""
        return cls(tuple(Axis.parse(t) for t in texts))

    @classmethod
    def from_table(cls, table: Mapping[str, Any], name: str = "[sweep]") -> Grid:
        """A grid from a scenario's ``[sweep]`` table.

        Keys are dotted paths (nested TOML tables are flattened, so
        ``twolink_pin.controllers.mpc.w0 = ...`` and ``"controllers.mpc.w0" = ...`` agree);
        values are a number, a list of numbers (or of strings such as ``"1/150"``),
        or a string ``"a:b:step"`` / ``"a,b,c"``.
        """
        axes = []
        for path, value in _flatten(table, ""):
            where = f"{name} {path}"
            if isinstance(value, str):
                values = parse_values(value, where)
                text = value
            elif isinstance(value, list):
                items = [str(v) if isinstance(v, (int, float, str)) else None for v in value]
                if not items or any(i is None or isinstance(v, bool) for i, v in zip(items, value)):
                    raise ParameterError(where, value, "a non-empty list of numbers")
                values = parse_values(",".join(items), where)
                text = ",".join(items)
            elif isinstance(value, (int, float)) and not isinstance(value, bool):
                values = parse_values(repr(value), where)
                text = repr(value)
            else:
                raise ParameterError(where, value, "a number, a list of numbers or 'a:b:step'")
            axes.append(Axis(path, values, text))
        return cls(tuple(axes))

    def merged(self, other: Grid | None) -> Grid:
        """This grid with ``other``'s axes added; an axis of ``other`` replaces the same path."""
        if other is None:
            return self
        replaced = {a.path: a for a in other.axes}
        kept = [replaced.pop(a.path, a) for a in self.axes]
        return Grid(tuple(kept) + tuple(a for a in other.axes if a.path in replaced))

    def to_dict(self) -> dict:
        """The JSON form (``{path: [values]}``, in order), as stored in ``sweep.json``."""
        return {a.path: list(a.values) for a in self.axes}

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(a.path for a in self.axes)

    def _per_controller(self, scenario: ScenarioLike) -> dict[str, list[Axis]]:
        """The axes of each controller's rows, the paths checked against ``scenario``."""
        labels = [spec.label for spec in scenario.controllers]
        check_axes_paths(self.axes, scenario)
        owner = {a.path: _owner(a, scenario) for a in self.axes}
        seen: dict[str, str] = {}
        for axis in self.axes:
            same = seen.setdefault(paths.canonical(scenario, axis.path), axis.path)
            if same != axis.path:
                raise ParameterError(
                    f"--param {axis.path}", axis.text, f"each value once (also given as {same})"
                )
        return {label: [a for a in self.axes if owner[a.path] in (label, None)] for label in labels}

    def count(self, scenario: ScenarioLike) -> int:
        """How many rows :meth:`plan` makes on ``scenario``, without making them.

        Raises:
            ParameterError: a path that is not a numeric value of the scenario.
        """
        per_controller = self._per_controller(scenario)
        return sum(math.prod(len(a) for a in axes) for axes in per_controller.values())

    def plan(self, scenario: ScenarioLike, *, yes: bool = False) -> tuple[GridRow, ...]:
        """The rows of this grid on ``scenario`` (see the module docstring).

        Raises:
            ParameterError: a path that is not a numeric value of the scenario
                (the close ones listed), or more than :data:`MAX_ROWS` rows without
                ``yes``.
        """
        labels = [spec.label for spec in scenario.controllers]
        per_controller = self._per_controller(scenario)
        total = sum(math.prod(len(a) for a in axes) for axes in per_controller.values())
        if total > MAX_ROWS and not yes:
            raise GridSizeError(total, self.axes)
        rows = []
        for label in labels:
            axes = per_controller[label]
            for combo in itertools.product(*(a.values for a in axes)):
                rows.append(
                    GridRow(len(rows), label, tuple((a.path, v) for a, v in zip(axes, combo)))
                )
        return tuple(rows)


def _owner(axis: Axis, scenario: ScenarioLike) -> str | None:
    """The label of the controller ``axis`` addresses (:mod:`~twolink_pin.studies.paths`),
    or ``None`` if it addresses none.

    Raises:
        ParameterError: a controller path that matches no controller of the
            scenario (its labels and kinds are listed).
    """
    specs = scenario.controllers
    try:
        index = paths.controller_index(axis.path, specs)
    except paths.PathError:
        known = ", ".join([repr(s.label) for s in specs] + sorted({repr(s.kind) for s in specs}))
        raise PathNotFoundError(
            axis.path, f"controllers.<label or unique kind>.<field> with one of {known}"
        ) from None
    return None if index is None else specs[index].label


def check_axes_paths(axes: Iterable[Axis], scenario: ScenarioLike) -> None:
    """Every axis's path must be one of ``scenario.numeric_paths()`` (close ones suggested)."""
    check_paths((a.path for a in axes), scenario)


def check_paths(paths: Iterable[str], scenario: ScenarioLike) -> None:
    """Every path must be one of ``scenario.numeric_paths()`` (close ones suggested).

    Raises:
        PathNotFoundError: ``--param PATH: not a numeric value of the scenario; expected ...``.
    """
    known = list(scenario.numeric_paths())
    for path in paths:
        if path in known:
            continue
        close = difflib.get_close_matches(path, known, n=4, cutoff=0.6)
        hint = (
            f"one of {', '.join(close)}"
            if close
            else f"a numeric value of the scenario ({len(known)} paths)"
        )
        raise PathNotFoundError(path, hint)


class PathNotFoundError(ParameterError):
    """A sweep axis whose path names no numeric value of the scenario.

    The message names the path where the user typed it:
    ``--param controllers.MPC.label: not a numeric value of the scenario; expected one
    of ...``. Attributes as :class:`~twolink_pin.exceptions.ParameterError`'s
    (``name`` ``"--param"``, ``value`` the path).
    """

    def __init__(self, path: str, expected: str) -> None:
        super().__init__("--param", path, expected)
        self.args = (f"--param {path}: not a numeric value of the scenario; expected {expected}",)


class GridSizeError(ParameterError):
    """A grid of more than :data:`MAX_ROWS` rows, refused from its axes' sizes.

    ``--param: the grid has 2002000 rows (values per axis: plant.payload 1001,
    plant.mass_scale 1000): expected at most 1e+06 rows, or --yes to run them all``.
    """

    def __init__(self, rows: int, axes: Sequence[Axis]) -> None:
        expected = f"at most {MAX_ROWS:.0e} rows, or --yes to run them all"
        super().__init__("--param", f"{rows} rows", expected)
        sizes = ", ".join(f"{a.path} {len(a)}" for a in axes)
        self.args = (
            f"--param: the grid has {rows} rows (values per axis: {sizes}): expected {expected}",
        )


def _flatten(table: Mapping[str, Any], prefix: str) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            out.extend(_flatten(value, path))
        else:
            out.append((path, value))
    return out


__all__ = [
    "MAX_AXIS_VALUES",
    "MAX_ROWS",
    "RANGE_TOLERANCE",
    "Axis",
    "Grid",
    "GridRow",
    "GridSizeError",
    "PathNotFoundError",
    "Value",
    "ValueRange",
    "check_paths",
    "parse_values",
]
