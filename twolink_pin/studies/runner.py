"""The one runner of every study: a :class:`~twolink_pin.studies.scenario.Scenario` in,
a :class:`~twolink_pin.studies.comparison.Comparison` out.

``simulate``'s flags, a scenario file given to ``compare``, ``reproduce``
(``paper.toml``) and each row of a sweep all become a scenario and come here,
so a fix or a speed-up reaches them all.

Steps (:func:`prepare`, then :func:`run_prepared`):

1. the controller's model from ``[robot]`` (a registry robot, a URDF, or the
   paper's arm), loaded once per process and cached;
2. the plant from ``[plant]``: the same model, or another URDF with the same
   joints, plus a payload at the end-effector frame and a mass scale (both
   change the plant's inertias, never the model's), its own gravity, joint
   friction and measurement noise (:class:`~twolink_pin.simulation.plant.Plant`);
3. the reference from ``[reference]`` (step, ramp, sine or quintic), with or
   without feed-forward;
4. each controller built on the controller's model and simulated on the plant
   from the same ``q0``; a run whose closed loop diverges is kept as a run with
   ``status = "diverged"`` and its reason, and the others go on.
"""

from __future__ import annotations

import functools
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from twolink_pin.controllers import ConstantReference, Controller, QuinticReference, Reference
from twolink_pin.controllers.signals import ControllerSignals, RecordsSignals

from ..exceptions import ParameterError, ScenarioError, SimulationDiverged, UrdfError
from ..models import robots
from ..models.assets import TWO_LINK_URDF
from ..models.payload import add_payload, scale_masses
from ..models.robot_model import RobotModel
from ..progress import ProgressCallback, TerminalProgress
from ..simulation.integrator import IntegratorSettings
from ..simulation.metrics import step_metrics
from ..simulation.plant import Friction, MeasurementNoise, Plant
from ..simulation.simulator import SimulationOptions, simulate
from .comparison import Comparison, Run
from .controller_spec import ControllerSpec
from .prepared import Names, Prepared, key_names
from .run_costs import check_run_costs
from .run_costs import reason as _reason
from .scenario import RobotSection, Scenario

Vector = NDArray[np.float64]


# ------------------------------------------------------------------ models
@functools.lru_cache(maxsize=32)
def _cached_model(
    name: str | None,
    urdf: Path | None,
    package_dirs: tuple[Path, ...],
    lock: tuple[str, ...],
    ee_frame: str | None,
    gravity: float,
) -> RobotModel:
    if urdf is None:
        spec = robots.robot_spec(name or "two_link")
        return robots.load_robot(
            spec.name,
            gravity=gravity,
            ee_frame=ee_frame,
            locked_joints=tuple(dict.fromkeys((*spec.locked_joints, *lock))),
        )
    return RobotModel.from_urdf(
        urdf,
        gravity=gravity,
        ee_frame=ee_frame,
        package_dirs=package_dirs,
        locked_joints=lock,
        validate=urdf.resolve() != TWO_LINK_URDF.resolve(),
    )


def load_model(section: RobotSection, gravity: float | None = None) -> RobotModel:
    """The robot of a ``[robot]`` section (cached: do not modify the result)."""
    return _cached_model(
        section.name,
        section.urdf,
        tuple(section.package_dirs),
        tuple(section.lock),
        section.ee_frame,
        float(section.gravity if gravity is None else gravity),
    )


def registry_spec(section: RobotSection) -> robots.RobotSpec | None:
    """The registry entry whose default step applies (the paper's arm by default)."""
    if section.name is not None:
        return robots.robot_spec(section.name)
    if section.urdf is None or section.urdf.resolve() == TWO_LINK_URDF.resolve():
        return robots.robot_spec("two_link")
    return None


