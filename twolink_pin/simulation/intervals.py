"""The one interval loop of :func:`~twolink_pin.simulation.simulator.simulate`.

A run is integrated one interval ``[k P, (k + 1) P)`` at a time, ``P`` the
period of whatever jumps at those instants, with the closed loop of each
interval built at its start:

- **continuous** control without noise: one interval, the whole run, under
  the law evaluated at every stage (:func:`~.closed_loop.closed_loop_acceleration`);
- **continuous** control with measurement noise: ``P = 1 / noise.rate``, the
  law evaluated at every stage on the state measured with the noise held over
  the interval (:func:`~.closed_loop.measured_acceleration`);
- **sampled** control (zero-order hold): ``P = 1 / control_rate``, the law
  evaluated once at the interval's start on the (measured) state, its torque
  held over the interval; no integrator step is longer than ``P``.

The output samples in ``[k P, (k + 1) P)`` come from interval ``k``'s dense
output (the last interval takes the rest); a sample at an interval's start is
the state there. The step size carries over from one interval to the next.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from twolink_pin.controllers import Controller, Reference

from .. import fast_paths
from ..exceptions import SimulationDiverged
from ..progress import RunProgress
from .closed_loop import (
    Accel,
    closed_loop_acceleration,
    held_forward,
    held_law,
    law_at_samples,
    measured_acceleration,
)
from .held_integrator import integrate_held
from .held_kernel import held_kernel
from .integrator import IntegrationCounters, IntegratorSettings, integrate_interval
from .loop_kernel import compiled_run
from .plant import Plant

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
#: ``(k, t0, q, v) -> a(t, q, v)``: the closed loop of interval ``k``, which starts
#: at ``t0`` [s] in state ``(q, v)``.
IntervalLoop = Callable[[int, float, Vector, Vector], Accel]


@dataclass(frozen=True, eq=False)
class RunInputs:
    """The checked inputs of one run.

    Attributes:
        plant: the simulated plant (model, friction, noise).
        controller: the control law (reset before the run).
        reference: the reference, sampled at any time.
        q0, v0: initial state [rad, rad/s].
        duration: simulated time [s].
        t_out: output sample times [s].
        limits: actuator limits [N m] per joint, or ``None``.
        settings: the integrator's tolerances.
        counters: incremented with the integrator's work.
        record_ee: whether the end effector is recorded.
        progress: told the simulated time reached (once a period, or once a
            stage of a continuous law), or ``None``.
    """

    plant: Plant
    controller: Controller
    reference: Reference
    q0: Vector
    v0: Vector
    duration: float
    t_out: Vector
    limits: Vector | None
    settings: IntegratorSettings
    counters: IntegrationCounters
    record_ee: bool
    progress: RunProgress | None = None


@dataclass(frozen=True, eq=False)
class RunSamples:
    """What a run gives at the output samples (``ee`` and ``error`` ``None``: not yet computed)."""

    q: Matrix
    v: Matrix
    tau: Matrix
    v_cmd: Matrix
    q_ref: Matrix
    ee: Matrix | None = None
    error: Matrix | None = None


def integrate_intervals(
    run: RunInputs,
    period: float,
    settings: IntegratorSettings,
    loop: IntervalLoop,
    progress: RunProgress | None = None,
) -> tuple[Matrix, Matrix]:
    """``(Q, V)`` at ``run.t_out``, integrating ``[0, duration]`` one interval of
    ``period`` [s] at a time under ``loop(k, t0, q, v)``; ``progress`` is told
    each interval's start."""
    model, t_out = run.plant.model, run.t_out
    n_intervals = int(math.ceil(run.duration / period - 1e-9))
    if n_intervals == 1:  # the run is one interval: its samples are the run's
        _, _, Q, V, _ = integrate_interval(
            loop(0, 0.0, run.q0, run.v0), model.integrate, 0.0, run.q0, run.v0, run.duration,
            t_out, settings, run.counters, euclidean=model.is_euclidean,
            integrate_many=model.integrate_batch,
        )  # fmt: skip
        return Q, V
    Q = np.empty((len(t_out), model.nq))
    V = np.empty((len(t_out), model.nv))
    q, v = run.q0, run.v0
    h = None
    k_out = 0
    for k in range(n_intervals):
        t0 = k * period
        t1 = min((k + 1) * period, run.duration)
        if progress is not None:
            progress(t0)
        accel = loop(k, t0, q, v)
        j = _segment_end(t_out, k_out, t1, k == n_intervals - 1)
        if k_out < j and t_out[k_out] <= t0 + 1e-12:
            # A sample at the interval's start is the state there: no dense output needed.
            Q[k_out], V[k_out] = q, v
            k_out += 1
        q, v, Qk, Vk, h = integrate_interval(
            accel, model.integrate, t0, q, v, t1, t_out[k_out:j], settings, run.counters, h,
            euclidean=model.is_euclidean, integrate_many=model.integrate_batch,
        )  # fmt: skip
        Q[k_out:j], V[k_out:j] = Qk, Vk
        k_out = j
    return Q, V


