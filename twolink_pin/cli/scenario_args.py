"""``simulate``'s flags as a scenario, and the one table from scenario keys to flags.

:func:`add_plant_arguments` and :func:`add_reference_arguments` add the flags of
a plant that differs from the model and of moving references;
:func:`scenario_from_args` turns all of ``simulate``'s flags into the same
:class:`~twolink_pin.studies.scenario.Scenario` a TOML file would give (the
sections built directly, each checking itself as a file's does), so that the run goes through
:func:`twolink_pin.studies.runner.prepare` like every study. Messages about a
scenario key name the flag the user typed (:func:`flag_of`: ``KEY_FLAGS`` and the
controller kind's declared flags, ``controllers[0].R`` -> ``--R``).
"""

from __future__ import annotations

import re
from pathlib import Path

from twolink_pin.controllers.exceptions import InvalidParameterError

from ..exceptions import ParameterError, ScenarioError
from ..studies.controller_spec import ControllerSpec
from ..studies.scenario import (
    REFERENCE_KINDS,
    FrictionSection,
    NoiseSection,
    PlantSection,
    ReferenceSection,
    RobotSection,
    Scenario,
    SimulationSection,
)
from ._args import UsageError, number, positive, whole
from .controller_args import CONTROLLER_KEY, controller_flags

#: Scenario keys as ``simulate``'s flags (the controller's keys: its kind's declared flags).
KEY_FLAGS: dict[str, str] = {
    "robot.name": "--robot",
    "robot.urdf": "--urdf",
    "robot.package_dirs": "--package-dir",
    "robot.lock": "--lock",
    "robot.gravity": "--gravity",
    "robot.ee_frame": "--ee-frame",
    "plant.urdf": "--plant-urdf",
    "plant.payload": "--payload",
    "plant.mass_scale": "--mass-scale",
    "plant.friction.viscous": "--friction-viscous",
    "plant.friction.coulomb": "--friction-coulomb",
    "plant.noise.q_std": "--noise-q-std",
    "plant.noise.v_std": "--noise-v-std",
    "plant.noise.seed": "--seed",
    "plant.torque_limit": "--saturate",
    "reference.kind": "--reference",
    "reference.q0": "--q0",
    "reference.target": "--qref",
    "reference.feedforward": "--no-feedforward",
    "reference.velocity": "--ref-velocity",
    "reference.amplitude": "--ref-amplitude",
    "reference.frequency": "--ref-frequency",
    "reference.duration": "--ref-duration",
    "simulation.duration": "--duration",
    "simulation.control_rate": "--control-rate",
    "simulation.settling_band": "--settling-band",
    "simulation.output_dt": "--output-step",
    CONTROLLER_KEY: "--controller",
}
_CONTROLLER_KEY = re.compile(re.escape(CONTROLLER_KEY) + r"\.(\w+)(\[\d+\])?")


def add_plant_arguments(parser) -> None:
    """Flags of a plant that differs from the controller's model (never seen by the controller)."""
    plant = parser.add_argument_group("plant (what is simulated, unknown to the controller)")
    plant.add_argument(
        "--plant-urdf", type=Path, metavar="PATH",
        help="integrate this URDF (same joints) instead of the controller's model",
    )  # fmt: skip
    plant.add_argument("--payload", type=number, metavar="KG", help="kg at the end effector")
    plant.add_argument(
        "--mass-scale", type=positive, metavar="S", help="every body's mass and inertia x S"
    )
    plant.add_argument(
        "--friction-viscous", type=number, nargs="+", metavar="B",
        help="viscous friction [N m s/rad], one value or one per joint",
    )  # fmt: skip
    plant.add_argument(
        "--friction-coulomb", type=number, nargs="+", metavar="TC",
        help="Coulomb (stick-slip) friction [N m], one value or one per joint",
    )  # fmt: skip
    plant.add_argument("--noise-q-std", type=number, metavar="S", help="position noise [rad]")
    plant.add_argument("--noise-v-std", type=number, metavar="S", help="velocity noise [rad/s]")
    plant.add_argument("--seed", type=whole, metavar="N", help="seed of the noise (default 0)")


