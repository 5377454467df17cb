"""Many closed loops that share a robot, simulated in lock step as one batch.

:func:`simulate_batch` runs ``B`` variants of one scenario at once: computed
torque (Guechi et al., Eq. 8) on a shared controller model around the linear
outer loop that every law of the paper is (Eq. 11 and its feed-forward form,
``v = a_d + k1 e + k2 de``: :class:`~twolink_pin.controllers.AnalyticMPC`,
:class:`~twolink_pin.controllers.LQRegulator`,
:class:`~twolink_pin.controllers.PD`), with per-variant

- gains ``k1`` [1/s^2], ``k2`` [1/s] (``LinearOuterLoop.gains(nv)``),
- initial state ``q0``, ``v0`` and constant target ``q_d`` (or one shared
  :class:`~twolink_pin.controllers.Reference`),
- actuator limits (``tau`` clipped to ``[-limit, limit]`` [N m]) and viscous
  friction ``b`` [N m s/rad] of the plant (``qdd = ABA(q, qd, tau - b qd)``).

The state of all variants is one matrix; each integrator stage is one
``pin.rneaInParallel`` (the control law on the controller's model) and one
``pin.abaInParallel`` (the plant) over a ``pin.ModelPool``; each variant keeps
its own adaptive step (:mod:`.batch_integrator`), so a row equals what
:func:`~twolink_pin.simulation.simulator.simulate` gives for that variant alone,
to rounding on a smooth closed loop (where the torque saturates, rounding can
tip a step's acceptance at the kink: then to the integrator's tolerance, about
1e-5 rad at the default 1e-6). Outputs at the shared sample times come from the dense output,
their torques from one batched RNEA pass per chunk of variants (traced, as
``simulate``'s, where the model offers it), and the metrics from :mod:`.batch_metrics`.
A variant that diverges is flagged (status and reason, as
:class:`~twolink_pin.SimulationDiverged` would say) and the others go on.

What cannot share a batch -- another Pinocchio model (URDF, payload, gravity),
a stateful or nonlinear controller, sampled control, Coulomb friction,
measurement noise -- is told by :func:`~.batch_support.batch_key` (re-exported
here with the other helpers of :mod:`.batch_support`) and goes to ``simulate``.
The lock-step engine is a fast path: while :func:`twolink_pin.fast_paths.enabled`
is false, :func:`simulate_batch` runs ``simulate`` once per variant
(:mod:`.batch_each`) and returns the same form of result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from twolink_pin.controllers import Reference
from twolink_pin.controllers.outer_loop import linear_law

from .. import fast_paths
from ..exceptions import ParameterError
from ..models.robot_model import RobotModel
from .batch_each import simulate_each
from .batch_inputs import batch_size, per_variant, shared_reference, viscous_of
from .batch_integrator import BatchSteps, dense_output, integrate_lockstep, sample_steps
from .batch_metrics import BatchMetrics, batch_step_metrics
from .batch_result import STATUS_DIVERGED, STATUS_OK, BatchResult, SampleLaw
from .batch_support import (
    batch_gains,
    batch_incompatibility,
    batch_key,
    can_batch,
    model_signature,
    stack_gains,
)
from .metrics import DEFAULT_BAND
from .plant import Plant
from .simulator import SimulationOptions

__all__ = [
    "CHUNK_VARIANTS",
    "STATUS_DIVERGED",
    "STATUS_OK",
    "BatchResult",
    "batch_gains",
    "batch_incompatibility",
    "batch_key",
    "can_batch",
    "model_signature",
    "simulate_batch",
    "stack_gains",
]

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Variants post-processed together (dense output, torques, metrics): for the
#: paper's 5001 samples, 320 kB per joint and quantity, near a core's L2 cache (1 MB
#: on the project's machine). Measured on a 32-row batch of the paper's 5-s run (CPU
#: time, interleaved, load 5-8): in a process with glibc's default malloc, 8 variants
#: 50 ms of post-processing against 77 for 64; where freed memory is kept (glibc's
#: ``mallopt``, as a sweep's processes set it) the whole batch costs the same either
#: way (133 ms, median of 12). Each variant's numbers do not depend on it.
CHUNK_VARIANTS = 8


def simulate_batch(
    plant: RobotModel | Plant,
    gains: tuple[ArrayLike, ArrayLike],
    reference: Reference | ArrayLike,
    q0: ArrayLike,
    v0: ArrayLike | None = None,
    options: SimulationOptions | None = None,
    *,
    model: RobotModel | None = None,
    torque_limits: ArrayLike | None = None,
    viscous: ArrayLike | None = None,
    band: float = DEFAULT_BAND,
    metric_limits: ArrayLike | None = None,
    samples: bool = True,
    threads: int = 1,
    labels: Sequence[str] = (),
    shared_step: bool = False,
) -> BatchResult:
    """Simulate ``B`` computed-torque closed loops on one robot in lock step.

    Each variant is the continuous-time loop ``tau = RNEA_model(q, qd, v)``
    with ``v = a_d + k1 e + k2 (qd_d - qd)``, ``e = q_d (-) q`` (Eqs. 8, 11;
    MPC Eq. 17, LQ Eq. 37), ``tau`` clipped to the limits, and the plant
    ``qdd = ABA_plant(q, qd, tau - b qd)``, integrated as
    :func:`~twolink_pin.simulation.simulator.simulate` integrates one.

    Per-variant inputs have a leading batch axis; shared ones do not:

    Args:
        plant: the simulated robot, or a :class:`Plant` with (viscous) friction.
        gains: ``(k1 [1/s^2], k2 [1/s])``, each a scalar, ``(nv,)`` or ``(B, nv)``
            (finite; negative gains are allowed and make unstable loops).
        reference: a shared :class:`~twolink_pin.controllers.Reference`, or constant targets
            ``q_d`` [rad]: ``(nq,)`` or ``(B, nq)``, or one Reference per variant
            when they are all :class:`~twolink_pin.controllers.ConstantReference` (or all
            the same object).
        q0: initial configurations [rad], ``(nq,)`` or ``(B, nq)``.
        v0: initial velocities [rad/s], ``(nv,)`` or ``(B, nv)`` (default zero).
        options: duration, output period and integrator settings as for
            ``simulate`` (``control_rate`` must be ``None``); its
            ``torque_limits`` apply unless ``torque_limits`` is given.
        model: the controller's model (default: the plant's robot).
        torque_limits: actuator limits [N m], scalar, ``(nv,)`` or ``(B, nv)``
            (``inf`` = none), overriding ``options.torque_limits``.
        viscous: viscous friction ``b`` [N m s/rad] of the plant, scalar,
            ``(nv,)`` or ``(B, nv)``; default: the Plant's, else none.
        band: settling band of the metrics [rad].
        metric_limits: limits for ``peak_torque_fraction`` (default: the
            applied limits).
        samples: keep the sampled trajectories (else only metrics and status).
        threads: OpenMP threads of the Pinocchio calls (1 is the safe default
            on a shared 2-core machine; use processes for more cores).
        labels: one label per variant, for :meth:`BatchResult.trajectory`.
        shared_step: one step size for the whole batch (the largest error
            norm) instead of one per variant; for comparison only: every
            variant then takes the steps of the hardest one (67 against 41 on
            average in ``benchmarks/bench_sweep.py``) and the rows differ from
            single runs by the integration error instead of rounding.

    Raises:
        ParameterError: inconsistent shapes or batch sizes, non-finite inputs,
            a sampled-control option, a Plant with noise or Coulomb friction.
    """
    options = options or SimulationOptions()
    plant = Plant.of(plant)
    robot, plant_b = plant.model, viscous_of(plant)
    model = robot if model is None else model
    nq, nv = robot.nq, robot.nv
    if (model.nq, model.nv) != (nq, nv):
        raise ParameterError(
            "model", f"nq = {model.nq}, nv = {model.nv}", f"the plant's nq = {nq}, nv = {nv}"
        )
    if options.control_rate is not None:
        raise ParameterError(
            "control_rate",
            options.control_rate,
            "None in a batch (simulate() runs sampled control)",
        )
    if not (isinstance(threads, int) and threads >= 1):
        raise ParameterError("threads", threads, "an integer >= 1")
    if not (isinstance(band, (int, float)) and math.isfinite(band) and band > 0):
        raise ParameterError("settling_band", band, "a finite number > 0 [rad]")
    shared_ref, reference = shared_reference(reference)
    inputs = {
        "k1": per_variant("k1", gains[0], nv),
        "k2": per_variant("k2", gains[1], nv),
        "q0": per_variant("q0", q0, nq),
        "v0": per_variant("v0", np.zeros(nv) if v0 is None else v0, nv),
    }
    if shared_ref is None:
        inputs["q_ref"] = per_variant("q_ref", reference, nq)
    limits = options.torque_limits if torque_limits is None else torque_limits
    if limits is not None:
        inputs["torque_limits"] = per_variant("torque_limits", limits, nv, positive=True)
    b = plant_b if viscous is None else viscous
    if b is not None:
        inputs["viscous"] = per_variant("viscous", b, nv, nonnegative=True)
    B = batch_size(inputs, labels)
    cols = {
        name: np.ascontiguousarray(np.broadcast_to(a, (B, a.shape[1])).T)
        for name, a in inputs.items()
    }
    n_out = int(math.floor(options.duration / options.output_dt + 1e-9)) + 1
    t_out = np.arange(n_out) * options.output_dt
    if metric_limits is None and limits is not None:
        metric_limits = cols["torque_limits"].T
    elif metric_limits is not None:
        metric_limits = np.broadcast_to(
            per_variant("metric_limits", metric_limits, nv, positive=True), (B, nv)
        )
    if not fast_paths.enabled():  # the plain path: one simulate() per variant
        return simulate_each(
            robot, model, cols, shared_ref, t_out, options, band, metric_limits, samples, labels
        )
    loop = _ClosedLoop(robot, model, cols, shared_ref, threads)
    steps = integrate_lockstep(
        loop, cols["q0"], cols["v0"], options.duration, options.integrator,
        robot.is_euclidean, _columns(robot.integrate_batch), shared_step,
    )  # fmt: skip
    return _outputs(
        steps, loop, robot, model, t_out, B, band, metric_limits, samples,
        options.record_ee and samples, labels,
    )  # fmt: skip


class _ClosedLoop:
    """Batched ``qdd(t, q, qd)`` of the variants ``rows``, in columns (see simulate_batch)."""

    def __init__(
        self,
        robot: RobotModel,
        model: RobotModel,
        cols: dict[str, Matrix],
        reference: Reference | None,
        threads: int,
    ) -> None:
        self.robot, self.model, self.cols, self.reference = robot, model, cols, reference
        self.threads = threads
        self.nv = robot.nv
        self.model_pool = pin.ModelPool(model.model, threads)
        self.plant_pool = pin.ModelPool(robot.model, threads)
        self._rows: NDArray[np.intp] | None = None
        self._params: dict[str, Matrix] = {}

    def params(self, rows: NDArray[np.intp]) -> dict[str, Matrix]:
        """The per-variant columns of ``rows`` (cached while the active set is the same)."""
        if rows is not self._rows:
            full = rows.size == next(iter(self.cols.values())).shape[1]
            self._params = {k: c if full else c[:, rows] for k, c in self.cols.items()}
            self._rows = rows
        return self._params

    def control(
        self, t: Vector, q: Matrix, v: Matrix, p: dict[str, Matrix]
    ) -> tuple[Matrix, Matrix, Matrix]:
        """``(tau, v_cmd, q_ref)``: the computed-torque law (before clipping) and the target."""
        if self.reference is None:
            q_ref = p["q_ref"]
            e = _difference(self.model, q, q_ref)
            v_cmd = linear_law(p["k1"], p["k2"], e, qd=v)
        else:
            q_ref, v_ref, a_ref = (
                np.ascontiguousarray(x.T) for x in self.reference.sample_batch(t)
            )
            e = _difference(self.model, q, q_ref)
            v_cmd = linear_law(p["k1"], p["k2"], e, v_ref - v, a_ref)
        tau = self.rnea(q, v, v_cmd)
        return tau, v_cmd, q_ref

    def applied(self, tau: Matrix, p: dict[str, Matrix]) -> Matrix:
        """The actuator torque after the limits."""
        lim = p.get("torque_limits")
        return tau if lim is None else np.clip(tau, -lim, lim)

    def rnea(self, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
        out = pin.rneaInParallel(self.threads, self.model_pool, q, v, a)
        return np.asarray(out).reshape(self.nv, -1)

    def output_torques(self, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
        """``RNEA_model(q, v, a)`` ``(nv, n)`` at the samples: the traced RNEA where the
        model's batch forms offer it for ``n`` states (as ``simulate``'s), else :meth:`rnea`."""
        traced = self.model.batch.traced_rnea(q.shape[1])
        if traced is None:
            return self.rnea(q, v, a)
        return traced.columns(q, v, a)

    def __call__(self, t: Vector, q: Matrix, v: Matrix, rows: NDArray[np.intp]) -> Matrix:
        p = self.params(rows)
        tau = self.applied(self.control(t, q, v, p)[0], p)
        b = p.get("viscous")
        if b is not None:
            tau = tau - b * v
        out = pin.abaInParallel(self.threads, self.plant_pool, q, v, tau)
        return np.asarray(out).reshape(self.nv, -1)


def _outputs(
    steps: BatchSteps, loop: _ClosedLoop, robot: RobotModel, model: RobotModel, t_out: Vector,
    B: int, band: float, metric_limits: Matrix | None, keep: bool, record_ee: bool,
    labels: Sequence[str],
) -> BatchResult:  # fmt: skip
    """Dense output, torques and metrics of the variants that reached the end, by chunks.

    Columns layout here: ``(n, c, N)`` for the ``c`` variants of a chunk (time
    last, so that the metrics reduce along contiguous memory); the result's
    arrays are ``(B, N, n)`` views of ``(B, n, N)`` storage.
    """
    nq, nv, N = robot.nq, robot.nv, len(t_out)
    status = [STATUS_OK if math.isnan(d) else STATUS_DIVERGED for d in steps.diverged_at]
    reasons, diverged_at = list(steps.reasons), steps.diverged_at.copy()
    sizes = {"q": nq, "v": nv, "tau": nv}
    store = {name: np.empty((B, size, N)) for name, size in sizes.items()} if keep else {}
    ee = np.full((B, N, 3), np.nan) if record_ee else None
    metrics = BatchMetrics.empty(B, nv, band)
    final_error = np.full((B, nv), np.nan)
    params = {k: col[:, :, None] for k, col in loop.cols.items()}  # (n, B, 1)
    ref = None
    if loop.reference is not None:
        ref = [np.ascontiguousarray(x.T)[:, None, :] for x in loop.reference.sample_batch(t_out)]
    done = np.flatnonzero(np.isnan(steps.diverged_at))
    for start in range(0, done.size, CHUNK_VARIANTS):
        chunk = done[start : start + CHUNK_VARIANTS]
        c = chunk.size
        index, count = sample_steps(steps, chunk, t_out)
        x = dense_output(steps, index, count, np.tile(t_out, c))
        if robot.is_euclidean:
            Q = x[:nv]
        else:
            configs = np.repeat(steps.config[:, index], count, axis=1)
            Q = _columns(robot.integrate_batch)(configs, x[:nv])
        V = x[nv:]
        p = {k: a[:, chunk] for k, a in params.items()}
        Q3, V3 = Q.reshape(nq, c, N), V.reshape(nv, c, N)
        q_ref = np.broadcast_to(p["q_ref"] if ref is None else ref[0], (nq, c, N))
        e = _difference3(model, Q3, q_ref)
        if ref is None:
            v_cmd = linear_law(p["k1"], p["k2"], e, qd=V3)
        else:
            v_cmd = linear_law(p["k1"], p["k2"], e, ref[1] - V3, ref[2])
        tau = loop.output_torques(Q, V, v_cmd.reshape(nv, c * N)).reshape(nv, c, N)
        finite = np.isfinite(tau).all(axis=0)  # (c, N)
        lim = p.get("torque_limits")
        if lim is not None:
            np.clip(tau, -lim, lim, out=tau)
        same = model.is_euclidean and robot.is_euclidean
        error = e if same else _difference3(robot, Q3, q_ref)
        final_error[chunk] = error[:, :, -1].T
        part = batch_step_metrics(
            t_out, *(a.transpose(1, 2, 0) for a in (error, tau, V3)), band,
            None if metric_limits is None else metric_limits[chunk],
        )  # fmt: skip
        for name in BatchMetrics.names():
            getattr(metrics, name)[chunk] = getattr(part, name)
        for j in np.flatnonzero(~finite.all(axis=1)):
            i = chunk[j]
            status[i], diverged_at[i] = STATUS_DIVERGED, float(t_out[np.argmin(finite[j])])
            reasons[i] = "the controller returned a non-finite torque"
        if keep:
            arrays = {"q": Q3, "v": V3, "tau": tau}
            for name, arr in arrays.items():
                store[name][chunk] = arr.transpose(1, 0, 2)
        if ee is not None:
            ee[chunk] = robot.ee_positions(Q.T).reshape(c, N, 3)
    failed = np.flatnonzero(np.array(status) != STATUS_OK)
    for arr in (*store.values(), *(() if ee is None else (ee,)), *_fields(metrics), final_error):
        arr[failed] = np.nan
    views = {k: a.transpose(0, 2, 1) for k, a in store.items()}
    law = None
    if keep:
        targets = loop.cols["q_ref"].T[:, None, :] if ref is None else ref[0][:, 0, :].T[None]
        views["q_ref"] = np.broadcast_to(targets, (B, N, nq))
        law = SampleLaw(
            plant=robot, model=model, k1=loop.cols["k1"].T, k2=loop.cols["k2"].T,
            v_ref=None if ref is None else ref[1][:, 0, :].T,
            a_ref=None if ref is None else ref[2][:, 0, :].T,
        )  # fmt: skip
    return BatchResult(
        t=t_out, status=tuple(status), reason=tuple(reasons), diverged_at=diverged_at,
        metrics=metrics, q=views.get("q"), v=views.get("v"), tau=views.get("tau"),
        q_ref=views.get("q_ref"), ee=ee, steps=steps.steps, rejected=steps.rejected,
        evaluations=steps.evaluations, joint_names=robot.joint_names,
        labels=tuple(labels) if labels else ("",) * B, law=law, final_error=final_error,
    )  # fmt: skip


def _fields(metrics: BatchMetrics) -> list[Matrix]:
    return [getattr(metrics, name) for name in BatchMetrics.names()]


def _difference3(robot: RobotModel, q: NDArray, q_ref: NDArray) -> NDArray:
    """``q_ref (-) q`` over ``(nq, c, N)`` columns: ``(nv, c, N)``."""
    if robot.is_euclidean:
        return q_ref - q
    nq, c, N = q.shape
    rows = robot.difference_batch(
        q.reshape(nq, -1).T, np.broadcast_to(q_ref, q.shape).reshape(nq, -1).T
    )
    return np.ascontiguousarray(rows.T).reshape(robot.nv, c, N)


def _difference(robot: RobotModel, q: Matrix, q_ref: Matrix) -> Matrix:
    """Column-wise ``q_ref (-) q`` (tangent vectors, shape ``(nv, n)``)."""
    if robot.is_euclidean:
        return q_ref - q
    return np.ascontiguousarray(robot.difference_batch(q.T, q_ref.T).T)


def _columns(rows_function):
    """A row-wise ``(q, dq) -> q'`` function applied to column layouts."""

    def apply(q: Matrix, dq: Matrix) -> Matrix:
        return np.ascontiguousarray(rows_function(q.T, dq.T).T)

    return apply