def continuous(run: RunInputs) -> RunSamples:
    """The law evaluated at every integrator stage (on the measured state, with noise)."""
    plant, controller, reference, t_out = run.plant, run.controller, run.reference, run.t_out
    noise = plant.noise
    if noise is None:
        compiled = compiled_run(plant, controller, reference, run.limits)
        if compiled is not None:
            kernel, k1, k2, q_d = compiled
            Q, V = kernel.integrate(k1, k2, q_d, run.q0, run.v0, run.duration, t_out,
                                    run.settings, run.counters, run.progress)  # fmt: skip
        else:
            accel = _reporting(
                closed_loop_acceleration(plant, controller, reference, run.limits), run.progress
            )
            Q, V = integrate_intervals(run, run.duration, run.settings, lambda *_: accel)
        # The reference at the samples is made after the integration: the integrator's dense
        # output is the run's memory peak, and these (N, nq + 2 nv) arrays need not be alive then.
        q_ref, v_ref, a_ref = reference.sample_batch(t_out)
        if compiled is not None and controller.model is plant.model:
            tau, v_cmd, ee, error = kernel.law_samples(Q, V, k1, k2, q_d)
            if not run.record_ee:
                ee = None
        else:
            tau, v_cmd, ee, error = law_at_samples(
                plant, controller, t_out, Q, V, q_ref, v_ref, a_ref, run.record_ee
            )
    else:
        noise_q, noise_v = noise.samples(run.duration, plant.nv)
        forward = plant.forward_dynamics_function()

        def loop(k: int, t0: float, q: Vector, v: Vector) -> Accel:
            return _reporting(
                measured_acceleration(
                    plant, controller, reference, run.limits, noise_q[k], noise_v[k], forward
                ),
                run.progress,
            )

        period = 1.0 / noise.rate
        Q, V = integrate_intervals(run, period, run.settings, loop)
        q_ref, v_ref, a_ref = reference.sample_batch(t_out)
        # The law at the samples, on the state measured there (same noise as the integration).
        n_intervals = int(math.ceil(run.duration / period - 1e-9))
        index = np.minimum(noise.index(t_out), n_intervals - 1)
        Qm = plant.model.integrate_batch(Q, noise_q[index])
        tau, v_cmd = controller.compute_batch(t_out, Qm, V + noise_v[index], q_ref, v_ref, a_ref)
        ee = error = None
    if not np.all(np.isfinite(tau)):
        bad = int(np.argmax(~np.all(np.isfinite(tau), axis=1)))
        raise SimulationDiverged(float(t_out[bad]), "the controller returned a non-finite torque")
    return RunSamples(Q, V, tau, v_cmd, q_ref, ee, error)


