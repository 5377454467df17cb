"""A continuous run of linear computed torque in compiled C: the closed loop and its integrator.

For a controller declared linear computed torque
(:class:`~twolink_pin.controllers.computed_torque.LinearComputedTorque`: MPC, LQ or
PD around ``tau = M(q) v + C(q, qd) + G(q)``, Guechi et al., Eqs. 8 and 11) with a
constant reference, no torque limit and a rigid plant, the closed loop is the
autonomous ODE

.. math::

    \\ddot q = \\mathrm{FD}_{plant}\\big(q, \\dot q,
        \\mathrm{RNEA}_{model}(q, \\dot q, k_1 (q_d - q) - k_2 \\dot q)\\big),

and :class:`LoopKernel` integrates it in C: the Dormand-Prince 5(4) steps of
:func:`~.integrator.integrate_interval` (the same stages, error norm, step control
and divergence tests), with the controller model's RNEA and the plant's forward
dynamics traced into C (:mod:`twolink_pin.models.forward_dynamics_c`). Each
accepted step is sampled where it lies (the continuous extension of
:func:`~.integrator._dense_output`), so the samples are the Python path's to
rounding (the forward dynamics by Cholesky instead of ``aba``).
The C loop returns to Python every :data:`STEPS_PER_CALL` steps, or every step
where the run's progress is reported (:data:`STEPS_PER_REPORT`); the step
sequence does not depend on it.

A fast path (:mod:`twolink_pin.fast_paths`), taken where a C compiler is found
(:mod:`twolink_pin.native`); ``tests/test_loop_kernel.py`` compares whole runs
with the plain path.
"""

from __future__ import annotations

import ctypes
import weakref

import numpy as np
from numpy.typing import NDArray

from ..exceptions import SimulationDiverged
from ..models.forward_dynamics_c import (
    forward_dynamics_c,
    inverse_dynamics_c,
    samples_c,
    structure_and_inputs,
    supports,
)
from .held_kernel import tableau_c
from .integrator import IntegrationCounters, IntegratorSettings, divergence_reason

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Accepted steps the C loop keeps before it hands them over.
STEPS_PER_CALL: int = 256
#: The same with a progress callback, which is told the time after each hand-over.
STEPS_PER_REPORT: int = 1

#: controller model -> plant model -> (the library or None, the inertial inputs)
_libraries: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: (the controller model's structure, the plant's, the end-effector frame) -> the source
_sources: dict[tuple, str] = {}


def loop_source(model, plant_model, frame_id: int) -> tuple[str, tuple]:
    """C source of ``int closed_loop(double *io, double *steps, long capacity, long *counts)``
    and of ``law_samples`` for the controller's Pinocchio model (its end effector
    ``frame_id``) and the plant's, and the inertial inputs of its three traced passes."""
    ctrl, ctrl_params = inverse_dynamics_c(model, "ctrl_")
    plant, plant_params = forward_dynamics_c(plant_model, "plant_")
    samples, samples_params = samples_c(model, frame_id, "samples_")
    source = "\n".join([ctrl, plant, samples, tableau_c(), LOOP, SAMPLES])
    return source, (ctrl_params, plant_params, samples_params)


#: The law at ``n`` output samples ``(q, qd)`` (rows of ``Q`` and ``V``): ``e = q_d - q``,
#: ``v = k1 e - k2 qd``, ``tau = RNEA(q, qd, v)`` and the end effector's position.
SAMPLES = """
void law_samples(const double *prm, const double *Q, const double *V, long n,
                 const double *gains,
                 double *tau, double *v_cmd, double *position, double *error) {
    const double *k1 = gains, *k2 = gains + NV, *q_ref = gains + 2 * NV;
    double x[N2];
    for (long k = 0; k < n; ++k) {
        for (int j = 0; j < NV; ++j) {
            x[j] = Q[k * NV + j];
            x[NV + j] = V[k * NV + j];
            double e = q_ref[j] - x[j];
            error[k * NV + j] = e;
            v_cmd[k * NV + j] = k1[j] * e - k2[j] * x[NV + j];
        }
        samples_torques_and_position(prm, x, v_cmd + k * NV, tau + k * NV, position + 3 * k);
    }
}
"""


