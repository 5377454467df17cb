"""Scenarios: one study (robot, plant, reference, run, controllers) as typed data.

A scenario file is TOML (read with :mod:`tomllib`); every key is documented in
the README's "Scenario files" section. It loads into the frozen dataclasses
below, and everything that runs a study builds one: ``simulate``'s flags, a
scenario file given to ``compare``, ``reproduce`` (``paper.toml``) and every row
of a sweep, so that they all go through :func:`twolink_pin.studies.runner.run_scenario`.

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

Paths are relative to the scenario file. A sweep varies a scenario with
:meth:`Scenario.replace` (``"plant.payload"``, ``"controllers.mpc.w0"``).
"""

from __future__ import annotations

import contextvars
from contextlib import contextmanager
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import tomllib

from ..exceptions import ScenarioError
from ..limits import MAX_PAYLOAD
from . import fields as f
from .controller_specs import CONTROLLER_KINDS, ControllerSpec, controller_from_table
from .controller_specs import with_default_label as _labelled
from .fields import Tuning, Where

#: Reference kinds.
REFERENCE_KINDS: tuple[str, ...] = ("step", "ramp", "sine", "quintic")
#: Largest scenario file read [bytes].
MAX_SCENARIO_BYTES: int = 1_000_000
#: Gravity accepted [m/s^2] (0 to 10 g).
MAX_GRAVITY: float = 100.0
#: Largest joint value of ``reference.q0`` / ``target`` [rad] (the simulator stops at 1e4).
MAX_ANGLE: float = 1000.0
#: Most controllers in one scenario (each is a run, a column, a trajectory file).
MAX_CONTROLLERS: int = 100
#: Longest controller label (a column title, a legend entry, a file name).
MAX_LABEL: int = 100
#: Largest noise seed (numpy's generators take any; a 64-bit one keeps reports exact).
MAX_SEED: int = 2**63 - 1


@dataclass(frozen=True)
class RobotSection:
    """``[robot]``: the controller's model. Neither ``name`` nor ``urdf``: the paper's arm."""

    name: str | None = None
    urdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    lock: tuple[str, ...] = ()
    ee_frame: str | None = None
    gravity: float = 9.81


@dataclass(frozen=True)
class FrictionSection:
    """``[plant.friction]``: joint friction of the plant only (never in the model)."""

    viscous: Tuning = 0.0
    coulomb: Tuning = 0.0

    @property
    def active(self) -> bool:
        return any(_any_positive(v) for v in (self.viscous, self.coulomb))


@dataclass(frozen=True)
class NoiseSection:
    """``[plant.noise]``: Gaussian noise on the state the controller measures."""

    q_std: float = 0.0
    v_std: float = 0.0
    seed: int = 0
    rate: float = 1000.0

    @property
    def active(self) -> bool:
        return self.q_std > 0 or self.v_std > 0


@dataclass(frozen=True)
class PlantSection:
    """``[plant]``: the simulated robot when it differs from the controller's model."""

    urdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    payload: float = 0.0
    mass_scale: float = 1.0
    gravity: float | None = None
    friction: FrictionSection = FrictionSection()
    noise: NoiseSection = NoiseSection()
    torque_limit: str | Tuning | None = None


@dataclass(frozen=True)
class ReferenceSection:
    """``[reference]``: what the joints track.

    - ``step``: ``q_d = target`` (the paper);
    - ``ramp``: ``q_d(t) = target + velocity t``;
    - ``sine``: ``q_d(t) = target + amplitude sin(2 pi frequency t)``;
    - ``quintic``: a rest-to-rest quintic from ``q0`` to ``target`` in ``duration`` s.

    ``q0``/``target`` default to the robot's documented step. With
    ``feedforward = false`` the outer loop ignores the reference's velocity
    and acceleration (``v = k1 e - k2 qd``).
    """

    kind: str = "step"
    q0: tuple[float, ...] | None = None
    target: tuple[float, ...] | None = None
    feedforward: bool = True
    velocity: Tuning | None = None
    amplitude: Tuning | None = None
    frequency: float | None = None
    duration: float | None = None


