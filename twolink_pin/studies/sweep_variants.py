"""A sweep's variants: the grid of a scenario, each value checked once, each row's scenario.

A row runs the scenario restricted to its one controller, with the row's
values set at their dotted paths (:mod:`twolink_pin.studies.paths`). Each value
of each axis is checked once on the base scenario (:func:`checked_value`, where a
row first uses it: :class:`Unchecked` until then): a value that the scenario
refuses makes every row that uses it an ``invalid`` row with the reason
(:class:`Invalid`), and an axis whose every value is refused is refused up
front (:func:`check_axes`). A row's values are then set
by :func:`variant`: each rebuilt section checks itself again (microseconds) and
the controller's spec, checked once per distinct value, is looked up.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import ParameterError, ScenarioError
from . import paths
from .grid import Grid, GridRow
from .scenario import Scenario
from .sections import in_file


@dataclass(frozen=True)
class Invalid:
    """A grid value that the scenario refused (why, in ``reason``)."""

    reason: str


def as_grid(grid: Grid | Sequence[str] | None, scenario: Scenario) -> Grid:
    """A :class:`Grid`: the scenario's ``[sweep]`` table merged with ``grid``.

    ``grid`` may be a :class:`Grid`, ``--param`` texts, or ``None`` (the table
    only); an axis of ``grid`` replaces the table's axis of the same path.
    """
    table = Grid.from_table(dict(scenario.sweep)) if scenario.sweep else None
    if grid is None or (not isinstance(grid, Grid) and len(grid) == 0):
        if table is None:
            return Grid(())  # refused: an empty grid
        return table
    extra = grid if isinstance(grid, Grid) else Grid.parse(list(grid))
    return table.merged(extra) if table is not None else extra


def _set(scenario: Scenario, path: str, value: Any) -> Scenario:
    """``scenario`` with ``value`` at ``path``, the controller keeping its label (the row's)."""
    try:
        return paths.replace(scenario, path, value, keep_label=True)
    except ScenarioError as error:
        raise in_file(error, scenario.name) from None


@dataclass(frozen=True)
class Unchecked:
    """A grid value of the axis ``axis`` not checked yet: it is checked where a row
    first uses it (:func:`resolve`, in the process that runs the row's chunk), by the
    same check as :func:`validate_values` would make, on the same base scenario."""

    axis: str
    value: Any


def checked_value(scenario: Scenario, axis: str, path: str, value: Any) -> Any:
    """``value`` of the axis ``axis`` (at ``path``, by label) checked on ``scenario``
    restricted to the axis's controller (the first one for a plant, reference or
    simulation axis): the typed value the scenario holds once it is set (``1``
    becomes ``1.0`` for a gain), or :class:`Invalid` with the reason."""
    index = paths.controller_index(axis, scenario.controllers)
    spec = scenario.controllers[0 if index is None else index]
    return _checked(scenario.with_controllers((spec,)), path, value)[0]


def _checked(base: Scenario, path: str, value: Any) -> tuple[Any, Scenario | None]:
    """``(typed value or Invalid, the scenario with it set or None)`` on the restricted ``base``."""
    try:
        scenario = _set(base, path, value)
        return paths.get(scenario, path), scenario
    except (ScenarioError, ControllerError) as error:
        return Invalid(str(error)), None


def validate_values(scenario: Scenario, grid: Grid) -> dict[tuple[str, Any], tuple[str, Any]]:
    """Each value of each axis, to be checked once, on the scenario restricted to its controller.

    Returns ``{(axis path, value): (path by label, typed value)}``, the typed value
    being what :func:`checked_value` gives (the value set and read back, or
    :class:`Invalid` with the reason), or :class:`Unchecked` until it is needed:
    the values are checked where the rows are made (:func:`resolve`, in the
    chunks' processes, in parallel) instead of one after the other before the
    first row runs (about 1 ms each: a second for a 1000-value axis). Only
    :func:`check_axes` checks values up front, until it finds one that holds.
    """
    out: dict[tuple[str, Any], tuple[str, Any]] = {}
    for axis in grid.axes:
        path = paths.canonical(scenario, axis.path)
        for value in axis.values:
            out[(axis.path, value)] = (path, Unchecked(axis.path, value))
    return out


def resolve(scenario: Scenario, values: Mapping, key: tuple[str, Any]) -> tuple[str, Any]:
    """``values[key]`` with an :class:`Unchecked` value checked (:func:`checked_value`);
    kept in ``values`` when it is a dict, so that each value is checked once there."""
    path, typed = values[key]
    if isinstance(typed, Unchecked):
        typed = checked_value(scenario, typed.axis, path, typed.value)
        if isinstance(values, dict):
            values[key] = (path, typed)
    return path, typed


def check_axes(scenario: Scenario, grid: Grid, checked: Mapping) -> None:
    """Refuse an axis whose every value the scenario refuses (a grid of invalid rows).

    The values are checked in order until one holds (usually the first).

    Raises:
        ParameterError: naming the axis and the first reason, with the element
            paths when the value is a list (``reference.q0`` -> ``reference.q0[0]``).
    """
    for axis in grid.axes:
        typed = []
        for v in axis.values:
            typed.append(resolve(scenario, checked, (axis.path, v))[1])
            if not isinstance(typed[-1], Invalid):
                break
        if not all(isinstance(t, Invalid) for t in typed):
            continue
        reason = typed[0].reason
        elements = [p for p in scenario.numeric_paths() if p.startswith(axis.path + "[")]
        hint = f"; it is a list: vary one element ({', '.join(elements)})" if elements else ""
        raise ParameterError(
            f"--param {axis.path}", axis.text, f"values the scenario accepts ({reason}){hint}"
        )


def variant(base: Scenario, row: GridRow, values: Mapping) -> Scenario | Invalid:
    """The scenario of ``row``: its one controller, with the row's typed values set.

    Raises:
        ScenarioError: values that are valid one by one but not together.
    """
    return Variants(base, values).variant(row)


class Variants:
    """The rows' scenarios of one base scenario, made with the least rebuilding.

    The same as :func:`resolve` and :func:`variant` (the same checks, the same
    scenarios), with two things made once: the base restricted to each controller,
    and, for a row with one value, its scenario, which is the one its value was
    checked on (that value set on the same restricted base: what :func:`variant`
    would build again). Every scenario still checks itself once where it is made.

    Args:
        base: the base scenario.
        values: as :func:`validate_values` returns it (a dict is updated in place,
            each :class:`Unchecked` value checked once).
    """

    def __init__(self, base: Scenario, values: Mapping) -> None:
        self.base = base
        self.values = values
        self._restricted: dict[str, Scenario] = {}
        self._scenarios: dict[tuple[str, Any], Scenario] = {}

    def restricted(self, label: str) -> Scenario:
        """The base scenario with only the controller labelled ``label``."""
        scenario = self._restricted.get(label)
        if scenario is None:
            spec = next(s for s in self.base.controllers if s.label == label)
            scenario = self._restricted[label] = self.base.with_controllers((spec,))
        return scenario

    def resolve(self, key: tuple[str, Any]) -> tuple[str, Any]:
        """:func:`resolve` of ``key``, keeping the scenario its value was checked on."""
        path, typed = self.values[key]
        if not isinstance(typed, Unchecked):
            return path, typed
        index = paths.controller_index(typed.axis, self.base.controllers)
        label = self.base.controllers[0 if index is None else index].label
        raw = typed.value
        typed, scenario = _checked(self.restricted(label), path, raw)
        if isinstance(self.values, dict):
            self.values[key] = (path, typed)
        if scenario is not None and type(typed) is type(raw) and typed == raw:
            self._scenarios[key] = scenario  # the value as set is the value read back
        return path, typed

    def variant(self, row: GridRow) -> Scenario | Invalid:
        """:func:`variant` of ``row``."""
        scenario = self.restricted(row.controller)
        for key in row.values:
            path, typed = self.resolve(key)
            if isinstance(typed, Invalid):
                return typed
            if len(row.values) == 1:
                made = self._scenarios.get(key)
                if made is not None and made.controllers[0].label == row.controller:
                    return made
            scenario = _set(scenario, path, typed)
        return scenario
