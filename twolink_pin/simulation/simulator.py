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
the plant's state). With noise in continuous mode, the run is integrated one
noise interval ``[k / rate, (k + 1) / rate)`` at a time, since the measured
state jumps at those instants; in sampled mode the controller sees the noise
held at the start of each control period.

Applied torques may be clipped to ``torque_limits`` (actuator saturation); the
recorded ``tau`` is the applied (clipped) actuator torque, without friction.
Outputs are sampled every ``output_dt`` seconds (1 ms by default) from the
integrator's continuous extension; torques and synthetic controls at the
samples are those of the law at the sampled state (continuous mode) or the
held values (sampled mode).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.controllers import ConstantReference, Controller, Reference

from ..exceptions import ParameterError, SimulationDiverged
from ..limits import (
    MAX_CONTROL_PERIODS,
    check_control_periods,
    check_sample_count,
    check_sample_memory,
)
from ..models.robot_model import RobotModel
from .closed_loop import closed_loop_acceleration, law_at_samples
from .integrator import IntegrationCounters, IntegratorSettings, integrate_interval
from .plant import MeasurementNoise, Plant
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
        record_ee: record the end-effector position (one forward-kinematics
            call per sample); ``False`` fills it with NaN.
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

    Raises:
        ParameterError: wrong size or non-finite ``q0``, ``v0`` or reference,
            a stateful controller in continuous mode, or more noise intervals
            than :data:`MAX_CONTROL_PERIODS`.
        SimulationDiverged: the closed loop left the bounds of
            ``options.integrator`` (or the controller returned NaN).
    """
    options = options or SimulationOptions()
    if isinstance(plant, Plant):
        noise = plant.noise
        forward = plant.forward_dynamics_function()
        plant = plant.model
    else:
        noise = None
        forward = plant.forward_dynamics
    nq, nv = plant.nq, plant.nv
    check_sample_memory(options.duration, options.output_dt, nq, nv)
    label = label or getattr(controller, "label", "")
    q0 = _vector("q0", q0, nq, plant)
    v0 = np.zeros(nv) if v0 is None else _vector("v0", v0, nv, plant)
    if not isinstance(reference, Reference):
        reference = ConstantReference(_vector("q_ref", reference, nq, plant), nv=nv)
    first = reference.sample(0.0)
    _vector("q_ref", first.q, nq, plant)
    _vector("reference velocity", first.v, nv, plant)
    _vector("reference acceleration", first.a, nv, plant)
    _check_controller_model(controller, plant)
    if options.control_rate is None and not controller.stateless:
        raise ParameterError(
            "control_rate",
            None,
            f"a control rate [Hz]: {type(controller).__name__} keeps state between steps "
            "and cannot be evaluated continuously",
        )
    limits = _limits(options.torque_limits, nv)
    counters = counters if counters is not None else IntegrationCounters()
    controller.reset()

    n_out = int(math.floor(options.duration / options.output_dt + 1e-9)) + 1
    t_out = np.arange(n_out) * options.output_dt
    integrate = plant.integrate
    noise_q = noise_v = None
    if noise is not None:
        intervals = options.duration * noise.rate
        if intervals > MAX_CONTROL_PERIODS:
            raise ParameterError(
                "noise.rate",
                noise.rate,
                f"at most {MAX_CONTROL_PERIODS:.0e} noise intervals in the run: "
                f"duration x rate = {intervals:.3g}",
            )
        noise_q, noise_v = noise.samples(options.duration, nv)

    ee = error = None  # computed below unless the law at the samples gave them
    if options.control_rate is None and noise is not None:
        Q, V, tau, v_cmd, q_ref = _simulate_continuous_noisy(
            plant, forward, controller, reference, q0, v0, options, t_out, limits, counters,
            noise, noise_q, noise_v,
        )  # fmt: skip
    elif options.control_rate is None:
        accel = closed_loop_acceleration(plant, forward, controller, reference, limits)
        _, _, Q, V, _ = integrate_interval(
            accel, integrate, 0.0, q0, v0, options.duration, t_out,
            options.integrator, counters, euclidean=plant.is_euclidean,
            integrate_many=plant.integrate_batch,
        )  # fmt: skip
        q_ref, v_ref, a_ref = reference.sample_batch(t_out)
        tau, v_cmd, ee, error = law_at_samples(
            plant, controller, t_out, Q, V, q_ref, v_ref, a_ref, options.record_ee
        )
        if not np.all(np.isfinite(tau)):
            bad = int(np.argmax(~np.all(np.isfinite(tau), axis=1)))
            raise SimulationDiverged(
                float(t_out[bad]), "the controller returned a non-finite torque"
            )
    else:
        Q, V, tau, v_cmd = _simulate_sampled(
            plant, forward, controller, reference, q0, v0, options, t_out, limits, counters,
            noise, noise_q, noise_v,
        )  # fmt: skip
        q_ref = reference.sample_batch(t_out)[0]
    if limits is not None:
        tau = np.clip(tau, -limits, limits)
    if ee is None:
        ee = plant.ee_positions(Q) if options.record_ee else np.full((n_out, 3), np.nan)
    return Trajectory(
        t=t_out,
        q=Q,
        v=V,
        tau=tau,
        v_cmd=v_cmd,
        q_ref=q_ref,
        ee=ee,
        error=plant.difference_batch(Q, q_ref) if error is None else error,
        joint_names=plant.joint_names,
        label=label,
    )


def _simulate_continuous_noisy(
    plant: RobotModel,
    forward: Callable[[Vector, Vector, Vector], Vector],
    controller: Controller,
    reference: Reference,
    q0: Vector,
    v0: Vector,
    options: SimulationOptions,
    t_out: Vector,
    limits: Vector | None,
    counters: IntegrationCounters,
    noise: MeasurementNoise,
    noise_q: Vector,
    noise_v: Vector,
) -> tuple[Vector, Vector, Vector, Vector, Vector]:
    """Continuous law on a measured state whose noise is held per interval ``1 / rate``."""
    period = 1.0 / noise.rate
    n_intervals = int(math.ceil(options.duration / period - 1e-9))
    Q = np.empty((len(t_out), plant.nq))
    V = np.empty((len(t_out), plant.nv))
    sample_ref = reference.sample
    compute = controller.torque
    measure = plant.integrate
    q, v = q0, v0
    h = None
    k_out = 0
    for k in range(n_intervals):
        t0 = k * period
        t1 = min((k + 1) * period, options.duration)
        j = _segment_end(t_out, k_out, t1, k == n_intervals - 1)
        if k_out < j and t_out[k_out] <= t0 + 1e-12:
            # A sample at the interval's start is the state there: no dense output needed.
            Q[k_out], V[k_out] = q, v
            k_out += 1
        nq_k, nv_k = noise_q[k], noise_v[k]

        def accel(t: float, qq: Vector, vv: Vector, nq_k: Vector = nq_k, nv_k: Vector = nv_k):
            tau = compute(t, measure(qq, nq_k), vv + nv_k, sample_ref(t))
            if limits is not None:
                tau = np.clip(tau, -limits, limits)
            return forward(qq, vv, tau)

        q, v, Qk, Vk, h = integrate_interval(
            accel, plant.integrate, t0, q, v, t1, t_out[k_out:j], options.integrator, counters,
            h, euclidean=plant.is_euclidean, integrate_many=plant.integrate_batch,
        )  # fmt: skip
        Q[k_out:j], V[k_out:j] = Qk, Vk
        k_out = j
    # The law at the samples, on the state measured there (same noise as the integration).
    index = np.minimum(noise.index(t_out), n_intervals - 1)
    Qm = plant.integrate_batch(Q, noise_q[index])
    Vm = V + noise_v[index]
    q_ref, v_ref, a_ref = reference.sample_batch(t_out)
    tau, v_cmd = controller.compute_batch(t_out, Qm, Vm, q_ref, v_ref, a_ref)
    if not np.all(np.isfinite(tau)):
        bad = int(np.argmax(~np.all(np.isfinite(tau), axis=1)))
        raise SimulationDiverged(float(t_out[bad]), "the controller returned a non-finite torque")
    return Q, V, tau, v_cmd, q_ref


def _segment_end(t_out: Vector, start: int, t1: float, last: bool) -> int:
    """End index of the samples in ``[t0, t1)`` from ``start`` (the last segment takes ``t1``)."""
    j = start
    while j < len(t_out) and (t_out[j] < t1 - 1e-12 or (last and t_out[j] <= t1 + 1e-12)):
        j += 1
    return j


def _simulate_sampled(
    plant: RobotModel,
    forward: Callable[[Vector, Vector, Vector], Vector],
    controller: Controller,
    reference: Reference,
    q0: Vector,
    v0: Vector,
    options: SimulationOptions,
    t_out: Vector,
    limits: Vector | None,
    counters: IntegrationCounters,
    noise: MeasurementNoise | None = None,
    noise_q: Vector | None = None,
    noise_v: Vector | None = None,
) -> tuple[Vector, Vector, Vector, Vector]:
    """Zero-order hold: one control evaluation per period, torque held in between.

    With noise, the controller sees the noise held at the period's start ``t0``.
    """
    period = 1.0 / float(options.control_rate)
    n_periods = int(math.ceil(options.duration / period - 1e-9))
    nv = plant.nv
    Q = np.empty((len(t_out), plant.nq))
    V = np.empty((len(t_out), nv))
    held_tau = np.empty((n_periods, nv))
    held_v = np.empty((n_periods, nv))
    q, v = q0, v0
    h = None
    settings = options.integrator
    if settings.max_step > period:
        settings = IntegratorSettings(
            rtol=settings.rtol, atol=settings.atol, max_step=period,
            first_step=min(settings.first_step, period), bound=settings.bound,
        )  # fmt: skip
    k_out = 0
    for k in range(n_periods):
        t0 = k * period
        t1 = min((k + 1) * period, options.duration)
        if noise is None:
            out = controller.compute(t0, q, v, reference.sample(t0))
        else:
            i = min(int(noise.index(t0)), len(noise_q) - 1)
            qm, vm = plant.integrate(q, noise_q[i]), v + noise_v[i]
            out = controller.compute(t0, qm, vm, reference.sample(t0))
        tau = np.asarray(out.tau, dtype=float)
        if not np.all(np.isfinite(tau)):
            raise SimulationDiverged(t0, "the controller returned a non-finite torque")
        if limits is not None:
            tau = np.clip(tau, -limits, limits)
        held_tau[k], held_v[k] = tau, out.v_cmd
        # Samples in [t0, t1) belong to this period; the last period also takes t1.
        j = _segment_end(t_out, k_out, t1, k == n_periods - 1)

        def accel(t: float, qq: Vector, vv: Vector, tau: Vector = tau) -> Vector:
            return forward(qq, vv, tau)

        q, v, Qk, Vk, h = integrate_interval(
            accel, plant.integrate, t0, q, v, t1, t_out[k_out:j], settings, counters, h,
            euclidean=plant.is_euclidean, integrate_many=plant.integrate_batch,
        )  # fmt: skip
        Q[k_out:j], V[k_out:j] = Qk, Vk
        k_out = j
    index = np.minimum((t_out / period + 1e-9).astype(int), n_periods - 1)
    return Q, V, held_tau[index], held_v[index]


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
    if not np.all(np.isfinite(arr)):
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