def _plant(scenario: Scenario, model: RobotModel) -> Plant:
    section = scenario.plant
    gravity = scenario.robot.gravity if section.gravity is None else section.gravity
    if section.urdf is not None:
        body = _plant_urdf(scenario, model, gravity)
    elif gravity != model.gravity:
        body = load_model(scenario.robot, gravity=gravity)
    else:
        body = model
    if section.mass_scale != 1.0:
        body = scale_masses(body, section.mass_scale)
    if section.payload > 0.0:
        body = add_payload(body, section.payload)
    friction = None
    if section.friction.active:
        friction = Friction(viscous=section.friction.viscous, coulomb=section.friction.coulomb)
    noise = None
    if section.noise.active:
        n = section.noise
        noise = MeasurementNoise(q_std=n.q_std, v_std=n.v_std, seed=n.seed, rate=n.rate)
    try:
        return Plant(body, friction=friction, noise=noise)
    except ParameterError as error:  # a per-joint list of the wrong length
        raise ScenarioError(scenario.name, f"plant.{error.name}", _reason(error)) from None


def _plant_urdf(scenario: Scenario, model: RobotModel, gravity: float) -> RobotModel:
    """The plant's own URDF, with the model's locks and end-effector frame where it has them."""
    section = scenario.plant
    other = RobotSection(
        urdf=section.urdf,
        package_dirs=section.package_dirs or scenario.robot.package_dirs,
        gravity=gravity,
    )
    try:
        body = load_model(other)
        if body.joint_names != model.joint_names or body.nq != model.nq:
            locked = set(model.locked_joints) & set(body.joint_names)
            if not locked:
                raise ScenarioError(
                    scenario.name,
                    "plant.urdf",
                    f"its joints ({', '.join(body.joint_names)}) differ from the model's "
                    f"({', '.join(model.joint_names)}); the plant must have the same joints",
                )
            body = load_model(replace(other, lock=tuple(model.locked_joints)))
        if body.model.existFrame(model.ee_frame):
            body = load_model(
                replace(other, lock=tuple(model.locked_joints), ee_frame=model.ee_frame)
            )
    except (UrdfError, ParameterError) as error:
        raise ScenarioError(scenario.name, "plant.urdf", str(error)) from None
    if body.joint_names != model.joint_names:
        raise ScenarioError(
            scenario.name,
            "plant.urdf",
            f"its joints ({', '.join(body.joint_names)}) differ from the model's "
            f"({', '.join(model.joint_names)}); the plant must have the same joints",
        )
    return body


def _joint_values(scenario: Scenario, robot: RobotModel, key: str, values) -> Vector:
    """A ``[reference]`` vector as a configuration of ``robot`` (angles for continuous joints)."""
    try:
        return robot.configuration(list(values), f"reference.{key}")
    except ParameterError as error:
        raise ScenarioError(scenario.name, f"reference.{key}", _reason(error)) from error


def _per_joint(scenario: Scenario, key: str, value, nv: int) -> Vector:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size not in (1, nv):
        raise ScenarioError(
            scenario.name, key, f"expected 1 value or {nv} (one per joint), got {arr.size}"
        )
    return np.broadcast_to(arr, (nv,)).copy()


def _reference(scenario: Scenario, model: RobotModel, q0: Vector, target: Vector) -> Reference:
    section = scenario.reference
    kind = section.kind
    if kind == "step":
        reference: Reference = ConstantReference(target, nv=model.nv)
    else:
        if not model.is_euclidean:
            raise ScenarioError(
                scenario.name,
                "reference.kind",
                f"'{kind}' needs joints whose configuration is a vector; {model.name} has "
                'continuous joints (use kind = "step")',
            )
        from twolink_pin.controllers import RampReference, SineReference

        if kind == "ramp":
            velocity = _per_joint(scenario, "reference.velocity", section.velocity, model.nv)
            reference = RampReference(target, velocity)
        elif kind == "sine":
            amplitude = _per_joint(scenario, "reference.amplitude", section.amplitude, model.nv)
            reference = SineReference(target, amplitude, section.frequency)
        else:
            reference = QuinticReference(q0, target, section.duration)
    return reference


