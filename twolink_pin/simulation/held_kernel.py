"""One control period of a zero-order-hold run in compiled C: the integrator and the dynamics.

Under sampled control the torque ``u_k`` is constant over period ``k`` and the
plant integrates ``qdd = FD(q, qd, u_k)`` there (:mod:`.held_integrator`). A
period is then a pure function of ``(q, qd, u_k)``, the step size carried over
and the tolerances, and :class:`HeldKernel` computes it in C: the same
Dormand-Prince 5(4) steps as :func:`~.held_integrator.integrate_held` (stages
from :mod:`.dormand_prince`, the same error norm, step control and divergence
tests), with the forward dynamics of
:func:`~twolink_pin.models.forward_dynamics_c.forward_dynamics_c` instead of
``pin.aba``. The law stays in Python, evaluated once a period.

The numbers are the Python path's to rounding (another factorisation of the
same ``M``, sums in another order); ``tests/test_held_kernel.py`` compares the
two on whole runs at the integrator's tolerance. It is a fast path
(:mod:`twolink_pin.fast_paths`), taken for a rigid plant or one with the
Karnopp friction law (:mod:`.friction_kernel`) whose joints are revolute or
prismatic, where a C compiler is found (:mod:`twolink_pin.native`); otherwise
the Python path runs.

:func:`held_kernel` builds the C source of a model once (its forward dynamics
traced, the tableau written out) and keeps its library for that
:class:`~twolink_pin.models.RobotModel`; each run gets a kernel with buffers of its own.
"""

from __future__ import annotations

import ctypes
import weakref

import numpy as np

from ..exceptions import SimulationDiverged
from ..models.forward_dynamics_c import forward_dynamics_c, structure_and_inputs, supports
from . import dormand_prince as dp
from .integrator import divergence_reason

