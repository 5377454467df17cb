"""Closed-loop simulation of a Pinocchio plant under any controller (``Controller``).

The plant is integrated with its forward dynamics (ABA),
``qdd = M(q)^-1 (tau - C(q, qd) - G(q))``, by the adaptive Dormand-Prince
integrator of :mod:`twolink_pin.simulation.integrator`. The plant is a
:class:`~twolink_pin.models.robot_model.RobotModel` of its own: the controller's
model may be another instance (other masses, other gravity), which is how a
model mismatch is simulated.

Two ways of applying the control law:

- **continuous** (default, ``control_rate=None``): the law is evaluated at
  every integrator stage, so the simulation is the continuous-time closed loop
  of the paper's tables (Guechi et al., Sections 3-5); only stateless
  controllers are allowed;
- **sampled**: the law is evaluated at ``control_rate`` Hz on the measured
  state and its torque is held constant in between (zero-order hold); the
  controller may keep state between calls.

The plant may also be a :class:`~twolink_pin.simulation.plant.Plant`: a model
plus joint friction (a torque of the plant only, inside its forward dynamics)
and measurement noise (added to the state given to the controller, never to
the plant's state); a model is taken as a Plant without either, once, where it
enters (:meth:`Plant.of`). With noise in continuous mode, the run is integrated
one noise interval ``[k / rate, (k + 1) / rate)`` at a time, since the measured
state jumps at those instants; in sampled mode the controller sees the noise
held at the start of each control period. Both, and the plain continuous run
(one interval), go through the one interval loop of :mod:`.intervals`.

Applied torques may be clipped to ``torque_limits`` (actuator saturation); the
recorded ``tau`` is the applied (clipped) actuator torque, without friction.
Outputs are sampled every ``output_dt`` seconds (1 ms by default) from the
integrator's continuous extension; torques and synthetic controls at the
samples are those of the law at the sampled state (continuous mode) or the
held values (sampled mode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.controllers import ConstantReference, Controller, Reference

from ..exceptions import ParameterError
from ..limits import (
    MAX_CONTROL_PERIODS,
    check_control_periods,
    check_sample_count,
    check_sample_memory,
)
from ..models.robot_model import RobotModel
from ..progress import ProgressCallback, RunProgress
from .integrator import IntegrationCounters, IntegratorSettings
from .intervals import RunInputs, continuous, sampled
from .plant import Plant
from .trajectory import Trajectory

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class SimulationOptions:
    """How to simulate.

    Attributes:
        duration: simulated time [s] (> 0).
        output_dt: period of the recorded samples [s] (> 0).
        control_rate: control frequency [Hz] with zero-order hold, or ``None``
            for a control law evaluated continuously.
        torque_limits: applied torques are clipped to ``[-limit, limit]``
            [N m], scalar or per joint (``inf`` = no limit); ``None``: no clipping.
        integrator: tolerances and divergence bound of the integrator.
        record_ee: record the end-effector position at every sample (one
            vectorized kinematics pass over the samples); ``False`` fills it with NaN.
    """

    duration: float = 5.0
    output_dt: float = 1e-3
    control_rate: float | None = None
    torque_limits: ArrayLike | None = None
    integrator: IntegratorSettings = field(default_factory=IntegratorSettings)
    record_ee: bool = True

    def __post_init__(self) -> None:
        _positive("duration", self.duration, "s")
        _positive("output_dt", self.output_dt, "s")
        if self.output_dt > self.duration:
            raise ParameterError(
                "output_dt", self.output_dt, f"at most the duration ({self.duration} s)"
            )
        check_sample_count(self.duration, self.output_dt)
        if self.control_rate is not None:
            _positive("control_rate", self.control_rate, "Hz")
            check_control_periods(self.duration, self.control_rate)
        if self.torque_limits is not None:
            lim = np.asarray(self.torque_limits, dtype=float)
            if lim.ndim > 1 or np.any(np.isnan(lim)) or np.any(lim <= 0):
                raise ParameterError(
                    "torque_limits", lim.tolist(), "numbers > 0 [N m], scalar or one per joint"
                )


def simulate(
    plant: RobotModel | Plant,
    controller: Controller,
    reference: Reference | ArrayLike,
    q0: ArrayLike,
    v0: ArrayLike | None = None,
    options: SimulationOptions | None = None,
    *,
    label: str = "",
    counters: IntegrationCounters | None = None,
    progress: ProgressCallback | None = None,
) -> Trajectory:
    """Simulate the closed loop and return the sampled trajectory.

    Args:
        plant: the simulated robot: a model, or a :class:`Plant` (model,
            friction, measurement noise).
        controller: the control law (its own model may differ from the plant).
        reference: a :class:`twolink_pin.controllers.Reference`, or a target configuration
            (constant reference).
        q0: initial configuration [rad], ``plant.nq`` values.
        v0: initial velocity [rad/s], ``plant.nv`` values (default zero).
        options: durations, control rate, limits, tolerances.
        label: stored in the trajectory ("MPC", "LQ"); default the controller's
            ``label`` (``"MPC (w0 = 3.5, ζ = 0.9)"``).
        counters: filled with the integrator's work, if given.
        progress: ``progress(t_done, t_end)`` [s], told the simulated time
            reached with increasing ``t_done`` at most every
            :data:`~twolink_pin.progress.REPORT_INTERVAL` seconds of wall time,
            and ``(duration, duration)`` at the end (see :mod:`twolink_pin.progress`);
            it changes no number of the run.

    Raises:
        ParameterError: wrong size or non-finite ``q0``, ``v0`` or reference,
            a stateful controller in continuous mode, noise drawn less than
            once in the run (``noise.rate < 1 / duration``), or more noise
            intervals than :data:`MAX_CONTROL_PERIODS`.
        SimulationDiverged: the closed loop left the bounds of
            ``options.integrator`` (or the controller returned NaN).
    """
    options = options or SimulationOptions()
    plant = Plant.of(plant)
    robot = plant.model
    nq, nv = robot.nq, robot.nv
    check_sample_memory(options.duration, options.output_dt, nq, nv)
    label = label or getattr(controller, "label", "")
    q0 = _vector("q0", q0, nq, robot)
    v0 = np.zeros(nv) if v0 is None else _vector("v0", v0, nv, robot)
    if not isinstance(reference, Reference):
        reference = ConstantReference(_vector("q_ref", reference, nq, robot), nv=nv)
    first = reference.sample(0.0)
    _vector("q_ref", first.q, nq, robot)
    _vector("reference velocity", first.v, nv, robot)
    _vector("reference acceleration", first.a, nv, robot)
    _check_controller_model(controller, robot)
    if options.control_rate is None and not controller.stateless:
        raise ParameterError(
            "control_rate",
            None,
            f"a control rate [Hz]: {type(controller).__name__} keeps state between steps "
            "and cannot be evaluated continuously",
        )
    if plant.noise is not None:
        intervals = options.duration * plant.noise.rate
        if intervals < 1.0 - 1e-9:  # the run would have no noise interval at all
            raise ParameterError(
                "noise.rate",
                plant.noise.rate,
                "at least one noise draw in the run: a rate >= 1/duration = "
                f"{1.0 / options.duration:g} Hz",
            )
        if intervals > MAX_CONTROL_PERIODS:
            raise ParameterError(
                "noise.rate",
                plant.noise.rate,
                f"at most {MAX_CONTROL_PERIODS:.0e} noise intervals in the run: "
                f"duration x rate = {intervals:.3g}",
            )
    limits = _limits(options.torque_limits, nv)
    controller.reset()
    n_out = int(math.floor(options.duration / options.output_dt + 1e-9)) + 1
    run = RunInputs(
        plant=plant, controller=controller, reference=reference, q0=q0, v0=v0,
        duration=options.duration, t_out=np.arange(n_out) * options.output_dt, limits=limits,
        settings=options.integrator,
        counters=counters if counters is not None else IntegrationCounters(),
        record_ee=options.record_ee,
        progress=None if progress is None else RunProgress(progress, options.duration),
    )  # fmt: skip
    if options.control_rate is None:
        out = continuous(run)
    else:
        out = sampled(run, options.control_rate)
    tau = out.tau if limits is None else np.clip(out.tau, -limits, limits)
    ee = out.ee
    if ee is None:
        ee = robot.ee_positions(out.q) if options.record_ee else np.full((n_out, 3), np.nan)
    trajectory = Trajectory(
        t=run.t_out,
        q=out.q,
        v=out.v,
        tau=tau,
        v_cmd=out.v_cmd,
        q_ref=out.q_ref,
        ee=ee,
        error=robot.difference_batch(out.q, out.q_ref) if out.error is None else out.error,
        joint_names=robot.joint_names,
        label=label,
    )
    if run.progress is not None:
        run.progress.finish()
    return trajectory


def _check_controller_model(controller: Controller, plant: RobotModel) -> None:
    """A controller's own model (``controller.model``, if any) must be the plant's size."""
    model = getattr(controller, "model", None)
    if model is None:
        return
    sizes = (getattr(model, "nq", None), getattr(model, "nv", None))
    if sizes != (plant.nq, plant.nv):
        raise ParameterError(
            "controller model",
            f"nq = {sizes[0]}, nv = {sizes[1]}",
            f"the plant's sizes nq = {plant.nq}, nv = {plant.nv} "
            f"(joints: {', '.join(plant.joint_names)})",
        )


def _positive(name: str, value: float | None, unit: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(name, value, f"a finite number > 0 [{unit}]")


def _vector(name: str, value: ArrayLike, size: int, plant: RobotModel) -> Vector:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ParameterError(name, value, f"{size} numbers") from error
    if arr.size != size:
        what = "configuration" if size == plant.nq else "velocity"
        raise ParameterError(
            name,
            arr.tolist(),
            f"{size} {what} values (joints: {', '.join(plant.joint_names)})",
        )
    if not np.isfinite(arr).all():  # the method: np.all adds a Python wrapper
        raise ParameterError(name, arr.tolist(), "finite numbers (no NaN or inf)")
    return arr


def _limits(value: ArrayLike | None, nv: int) -> Vector | None:
    if value is None:
        return None
    lim = np.asarray(value, dtype=float).reshape(-1)
    if lim.size == 1:
        return np.full(nv, lim[0])
    if lim.size != nv:
        raise ParameterError("torque_limits", lim.tolist(), f"1 or {nv} values")
    return lim
