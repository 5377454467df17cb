"""Adaptive Dormand-Prince 5(4) integration of second-order robot dynamics.

The state is ``(q, v)`` with ``q`` on the configuration manifold. Each step is
taken in local tangent coordinates around the step's start ``q_n``:
``x = (dq, v)``, ``q = q_n (+) dq``, ``dq' = v``, ``v' = a(t, q, v)``. For the
one-degree-of-freedom joints of fixed-base arms (revolute, prismatic,
continuous) the map ``dq -> q_n (+) dq`` is a translation of the joint angles,
so this is exactly the ODE; for ordinary joints it is plain RK on ``(q, v)``.

The method is the Dormand-Prince pair of :mod:`.dormand_prince` (5th-order
solution, 4th-order error estimate, first-same-as-last), with its 4th-order
continuous extension for output between steps. Step sizes follow the usual controller
``h <- h min(5, max(0.2, 0.9 err^-1/5))`` on the RMS of the error scaled by
``atol + rtol |x|``.

References:
    J. R. Dormand, P. J. Prince, "A family of embedded Runge-Kutta formulae",
    J. Comp. Appl. Math. 6 (1980); L. F. Shampine, "Some practical Runge-Kutta
    formulas", Math. Comp. 46 (1986) for the dense output.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..exceptions import SimulationDiverged
from . import dormand_prince as dp

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

Accel = Callable[[float, Vector, Vector], Vector]
Integrate = Callable[[Vector, Vector], Vector]


@dataclass(frozen=True)
class IntegratorSettings:
    """Tolerances and limits of the adaptive integrator.

    Attributes:
        rtol: relative tolerance on ``(dq, v)`` per step.
        atol: absolute tolerance [rad, rad/s].
        max_step: largest step [s].
        first_step: first trial step [s].
        bound: the state is declared divergent when ``|v|`` [rad/s] or
            ``|q|`` [rad] (for continuous joints: the change of ``q`` in one
            step) exceeds it.
    """

    rtol: float = 1e-6
    atol: float = 1e-6
    max_step: float = np.inf
    first_step: float = 1e-3
    bound: float = 1e4


@dataclass
class IntegrationCounters:
    """Work done by the integrator (for benchmarks and tests)."""

    steps: int = 0
    rejected: int = 0
    evaluations: int = 0


def integrate_interval(
    accel: Accel,
    integrate: Integrate,
    t0: float,
    q0: Vector,
    v0: Vector,
    t1: float,
    t_out: Vector,
    settings: IntegratorSettings,
    counters: IntegrationCounters | None = None,
    h: float | None = None,
    euclidean: bool = False,
    integrate_many: Callable[[Matrix, Matrix], Matrix] | None = None,
) -> tuple[Vector, Vector, Matrix, Matrix, float]:
    """Integrate from ``t0`` to ``t1`` and sample the solution at ``t_out``.

    Args:
        accel: ``a(t, q, v)`` [rad/s^2], the closed-loop forward dynamics. Its
            ``q`` and ``v`` may be views of the integrator's stage buffer, rewritten
            at the next stage: ``accel`` reads them and keeps no reference to them.
        integrate: ``(q, dq) -> q (+) dq`` on the configuration manifold.
        t0, q0, v0: initial time [s] and state.
        t1: final time [s] (> t0).
        t_out: increasing output times in ``[t0, t1]``.
        settings: tolerances.
        counters: incremented with the work done, if given.
        h: first trial step (default ``settings.first_step``).
        euclidean: True when ``integrate(q, dq)`` is ``q + dq`` (samples are
            then converted in one vector operation).
        integrate_many: row-wise ``integrate`` for many samples at once; by
            default ``integrate`` is called once per output sample.

    Returns:
        ``(q1, v1, Q, V, h_next)``: the state at ``t1``, the samples at
        ``t_out`` (rows) and the step size to try next.

    Raises:
        SimulationDiverged: the state became non-finite or exceeded the bound,
            or the step size collapsed.
    """
    nv = v0.shape[0]
    rtol, atol, bound = settings.rtol, settings.atol, settings.bound
    max_step = settings.max_step
    h = settings.first_step if h is None else h
    h = min(h, max_step, t1 - t0)
    counters = counters if counters is not None else IntegrationCounters()
    t, q, v = float(t0), np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    # Accepted steps, kept for the dense output evaluated once at the end.
    starts: list[float] = []
    sizes: list[float] = []
    configs: list[Vector] = []
    states: list[Vector] = []
    stages: list[Matrix] = []
    # K holds the 7 stage derivatives (v, a) and, in row 7, the step's start x0,
    # so that every stage value is one product: x_i = [h a_i1 .. h a_ii, 1] @ K.
    # Stage values x_2..x_6 are written into the rows of X (``ndarray.dot`` with its
    # output given; the method, not np.dot, which adds a Python dispatch frame), the
    # law reads them through row views made once, and the stages' rows of K are
    # written through views made once: a numpy call on a 4-vector costs about as much
    # as a Pinocchio call, so a stage is four (product, copy of v, law, copy of a).
    # The states handed to ``accel`` are these views, rewritten at the next stage.
    K = np.zeros((8, 2 * nv))
    K_dq = [K[j, :nv] for j in range(8)]
    K_a = [K[j, nv:] for j in range(8)]
    K0, K6, K7 = K[0], K[6], K[7]
    X = np.zeros((5, 2 * nv))
    X_rows = list(X)
    X_q = [X[j, :nv] for j in range(5)]
    X_v = [X[j, nv:] for j in range(5)]
    # The step's coefficients h STEP + START, written in place: rows 0-4 give
    # the stage values x_2..x_6, row 5 the 5th-order solution x1.
    M = dp.START.copy()
    m1, m2, m3, m4, m5, m6 = M
    M_step = M[:, :7]
    A_step = dp.STEP[:, :7]
    # Ordinary joints: x = (q, v). Manifold: x = (dq, v) around the step's start q.
    x0 = np.concatenate([q if euclidean else np.zeros(nv), v])
    K_dq[0][...] = v
    K_a[0][...] = accel(t, q, v)
    K7[...] = x0
    counters.evaluations += 1
    evaluations = steps = rejected = 0
    eps = 1e-12 * max(1.0, abs(t1))
    h_min = eps
    c1, c2, c3, c4, c5 = dp.C[1:].tolist()
    n2 = 2 * nv
    # Error scale per component: positions on a manifold are scaled by 1 rad.
    scaled = [euclidean or k >= nv for k in range(n2)]
    all_scaled = all(scaled)
    error_row = dp.E8
    multiply, sqrt, isfinite = np.multiply, math.sqrt, math.isfinite
    grown, shrunk = dp.grown_step, dp.shrunk_step
    x2, x3, x4, x5, x6 = X_rows
    q2, q3, q4, q5, q6 = X_q
    v2, v3, v4, v5, v6 = X_v
    kv1, kv2, kv3, kv4, kv5, kv6 = K_dq[1:7]  # rows of K: the stages' v and a
    ka1, ka2, ka3, ka4, ka5, ka6 = K_a[1:7]
    a0 = x0.tolist()  # the step's start in plain floats (the last accepted x1's list)
    try:
        while t1 - t > eps:
            if t + h > t1 - eps:
                h = t1 - t
            multiply(A_step, h, M_step)
            m1.dot(K, x2)
            kv1[...] = v2
            ka1[...] = accel(t + c1 * h, q2 if euclidean else integrate(q, q2), v2)
            m2.dot(K, x3)
            kv2[...] = v3
            ka2[...] = accel(t + c2 * h, q3 if euclidean else integrate(q, q3), v3)
            m3.dot(K, x4)
            kv3[...] = v4
            ka3[...] = accel(t + c3 * h, q4 if euclidean else integrate(q, q4), v4)
            m4.dot(K, x5)
            kv4[...] = v5
            ka4[...] = accel(t + c4 * h, q5 if euclidean else integrate(q, q5), v5)
            m5.dot(K, x6)
            kv5[...] = v6
            ka5[...] = accel(t + c5 * h, q6 if euclidean else integrate(q, q6), v6)
            x1 = m6.dot(K)
            kv6[...] = v1 = x1[nv:]
            q1 = x1[:nv] if euclidean else integrate(q, x1[:nv])
            ka6[...] = accel(t + h, q1, v1)
            evaluations += 6
            # Scaled RMS of the error estimate, in plain floats (n2 is small).
            est, a1 = error_row.dot(K).tolist(), x1.tolist()
            total = 0.0
            if all_scaled:
                for e_k, p_k, r_k in zip(est, a0, a1):
                    r = e_k * h / (atol + rtol * max(abs(p_k), abs(r_k)))
                    total += r * r
            else:
                for k in range(n2):
                    mag = max(abs(a0[k]), abs(a1[k])) if scaled[k] else 1.0
                    r = est[k] * h / (atol + rtol * mag)
                    total += r * r
            err = sqrt(total / n2) if isfinite(total) else math.inf
            if err <= 1.0:
                # NaN fails every comparison, so this also catches a non-finite state.
                # A rounded sum of magnitudes is at least each of them: when it is
                # within the bound, every component is (the cheap test of most steps).
                if not (sum(map(abs, a1)) <= bound or all(abs(x) <= bound for x in a1)):
                    raise SimulationDiverged(t + h, divergence_reason(x1, nv, bound, euclidean))
                starts.append(t)
                sizes.append(h)
                configs.append(q)
                states.append(x0)
                stages.append(K[:7].copy())
                t, q = t + h, q1
                if euclidean:
                    x0, a0 = x1, a1
                else:
                    x0 = np.zeros(n2)
                    x0[nv:] = v1
                    a0 = x0.tolist()
                K0[...] = K6
                K7[...] = x0
                steps += 1
                h = grown(h, err, max_step)
            else:
                rejected += 1
                h = shrunk(h, err)
                if h < h_min:
                    raise SimulationDiverged(t, f"the step size fell below {h_min:.1e} s")
    finally:
        counters.steps += steps
        counters.rejected += rejected
        counters.evaluations += evaluations
    Q, V = _dense_output(
        np.asarray(t_out, dtype=float), starts, sizes, configs, states, stages,
        q, x0, integrate, euclidean, integrate_many,
    )  # fmt: skip
    return np.array(q, dtype=float), x0[nv:].copy(), Q, V, h


def _dense_output(
    t_out: Vector,
    starts: list[float],
    sizes: list[float],
    configs: list[Vector],
    states: list[Vector],
    stages: list[Matrix],
    q_end: Vector,
    x_end: Vector,
    integrate: Integrate,
    euclidean: bool,
    integrate_many: Callable[[Matrix, Matrix], Matrix] | None = None,
) -> tuple[Matrix, Matrix]:
    """Evaluate the continuous extension of the accepted steps at ``t_out``.

    ``t_out`` is increasing, so the samples of each step are one slice: the
    powers of ``s`` are computed for all samples at once, every step's
    polynomial coefficients ``[x_j; h_j P^T K_j]`` in one product, and each
    step's slice is one product with its coefficients.
    """
    nv = x_end.shape[0] // 2
    n = len(t_out)
    if not starts or n == 0:
        return np.tile(q_end, (n, 1)), np.tile(x_end[nv:], (n, 1))
    T = np.asarray(starts)
    H = np.asarray(sizes)
    # Sample k belongs to the last step that starts at or before it (the first
    # step for earlier samples): the steps' samples are the slices between cuts.
    cuts = np.zeros(len(T) + 1, dtype=np.intp)
    cuts[1:-1] = np.searchsorted(t_out, T[1:], side="left")
    cuts[-1] = n
    idx = np.repeat(np.arange(len(T)), np.diff(cuts))
    # Rows [1, s, s^2, s^3, s^4] (products, not pow: a pow call per sample costs more
    # than the rest of the extension), s = (t - t_j) / h_j clipped to [0, 1] in place
    # (maximum, minimum: np.clip for floats, without its Python wrapper).
    powers = np.empty((5, n))
    one, s, s2, s3, s4 = powers
    one[...] = 1.0
    np.subtract(t_out, T[idx], s)
    np.divide(s, H[idx], s)
    np.minimum(np.maximum(s, 0.0, out=s), 1.0, out=s)
    np.multiply(s, s, s2)
    np.multiply(s2, s, s3)
    np.multiply(s2, s2, s4)
    # Step j's extension as a polynomial in s: x = [1, s, .., s^4] @ [x_j; h_j P^T K_j].
    coefficients = np.empty((len(T), 5, x_end.shape[0]))
    coefficients[:, 0] = states
    np.multiply(np.matmul(dp.P.T, np.asarray(stages)), H[:, None, None], out=coefficients[:, 1:])
    rows = powers.T
    xs = np.empty((n, x_end.shape[0]))
    bounds = cuts.tolist()
    for j, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        if b > a:
            rows[a:b].dot(coefficients[j], xs[a:b])
    if euclidean:
        Q = xs[:, :nv].copy()
    else:
        Qs = np.asarray(configs)[idx]
        if integrate_many is not None:
            Q = integrate_many(Qs, xs[:, :nv])
        else:
            Q = np.array([integrate(qs, dq) for qs, dq in zip(Qs, xs[:, :nv])])
    return Q, xs[:, nv:].copy()


def divergence_reason(x: Vector, nv: int, bound: float, euclidean: bool) -> str:
    """Why the state ``x = (dq or q, v)`` left the bound, in :class:`SimulationDiverged`'s words."""
    if not np.all(np.isfinite(x)):
        return "the state is not finite"
    dq, v = np.abs(x[:nv]), np.abs(x[nv:])
    if v.max() > bound:
        return f"joint {int(v.argmax()) + 1} velocity {v.max():.3g} rad/s exceeds {bound:g}"
    what = "angle" if euclidean else "change in one step"
    return f"joint {int(dq.argmax()) + 1} {what} {dq.max():.3g} rad exceeds {bound:g}"
