"""The floor of the paper's run: what ``simulate()`` + ``step_metrics()`` compute, compiled.

What :mod:`bench_simulator` compares our default call with, to say how far the
Python path is from what the computation itself costs: the paper's MPC run
(w0 = 3.5 rad/s, zeta = 0.9, g = 10 m/s^2, 5 s, outputs every 1 ms) with

- the same Dormand-Prince 5(4) pair (the project's tableau), the same step
  control (``h <- h min(5, max(0.2, 0.9 err^-1/5))`` on the scaled RMS error,
  rtol = atol = 1e-6, first step 1e-3 s) and first-same-as-last stages;
- the same closed loop at every stage: ``v = k1 (q_d - q) - k2 qd``,
  ``tau = M(q) v + C(q, qd) + G(q)`` (what RNEA computes), then
  ``qdd = M(q)^-1 (tau - C - G)`` (what ABA computes), from the closed form of the
  arm (Guechi et al., Eq. 6, with the Coriolis vector derived from Eq. 2;
  Pinocchio's URDF arm has tip inertias of 1e-9, so the two differ by ~1e-9);
- the same continuous extension at the 5001 samples, the torques and the tip
  position there, and the metrics of :class:`~twolink_pin.StepMetrics`
  (extremes, settling time with interpolation, overshoot, errors, IAE, ISE,
  effort, work by the trapezoidal rule).

Compiled with numba (a test extra, never a dependency of the package); the first
call compiles (cached in ``__pycache__``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from twolink_pin.simulation import dormand_prince as dp

A = np.ascontiguousarray(dp.A)
B = np.ascontiguousarray(dp.B)
C = np.ascontiguousarray(dp.C)
E = np.ascontiguousarray(dp.E)
P = np.ascontiguousarray(dp.P)
MAX_STEPS = 100_000


@njit(cache=True, fastmath=False)
def _dynamics(q0, q1, v0, v1, m1, m2, l1, l2, g):
    """``(M11, M12, M22, h1, h2)``: the inertia matrix and ``C + G`` of Eq. (6)."""
    c2, s2 = math.cos(q1), math.sin(q1)
    s1, s12 = math.sin(q0), math.sin(q0 + q1)
    d2 = m2 * l2 * l2 + m2 * l1 * l2 * c2
    d1 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2 * c2
    d4 = m2 * l2 * l2
    k = m2 * l1 * l2 * s2
    h1 = -k * (2.0 * v0 * v1 + v1 * v1) - (m1 + m2) * g * l1 * s1 - m2 * g * l2 * s12
    h2 = k * v0 * v0 - m2 * g * l2 * s12
    return d1, d2, d4, h1, h2


@njit(cache=True, fastmath=False)
def _closed_loop(x, out, qr0, qr1, k1, k2, par):
    """``out = (qd, qdd)`` of the closed loop at ``x = (q, qd)``: law, RNEA, ABA."""
    m1, m2, l1, l2, g = par[0], par[1], par[2], par[3], par[4]
    q0, q1, v0, v1 = x[0], x[1], x[2], x[3]
    a0 = k1 * (qr0 - q0) - k2 * v0
    a1 = k1 * (qr1 - q1) - k2 * v1
    d1, d2, d4, h1, h2 = _dynamics(q0, q1, v0, v1, m1, m2, l1, l2, g)
    tau0 = d1 * a0 + d2 * a1 + h1
    tau1 = d2 * a0 + d4 * a1 + h2
    det = d1 * d4 - d2 * d2
    r0, r1 = tau0 - h1, tau1 - h2
    out[0], out[1] = v0, v1
    out[2] = (d4 * r0 - d2 * r1) / det
    out[3] = (d1 * r1 - d2 * r0) / det


@njit(cache=True, fastmath=False)
def run_floor(x0, t1, t_out, qr, k1, k2, par, rtol, atol, first_step, band):
    """The run and its metrics: ``(X (N, 4), tau (N, 2), tip (N, 2), metrics (12, 2), n_eval)``."""
    n2 = 4
    K = np.zeros((7, n2))
    starts = np.empty(MAX_STEPS)
    sizes = np.empty(MAX_STEPS)
    states = np.empty((MAX_STEPS, n2))
    stages = np.empty((MAX_STEPS, 7, n2))
    x = x0.copy()
    xs = np.empty(n2)
    x1 = np.empty(n2)
    _closed_loop(x, K[0], qr[0], qr[1], k1, k2, par)
    n_eval = 1
    t, h = 0.0, min(first_step, t1)
    eps = 1e-12 * max(1.0, abs(t1))
    n_steps = 0
    while t1 - t > eps:
        if t + h > t1 - eps:
            h = t1 - t
        for i in range(5):
            for c in range(n2):
                acc = 0.0
                for j in range(i + 1):
                    acc += A[i, j] * K[j, c]
                xs[c] = x[c] + h * acc
            _closed_loop(xs, K[i + 1], qr[0], qr[1], k1, k2, par)
        for c in range(n2):
            acc = 0.0
            for j in range(6):
                acc += B[j] * K[j, c]
            x1[c] = x[c] + h * acc
        _closed_loop(x1, K[6], qr[0], qr[1], k1, k2, par)
        n_eval += 6
        total = 0.0
        for c in range(n2):
            e = 0.0
            for j in range(7):
                e += E[j] * K[j, c]
            r = e * h / (atol + rtol * max(abs(x[c]), abs(x1[c])))
            total += r * r
        err = math.sqrt(total / n2)
        if err <= 1.0:
            starts[n_steps], sizes[n_steps] = t, h
            states[n_steps] = x
            stages[n_steps] = K
            n_steps += 1
            t += h
            x[:] = x1
            K[0] = K[6]
            h = h * (5.0 if err == 0.0 else min(5.0, 0.9 * err**-0.2))
        else:
            h = h * max(0.2, 0.9 * err**-0.2)
    # Dense output: the step that starts at or before each sample.
    n = t_out.shape[0]
    X = np.empty((n, n2))
    j = 0
    w = np.empty(7)
    for k in range(n):
        while j + 1 < n_steps and starts[j + 1] <= t_out[k]:
            j += 1
        s = min(1.0, max(0.0, (t_out[k] - starts[j]) / sizes[j]))
        for i in range(7):
            w[i] = P[i, 0] * s + P[i, 1] * s * s + P[i, 2] * s**3 + P[i, 3] * s**4
        for c in range(n2):
            acc = 0.0
            for i in range(7):
                acc += w[i] * stages[j, i, c]
            X[k, c] = states[j, c] + sizes[j] * acc
    # Torques (the law and RNEA at the samples) and the tip position.
    tau = np.empty((n, 2))
    tip = np.empty((n, 2))
    m1, m2, l1, l2, g = par[0], par[1], par[2], par[3], par[4]
    for k in range(n):
        q0, q1, v0, v1 = X[k, 0], X[k, 1], X[k, 2], X[k, 3]
        a0 = k1 * (qr[0] - q0) - k2 * v0
        a1 = k1 * (qr[1] - q1) - k2 * v1
        d1, d2, d4, h1, h2 = _dynamics(q0, q1, v0, v1, m1, m2, l1, l2, g)
        tau[k, 0] = d1 * a0 + d2 * a1 + h1
        tau[k, 1] = d2 * a0 + d4 * a1 + h2
        tip[k, 0] = l1 * math.sin(q0) + l2 * math.sin(q0 + q1)
        tip[k, 1] = l1 * math.cos(q0) + l2 * math.cos(q0 + q1)
    # Metrics per joint: tau_min, tau_max, settling, overshoot, overshoot %, max |e|,
    # rms e, iae, ise, effort, work (rows 0-10; row 11 unused: no torque limits).
    metrics = np.full((12, 2), np.nan)
    for jt in range(2):
        e0 = qr[jt] - X[0, jt]
        direction = 1.0 if e0 > 0 else (-1.0 if e0 < 0 else 0.0)
        tmin, tmax, past, emax, sq = np.inf, -np.inf, -np.inf, 0.0, 0.0
        iae = ise = effort = work = 0.0
        last = -1
        prev_e = prev_tau = prev_w = 0.0
        for k in range(n):
            e = qr[jt] - X[k, jt]
            ta = tau[k, jt]
            tmin, tmax = min(tmin, ta), max(tmax, ta)
            past = max(past, -direction * e)
            emax = max(emax, abs(e))
            sq += e * e
            if abs(e) > band:
                last = k
            wk = abs(ta * X[k, 2 + jt])
            if k > 0:
                dt = t_out[k] - t_out[k - 1]
                iae += dt * (abs(e) + abs(prev_e)) / 2.0
                ise += dt * (e * e + prev_e * prev_e) / 2.0
                effort += dt * (ta * ta + prev_tau * prev_tau) / 2.0
                work += dt * (wk + prev_w) / 2.0
            prev_e, prev_tau, prev_w = e, ta, wk
        if last == -1:
            settle = t_out[0]
        elif last == n - 1:
            settle = np.nan
        else:
            a, b = abs(qr[jt] - X[last, jt]), abs(qr[jt] - X[last + 1, jt])
            frac = (a - band) / (a - b) if a != b else 0.0
            settle = t_out[last] + frac * (t_out[last + 1] - t_out[last])
        over = 0.0 if direction == 0.0 else max(0.0, past)
        metrics[0, jt], metrics[1, jt], metrics[2, jt], metrics[3, jt] = tmin, tmax, settle, over
        metrics[4, jt] = 100.0 * over / abs(e0) if e0 != 0.0 else np.nan
        metrics[5, jt], metrics[6, jt] = emax, math.sqrt(sq / n)
        metrics[7, jt], metrics[8, jt], metrics[9, jt], metrics[10, jt] = iae, ise, effort, work
    return X, tau, tip, metrics, n_eval


#: Row names of the metrics array, in :class:`~twolink_pin.StepMetrics` order.
METRIC_ROWS = (
    "tau_min", "tau_max", "settling_time", "overshoot", "overshoot_pct_of_step",
    "max_error", "rms_error", "iae", "ise", "effort", "work",
)  # fmt: skip


def paper_floor(q0, q_ref, k1, k2, duration, t_out, g=10.0):
    """The paper's run on the closed-form arm (unit masses and lengths): see :func:`run_floor`."""
    par = np.array([1.0, 1.0, 1.0, 1.0, g])
    x0 = np.concatenate([np.asarray(q0, float), np.zeros(2)])
    return run_floor(
        x0, duration, t_out, np.asarray(q_ref, float), k1, k2, par, 1e-6, 1e-6, 1e-3, 0.05
    )