#: RobotModel -> (its library or None, its inertial inputs)
_libraries: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: RobotModel -> the same, for its plants with Karnopp friction
_friction_libraries: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: (friction or not, a model's structure) -> its period's source (models that differ
#: only in their masses share it: traced once, not once per payload)
_sources: dict[tuple, str] = {}


def _c_array(name: str, values) -> str:
    return f"static const double {name}[{len(values)}] = {{{', '.join(map(repr, values))}}};"


def tableau_c() -> str:
    """The Dormand-Prince 5(4) tableau (:mod:`.dormand_prince`) and step control in C:
    ``A1`` .. ``A5`` (stage rows, also as ``A_ROWS``), ``B``, ``E``, the continuous
    extension ``P`` and the step factors."""
    a_rows = [_c_array(f"A{s}", [float(x) for x in dp.A[s - 1, :s]]) for s in range(1, 6)]
    return "\n".join([
        *a_rows,
        "static const double *const A_ROWS[5] = {A1, A2, A3, A4, A5};",
        _c_array("B", [float(x) for x in dp.B]),
        _c_array("E", [float(x) for x in dp.E]),
        "static const double P[7][4] = {"
        + ", ".join("{" + ", ".join(repr(float(x)) for x in row) + "}" for row in dp.P)
        + "};",
        f"#define SAFETY {dp.SAFETY!r}",
        f"#define ERROR_EXPONENT {dp.ERROR_EXPONENT!r}",
        f"#define MAX_FACTOR {dp.MAX_FACTOR!r}",
        f"#define MIN_FACTOR {dp.MIN_FACTOR!r}",
        DP_STEP,
    ])  # fmt: skip


#: One Dormand-Prince attempt and its step control, shared by the compiled period and
#: the compiled continuous loop (the arithmetic of :func:`~.integrator.integrate_interval`).
DP_STEP = """
#define N2 (2 * NV)
typedef void (*dp_rhs)(const void *context, const double *x, double *acceleration);
/* Stages 2-7 of a step of size h from x0 (K[0] given; the rows of K are (qd, qdd)):
   the solution x1 and K[1..6]; returns the scaled RMS error (infinite if not finite). */
static double dp_attempt(dp_rhs f, const void *context, double h, const double *x0,
                         double K[7][N2], double *x1, double rtol, double atol) {
    double xs[N2];
    for (int s = 1; s < 6; ++s) {
        const double *a = A_ROWS[s - 1];
        for (int i = 0; i < N2; ++i) {
            double acc = 0.0;
            for (int j = 0; j < s; ++j) acc += (h * a[j]) * K[j][i];
            xs[i] = acc + x0[i];
        }
        for (int i = 0; i < NV; ++i) K[s][i] = xs[NV + i];
        f(context, xs, K[s] + NV);
    }
    for (int i = 0; i < N2; ++i) {
        double acc = 0.0;
        for (int j = 0; j < 6; ++j) acc += (h * B[j]) * K[j][i];
        x1[i] = acc + x0[i];
    }
    for (int i = 0; i < NV; ++i) K[6][i] = x1[NV + i];
    f(context, x1, K[6] + NV);
    double total = 0.0;
    for (int i = 0; i < N2; ++i) {
        double est = 0.0;
        for (int j = 0; j < 7; ++j) est += E[j] * K[j][i];
        double mag = fabs(x0[i]) > fabs(x1[i]) ? fabs(x0[i]) : fabs(x1[i]);
        double r = est * h / (atol + rtol * mag);
        total += r * r;
    }
    return isfinite(total) ? sqrt(total / N2) : INFINITY;
}
/* The state within the bound (a rounded sum of magnitudes first; NaN fails both). */
static int dp_inside(const double *x, double bound) {
    double sum = 0.0;
    int inside = 1;
    for (int i = 0; i < N2; ++i) {
        sum += fabs(x[i]);
        if (!(fabs(x[i]) <= bound)) inside = 0;
    }
    return sum <= bound || inside;
}
/* The step after an accepted one (dormand_prince.grown_step), after a rejected one
   (dormand_prince.shrunk_step). */
static double dp_grown(double h, double err, double max_step) {
    double factor = err == 0.0 ? MAX_FACTOR : SAFETY * pow(err, ERROR_EXPONENT);
    if (factor > MAX_FACTOR) factor = MAX_FACTOR;
    return h * factor < max_step ? h * factor : max_step;
}
static double dp_shrunk(double h, double err) {
    if (!isfinite(err)) return h * MIN_FACTOR;
    double factor = SAFETY * pow(err, ERROR_EXPONENT);
    return h * (factor > MIN_FACTOR ? factor : MIN_FACTOR);
}
"""


def period_source(model, friction: bool = False) -> tuple[str, list[float]]:
    """The C source of ``int held_period(const double *prm, double *io, long *counts)`` for
    a Pinocchio model, rigid or with the Karnopp friction law (whose coefficients then
    follow the inertial inputs in ``prm``), and the model's inertial inputs."""
    if friction:
        from .friction_kernel import friction_dynamics_source

        dynamics, params = friction_dynamics_source(model)
    else:
        dynamics, params = forward_dynamics_c(model)
    return "\n".join([dynamics, tableau_c(), PERIOD]), params


#: One period (the inner loop of :func:`~.held_integrator.integrate_held`); ``prm``: the
#: plant's inertial inputs.
#: ``io``: ``q``, ``qd``, ``u`` (``NV`` each), ``t0``, ``t1``, ``h`` (in and out), rtol,
#: atol, bound, max_step, then what a failure leaves: its time and state (``2 NV``).
#: ``counts``: steps, rejected steps, evaluations (added to). Returns 0, 1 (the
#: state left the bound) or 2 (the step size fell below its minimum).
PERIOD = """
struct held_context { const double *prm, *u; };
static void held_rhs(const void *context, const double *x, double *acceleration) {
    const struct held_context *c = context;
    fd(c->prm, x, c->u, acceleration);
}
int held_period(const double *prm, double *io, long *counts) {
    double K[7][N2], x0[N2], x1[N2];
    const struct held_context context = {prm, io + 2 * NV};
    const double t0 = io[3 * NV], t1 = io[3 * NV + 1];
    const double rtol = io[3 * NV + 3], atol = io[3 * NV + 4];
    const double bound = io[3 * NV + 5], max_step = io[3 * NV + 6];
    double h = io[3 * NV + 2];
    long steps = 0, rejected = 0, evaluations = 1;
    int status = 0;
    for (int i = 0; i < N2; ++i) x0[i] = io[i];
    if (max_step < h) h = max_step;
    if (t1 - t0 < h) h = t1 - t0;
    double t = t0;
    for (int i = 0; i < NV; ++i) K[0][i] = x0[NV + i];
    held_rhs(&context, x0, K[0] + NV);
    const double eps = 1e-12 * (fabs(t1) > 1.0 ? fabs(t1) : 1.0);
    while (t1 - t > eps) {
        if (t + h > t1 - eps) h = t1 - t;
        const double err = dp_attempt(held_rhs, &context, h, x0, K, x1, rtol, atol);
        evaluations += 6;
        if (err <= 1.0) {
            if (!dp_inside(x1, bound)) {
                io[3 * NV + 7] = t + h;
                for (int i = 0; i < N2; ++i) io[3 * NV + 8 + i] = x1[i];
                status = 1;
                break;
            }
            t = t + h;
            for (int i = 0; i < N2; ++i) { x0[i] = x1[i]; K[0][i] = K[6][i]; }
            steps += 1;
            h = dp_grown(h, err, max_step);
        } else {
            rejected += 1;
            h = dp_shrunk(h, err);
            if (h < eps) {
                io[3 * NV + 7] = t;
                status = 2;
                break;
            }
        }
    }
    for (int i = 0; i < N2; ++i) io[i] = x0[i];
    io[3 * NV + 2] = h;
    counts[0] += steps;
    counts[1] += rejected;
    counts[2] += evaluations;
    return status;
}
"""


class HeldKernel:
    """A model's compiled period (the module docstring), with its own buffers.

    Attributes:
        nv: the number of joints.
    """

    def __init__(self, library: ctypes.CDLL, params: list[float], nv: int) -> None:
        self.nv = nv
        self._function = library.held_period
        self._function.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
        self._function.restype = ctypes.c_int
        self.io = np.zeros(5 * nv + 8)
        self.counts = np.zeros(3, dtype=np.int64)
        self.params = np.array(params + [0.0])  # never empty: a valid pointer
        self._pointers = (self.params.ctypes.data, self.io.ctypes.data, self.counts.ctypes.data)

    def start(self, rtol: float, atol: float, bound: float, max_step: float) -> None:
        """The tolerances of a run; the counts start at zero."""
        nv = self.nv
        self.io[3 * nv + 3 : 3 * nv + 7] = (rtol, atol, bound, max_step)
        self.counts[:] = 0

    def period(self, q, v, u, t0: float, t1: float, h: float):
        """``(q, qd, h)`` at ``t1`` from ``(q, qd)`` at ``t0`` under the torque ``u`` held,
        ``h`` the step size carried in and out [s].

        Raises:
            SimulationDiverged: as :func:`~.held_integrator.integrate_held`.
        """
        nv, io = self.nv, self.io
        io[:nv] = q
        io[nv : 2 * nv] = v
        io[2 * nv : 3 * nv] = u
        io[3 * nv : 3 * nv + 3] = (t0, t1, h)
        status = self._function(*self._pointers)
        if status == 1:
            x = io[3 * nv + 8 :].copy()
            reason = divergence_reason(x, nv, float(io[3 * nv + 5]), True)
            raise SimulationDiverged(float(io[3 * nv + 7]), reason)
        if status == 2:
            h_min = 1e-12 * max(1.0, abs(t1))
            reason = f"the step size fell below {h_min:.1e} s"
            raise SimulationDiverged(float(io[3 * nv + 7]), reason)
        return io[:nv].copy(), io[nv : 2 * nv].copy(), float(io[3 * nv + 2])


def held_kernel(plant) -> HeldKernel | None:
    """The compiled period of ``plant`` (a :class:`~.plant.Plant`): a rigid plant, or one
    with the Karnopp friction law (:mod:`.friction_kernel`); ``None`` where it does not
    apply: a plant subclass, a joint that is not revolute or prismatic, or no working C
    compiler."""
    from .. import native
    from ..models.robot_model import RobotModel
    from .plant import Plant

    if not native.enabled():
        return None
    if plant.has_pinocchio_dynamics:
        friction = None
    elif type(plant) is Plant and type(plant.model) is RobotModel and plant.has_friction:
        friction = plant.friction
    else:
        return None
    robot = plant.model
    cache = _libraries if friction is None else _friction_libraries
    try:
        library, params = cache[robot]
    except KeyError:
        library, params = None, []
        if supports(robot.model):
            structure, params = structure_and_inputs(robot.model)
            key = (friction is not None, structure)
            source = _sources.get(key)
            if source is None:
                source = _sources[key] = period_source(robot.model, friction is not None)[0]
            library = native.load(source)
        cache[robot] = library, params
    if library is None:
        return None
    if friction is not None:
        from .friction_kernel import friction_inputs

        params = params + friction_inputs(friction, robot.nv)
    return HeldKernel(library, params, robot.nv)


__all__ = ["HeldKernel", "held_kernel", "period_source", "tableau_c", "DP_STEP"]
