"""The sections of a scenario: frozen dataclasses that check their values on construction.

Each section checks and types its own values in ``__post_init__`` (a string
``"1/150"`` or an int becomes a float, a list a tuple, a path an absolute
:class:`~pathlib.Path` of an existing file), whether it is built by the file
reader (:func:`~twolink_pin.studies.scenario.scenario_from_dict`), in Python, or
again by :func:`dataclasses.replace` (a sweep's row). A refused value raises
:class:`~twolink_pin.exceptions.ScenarioError` naming the dotted key and what was
expected (``plant.payload: expected a number >= 0, got -1``); the source is
``"<scenario>"``, which the file reader replaces with the file's name.

Units: gravity [m/s^2], payload [kg], friction ``viscous`` [N m s/rad] and
``coulomb`` [N m], noise ``q_std`` [rad], ``v_std`` [rad/s], ``rate`` [Hz],
torque limits [N m], joint values [rad], durations [s], rates [Hz].
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ..exceptions import ScenarioError
from ..limits import MAX_PAYLOAD
from ..numbers import NumberSyntaxError, parse_number
from . import fields as f
from .fields import Tuning, Where

#: Reference kinds.
REFERENCE_KINDS: tuple[str, ...] = ("step", "ramp", "sine", "quintic")
#: Gravity accepted [m/s^2] (0 to 10 g).
MAX_GRAVITY: float = 100.0
#: Largest joint value of ``reference.q0`` / ``target`` [rad] (the simulator stops at 1e4).
MAX_ANGLE: float = 1000.0
#: Largest noise seed (numpy's generators take any; a 64-bit one keeps reports exact).
MAX_SEED: int = 2**63 - 1
#: The source named by the errors of a section (the file reader names the file instead).
SOURCE: str = "<scenario>"

#: The parameters each reference kind takes besides ``q0``, ``target`` and ``feedforward``.
_OWN_KEYS: dict[str, tuple[str, ...]] = {
    "ramp": ("velocity",),
    "sine": ("amplitude", "frequency"),
    "quintic": ("duration",),
}


def in_file(error: ScenarioError, name: str) -> ScenarioError:
    """``error`` naming the file ``name`` instead of a section's :data:`SOURCE`."""
    if error.source == SOURCE and name != SOURCE:
        return ScenarioError(name, error.key, error.reason)
    return error


def _set(section: Any, name: str, value: Any) -> None:
    object.__setattr__(section, name, value)  # a frozen dataclass typing its own field


def _optional(value: Any, check, where: Where, **bounds) -> Any:
    return None if value is None else check(value, where, **bounds)


def _table(value: Any, cls: type, where: Where) -> Any:
    """A sub-table: the section itself, or a plain table (the file's) made into one."""
    if isinstance(value, cls):
        return value
    if not isinstance(value, dict):
        raise where.error(f"expected a table, got {f.show(value)}")
    f.check_keys(value, tuple(fl.name for fl in fields(cls)), where)
    return cls(**value)


@dataclass(frozen=True)
class RobotSection:
    """``[robot]``: the controller's model. Neither ``name`` nor ``urdf``: the paper's arm."""

    name: str | None = None
    urdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    lock: tuple[str, ...] = ()
    ee_frame: str | None = None
    gravity: float = 9.81

    def __post_init__(self) -> None:
        w = Where(SOURCE, "robot")
        name = _optional(self.name, f.as_name, w.child("name"))
        urdf = _optional(self.urdf, f.as_path, w.child("urdf"))
        if name is not None and urdf is not None:
            raise w.child("urdf").error("give either name (a registry robot) or urdf, not both")
        package_dirs = f.as_paths(self.package_dirs, w.child("package_dirs"))
        if package_dirs and urdf is None:
            raise w.child("package_dirs").error(
                "goes with urdf (a registry robot knows its meshes)"
            )
        _set(self, "name", name)
        _set(self, "urdf", urdf)
        _set(self, "package_dirs", package_dirs)
        _set(self, "lock", f.as_names(self.lock, w.child("lock")))
        _set(self, "ee_frame", _optional(self.ee_frame, f.as_name, w.child("ee_frame")))
        gravity = f.as_number(self.gravity, w.child("gravity"), minimum=0.0, maximum=MAX_GRAVITY)
        _set(self, "gravity", gravity)