#: ``io``: x0 (2 NV), K0 (2 NV), t, t1, h, rtol, atol, bound, max_step, K0 given
#: (1.0) or to evaluate (0.0), k1, k2, q_d (NV each), then the samples written so
#: far, the failure time and state (2 NV). The samples at ``t_out`` go to the rows
#: of ``Q`` and ``V``. Returns 0 (at t1), 1 (state out of bound), 2 (step size too
#: small) or 3 (``capacity`` steps taken: call again, K0 given).
LOOP = """
struct loop_context { const double *const *prm; const double *gains; };
static void closed_loop_accel(const void *context, const double *x, double *a) {
    const struct loop_context *c = context;
    double v_cmd[NV], tau[NV];
    const double *k1 = c->gains, *k2 = c->gains + NV, *q_ref = c->gains + 2 * NV;
    for (int j = 0; j < NV; ++j) v_cmd[j] = k1[j] * (q_ref[j] - x[j]) - k2[j] * x[NV + j];
    ctrl_rnea(c->prm[0], x, v_cmd, tau);
    plant_fd(c->prm[1], x, tau, a);
}
int closed_loop(const double *const *prm, double *io, const double *t_out, long n_out,
                double *Q, double *V, long capacity, long *counts) {
    double K[7][N2], x1[N2], c[4][N2];
    double *x0 = io, *K0_io = io + N2;
    double *p = io + 2 * N2;
    double t = p[0];
    const double t1 = p[1];
    double h = p[2];
    const double rtol = p[3], atol = p[4], bound = p[5], max_step = p[6];
    const struct loop_context context = {prm, p + 8};
    double *result = p + 8 + 3 * NV;
    long k_out = (long)result[0];
    long n_steps = 0, rejected = 0, evaluations = 0;  /* this call's */
    int status = 0;
    if (p[7] != 0.0) {
        for (int i = 0; i < N2; ++i) K[0][i] = K0_io[i];
    } else {
        for (int i = 0; i < NV; ++i) K[0][i] = x0[NV + i];
        closed_loop_accel(&context, x0, K[0] + NV);
        evaluations += 1;
    }
    const double eps = 1e-12 * (fabs(t1) > 1.0 ? fabs(t1) : 1.0);
    while (t1 - t > eps) {
        if (n_steps == capacity) { status = 3; break; }
        if (t + h > t1 - eps) h = t1 - t;
        const double err = dp_attempt(closed_loop_accel, &context, h, x0, K, x1, rtol, atol);
        evaluations += 6;
        if (err <= 1.0) {
            if (!dp_inside(x1, bound)) {
                result[1] = t + h;
                for (int i = 0; i < N2; ++i) result[2 + i] = x1[i];
                status = 1;
                break;
            }
            /* The dense output of this step at its samples: those before the next
               step's start, every one left for the last step (integrate.py's
               _dense_output: x(t + s h) = x0 + h K^T P [s, s^2, s^3, s^4], s in [0, 1]). */
            const double t_next = t + h;
            const int last = !(t1 - t_next > eps);
            if (k_out < n_out && (last || t_out[k_out] < t_next)) {
                for (int m = 0; m < 4; ++m)
                    for (int i = 0; i < N2; ++i) {
                        double acc = 0.0;
                        for (int j = 0; j < 7; ++j) acc += P[j][m] * K[j][i];
                        c[m][i] = acc * h;
                    }
                while (k_out < n_out && (last || t_out[k_out] < t_next)) {
                    double s = (t_out[k_out] - t) / h;
                    s = s > 0.0 ? s : 0.0;
                    s = s < 1.0 ? s : 1.0;
                    const double s2 = s * s, s3 = s2 * s, s4 = s2 * s2;
                    for (int i = 0; i < N2; ++i) {
                        double x = x0[i] + s * c[0][i] + s2 * c[1][i] + s3 * c[2][i] + s4 * c[3][i];
                        if (i < NV) Q[k_out * NV + i] = x; else V[k_out * NV + i - NV] = x;
                    }
                    k_out += 1;
                }
            }
            t = t + h;
            for (int i = 0; i < N2; ++i) { x0[i] = x1[i]; K[0][i] = K[6][i]; }
            n_steps += 1;
            h = dp_grown(h, err, max_step);
        } else {
            rejected += 1;
            h = dp_shrunk(h, err);
            if (h < eps) {
                result[1] = t;
                status = 2;
                break;
            }
        }
    }
    for (int i = 0; i < N2; ++i) K0_io[i] = K[0][i];
    p[0] = t;
    p[2] = h;
    p[7] = 1.0;
    result[0] = (double)k_out;
    counts[0] += n_steps;
    counts[1] += rejected;
    counts[2] += evaluations;
    return status;
}
"""