@dataclass(frozen=True)
class SimulationSection:
    """``[simulation]``: how long, how the law is sampled, and the metrics' band."""

    duration: float = 10.0
    control_rate: float = 0.0
    settling_band: float = 0.05
    output_dt: float = 1e-3
    rtol: float = 1e-6
    atol: float = 1e-6


@dataclass(frozen=True)
class Scenario:
    """One study: the same plant and reference for every controller.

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
        if not self.controllers:
            raise where.child("controllers").error("no controller: add a [[controllers]] table")
        if len(self.controllers) > MAX_CONTROLLERS:
            raise where.child("controllers").error(
                f"at most {MAX_CONTROLLERS} controllers in one scenario, got "
                f"{len(self.controllers)} (a sweep varies one controller over many values)"
            )
        if not _TRUSTED.get():
            # Built in Python (not by the readers): every value goes through the same
            # checks as a file's, and takes the type the readers give it.
            with trusted():
                valid = scenario_from_dict(self.to_dict(), source=self.source)
            for name in ("robot", "plant", "reference", "simulation", "controllers"):
                object.__setattr__(self, name, getattr(valid, name))
            return
        labelled = tuple(_labelled(c) for c in self.controllers)
        seen: dict[str, int] = {}
        for i, spec in enumerate(labelled):
            _check_label(spec.label, where.child("controllers").child(i).child("label"))
            if spec.label in seen:
                raise (
                    where.child("controllers")
                    .child(i)
                    .child("label")
                    .error(
                        f"'{spec.label}' is also the label of controllers[{seen[spec.label]}]: "
                        "labels must be unique"
                    )
                )
            seen[spec.label] = i
        object.__setattr__(self, "controllers", labelled)

    @property
    def name(self) -> str:
        """The file's name for messages (``"<scenario>"`` when built in Python)."""
        return self.source.name if self.source is not None else "<scenario>"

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
        """A copy with the value at the dotted ``path`` set, validated again.

        ``path`` is ``section.key`` (``"plant.payload"``, ``"plant.noise.seed"``,
        ``"simulation.control_rate"``) or ``controllers.<label or kind>.<key>``
        (``"controllers.mpc.w0"``; a kind must then be unique), or
        ``controllers[<index>].<key>``.

        Raises:
            ScenarioError: unknown path (with the closest known ones) or a value
                the section refuses.
        """
        data = self.to_dict()
        parts = _split_path(self, path)
        key, index = split_index(parts[-1])
        node = data
        for part in parts[:-1]:
            node = node[part]
        if index is not None:  # one element of a list value (``reference.q0[1]``)
            node = node[key]
            key = index
        node[key] = list(value) if isinstance(value, tuple) else value
        new = scenario_from_dict(data, source=self.source, base=None)
        with trusted():
            return replace(new, sweep=self.sweep)

    def numeric_paths(self) -> tuple[str, ...]:
        """Every numeric value a sweep may vary, as dotted paths.

        A value that the scenario holds as a list (``reference.q0``, a per-joint
        tuning) also has one path per element: ``reference.q0[1]``.
        """
        out = []
        for section in (RobotSection, PlantSection, ReferenceSection, SimulationSection):
            prefix = section.__name__.removesuffix("Section").lower()
            held = getattr(self, prefix)
            for fl in fields(section):
                if fl.name in ("friction", "noise"):
                    sub = getattr(held, fl.name)
                    for g in fields(sub):
                        out += _with_elements(f"{prefix}.{fl.name}.{g.name}", getattr(sub, g.name))
                elif fl.name not in _NON_NUMERIC:
                    out += _with_elements(f"{prefix}.{fl.name}", getattr(held, fl.name))
        for i, spec in enumerate(self.controllers):
            names = [f"controllers.{spec.label}", f"controllers[{i}]"]
            if sum(c.kind == spec.kind for c in self.controllers) == 1:
                names.append(f"controllers.{spec.kind}")
            for name in names:
                for k in spec.numeric_keys():
                    out += _with_elements(f"{name}.{k}", getattr(spec, k))
        return tuple(dict.fromkeys(out))

    def with_controllers(self, controllers: tuple[ControllerSpec, ...]) -> Scenario:
        """The same study with other controllers."""
        return replace(self, controllers=controllers)