def add_reference_arguments(parser) -> None:
    """Flags of the reference: a step (default), a ramp, a sine or a quintic."""
    ref = parser.add_argument_group("reference")
    ref.add_argument(
        "--reference", choices=REFERENCE_KINDS, default="step",
        help="step: q_d = qref; ramp: qref + V t; sine: qref + A sin(2 pi F t); "
        "quintic: q0 -> qref in T s",
    )  # fmt: skip
    ref.add_argument("--ref-velocity", type=number, nargs="+", metavar="V", help="ramp [rad/s]")
    ref.add_argument("--ref-amplitude", type=number, nargs="+", metavar="A", help="sine [rad]")
    ref.add_argument("--ref-frequency", type=number, metavar="F", help="sine [Hz]")
    ref.add_argument("--ref-duration", type=number, metavar="T", help="quintic [s]")
    ref.add_argument(
        "--no-feedforward", action="store_true",
        help="ignore the reference's velocity and acceleration (v = k1 e - k2 qd)",
    )  # fmt: skip


def _value(values):
    """A scalar for one value, else a tuple (one per joint)."""
    if isinstance(values, list):
        return values[0] if len(values) == 1 else tuple(values)
    return values


def _given(**values) -> dict:
    """The values the user gave (the sections' defaults stand for the others)."""
    return {key: value for key, value in values.items() if value is not None}


def scenario_sections(args, controller: ControllerSpec) -> Scenario:
    """The scenario of ``simulate``'s flags, its sections built (and checked) directly.

    Raises:
        ScenarioError: a value a section refuses, at its key.
    """
    robot = RobotSection(**_given(
        name=args.robot, urdf=args.urdf, package_dirs=tuple(args.package_dir or ()),
        lock=tuple(args.lock or ()), ee_frame=args.ee_frame, gravity=args.gravity,
    ))  # fmt: skip
    friction = FrictionSection(**_given(
        viscous=_value(args.friction_viscous), coulomb=_value(args.friction_coulomb)
    ))  # fmt: skip
    noise = NoiseSection(**_given(q_std=args.noise_q_std, v_std=args.noise_v_std, seed=args.seed))
    plant = PlantSection(**_given(
        urdf=args.plant_urdf, payload=args.payload, mass_scale=args.mass_scale,
        torque_limit="urdf" if args.saturate else None,
    ), friction=friction, noise=noise)  # fmt: skip
    reference = ReferenceSection(**_given(
        kind=args.reference, feedforward=not args.no_feedforward,
        q0=None if args.q0 is None else tuple(args.q0),
        target=None if args.qref is None else tuple(args.qref),
        velocity=_value(args.ref_velocity), amplitude=_value(args.ref_amplitude),
        frequency=args.ref_frequency, duration=args.ref_duration,
    ))  # fmt: skip
    simulation = SimulationSection(**_given(
        duration=args.duration, settling_band=args.settling_band,
        control_rate=args.control_rate, output_dt=args.output_step,
    ))  # fmt: skip
    return Scenario(robot, plant, reference, simulation, (controller,))


def flag_of(key: str, kind: str) -> str | None:
    """The flag of a scenario key (``controllers[0].R`` -> ``--R``, ``reference.q0[1]`` ->
    ``--q0``), or ``None`` for a key that no flag sets; ``kind``: the controller's."""
    match = _CONTROLLER_KEY.fullmatch(key)
    if match:
        return controller_flags(kind).get(match.group(1))
    return KEY_FLAGS.get(key) or KEY_FLAGS.get(re.sub(r"\[\d+\]$", "", key))


def flag_names(kind: str):
    """The names of ``simulate``'s messages: each scenario key as its flag (else the key)."""

    def name(key: str) -> str:
        return flag_of(key, kind) or key

    return name


def as_usage_error(error: ScenarioError, kind: str) -> UsageError:
    """A scenario error, worded with the flag the user typed.

    A refusal of a parameter (its ``__cause__``: name, value, expected) reads
    ``--w0 = 0.0 is invalid: expected ...``; several parameters of the controller
    (``zeta, w0``) are named by their flags; any other reads ``--flag: reason``.
    """
    cause = error.__cause__
    flag = flag_of(error.key, kind) if error.key else None
    if isinstance(cause, InvalidParameterError):
        if error.key == CONTROLLER_KEY:
            names = [part.strip() for part in str(cause.name).split(",")]
            parts = [flag_of(f"{CONTROLLER_KEY}.{part}", kind) for part in names]
            flag = ", ".join(p for p in parts if p) if all(parts) else None
        if flag is not None:
            return UsageError(str(ParameterError(flag, cause.value, cause.expected)))
    return UsageError(f"{flag}: {error.reason}" if flag else error.reason)


def scenario_from_args(args, controller: ControllerSpec) -> Scenario:
    """``simulate``'s flags as a validated scenario (errors name the flags)."""
    try:
        return scenario_sections(args, controller)
    except ScenarioError as error:
        raise as_usage_error(error, args.controller) from None