class LoopKernel:
    """The compiled closed loop of one controller model on one plant model."""

    def __init__(self, library: ctypes.CDLL, params: tuple, nv: int) -> None:
        self.nv = nv
        # The inertial inputs of the controller's RNEA, the plant's FD and the samples'
        # pass (never empty: each is a valid pointer), and the pair the loop reads.
        self._params = [np.array(list(p) + [0.0]) for p in params]
        self._pair = (ctypes.c_void_p * 2)(*(p.ctypes.data for p in self._params[:2]))
        self._function = library.closed_loop
        self._function.argtypes = (
            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p,
            ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p,
        )  # fmt: skip
        self._function.restype = ctypes.c_int
        self._samples = library.law_samples
        self._samples.argtypes = (
            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p,
            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
        )  # fmt: skip
        self._samples.restype = None

    def law_samples(
        self, Q: Matrix, V: Matrix, k1: Vector, k2: Vector, q_ref: Vector
    ) -> tuple[Matrix, Matrix, Matrix, Matrix]:
        """``(tau, v_cmd, ee, error)`` at the samples (rows of ``Q``, ``V``): the law of
        :func:`~.closed_loop.law_at_samples` for a constant reference, in C."""
        Q, V = np.ascontiguousarray(Q, dtype=float), np.ascontiguousarray(V, dtype=float)
        n = len(Q)
        tau, v_cmd, error = (np.empty((n, self.nv)) for _ in range(3))
        ee = np.empty((n, 3))
        gains = np.concatenate([k1, k2, q_ref])
        self._samples(self._params[2].ctypes.data, Q.ctypes.data, V.ctypes.data, n,
                      gains.ctypes.data, tau.ctypes.data, v_cmd.ctypes.data, ee.ctypes.data,
                      error.ctypes.data)  # fmt: skip
        return tau, v_cmd, ee, error

    def integrate(
        self,
        k1: Vector,
        k2: Vector,
        q_ref: Vector,
        q0: Vector,
        v0: Vector,
        duration: float,
        t_out: Vector,
        settings: IntegratorSettings,
        counters: IntegrationCounters,
        progress=None,
    ) -> tuple[Matrix, Matrix]:
        """``(Q, V)`` at ``t_out`` of the run from ``(q0, v0)`` over ``[0, duration]`` [s]
        (what :func:`~.integrator.integrate_interval` returns as its samples).

        Raises:
            SimulationDiverged: as :func:`~.integrator.integrate_interval`.
        """
        nv, n2 = self.nv, 2 * self.nv
        io = np.zeros(4 * n2 + 8 + 3 * nv + 2 + n2)
        io[:nv], io[nv:n2] = q0, v0
        p = 2 * n2
        h = min(settings.first_step, settings.max_step, duration)
        io[p : p + 8] = (0.0, duration, h, settings.rtol, settings.atol, settings.bound,
                         settings.max_step, 0.0)  # fmt: skip
        io[p + 8 : p + 8 + 3 * nv] = np.concatenate([k1, k2, q_ref])
        result = p + 8 + 3 * nv
        t_out = np.ascontiguousarray(t_out, dtype=float)
        n = len(t_out)
        Q, V = np.empty((n, nv)), np.empty((n, nv))
        capacity = STEPS_PER_CALL if progress is None else STEPS_PER_REPORT
        counts = np.zeros(3, dtype=np.int64)
        pointers = (ctypes.addressof(self._pair), io.ctypes.data, t_out.ctypes.data, n,
                    Q.ctypes.data, V.ctypes.data)  # fmt: skip
        try:
            while True:
                status = self._function(*pointers, capacity, counts.ctypes.data)
                if status == 1:
                    x = io[result + 2 : result + 2 + n2].copy()
                    reason = divergence_reason(x, nv, settings.bound, True)
                    raise SimulationDiverged(float(io[result + 1]), reason)
                if status == 2:
                    reason = f"the step size fell below {1e-12 * max(1.0, duration):.1e} s"
                    raise SimulationDiverged(float(io[result + 1]), reason)
                if status == 0:
                    break
                if progress is not None:
                    progress(float(io[p]))
        finally:
            counters.steps += int(counts[0])
            counters.rejected += int(counts[1])
            counters.evaluations += int(counts[2])
        if counts[0] == 0:  # no step (a run within rounding of zero): the start state
            Q[:], V[:] = io[:nv], io[nv:n2]
        return Q, V


