"""Dotted paths: the one way to name, read and replace a numeric value of a scenario.

A path names one numeric value of a :class:`~twolink_pin.studies.scenario.Scenario`
(what ``--param``, a ``[sweep]`` table and :meth:`Scenario.replace` take):

- ``<section>.<key>``: ``robot.gravity``, ``plant.payload``, ``reference.q0``,
  ``simulation.control_rate``; ``plant.friction.<key>`` and ``plant.noise.<key>``;
- ``controllers.<label>.<key>``, ``controllers.<kind>.<key>`` (when exactly one
  controller has that kind; a label is tried first and may hold dots), or
  ``controllers[<i>].<key>``;
- any of these followed by ``[<j>]`` for one element of a value held as a list:
  ``reference.q0[1]``, ``controllers.mpc.w0[1]``.

:func:`get` and :func:`replace` work on the frozen dataclasses themselves
(:func:`dataclasses.replace` along the path, so each rebuilt section checks
itself again), a few microseconds a call: a sweep makes its rows with them. A
controller whose label is its default one (``MPC (w0 = 3.5, zeta = 0.9)``) gets
the default label of its new tuning (unless asked to keep it). Parsing a path does not depend on the
scenario and is cached; finding its controller does.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields
from dataclasses import replace as dc_replace
from typing import Any, Protocol

from ..exceptions import TwoLinkPinError

#: The sections of a scenario that paths reach, in the order of ``numeric_paths``.
SECTIONS: tuple[str, ...] = ("robot", "plant", "reference", "simulation")
#: Sub-tables of a section whose keys are numeric values.
NESTED: dict[str, tuple[str, ...]] = {"plant": ("friction", "noise")}
#: Section keys that are no numeric value.
NON_NUMERIC: frozenset[str] = frozenset(
    {"name", "urdf", "package_dirs", "lock", "ee_frame", "kind", "feedforward"}
)


class PathError(TwoLinkPinError, LookupError):
    """A path that names no numeric value of the scenario.

    Attributes:
        path: the path as given.
        controller: ``True`` when its ``controllers.<name>`` matches no controller.
    """

    def __init__(self, path: str, controller: bool = False) -> None:
        self.path = path
        self.controller = controller
        super().__init__(f"{path}: no such numeric value")


class ScenarioLike(Protocol):
    """What paths need of a scenario: its sections (attributes) and its controllers."""

    controllers: tuple[Any, ...]


@dataclass(frozen=True)
class Parsed:
    """A path split once, before any scenario is consulted.

    Attributes:
        controller: ``None`` (a section path), the label-or-kind text, or an index.
        names: the attributes below the scenario (``("plant", "noise", "seed")``)
            or below the controller (``("w0",)``).
        index: the element ``[j]`` of a list value, or ``None``.
    """

    controller: str | int | None
    names: tuple[str, ...]
    index: int | None


@dataclass(frozen=True)
class Address:
    """A path bound to one scenario: the controller by position, checked to exist."""

    path: str
    controller: int | None
    names: tuple[str, ...]
    index: int | None


def split_index(key: str) -> tuple[str, int | None]:
    """``"q0[1]"`` -> ``("q0", 1)``; ``"q0"`` -> ``("q0", None)``."""
    name, bracket, rest = key.partition("[")
    if bracket and rest.endswith("]") and rest[:-1].isdigit():
        return name, int(rest[:-1])
    return key, None


@functools.lru_cache(maxsize=4096)
def parse(path: str) -> Parsed:
    """The parts of ``path`` (see the module docstring); no scenario is needed.

    Raises:
        PathError: not of one of the forms.
    """
    if not isinstance(path, str) or not path:
        raise PathError(str(path))
    if path.startswith("controllers["):
        head, dot, key = path.partition("].")
        number = head[len("controllers[") :]
        if not dot or not number.isdigit() or not key or "." in key:
            raise PathError(path)
        name, index = split_index(key)
        return Parsed(int(number), (name,), index)
    if path.startswith("controllers."):
        label, _, key = path[len("controllers.") :].rpartition(".")
        if not label or not key:
            raise PathError(path)
        name, index = split_index(key)
        return Parsed(label, (name,), index)
    *head, last = path.split(".")
    name, index = split_index(last)
    return Parsed(None, (*head, name), index)


def controller_index(path: str, controllers: tuple[Any, ...]) -> int | None:
    """The position of the controller ``path`` addresses, or ``None`` for a section path.

    Raises:
        PathError: a controller path that matches no controller (``controller=True``).
    """
    which = parse(path).controller
    if which is None:
        return None
    if isinstance(which, int):
        if which < len(controllers):
            return which
        raise PathError(path, controller=True)
    for i, spec in enumerate(controllers):
        if spec.label == which:
            return i
    same_kind = [i for i, spec in enumerate(controllers) if spec.kind == which]
    if len(same_kind) == 1:
        return same_kind[0]
    raise PathError(path, controller=True)


@functools.lru_cache(maxsize=64)
def _numeric_fields(cls: type) -> frozenset[str]:
    """The numeric keys of a section class (sub-tables and text excluded)."""
    return frozenset(fl.name for fl in fields(cls)) - NON_NUMERIC


def address(scenario: ScenarioLike, path: str) -> Address:
    """``path`` bound to ``scenario``: its controller found, its value checked to be numeric.

    Raises:
        PathError: the path names no numeric value of ``scenario``.
    """
    parsed = parse(path)
    names = parsed.names
    index = controller_index(path, scenario.controllers)
    if index is not None:
        spec = scenario.controllers[index]
        if len(names) != 1 or names[0] not in spec.numeric_keys():
            raise PathError(path)
        node = spec
    else:
        node = _section_node(scenario, names, path)
    value = getattr(node, names[-1])
    if parsed.index is not None and not (_is_vector(value) and parsed.index < len(value)):
        raise PathError(path)
    return Address(path, index, names, parsed.index)


def _section_node(scenario: ScenarioLike, names: tuple[str, ...], path: str) -> Any:
    """The section (or sub-table) that holds the value ``names`` ends with."""
    if not names or names[0] not in SECTIONS:
        raise PathError(path)
    node = getattr(scenario, names[0])
    nested = NESTED.get(names[0], ())
    if len(names) == 3 and names[1] in nested:
        node = getattr(node, names[1])
    elif len(names) != 2 or names[1] in nested:
        raise PathError(path)
    if names[-1] not in _numeric_fields(type(node)):
        raise PathError(path)
    return node


def _is_vector(value: Any) -> bool:
    return isinstance(value, tuple) and all(isinstance(x, (int, float)) for x in value)


def _bound(scenario: ScenarioLike, path: str | Address) -> Address:
    return path if isinstance(path, Address) else address(scenario, path)


def get(scenario: ScenarioLike, path: str | Address) -> Any:
    """The value at ``path`` (an element for ``...[j]``).

    Raises:
        PathError: the path names no numeric value of ``scenario``.
    """
    where = _bound(scenario, path)
    node: Any = scenario if where.controller is None else scenario.controllers[where.controller]
    for name in where.names:
        node = getattr(node, name)
    return node if where.index is None else node[where.index]


def replace(scenario: Any, path: str | Address, value: Any, *, keep_label: bool = False) -> Any:
    """A copy of ``scenario`` with the value at ``path`` set (each rebuilt part checks itself).

    ``keep_label``: a controller keeps its label even when it is the default one
    (a sweep's row keeps the label of its grid row).

    Raises:
        PathError: the path names no numeric value of ``scenario``.
        ScenarioError: a value that the rebuilt section (or the scenario) refuses.
    """
    where = _bound(scenario, path)
    if where.controller is None:
        return _replace_in(scenario, where.names, where.index, value)
    specs = list(scenario.controllers)
    spec = specs[where.controller]
    if (
        not keep_label and spec.label and spec.label == spec.default_label()
    ):  # a default label follows the tuning
        spec = dc_replace(spec, label="")
    specs[where.controller] = _replace_in(spec, where.names, where.index, value)
    return dc_replace(scenario, controllers=tuple(specs))


def _replace_in(node: Any, names: tuple[str, ...], index: int | None, value: Any) -> Any:
    name = names[0]
    if len(names) > 1:
        return dc_replace(node, **{name: _replace_in(getattr(node, name), names[1:], index, value)})
    if index is not None:
        held = list(getattr(node, name))
        held[index] = value
        value = tuple(held)
    return dc_replace(node, **{name: value})


def canonical(scenario: ScenarioLike, path: str) -> str:
    """``path`` with its controller named by label (``controllers.<label>.<key>``).

    A sweep's row runs a scenario restricted to its one controller, where index
    and kind forms may no longer point to the same one; the label form does.

    Raises:
        PathError: a controller path that matches no controller.
    """
    index = controller_index(path, scenario.controllers)
    if index is None:
        return path
    parsed = parse(path)
    key = parsed.names[0] if parsed.index is None else f"{parsed.names[0]}[{parsed.index}]"
    return f"controllers.{scenario.controllers[index].label}.{key}"


def numeric_paths(scenario: ScenarioLike) -> tuple[str, ...]:
    """Every numeric value a sweep may vary, as paths (in a fixed order).

    A value held as a list (``reference.q0``, a per-joint tuning) also has one
    path per element: ``reference.q0[1]``.
    """
    out: list[str] = []
    for prefix in SECTIONS:
        held = getattr(scenario, prefix)
        for fl in fields(held):
            if fl.name in NESTED.get(prefix, ()):
                sub = getattr(held, fl.name)
                for g in fields(sub):
                    out += _with_elements(f"{prefix}.{fl.name}.{g.name}", getattr(sub, g.name))
            elif fl.name not in NON_NUMERIC:
                out += _with_elements(f"{prefix}.{fl.name}", getattr(held, fl.name))
    specs = scenario.controllers
    for i, spec in enumerate(specs):
        names = [f"controllers.{spec.label}", f"controllers[{i}]"]
        if sum(c.kind == spec.kind for c in specs) == 1:
            names.append(f"controllers.{spec.kind}")
        for name in names:
            for key in spec.numeric_keys():
                out += _with_elements(f"{name}.{key}", getattr(spec, key))
    return tuple(dict.fromkeys(out))


def _with_elements(path: str, value: Any) -> list[str]:
    """``path``, and ``path[j]`` for each element when the value is a list."""
    if _is_vector(value):
        return [path, *(f"{path}[{j}]" for j in range(len(value)))]
    return [path]


def close_paths(scenario: ScenarioLike, path: str, n: int, cutoff: float) -> list[str]:
    """The numeric paths of ``scenario`` closest to ``path`` (``difflib``), for messages."""
    import difflib

    return difflib.get_close_matches(path, numeric_paths(scenario), n=n, cutoff=cutoff)
