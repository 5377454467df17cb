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
    base = scenario.with_controllers((spec,))
    try:
        return paths.get(_set(base, path, value), path)
    except (ScenarioError, ControllerError) as error:
        return Invalid(str(error))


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
    spec = next(s for s in base.controllers if s.label == row.controller)
    scenario = base.with_controllers((spec,))
    for key in row.values:
        path, typed = resolve(base, values, key)
        if isinstance(typed, Invalid):
            return typed
        scenario = _set(scenario, path, typed)
    return scenario
