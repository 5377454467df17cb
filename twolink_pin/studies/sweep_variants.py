"""A sweep's variants: the grid of a scenario, each value checked once, each row's scenario.

A row runs the scenario restricted to its one controller, with the row's
values set at their dotted paths (:mod:`twolink_pin.studies.paths`). Each value
of each axis is first checked once on the base scenario (:func:`validate_values`):
a value that the scenario refuses makes every row that uses it an ``invalid``
row with the reason (:class:`Invalid`), and an axis whose every value is
refused is refused up front (:func:`check_axes`). A row's values are then set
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


def validate_values(scenario: Scenario, grid: Grid) -> dict[tuple[str, Any], tuple[str, Any]]:
    """Each value of each axis checked once, on the scenario restricted to its controller.

    Returns ``{(axis path, value): (path by label, typed value)}``, the typed value
    being what the scenario holds once it is set (``1`` becomes ``1.0`` for a
    gain), or :class:`Invalid` with the reason.
    """
    out = {}
    for axis in grid.axes:
        path = paths.canonical(scenario, axis.path)
        index = paths.controller_index(axis.path, scenario.controllers)
        spec = scenario.controllers[0 if index is None else index]
        base = scenario.with_controllers((spec,))
        for value in axis.values:
            try:
                typed: Any = paths.get(_set(base, path, value), path)
            except (ScenarioError, ControllerError) as error:
                typed = Invalid(str(error))
            out[(axis.path, value)] = (path, typed)
    return out


def check_axes(scenario: Scenario, grid: Grid, checked: Mapping) -> None:
    """Refuse an axis whose every value the scenario refuses (a grid of invalid rows).

    Raises:
        ParameterError: naming the axis and the first reason, with the element
            paths when the value is a list (``reference.q0`` -> ``reference.q0[0]``).
    """
    for axis in grid.axes:
        typed = [checked[(axis.path, v)][1] for v in axis.values]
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
        path, typed = values[key]
        if isinstance(typed, Invalid):
            return typed
        scenario = _set(scenario, path, typed)
    return scenario