@dataclass(frozen=True)
class FrictionSection:
    """``[plant.friction]``: joint friction of the plant only (never in the model)."""

    viscous: Tuning = 0.0
    coulomb: Tuning = 0.0

    def __post_init__(self) -> None:
        w = Where(SOURCE, "plant.friction")
        for key in ("viscous", "coulomb"):
            value = f.as_tuning(getattr(self, key), w.child(key), minimum=0.0, maximum=1e6)
            _set(self, key, value)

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

    def __post_init__(self) -> None:
        w = Where(SOURCE, "plant.noise")
        _set(self, "q_std", f.as_number(self.q_std, w.child("q_std"), minimum=0.0, maximum=10.0))
        _set(self, "v_std", f.as_number(self.v_std, w.child("v_std"), minimum=0.0, maximum=100.0))
        _set(self, "seed", f.as_integer(self.seed, w.child("seed"), maximum=MAX_SEED))
        _set(self, "rate", f.as_number(self.rate, w.child("rate"), above=0.0, maximum=1e6))

    @property
    def active(self) -> bool:
        return self.q_std > 0 or self.v_std > 0


@dataclass(frozen=True)
class PlantSection:
    """``[plant]``: the simulated robot when it differs from the controller's model.

    ``friction`` and ``noise`` may be given as plain tables (the file's), made
    into their sections here.
    """

    urdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    payload: float = 0.0
    mass_scale: float = 1.0
    gravity: float | None = None
    friction: FrictionSection = FrictionSection()
    noise: NoiseSection = NoiseSection()
    torque_limit: str | Tuning | None = None

    def __post_init__(self) -> None:
        w = Where(SOURCE, "plant")
        _set(self, "urdf", _optional(self.urdf, f.as_path, w.child("urdf")))
        _set(self, "package_dirs", f.as_paths(self.package_dirs, w.child("package_dirs")))
        payload = f.as_number(self.payload, w.child("payload"), minimum=0.0, maximum=MAX_PAYLOAD)
        _set(self, "payload", payload)
        scale = f.as_number(self.mass_scale, w.child("mass_scale"), minimum=1e-3, maximum=1e3)
        _set(self, "mass_scale", scale)
        gravity = _optional(self.gravity, f.as_number, w.child("gravity"), minimum=0.0,
                            maximum=MAX_GRAVITY)  # fmt: skip
        _set(self, "gravity", gravity)
        _set(self, "friction", _table(self.friction, FrictionSection, w.child("friction")))
        _set(self, "noise", _table(self.noise, NoiseSection, w.child("noise")))
        _set(self, "torque_limit", _torque_limit(self.torque_limit, w.child("torque_limit")))