def _torque_limits(scenario: Scenario, plant: Plant, names: Names) -> Vector | None:
    value = scenario.plant.torque_limit
    if value is None:
        return None
    if value == "urdf":
        limits = plant.model.torque_limits
        if limits is None:
            key = "plant.torque_limit"
            raise ScenarioError(
                scenario.name,
                key,
                f"robot '{plant.model.name}' "
                f"({plant.model.urdf_path}) has no effort limit in its URDF (all zero or "
                f"missing, which means 'no limit'); give a number [N m] or drop {names(key)}",
            )
        return limits
    return _per_joint(scenario, "plant.torque_limit", value, plant.nv)


def prepare(
    scenario: Scenario,
    model: RobotModel | None = None,
    *,
    names: Names = key_names,
    file_suffix: str | None = None,
) -> Prepared:
    """Load the models, build plant, reference, ``q0`` and options, and bound the run's costs.

    Args:
        scenario: the study.
        model: the controller's model when the caller has already loaded the robot that
            ``[robot]`` describes: not loaded twice.
        names: how the scenario's keys are named in messages (a file's keys by default;
            ``simulate`` gives its flags).
        file_suffix: the file (``.csv``, ``.npz``) the caller will make of a trajectory in
            memory, counted in the run's memory (:mod:`~twolink_pin.studies.run_costs`).

    Raises:
        ScenarioError: at the key to change (joint counts or names that do not fit the
            robot, a URDF that does not load, a run above the limits); a parameter error
            of the models or the simulator is its ``__cause__``.
    """
    try:
        model = load_model(scenario.robot) if model is None else model
    except ParameterError as error:  # a registry name, end-effector frame... of [robot]
        key = parameter_key(error.name, "robot")
        raise ScenarioError(scenario.name, key, _reason(error)) from error
    except UrdfError as error:
        raise ScenarioError(scenario.name, "robot", str(error)) from error
    plant = _plant(scenario, model)
    q0, target = _step(scenario, model)
    limits = _torque_limits(scenario, plant, names)
    check_run_costs(scenario, model, names, file_suffix)
    sim = scenario.simulation
    try:
        options = SimulationOptions(
            duration=sim.duration,
            output_dt=sim.output_dt,
            control_rate=sim.control_rate if sim.control_rate > 0 else None,
            torque_limits=limits,
            integrator=IntegratorSettings(rtol=sim.rtol, atol=sim.atol),
        )
    except ParameterError as error:  # the simulator's own checks
        raise ScenarioError(scenario.name, parameter_key(error.name), _reason(error)) from error
    return Prepared(
        scenario=scenario,
        model=model,
        plant=plant,
        reference=_reference(scenario, model, q0, target),
        q0=q0,
        options=options,
        torque_limits=limits,
        metric_limits=limits if limits is not None else plant.model.torque_limits,
        names=names,
    )


def _step(scenario: Scenario, model: RobotModel) -> tuple[Vector, Vector]:
    """``q0`` and the target of ``[reference]``, else the robot's documented step."""
    section = scenario.reference
    q0 = None if section.q0 is None else _joint_values(scenario, model, "q0", section.q0)
    q0, target = default_step(scenario.robot, model, q0)
    if section.target is not None:
        target = _joint_values(scenario, model, "target", section.target)
    return q0, target


def default_step(
    section: RobotSection, model: RobotModel, q0: Vector | None = None
) -> tuple[Vector, Vector]:
    """The documented step of a ``[robot]``: ``(q0, target)``.

    The registry's (:func:`~twolink_pin.models.robots.default_q0` and
    :func:`~twolink_pin.models.robots.default_qref`) for the robot's entry (the
    paper's arm by default), or for a URDF outside the registry, which starts at
    its neutral configuration and steps by +0.5 rad on every joint.
    ``q0``: the start when the caller has one (the target is then the step from it).
    """
    spec = registry_spec(section)
    q0 = robots.default_q0(spec, model) if q0 is None else q0
    return q0, robots.default_qref(spec, model, q0)


#: Scenario keys of the names that the models and the simulator give their parameters.
_KEYS: dict[str, str] = {
    "robot": "robot.name",
    "ee_frame": "robot.ee_frame",
    "gravity": "robot.gravity",
    "duration": "simulation.duration",
    "output step": "simulation.output_dt",
    "output_dt": "simulation.output_dt",
    "control_rate": "simulation.control_rate",
    "noise.rate": "plant.noise.rate",
}