_NON_NUMERIC = {"name", "urdf", "package_dirs", "lock", "ee_frame", "kind", "feedforward"}


#: True while scenarios are made from values already checked (by the readers, or a
#: sweep's values checked once each): their ``__post_init__`` skips the full check.
_TRUSTED: contextvars.ContextVar[bool] = contextvars.ContextVar("trusted", default=False)


@contextmanager
def trusted():
    """Scenarios made in the block are not checked again (their values were checked).

    For code that builds variants of a validated scenario from checked values
    (:func:`twolink_pin.studies.sweep.variant`); a scenario built from unchecked
    values must not be made inside it.
    """
    token = _TRUSTED.set(True)
    try:
        yield
    finally:
        _TRUSTED.reset(token)


def _check_label(label: str, where: Where) -> None:
    """A label is a short line of printable text (a column title, a legend, a file name)."""
    import unicodedata

    if len(label) > MAX_LABEL:
        raise where.error(f"expected at most {MAX_LABEL} characters, got {len(label)}")
    bad = next((c for c in label if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp")), None)
    if bad is not None:
        raise where.error(f"expected printable text, got the control character {bad!r}")


def split_index(key: str) -> tuple[str, int | None]:
    """``"q0[1]"`` -> ``("q0", 1)``; ``"q0"`` -> ``("q0", None)``."""
    name, bracket, rest = key.partition("[")
    if bracket and rest.endswith("]") and rest[:-1].isdigit():
        return name, int(rest[:-1])
    return key, None


def _with_elements(path: str, value: Any) -> list[str]:
    """``path``, and ``path[i]`` for each element when the value is a list."""
    if isinstance(value, tuple) and all(isinstance(x, (int, float)) for x in value):
        return [path, *(f"{path}[{i}]" for i in range(len(value)))]
    return [path]


def _any_positive(value: Tuning) -> bool:
    return any(x > 0 for x in value) if isinstance(value, tuple) else value > 0


def _section_dict(section: Any) -> dict:
    out: dict = {}
    for fl in fields(section):
        value = getattr(section, fl.name)
        if value is None:
            continue
        if hasattr(value, "__dataclass_fields__"):
            value = _section_dict(value)
        elif isinstance(value, Path):
            value = str(value)
        elif isinstance(value, tuple):
            value = [str(x) if isinstance(x, Path) else x for x in value]
        out[fl.name] = value
    return out


def _split_path(scenario: Scenario, path: str) -> list:
    """``"controllers.mpc.w0"`` -> ``["controllers", 0, "w0"]``, checked against the schema."""
    known = scenario.numeric_paths()
    if path not in known:
        import difflib

        close = difflib.get_close_matches(path, known, n=3, cutoff=0.5)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ScenarioError(scenario.name, path, f"no such numeric value{hint}")
    head, _, rest = path.partition(".")
    if head.startswith("controllers["):
        index = int(head[len("controllers[") : -1])
        return ["controllers", index, rest]
    if head == "controllers":
        name, _, key = rest.rpartition(".")
        for i, spec in enumerate(scenario.controllers):
            if spec.label == name:
                return ["controllers", i, key]
        index = next(i for i, spec in enumerate(scenario.controllers) if spec.kind == name)
        return ["controllers", index, key]
    return [head, *rest.split(".")]


# ------------------------------------------------------------------ loading
def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file.

    Raises:
        ScenarioError: the file is missing, not TOML, or a value is invalid
            (the message names the file and the dotted key).
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(path, "", "no such file" if not path.exists() else "not a file")
    size = path.stat().st_size
    if size > MAX_SCENARIO_BYTES:
        raise ScenarioError(
            path.name, "", f"{size} bytes: a scenario file is at most {MAX_SCENARIO_BYTES} bytes"
        )
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise ScenarioError(path.name, "", "not a text file (expected UTF-8 TOML)") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(path.name, "", f"not valid TOML: {error}") from None
    return scenario_from_dict(data, source=path.resolve(), base=path.resolve().parent)


def scenario_from_dict(
    data: dict, source: Path | None = None, base: Path | None = None
) -> Scenario:
    """Validate plain data (a parsed TOML file) into a :class:`Scenario`.

    Args:
        data: the tables.
        source: the file for messages.
        base: folder that relative paths start from (default: the current folder).
    """
    where = Where(source.name if source is not None else "<scenario>")
    f.check_keys(data, ("robot", "plant", "reference", "simulation", "controllers", "sweep"), where)
    robot = _robot(f.table(data, "robot", where) or {}, where.child("robot"), base)
    plant = _plant(f.table(data, "plant", where) or {}, where.child("plant"), base)
    reference = _reference(f.table(data, "reference", where) or {}, where.child("reference"))
    simulation = _simulation(f.table(data, "simulation", where) or {}, where.child("simulation"))
    entries = data.get("controllers", [])
    cw = where.child("controllers")
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise cw.error("expected [[controllers]] tables")
    if not entries:
        raise cw.error("no controller: add a [[controllers]] table")
    specs = tuple(controller_from_table(e, cw.child(i)) for i, e in enumerate(entries))
    sweep = f.table(data, "sweep", where) or {}
    with trusted():
        return Scenario(robot, plant, reference, simulation, specs, source, tuple(sweep.items()))


def _robot(t: dict, w: Where, base: Path | None) -> RobotSection:
    f.check_keys(t, ("name", "urdf", "package_dirs", "lock", "ee_frame", "gravity"), w)
    name = f.text(t, "name", w)
    urdf = f.path(t, "urdf", w, base)
    if name is not None and urdf is not None:
        raise w.child("urdf").error("give either name (a registry robot) or urdf, not both")
    package_dirs = f.paths(t, "package_dirs", w, base)
    if package_dirs and urdf is None:
        raise w.child("package_dirs").error("goes with urdf (a registry robot knows its meshes)")
    return RobotSection(
        name=name,
        urdf=urdf,
        package_dirs=package_dirs,
        lock=f.names(t, "lock", w),
        ee_frame=f.text(t, "ee_frame", w),
        gravity=f.number(t, "gravity", w, 9.81, minimum=0.0, maximum=MAX_GRAVITY),
    )


def _plant(t: dict, w: Where, base: Path | None) -> PlantSection:
    keys = ("urdf", "package_dirs", "payload", "mass_scale", "gravity", "friction", "noise",
            "torque_limit")  # fmt: skip
    f.check_keys(t, keys, w)
    friction_t = f.table(t, "friction", w) or {}
    fw = w.child("friction")
    f.check_keys(friction_t, ("viscous", "coulomb"), fw)
    noise_t = f.table(t, "noise", w) or {}
    nw = w.child("noise")
    f.check_keys(noise_t, ("q_std", "v_std", "seed", "rate"), nw)
    return PlantSection(
        urdf=f.path(t, "urdf", w, base),
        package_dirs=f.paths(t, "package_dirs", w, base),
        payload=f.number(t, "payload", w, 0.0, minimum=0.0, maximum=MAX_PAYLOAD),
        mass_scale=f.number(t, "mass_scale", w, 1.0, minimum=1e-3, maximum=1e3),
        gravity=f.number(t, "gravity", w, None, minimum=0.0, maximum=MAX_GRAVITY),
        friction=FrictionSection(
            viscous=f.tuning(friction_t, "viscous", fw, 0.0, minimum=0.0, maximum=1e6),
            coulomb=f.tuning(friction_t, "coulomb", fw, 0.0, minimum=0.0, maximum=1e6),
        ),
        noise=NoiseSection(
            q_std=f.number(noise_t, "q_std", nw, 0.0, minimum=0.0, maximum=10.0),
            v_std=f.number(noise_t, "v_std", nw, 0.0, minimum=0.0, maximum=100.0),
            seed=f.integer(noise_t, "seed", nw, 0, maximum=MAX_SEED),
            rate=f.number(noise_t, "rate", nw, 1000.0, above=0.0, maximum=1e6),
        ),
        torque_limit=_torque_limit(t, w),
    )


def _torque_limit(t: dict, w: Where) -> str | Tuning | None:
    value = t.get("torque_limit")
    if value is None or value == "urdf":
        return value
    if isinstance(value, str) and "/" not in value:
        try:
            float(value)
        except ValueError:
            raise w.child("torque_limit").error(
                f"expected \"urdf\", a number > 0 or a list of numbers > 0 [N m], got '{value}'"
            ) from None
    return f.tuning(t, "torque_limit", w, above=0.0)


def _reference(t: dict, w: Where) -> ReferenceSection:
    keys = ("kind", "q0", "target", "feedforward", "velocity", "amplitude", "frequency",
            "duration")  # fmt: skip
    f.check_keys(t, keys, w)
    kind = f.text(t, "kind", w, "step", choices=REFERENCE_KINDS)
    own = {"ramp": {"velocity"}, "sine": {"amplitude", "frequency"}, "quintic": {"duration"}}
    for key in ("velocity", "amplitude", "frequency", "duration"):
        if key in t and key not in own.get(kind, set()):
            raise w.child(key).error(f'does not apply to kind = "{kind}"')
    section = ReferenceSection(
        kind=kind,
        q0=f.vector(t, "q0", w, bound=MAX_ANGLE),
        target=f.vector(t, "target", w, bound=MAX_ANGLE),
        feedforward=f.flag(t, "feedforward", w, True),
        velocity=f.tuning(t, "velocity", w, None, minimum=-1e3, maximum=1e3),
        amplitude=f.tuning(t, "amplitude", w, None, minimum=-100.0, maximum=100.0),
        frequency=f.number(t, "frequency", w, None, above=0.0, maximum=1e3),
        duration=f.number(t, "duration", w, None, minimum=1e-3, maximum=1e6),
    )
    required = {"ramp": ("velocity",), "sine": ("amplitude", "frequency"), "quintic": ("duration",)}
    for key in required.get(kind, ()):
        if getattr(section, key) is None:
            raise w.child(key).error(f'missing: kind = "{kind}" needs {key}')
    return section


def _simulation(t: dict, w: Where) -> SimulationSection:
    f.check_keys(t, ("duration", "control_rate", "settling_band", "output_dt", "rtol", "atol"), w)
    duration = f.number(t, "duration", w, 10.0, above=0.0, maximum=1e5)
    output_dt = f.number(t, "output_dt", w, None, above=0.0, maximum=1e3)
    if output_dt is None:  # 1 ms, or two samples for runs shorter than that
        output_dt = min(1e-3, duration)
    elif output_dt > duration:
        raise w.child("output_dt").error(
            f"expected at most the duration ({duration:g} s), got {output_dt:g}"
        )
    return SimulationSection(
        duration=duration,
        control_rate=f.number(t, "control_rate", w, 0.0, minimum=0.0, maximum=1e6),
        settling_band=f.number(t, "settling_band", w, 0.05, above=0.0, maximum=1e3),
        output_dt=output_dt,
        rtol=f.number(t, "rtol", w, 1e-6, minimum=1e-12, maximum=1.0),
        atol=f.number(t, "atol", w, 1e-6, minimum=1e-14, maximum=1.0),
    )


__all__ = [
    "CONTROLLER_KINDS",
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
    "trusted",
]