def _torque_limit(value: Any, w: Where) -> str | Tuning | None:
    """``"urdf"``, a number > 0 or a list of numbers > 0 [N m], or ``None`` (no clipping)."""
    if value is None or value == "urdf":
        return value
    if isinstance(value, str):
        try:
            parse_number(value)
        except NumberSyntaxError:
            raise w.error(
                f'expected "urdf", a number > 0 or a list of numbers > 0 [N m], got {f.show(value)}'
            ) from None
    return f.as_tuning(value, w, above=0.0)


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

    def __post_init__(self) -> None:
        w = Where(SOURCE, "reference")
        kind = f.as_text(self.kind, w.child("kind"), choices=REFERENCE_KINDS)
        own = _OWN_KEYS.get(kind, ())
        for key in ("velocity", "amplitude", "frequency", "duration"):
            if getattr(self, key) is not None and key not in own:
                raise w.child(key).error(f'does not apply to kind = "{kind}"')
        _set(self, "kind", kind)
        for key in ("q0", "target"):
            _set(self, key, _optional(getattr(self, key), f.as_vector, w.child(key),
                                      bound=MAX_ANGLE))  # fmt: skip
        _set(self, "feedforward", f.as_flag(self.feedforward, w.child("feedforward")))
        _set(self, "velocity", _optional(self.velocity, f.as_tuning, w.child("velocity"),
                                         minimum=-1e3, maximum=1e3))  # fmt: skip
        _set(self, "amplitude", _optional(self.amplitude, f.as_tuning, w.child("amplitude"),
                                          minimum=-100.0, maximum=100.0))  # fmt: skip
        _set(self, "frequency", _optional(self.frequency, f.as_number, w.child("frequency"),
                                          above=0.0, maximum=1e3))  # fmt: skip
        _set(self, "duration", _optional(self.duration, f.as_number, w.child("duration"),
                                         minimum=1e-3, maximum=1e6))  # fmt: skip
        for key in own:
            if getattr(self, key) is None:
                raise w.child(key).error(f'missing: kind = "{kind}" needs {key}')


@dataclass(frozen=True)
class SimulationSection:
    """``[simulation]``: how long, how the law is sampled, and the metrics' band.

    ``output_dt`` [s] left out (``None``) is 1 ms, or the duration for runs shorter than that.
    """

    duration: float = 10.0
    control_rate: float = 0.0
    settling_band: float = 0.05
    output_dt: float | None = None
    rtol: float = 1e-6
    atol: float = 1e-6

    def __post_init__(self) -> None:
        w = Where(SOURCE, "simulation")
        duration = f.as_number(self.duration, w.child("duration"), above=0.0, maximum=1e5)
        output_dt = _optional(self.output_dt, f.as_number, w.child("output_dt"), above=0.0,
                              maximum=1e3)  # fmt: skip
        if output_dt is None:
            output_dt = min(1e-3, duration)
        elif output_dt > duration:
            raise w.child("output_dt").error(
                f"expected at most the duration ({duration:g} s), got {output_dt:g}"
            )
        _set(self, "duration", duration)
        rate = f.as_number(self.control_rate, w.child("control_rate"), minimum=0.0, maximum=1e6)
        _set(self, "control_rate", rate)
        band = f.as_number(self.settling_band, w.child("settling_band"), above=0.0, maximum=1e3)
        _set(self, "settling_band", band)
        _set(self, "output_dt", output_dt)
        _set(self, "rtol", f.as_number(self.rtol, w.child("rtol"), minimum=1e-12, maximum=1.0))
        _set(self, "atol", f.as_number(self.atol, w.child("atol"), minimum=1e-14, maximum=1.0))


def check_noise_rate(plant: PlantSection, simulation: SimulationSection, where: Where) -> None:
    """Active noise draws at least once per run: ``rate >= 1 / duration`` [Hz].

    A rate below it makes the one noise interval longer than the run (with
    ``rate = 1e-12`` the simulator's interval count rounds to zero), so it is
    refused at ``plant.noise.rate`` with the least rate the run accepts.
    """
    noise = plant.noise
    if noise.active and noise.rate * simulation.duration < 1.0:
        raise (
            where.child("plant")
            .child("noise")
            .child("rate")
            .error(
                f"expected at least one noise draw in the run: a rate >= 1/duration = "
                f"{1.0 / simulation.duration:g} Hz, got {noise.rate:g}"
            )
        )


def _any_positive(value: Tuning) -> bool:
    return any(x > 0 for x in value) if isinstance(value, tuple) else value > 0


__all__ = [
    "MAX_ANGLE",
    "MAX_GRAVITY",
    "MAX_SEED",
    "REFERENCE_KINDS",
    "FrictionSection",
    "NoiseSection",
    "PlantSection",
    "ReferenceSection",
    "RobotSection",
    "SimulationSection",
    "check_noise_rate",
    "in_file",
]
