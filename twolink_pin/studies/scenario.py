"""Scenarios: one study (robot, plant, reference, run, controllers) as typed data.

A scenario file is TOML (read by :func:`twolink_pin.studies.toml_file.read_toml`); every
key is documented in the README's "Scenario files" section. It loads into frozen
dataclasses (the sections, :mod:`twolink_pin.studies.sections`, each checking its own
values on construction, and :class:`Scenario` its controllers), and everything that runs
a study builds one: ``simulate``'s flags, a scenario file given to ``compare``,
``reproduce`` (``paper.toml``) and every row of a sweep, so that they all go through
:func:`twolink_pin.studies.runner.run_scenario`.

Sections:

- ``[robot]``: the controller's model (``name`` of a registry robot, or ``urdf``
  with ``package_dirs``, ``lock``, ``ee_frame``; ``gravity`` [m/s^2]);
- ``[plant]``: what is simulated when it is not the model: another ``urdf``
  with the same joints, a ``payload`` [kg] at the end-effector frame, a
  ``mass_scale`` of every body, ``gravity``, ``friction`` (``viscous``
  [N m s/rad], ``coulomb`` [N m]), measurement ``noise`` (``q_std`` [rad],
  ``v_std`` [rad/s], ``seed``, ``rate`` [Hz]) and ``torque_limit``
  (``"urdf"``, a number or a list [N m]: the applied torque is clipped);
- ``[reference]``: ``kind`` = ``step | ramp | sine | quintic``, ``q0`` and
  ``target`` [rad], ``feedforward``, and the kind's parameters;
- ``[simulation]``: ``duration`` [s], ``control_rate`` [Hz] (0: continuous),
  ``settling_band`` [rad], ``output_dt`` [s], ``rtol``, ``atol``;
- ``[[controllers]]``: see :mod:`twolink_pin.studies.controller_specs`.

Paths are relative to the scenario file. A value is named by its dotted path
(``"plant.payload"``, ``"controllers.mpc.w0"``, :mod:`twolink_pin.studies.paths`);
:meth:`Scenario.replace` and a sweep's rows set it there.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .. import input_paths
from ..exceptions import ScenarioError
from . import fields as f
from .controller_specs import CONTROLLER_KINDS, ControllerSpec, controller_from_table
from .controller_specs import with_default_label as _labelled
from .fields import Where
from .sections import (
    MAX_ANGLE,
    MAX_GRAVITY,
    MAX_SEED,
    REFERENCE_KINDS,
    SOURCE,
    FrictionSection,
    NoiseSection,
    PlantSection,
    ReferenceSection,
    RobotSection,
    SimulationSection,
    check_noise_rate,
    in_file,
)
from .toml_file import MAX_SCENARIO_BYTES, read_toml

#: Most controllers in one scenario (each is a run, a column, a trajectory file).
MAX_CONTROLLERS: int = 100
#: Longest controller label (a column title, a legend entry, a file name).
MAX_LABEL: int = 100

_SECTIONS: tuple[tuple[str, type], ...] = (
    ("robot", RobotSection),
    ("plant", PlantSection),
    ("reference", ReferenceSection),
    ("simulation", SimulationSection),
)


@dataclass(frozen=True)
class Scenario:
    """One study: the same plant and reference for every controller.

    Each section checked itself when it was made; the scenario checks its
    controllers (each spec as a file's table is checked, then labels filled in
    from the tuning, short, printable and unique).

    Attributes:
        robot, plant, reference, simulation: the sections.
        controllers: at least one; labels are unique.
        source: the file it was read from (for messages), or ``None``.
        sweep: the file's ``[sweep]`` table as ``(dotted path, value)`` pairs
            (read by :mod:`twolink_pin.studies.grid`), unused by a single run.
    """

    robot: RobotSection = RobotSection()
    plant: PlantSection = PlantSection()
    reference: ReferenceSection = ReferenceSection()
    simulation: SimulationSection = SimulationSection()
    controllers: tuple[ControllerSpec, ...] = ()
    source: Path | None = None
    sweep: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        where = Where(self.name)
        for name, cls in _SECTIONS:
            if not isinstance(getattr(self, name), cls):
                raise where.child(name).error(
                    f"expected a {cls.__name__}, got {type(getattr(self, name)).__name__}"
                )
        check_noise_rate(self.plant, self.simulation, where)
        cw = where.child("controllers")
        specs = tuple(self.controllers)
        if not specs:
            raise cw.error("no controller: add a [[controllers]] table")
        if len(specs) > MAX_CONTROLLERS:
            raise cw.error(
                f"at most {MAX_CONTROLLERS} controllers in one scenario, got "
                f"{len(specs)} (a sweep varies one controller over many values)"
            )
        labelled = tuple(_checked_spec(spec, cw, i) for i, spec in enumerate(specs))
        seen: dict[str, int] = {}
        for i, spec in enumerate(labelled):
            if spec.label in seen:
                raise (
                    cw.child(i)
                    .child("label")
                    .error(
                        f"'{spec.label}' is also the label of controllers[{seen[spec.label]}]: "
                        "labels must be unique"
                    )
                )
            seen[spec.label] = i
        object.__setattr__(self, "controllers", labelled)  # the checked, labelled specs

    @property
    def name(self) -> str:
        """The file's name for messages (``"<scenario>"`` when built in Python)."""
        return self.source.name if self.source is not None else SOURCE

    # ---------------------------------------------------------------- data
    def to_dict(self) -> dict:
        """The resolved scenario as plain data (absolute paths; TOML/JSON-ready)."""
        return {
            "robot": _section_dict(self.robot),
            "plant": _section_dict(self.plant),
            "reference": _section_dict(self.reference),
            "simulation": _section_dict(self.simulation),
            "controllers": [c.to_dict() for c in self.controllers],
        }

    def replace(self, path: str, value: Any) -> Scenario:
        """A copy with the value at the dotted ``path`` set, checked by its section.

        ``path`` is ``section.key`` (``"plant.payload"``, ``"plant.noise.seed"``,
        ``"simulation.control_rate"``) or ``controllers.<label or kind>.<key>``
        (``"controllers.mpc.w0"``; a kind must then be unique), or
        ``controllers[<index>].<key>``, with ``[j]`` for one element of a list
        (:mod:`twolink_pin.studies.paths`).

        Raises:
            ScenarioError: unknown path (with the closest known ones) or a value
                the section refuses.
        """
        from . import paths  # sweeps' paths: imported where a value is varied

        try:
            address = paths.address(self, path)
        except paths.PathError:
            close = paths.close_paths(self, path, n=3, cutoff=0.5)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ScenarioError(self.name, path, f"no such numeric value{hint}") from None
        try:
            return paths.replace(self, address, value)
        except ScenarioError as error:
            raise in_file(error, self.name) from None

    def numeric_paths(self) -> tuple[str, ...]:
        """Every numeric value a sweep may vary, as dotted paths.

        A value that the scenario holds as a list (``reference.q0``, a per-joint
        tuning) also has one path per element: ``reference.q0[1]``.
        """
        from . import paths

        return paths.numeric_paths(self)

    def with_controllers(self, controllers: tuple[ControllerSpec, ...]) -> Scenario:
        """The same study with other controllers."""
        return replace(self, controllers=controllers)