def compiled_run(plant, controller, reference, limits) -> tuple | None:
    """``(kernel, k1, k2, q_d)`` for a run the compiled closed loop computes (the module
    docstring's conditions, with the fast paths on), or ``None``."""
    from twolink_pin.controllers import ConstantReference
    from twolink_pin.controllers.computed_torque import LinearComputedTorque

    from .. import fast_paths
    from ..models.robot_model import RobotModel

    if not (fast_paths.enabled() and isinstance(controller, LinearComputedTorque)):
        return None
    model = controller.model
    if type(model) is not RobotModel or type(reference) is not ConstantReference:
        return None
    if limits is not None or not plant.has_pinocchio_dynamics or not model.is_euclidean:
        return None
    gains = controller.linear_gains(model.nv)
    if gains is None:
        return None
    kernel = loop_kernel(model, plant.model)
    if kernel is None:
        return None
    k1, k2 = (np.asarray(k, dtype=float) for k in gains)
    return kernel, k1, k2, np.asarray(reference.q, dtype=float)


def loop_kernel(model, plant_model) -> LoopKernel | None:
    """The compiled closed loop of a controller's :class:`~twolink_pin.models.RobotModel`
    on the plant's, or ``None`` where it does not apply (a joint that is not revolute or
    prismatic, different joint counts, compiled code off or no C compiler)."""
    from .. import native

    if not native.enabled() or model.nv != plant_model.nv:
        return None
    on_plant = _libraries.get(model)
    if on_plant is None:
        on_plant = _libraries[model] = weakref.WeakKeyDictionary()
    try:
        library, params = on_plant[plant_model]
    except KeyError:
        library, params = None, ()
        if supports(model.model) and supports(plant_model.model):
            ctrl, ctrl_params = structure_and_inputs(model.model)
            plant, plant_params = structure_and_inputs(plant_model.model)
            key = (ctrl, plant, model.ee_frame_id)
            params = (ctrl_params, plant_params, ctrl_params)
            source = _sources.get(key)
            if source is None:
                source = loop_source(model.model, plant_model.model, model.ee_frame_id)[0]
                _sources[key] = source
            library = native.load(source)
        on_plant[plant_model] = library, params
    return None if library is None else LoopKernel(library, params, model.nv)


__all__ = [
    "STEPS_PER_CALL",
    "STEPS_PER_REPORT",
    "LoopKernel",
    "compiled_run",
    "loop_kernel",
    "loop_source",
]
