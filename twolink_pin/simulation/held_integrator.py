"""Zero-order-hold runs: every control period integrated in one loop, with the least work.

Under sampled control the input ``u_k`` (the applied torque) is constant over
period ``k``, ``[t_k, t_{k+1})``, ``t_k = k P``, and the plant integrates the
autonomous ODE ``qdd = FD(q, qd, u_k)`` there. :func:`integrate_held` does
what :func:`~.intervals.integrate_intervals` does with one
:func:`~.integrator.integrate_interval` call a period, with the same method,
step control and arithmetic (so the same numbers), but:

- the law is evaluated once a period (``hold(k, t_k, q, qd) -> u_k``) and
  the stages call the forward dynamics ``FD(q, qd, u_k)`` directly, with no
  closure made per period;
- the stage matrix, the step's coefficients and their row views are made once
  for the run, not once a period, and the coefficients again only when the step
  size changes; stages 2-6 are computed into preallocated rows
  (``m.dot(K, out=row)``, the same product) whose configuration and velocity
  views are made once; the state at a period's end is the next period's start,
  not copied;
- a step is kept for the dense output only in a period that has output
  samples after its start (a sample at a period's start is the state there):
  with outputs at the control rate no step is kept at all;
- the output samples of every period are found in one ``searchsorted``.

The step size carries over from one period to the next, so that when the
tolerance allows, each period is one step spanning it (first stage at the
period's start with the new torque, six more evaluations).

Given the plant's compiled period (:mod:`.held_kernel`), a period with no output
sample after its start (every period, when the outputs are at the control rate,
but the last) is one call of it: the same steps in C, the numbers to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..exceptions import SimulationDiverged
from . import dormand_prince as dp
from .held_kernel import HeldKernel
from .integrator import (
    IntegrationCounters,
    IntegratorSettings,
    _dense_output,
    divergence_reason,
)

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
#: ``(k, t_k, q, qd) -> u_k``: the input held over period ``k`` (evaluated once a period).
Hold = Callable[[int, float, Vector, Vector], Vector]
#: ``(q, qd, u) -> qdd`` [rad/s^2]: the plant's forward dynamics under the held input.
Forward = Callable[[Vector, Vector, Vector], Vector]


def integrate_held(
    hold: Hold,
    forward: Forward,
    integrate: Callable[[Vector, Vector], Vector],
    q0: Vector,
    v0: Vector,
    duration: float,
    period: float,
    t_out: Vector,
    settings: IntegratorSettings,
    counters: IntegrationCounters,
    euclidean: bool,
    integrate_many: Callable[[Matrix, Matrix], Matrix] | None = None,
    progress: Callable[[float], None] | None = None,
    kernel: HeldKernel | None = None,
) -> tuple[Matrix, Matrix]:
    """``(Q, V)`` at ``t_out`` for the input held over each period of ``period`` [s].

    Args:
        hold: the held input of each period, called once a period in order.
        forward: the plant's forward dynamics ``FD(q, qd, u)``.
        integrate: ``(q, dq) -> q (+) dq`` on the configuration manifold.
        q0, v0: initial state [rad, rad/s].
        duration: simulated time [s]; the last period ends there.
        period: control period [s] (``settings.max_step`` at most ``period``).
        t_out: increasing output times in ``[0, duration]``.
        settings: tolerances, as for :func:`~.integrator.integrate_interval`.
        counters: incremented with the integrator's work.
        euclidean: True when ``integrate(q, dq)`` is ``q + dq``.
        integrate_many: row-wise ``integrate`` for the dense output.
        progress: told each period's start time ``t_k`` [s], or ``None``.
        kernel: the plant's compiled period (:mod:`.held_kernel`), which integrates
            every period that has no output sample after its start; ``None``: every
            period in Python.

    Raises:
        SimulationDiverged: as :func:`~.integrator.integrate_interval`.
    """
    nv = v0.shape[0]
    n = len(t_out)
    n_intervals = int(math.ceil(duration / period - 1e-9))
    Q = np.empty((n, q0.shape[0]))
    V = np.empty((n, nv))
    t_out = np.asarray(t_out, dtype=float)
    ends_t = [min((k + 1) * period, duration) for k in range(n_intervals)]
    ends = np.searchsorted(t_out, np.array(ends_t) - 1e-12, side="left").tolist()
    ends[-1] = n
    first_times = t_out.tolist()
    rtol, atol, bound = settings.rtol, settings.atol, settings.bound
    max_step = settings.max_step
    # The buffers of integrate_interval, made once for the run.
    K = np.zeros((8, 2 * nv))
    K_dq = [K[j, :nv] for j in range(8)]
    K_a = [K[j, nv:] for j in range(8)]
    K0, K6, K7 = K[0], K[6], K[7]
    M = dp.START.copy()
    m1, m2, m3, m4, m5, m6 = M
    M_step = M[:, :7]
    A_step = dp.STEP[:, :7]
    c1, c2, c3, c4, c5 = dp.C[1:].tolist()
    n2 = 2 * nv
    scaled = [euclidean or k >= nv for k in range(n2)]
    all_scaled = all(scaled)
    error_row = dp.E8
    # Stages 2-6 are computed into rows of X (``m.dot(K, out=...)``: the same product),
    # their configuration and velocity parts viewed once; x1 is a new array each step
    # (it becomes the next period's start state).
    X = np.empty((5, n2))
    X_rows = list(X)
    X_q = [row[:nv] for row in X_rows]
    X_v = [row[nv:] for row in X_rows]
    x2, x3, x4, x5, x6 = X_rows
    q2, q3, q4, q5, q6 = X_q
    v2, v3, v4, v5, v6 = X_v
    Kd1, Kd2, Kd3, Kd4, Kd5, Kd6 = K_dq[1:7]
    Ka1, Ka2, Ka3, Ka4, Ka5, Ka6 = K_a[1:7]
    zeros_dq = np.zeros(nv)
    evaluations = steps = rejected = 0
    q, v = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    h = settings.first_step
    h_coefficients = math.nan  # the step size M was last made for
    k_out = 0
    # The period's start state (x0 and row 0's and row 7's velocities and state) is
    # written once here; after that, the last accepted step of a period leaves them
    # equal to the next period's start (the first stage's acceleration is new).
    x0 = np.concatenate([q if euclidean else zeros_dq, v])
    K_dq[0][...] = v
    K7[...] = x0
    if kernel is not None:
        kernel.start(rtol, atol, bound, max_step)
    compiled_last = False  # the previous period ran in the kernel: x0 and K are stale
    try:
        for k in range(n_intervals):
            t0 = k * period
            t1 = ends_t[k]
            if progress is not None:
                progress(t0)
            u = hold(k, t0, q, v)
            j = max(ends[k], k_out)
            if k_out < j and first_times[k_out] <= t0 + 1e-12:
                Q[k_out], V[k_out] = q, v
                k_out += 1
            keep = k_out < j
            if kernel is not None and not keep:
                q, v, h = kernel.period(q, v, u, t0, t1, h)
                compiled_last = True
                continue
            if compiled_last:
                x0 = np.concatenate([q, v])
                K_dq[0][...] = v
                K7[...] = x0
                compiled_last = False
            if keep:
                starts: list[float] = []
                sizes: list[float] = []
                configs: list[Vector] = []
                states: list[Vector] = []
                stages: list[Matrix] = []
            # From here to the end of the period: integrate_interval's loop, unchanged.
            h = min(h, max_step, t1 - t0)
            t = float(t0)
            K_a[0][...] = forward(q, v, u)
            evaluations += 1
            eps = 1e-12 * max(1.0, abs(t1))
            h_min = eps
            while t1 - t > eps:
                if t + h > t1 - eps:
                    h = t1 - t
                if h != h_coefficients:  # a step spanning each period: made once
                    np.multiply(A_step, h, out=M_step)
                    h_coefficients = h
                m1.dot(K, out=x2)
                Kd1[...] = v2
                Ka1[...] = forward(q2 if euclidean else integrate(q, q2), v2, u)
                m2.dot(K, out=x3)
                Kd2[...] = v3
                Ka2[...] = forward(q3 if euclidean else integrate(q, q3), v3, u)
                m3.dot(K, out=x4)
                Kd3[...] = v4
                Ka3[...] = forward(q4 if euclidean else integrate(q, q4), v4, u)
                m4.dot(K, out=x5)
                Kd4[...] = v5
                Ka4[...] = forward(q5 if euclidean else integrate(q, q5), v5, u)
                m5.dot(K, out=x6)
                Kd5[...] = v6
                Ka5[...] = forward(q6 if euclidean else integrate(q, q6), v6, u)
                x1 = m6.dot(K)
                Kd6[...] = v1 = x1[nv:]
                q1 = x1[:nv] if euclidean else integrate(q, x1[:nv])
                Ka6[...] = forward(q1, v1, u)
                evaluations += 6
                est, a0, a1 = error_row.dot(K).tolist(), x0.tolist(), x1.tolist()
                total = 0.0
                if all_scaled:
                    for e_k, p_k, r_k in zip(est, a0, a1):
                        r = e_k * h / (atol + rtol * max(abs(p_k), abs(r_k)))
                        total += r * r
                else:
                    for i in range(n2):
                        mag = max(abs(a0[i]), abs(a1[i])) if scaled[i] else 1.0
                        r = est[i] * h / (atol + rtol * mag)
                        total += r * r
                err = math.sqrt(total / n2) if math.isfinite(total) else math.inf
                if err <= 1.0:
                    if not (sum(map(abs, a1)) <= bound or all(abs(y) <= bound for y in a1)):
                        raise SimulationDiverged(t + h, divergence_reason(x1, nv, bound, euclidean))
                    if keep:
                        starts.append(t)
                        sizes.append(h)
                        configs.append(q)
                        states.append(x0)
                        stages.append(K[:7].copy())
                    t, q = t + h, q1
                    if euclidean:
                        x0 = x1
                    else:
                        x0 = np.zeros(n2)
                        x0[nv:] = v1
                    K0[...] = K6
                    K7[...] = x0
                    steps += 1
                    h = dp.grown_step(h, err, max_step)
                else:
                    rejected += 1
                    h = dp.shrunk_step(h, err)
                    if h < h_min:
                        raise SimulationDiverged(t, f"the step size fell below {h_min:.1e} s")
            if keep:
                Q[k_out:j], V[k_out:j] = _dense_output(
                    t_out[k_out:j], starts, sizes, configs, states, stages,
                    q, x0, integrate, euclidean, integrate_many,
                )  # fmt: skip
                k_out = j
            v = x0[nv:]  # q and x0 are arrays of the last step, never written again
    finally:
        if kernel is not None:
            steps, rejected, evaluations = (
                x + int(c) for x, c in zip((steps, rejected, evaluations), kernel.counts)
            )
        counters.steps += steps
        counters.rejected += rejected
        counters.evaluations += evaluations
    return Q, V