def sampled(run: RunInputs, control_rate: float) -> RunSamples:
    """Zero-order hold: one control evaluation per period, torque held in between.

    With noise, the controller sees the noise held at the period's start ``t0``.
    While :func:`twolink_pin.fast_paths.enabled`, the periods are integrated in one
    loop (:func:`~.held_integrator.integrate_held`, the same steps and numbers) under
    the law of :func:`~.closed_loop.held_law`, its periods in compiled C where the
    plant has one (:func:`~.held_kernel.held_kernel`: the numbers to rounding); otherwise one
    :func:`~.integrator.integrate_interval` call a period, under a closure made there.
    """
    plant, controller, reference = run.plant, run.controller, run.reference
    model, noise, limits = plant.model, plant.noise, run.limits
    fast = fast_paths.enabled()
    forward = held_forward(plant) if fast else plant.forward_dynamics_function()
    law = held_law(controller, reference) if fast else None
    period = 1.0 / float(control_rate)
    n_periods = int(math.ceil(run.duration / period - 1e-9))
    held_tau = np.empty((n_periods, model.nv))
    held_v = np.empty((n_periods, model.nv))
    noise_q = noise_v = None
    if noise is not None:
        noise_q, noise_v = noise.samples(run.duration, model.nv)
    settings = run.settings
    if settings.max_step > period:
        settings = replace(settings, max_step=period, first_step=min(settings.first_step, period))
    if limits is not None:
        low, high = -limits, limits
    isfinite = math.isfinite

    def hold(k: int, t0: float, q: Vector, v: Vector) -> Vector:
        if noise is not None:
            i = min(int(noise.index(t0)), len(noise_q) - 1)
            q, v = model.integrate(q, noise_q[i]), v + noise_v[i]
        tau, v_cmd = law(t0, q, v)
        if not all(map(isfinite, tau.tolist())):
            raise SimulationDiverged(t0, "the controller returned a non-finite torque")
        if limits is not None:
            tau = np.minimum(np.maximum(tau, low), high)  # np.clip for finite floats
        held_tau[k], held_v[k] = tau, v_cmd
        return tau

    def loop(k: int, t0: float, q: Vector, v: Vector) -> Accel:
        if noise is not None:
            i = min(int(noise.index(t0)), len(noise_q) - 1)
            q, v = model.integrate(q, noise_q[i]), v + noise_v[i]
        out = controller.compute(t0, q, v, reference.sample(t0))
        tau = np.asarray(out.tau, dtype=float)
        if not np.all(np.isfinite(tau)):
            raise SimulationDiverged(t0, "the controller returned a non-finite torque")
        if limits is not None:
            tau = np.clip(tau, -limits, limits)
        held_tau[k], held_v[k] = tau, out.v_cmd

        def accel(t: float, qq: Vector, vv: Vector) -> Vector:
            return forward(qq, vv, tau)

        return accel

    if fast:
        Q, V = integrate_held(
            hold, forward, model.integrate, run.q0, run.v0, run.duration, period, run.t_out,
            settings, run.counters, model.is_euclidean, model.integrate_batch, run.progress,
            held_kernel(plant),
        )  # fmt: skip
    else:
        Q, V = integrate_intervals(run, period, settings, loop, run.progress)
    index = np.minimum((run.t_out / period + 1e-9).astype(int), n_periods - 1)
    q_ref = reference.sample_batch(run.t_out)[0]
    return RunSamples(Q, V, held_tau[index], held_v[index], q_ref)


def _reporting(accel: Accel, progress: RunProgress | None) -> Accel:
    """``accel`` itself, or with ``progress`` told every stage's time (the same numbers)."""
    if progress is None:
        return accel

    def reported(t: float, q: Vector, v: Vector) -> Vector:
        progress(t)
        return accel(t, q, v)

    return reported


def _segment_end(t_out: Vector, start: int, t1: float, last: bool) -> int:
    """End index of the samples in ``[t0, t1)`` from ``start``; the last interval takes the rest."""
    if last:
        return len(t_out)
    j = start
    while j < len(t_out) and t_out[j] < t1 - 1e-12:
        j += 1
    return j