def parameter_key(name: object, default: str = "") -> str:
    """The scenario key of a parameter name of the models or the simulator."""
    return _KEYS.get(str(name), default or str(name))


def build_controller(prepared: Prepared, spec: ControllerSpec) -> Controller:
    """The controller of ``spec`` on the prepared scenario's controller model."""
    return spec.build(prepared.model)


def run_controller(
    prepared: Prepared,
    spec: ControllerSpec,
    controller: Controller | None = None,
    progress: ProgressCallback | None = None,
) -> Run:
    """Simulate one controller of the prepared scenario (divergence becomes a run's status).

    ``controller``: the one :func:`build_controller` made for ``spec``, if the caller has it.
    ``progress``: ``progress(t_done, t_end)`` [s] as :func:`simulate` calls it
    (:func:`twolink_pin.progress.terminal_progress` for a command line); a
    :class:`~twolink_pin.progress.TerminalProgress` is closed when the run ends
    or fails; one that can draw no bar (not a terminal) is not passed to the simulator,
    whose loops then run without the progress calls.
    """
    controller = build_controller(prepared, spec) if controller is None else controller
    if isinstance(progress, TerminalProgress) and not progress.enabled:
        progress = None
    try:
        trajectory = simulate(
            prepared.plant,
            controller,
            prepared.reference_for(spec),
            prepared.q0,
            options=options_for(prepared, controller),
            label=spec.label,
            progress=progress,
        )
    except SimulationDiverged as error:
        return Run(spec, "diverged", str(error), None, None, *_report(controller))
    except ParameterError as error:  # a bound of the simulator not checked up front
        raise ScenarioError(
            prepared.scenario.name, parameter_key(error.name), _reason(error)
        ) from error
    finally:
        if isinstance(progress, TerminalProgress):
            progress.close()
    metrics = step_metrics(
        trajectory, band=prepared.scenario.simulation.settling_band,
        torque_limits=prepared.metric_limits,
    )  # fmt: skip
    return Run(spec, "ok", "", trajectory, metrics, *_report(controller))


def options_for(prepared: Prepared, controller: Controller) -> SimulationOptions:
    """The run's options; a stateful controller runs sampled at ``1/dt`` when no rate is set."""
    options = prepared.options
    if options.control_rate is not None or controller.stateless:
        return options
    settings = getattr(controller, "settings", None)
    dt = getattr(settings, "dt", None)
    if dt is None:
        raise ScenarioError(
            prepared.scenario.name,
            "simulation.control_rate",
            f"{type(controller).__name__} keeps state between steps: give a control rate [Hz]",
        )
    return replace(options, control_rate=1.0 / dt)


def _report(controller: Controller) -> tuple[dict, ControllerSignals | None, str]:
    """The controller's parameters, what it did, its signals and its summary line.

    A controller's ``stats`` may give its statistics (``as_dict()``, kept in the
    report), its per-sample signals (:class:`RecordsSignals`) and one summary line
    (``summary() -> str``); each is read only where the stats declare it.
    """
    report = dict(controller.describe())
    stats = getattr(controller, "stats", None)
    if stats is not None and hasattr(stats, "as_dict"):
        report["stats"] = stats.as_dict()
    signals = stats.signals() if isinstance(stats, RecordsSignals) else None
    summary = getattr(type(stats), "summary", None)
    return report, signals, str(summary(stats)) if callable(summary) else ""


def run_prepared(prepared: Prepared) -> Comparison:
    """Every controller of the prepared scenario, in order."""
    runs = tuple(run_controller(prepared, spec) for spec in prepared.scenario.controllers)
    return Comparison(prepared.scenario, prepared, runs)


def run_scenario(scenario: Scenario) -> Comparison:
    """Prepare ``scenario`` and run every controller on the same plant and reference."""
    return run_prepared(prepare(scenario))