#: Specs already checked, by value (with the types of their values), and their
#: checked, labelled form. Checking a spec builds its law (an LQ regulator solves a
#: Riccati equation per joint, ~1 ms), and a sweep makes thousands of scenarios from
#: a few specs; an equal spec is valid alike, so its check is looked up.
_CHECKED: dict[tuple, ControllerSpec] = {}
#: The checked specs whose label was checked too, by identity: a scenario remade from
#: another one (``dataclasses.replace``) holds the same spec objects, found at once.
_CHECKED_OBJECTS: dict[int, ControllerSpec] = {}
#: Entries kept in :data:`_CHECKED` before it is emptied.
MAX_CHECKED_SPECS: int = 4096


def _checked_spec(spec: Any, controllers: Where, i: int) -> ControllerSpec:
    """``spec`` (``controllers[i]``) checked like a file's table: the readers' types, the
    default label filled in, the label a short printable line."""
    where = controllers.child(i)
    if not isinstance(spec, ControllerSpec):
        kinds = ", ".join(c.__name__ for c in CONTROLLER_KINDS.values())
        raise where.error(f"expected a controller spec ({kinds}), got {type(spec).__name__}")
    registered = CONTROLLER_KINDS.get(spec.kind) is type(spec)
    if registered and _CHECKED_OBJECTS.get(id(spec)) is spec:
        return spec
    key = _spec_key(spec) if registered else None  # a kind no longer registered: read again
    checked = _CHECKED.get(key) if key is not None else None
    if checked is None:
        entry = spec.to_dict()
        if spec.label:
            entry["label"] = spec.label
        checked = _labelled(controller_from_table(entry, where))
        _remember(key, checked)
    _check_label(checked.label, where.child("label"))
    _CHECKED_OBJECTS[id(checked)] = checked  # holds the object: its id is not reused
    return checked


def _remember(key: tuple | None, spec: ControllerSpec) -> None:
    """``spec`` is the checked form of the specs of value ``key`` (and of its own)."""
    if len(_CHECKED) >= MAX_CHECKED_SPECS:
        _CHECKED.clear()
        _CHECKED_OBJECTS.clear()
    own = _spec_key(spec)
    for k in (key, own):
        if k is not None:
            _CHECKED[k] = spec


def _spec_key(spec: ControllerSpec) -> tuple | None:
    """The spec's class and values with their types (``1`` and ``1.0`` differ), if hashable."""
    key = (type(spec), *(_typed(getattr(spec, name)) for name in spec.__dataclass_fields__))
    try:
        hash(key)
    except TypeError:
        return None
    return key


def _typed(value: Any) -> Any:
    if isinstance(value, (tuple, list)):
        return (type(value), tuple(_typed(x) for x in value))
    return (type(value), value)


#: Unicode categories a label may not hold: controls, formats, line and paragraph separators.
_NOT_PRINTABLE = ("Cc", "Cf", "Zl", "Zp")


def _check_label(label: str, where: Where) -> None:
    """A label is a short line of printable text (a column title, a legend, a file name)."""
    if len(label) > MAX_LABEL:
        raise where.error(f"expected at most {MAX_LABEL} characters, got {len(label)}")
    if label.isascii():  # of the categories below, ASCII has only Cc: C0 controls and DEL
        bad = next((c for c in label if c < " " or c == "\x7f"), None)
    else:
        import unicodedata

        bad = next((c for c in label if unicodedata.category(c) in _NOT_PRINTABLE), None)
    if bad is not None:
        raise where.error(f"expected printable text, got the control character {bad!r}")


def _section_dict(section: Any) -> dict:
    out: dict = {}
    for name in section.__dataclass_fields__:
        value = getattr(section, name)
        if value is None:
            continue
        if hasattr(value, "__dataclass_fields__"):
            value = _section_dict(value)
        elif isinstance(value, Path):
            value = str(value)
        elif isinstance(value, tuple):
            value = [str(x) if isinstance(x, Path) else x for x in value]
        out[name] = value
    return out


# ------------------------------------------------------------------ loading
def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file.

    Raises:
        ScenarioError: the file is missing or not a file, not TOML, nested too
            deep, or a value is invalid (the message names the file and the dotted key).
    """
    path = Path(path)
    data = read_toml(path)
    source = input_paths.resolved(path)
    return scenario_from_dict(data, source=source, base=source.parent)


def scenario_from_dict(
    data: dict, source: Path | None = None, base: Path | None = None
) -> Scenario:
    """Validate plain data (a parsed TOML file) into a :class:`Scenario`.

    The reader checks the keys of each table and starts relative paths at
    ``base``; each section then checks its values itself (see
    :mod:`twolink_pin.studies.sections`), as it does when built in Python.

    Args:
        data: the tables.
        source: the file for messages.
        base: folder that relative paths start from (default: the current folder).
    """
    name = source.name if source is not None else SOURCE
    where = Where(name)
    f.check_keys(data, ("robot", "plant", "reference", "simulation", "controllers", "sweep"), where)
    try:
        robot = _robot(f.table(data, "robot", where) or {}, where.child("robot"), base)
        plant = _plant(f.table(data, "plant", where) or {}, where.child("plant"), base)
        reference = _section(data, "reference", ReferenceSection, where)
        simulation = _section(data, "simulation", SimulationSection, where)
    except ScenarioError as error:
        raise in_file(error, name) from None
    entries = data.get("controllers", [])
    cw = where.child("controllers")
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise cw.error("expected [[controllers]] tables")
    if not entries:
        raise cw.error("no controller: add a [[controllers]] table")
    specs = []
    for i, entry in enumerate(entries):
        spec = controller_from_table(entry, cw.child(i))
        _remember(_spec_key(spec), _labelled(spec))  # checked: the scenario looks it up
        specs.append(spec)
    sweep = f.table(data, "sweep", where) or {}
    return Scenario(robot, plant, reference, simulation, tuple(specs), source, tuple(sweep.items()))


def _fields(cls: type) -> tuple[str, ...]:
    return tuple(cls.__dataclass_fields__)


def _joined(value: Any, base: Path | None) -> Any:
    """A relative path of the file started at ``base`` (other values are left to the section)."""
    if base is None or not isinstance(value, str) or not value:
        return value
    path = Path(value).expanduser()
    return value if path.is_absolute() else str(base / path)


def _with_paths(t: dict, base: Path | None) -> dict:
    out = dict(t)
    if "urdf" in out:
        out["urdf"] = _joined(out["urdf"], base)
    dirs = out.get("package_dirs")
    if isinstance(dirs, list):
        out["package_dirs"] = [_joined(d, base) for d in dirs]
    elif dirs is not None:
        out["package_dirs"] = _joined(dirs, base)
    return out


def _robot(t: dict, w: Where, base: Path | None) -> RobotSection:
    f.check_keys(t, _fields(RobotSection), w)
    return RobotSection(**_with_paths(t, base))


def _plant(t: dict, w: Where, base: Path | None) -> PlantSection:
    f.check_keys(t, _fields(PlantSection), w)
    values = _with_paths(t, base)
    for key, cls in (("friction", FrictionSection), ("noise", NoiseSection)):
        table = f.table(t, key, w) or {}
        f.check_keys(table, _fields(cls), w.child(key))
        values[key] = table
    return PlantSection(**values)


def _section(data: dict, key: str, cls: type, where: Where) -> Any:
    t = f.table(data, key, where) or {}
    f.check_keys(t, _fields(cls), where.child(key))
    return cls(**t)


__all__ = [
    "CONTROLLER_KINDS",
    "MAX_SCENARIO_BYTES",
    "MAX_ANGLE",
    "MAX_GRAVITY",
    "MAX_SEED",
    "REFERENCE_KINDS",
    "FrictionSection",
    "NoiseSection",
    "PlantSection",
    "ReferenceSection",
    "RobotSection",
    "Scenario",
    "SimulationSection",
    "load_scenario",
    "scenario_from_dict",
]
