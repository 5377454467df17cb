"""Lock-step adaptive Dormand-Prince 5(4) for a batch of independent closed loops.

The same method as :mod:`twolink_pin.simulation.integrator` (the tableau of
:mod:`.dormand_prince`, error norm, step-size controller, divergence checks,
dense output), applied to ``B`` variants at once: the states are the columns
of one matrix, every stage is one batched evaluation of the closed-loop
dynamics for all variants still running, and **each variant keeps its own step
size** -- its error norm is its own, accepted and rejected steps are decided
per column, and a variant that reached the end (or diverged) leaves the batch.
A variant therefore takes the steps it would take alone, and the batch
reproduces a loop of single runs to rounding (the stage sums are ordered
differently; at a kink of the law, such as saturation, rounding can tip a
step's acceptance, and the rows then agree to the integrator's tolerance); a
shared error norm would force every variant to the smallest step (measured:
see ``benchmarks/bench_sweep.py``).

Layout: component-major, ``(n, A)`` for ``A`` active variants, so that the
positions ``x[:nv]`` are the contiguous ``(nv, A)`` block Pinocchio's batched
algorithms take. For the one-degree-of-freedom joints of fixed-base arms the
step is taken in tangent coordinates around the step's start, as in the
single-run integrator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import dormand_prince as dp
from .integrator import IntegratorSettings, divergence_reason

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: ``accel(t (A,), q (nq, A), v (nv, A), rows (A,)) -> qdd (nv, A)`` for the
#: variants ``rows`` (indices into the batch) at their own times ``t``.
BatchAccel = Callable[[Vector, Matrix, Matrix, NDArray[np.intp]], Matrix]
#: Column-wise ``q (+) dq``: ``(q (nq, A), dq (nv, A)) -> (nq, A)``.
BatchIntegrate = Callable[[Matrix, Matrix], Matrix]


@dataclass(frozen=True, eq=False)
class BatchSteps:
    """The accepted steps of every variant, sorted by variant, then by time.

    Attributes:
        variant: the variant of each step, shape ``(S,)``, non-decreasing.
        start, size: start time and size of each step [s], shape ``(S,)``.
        config: configuration at each step's start, shape ``(nq, S)``.
        poly: the step's continuous extension as polynomial coefficients,
            ``x(start + s size) = sum_k poly[k] s^k`` for ``s`` in ``[0, 1]``,
            shape ``(5, 2 nv, S)``; ``x = (dq, v)`` around ``config`` (or
            ``(q, v)`` for ordinary joints).
        diverged_at: time of divergence per variant [s], NaN where none.
        reasons: why each variant diverged (``""`` where it did not).
        steps, rejected, evaluations: work per variant, shape ``(B,)``.
    """

    variant: NDArray[np.intp]
    start: Vector
    size: Vector
    config: Matrix
    poly: NDArray[np.float64]
    diverged_at: Vector
    reasons: tuple[str, ...]
    steps: NDArray[np.int64]
    rejected: NDArray[np.int64]
    evaluations: NDArray[np.int64]


def integrate_lockstep(
    accel: BatchAccel,
    q0: Matrix,
    v0: Matrix,
    t1: float,
    settings: IntegratorSettings,
    euclidean: bool,
    integrate: BatchIntegrate,
    shared_step: bool = False,
) -> BatchSteps:
    """Integrate ``B`` closed loops from ``t = 0`` to ``t1`` in lock step.

    Args:
        accel: the batched closed-loop forward dynamics [rad/s^2].
        q0: initial configurations, shape ``(nq, B)``.
        v0: initial velocities, shape ``(nv, B)``.
        t1: final time [s].
        settings: tolerances and divergence bound, as for one run.
        euclidean: ``q (+) dq = q + dq`` (no continuous joints).
        integrate: column-wise ``q (+) dq`` (used when not ``euclidean``).
        shared_step: one step size for the whole batch, from the largest error
            norm of the variants still running (the alternative to per-variant
            steps; the variants then take more steps than alone, and differ
            from their single runs by the integration error).

    Returns:
        The accepted steps; a diverged variant keeps the steps it took before
        and its time and reason, like :class:`~twolink_pin.SimulationDiverged`.
    """
    nv, B = v0.shape
    n2 = 2 * nv
    rtol, atol, bound = settings.rtol, settings.atol, settings.bound
    eps = 1e-12 * max(1.0, abs(t1))
    h_min = eps
    rows = np.arange(B)
    t = np.zeros(B)
    h = np.full(B, min(settings.first_step, settings.max_step, t1))
    q = np.array(q0, dtype=float)
    x0 = np.concatenate([q if euclidean else np.zeros((nv, B)), v0])
    K = np.zeros((8, n2, B))
    K[0, :nv], K[0, nv:] = v0, accel(t, q, v0, rows)
    K[7] = x0
    steps, rejected = np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64)
    evaluations = np.ones(B, dtype=np.int64)
    diverged_at = np.full(B, np.nan)
    reasons = [""] * B
    scaled = np.array([euclidean or k >= nv for k in range(n2)])[:, None]
    kept: list[tuple[NDArray[np.intp], Vector, Vector, Matrix, Matrix, NDArray[np.float64]]] = []
    C = dp.C.tolist()
    while rows.size:
        h = np.where(t + h > t1 - eps, t1 - t, h)
        M = h[None, None, :] * dp.STEP[:, :, None] + dp.START[:, :, None]  # (6, 8, A)
        for i in range(5):
            xi = np.einsum("ka,kda->da", M[i], K)
            K[i + 1, :nv] = vi = xi[nv:]
            qi = xi[:nv] if euclidean else integrate(q, xi[:nv])
            K[i + 1, nv:] = accel(t + C[i + 1] * h, qi, vi, rows)
        x1 = np.einsum("ka,kda->da", M[5], K)
        K[6, :nv] = v1 = x1[nv:]
        q1 = x1[:nv] if euclidean else integrate(q, x1[:nv])
        K[6, nv:] = accel(t + h, q1, v1, rows)
        evaluations[rows] += 6
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            est = np.einsum("k,kda->da", dp.E8, K)
            mag = np.where(scaled, np.maximum(np.abs(x0), np.abs(x1)), 1.0)
            r = est * h / (atol + rtol * mag)
            total = (r * r).sum(axis=0)
            err = np.where(np.isfinite(total), np.sqrt(total / n2), np.inf)
            if shared_step:
                err = np.full_like(err, err.max())
            # The step-size control of dormand_prince.grown_step/shrunk_step, per row.
            scale = dp.SAFETY * err**dp.ERROR_EXPONENT
            factor = np.where(err == 0.0, dp.MAX_FACTOR, np.minimum(dp.MAX_FACTOR, scale))
            shrink = np.where(
                np.isfinite(err), h * np.maximum(dp.MIN_FACTOR, scale), h * dp.MIN_FACTOR
            )
        accept = err <= 1.0
        # NaN fails every comparison, so this also catches a non-finite state.
        blown = accept & ~np.all(np.abs(x1) <= bound, axis=0)
        for a in np.flatnonzero(blown):
            diverged_at[rows[a]] = t[a] + h[a]
            reasons[rows[a]] = divergence_reason(x1[:, a], nv, bound, euclidean)
        good = accept & ~blown
        if good.any():
            kept.append((rows[good], t[good], h[good], q[:, good], x0[:, good], K[:7, :, good]))
            t = np.where(good, t + h, t)
            q = np.where(good, q1, q)
            x0 = np.where(good, x1 if euclidean else np.concatenate([np.zeros_like(v1), v1]), x0)
            K[0] = np.where(good, K[6], K[0])
            K[7] = x0
            steps[rows[good]] += 1
        rejected[rows[~accept]] += 1
        h = np.where(good, np.minimum(h * factor, settings.max_step), np.where(accept, h, shrink))
        collapsed = ~accept & (h < h_min)
        for a in np.flatnonzero(collapsed):
            diverged_at[rows[a]] = t[a]
            reasons[rows[a]] = f"the step size fell below {h_min:.1e} s"
        stay = ~blown & ~collapsed & (t1 - t > eps)
        if not stay.all():
            rows, t, h, q, x0, K = (
                rows[stay],
                t[stay],
                h[stay],
                q[:, stay],
                x0[:, stay],
                K[..., stay],
            )
    return _collect(kept, B, nv, q0.shape[0], diverged_at, reasons, steps, rejected, evaluations)


def _collect(kept, B, nv, nq, diverged_at, reasons, steps, rejected, evaluations) -> BatchSteps:
    """Concatenate the kept steps, sort them by variant, turn stages into polynomials."""
    if kept:
        variant = np.concatenate([k[0] for k in kept])
        start = np.concatenate([k[1] for k in kept])
        size = np.concatenate([k[2] for k in kept])
        config = np.concatenate([k[3] for k in kept], axis=1)
        state = np.concatenate([k[4] for k in kept], axis=1)
        stages = np.concatenate([k[5] for k in kept], axis=2)  # (7, 2 nv, S)
    else:
        variant, start, size = np.zeros(0, dtype=np.intp), np.zeros(0), np.zeros(0)
        config, state, stages = np.zeros((nq, 0)), np.zeros((2 * nv, 0)), np.zeros((7, 2 * nv, 0))
    # Steps of one variant were appended in time order: a stable sort keeps it.
    order = np.argsort(variant, kind="stable")
    # Continuous extension: x(s) = x0 + h sum_i K_i (P[i] . [s, s^2, s^3, s^4]).
    poly = np.empty((5, 2 * nv, variant.size))
    poly[0] = state[:, order]
    poly[1:] = np.einsum("ip,ida->pda", dp.P, stages[:, :, order]) * size[order]
    return BatchSteps(
        variant=variant[order],
        start=start[order],
        size=size[order],
        config=config[:, order],
        poly=poly,
        diverged_at=diverged_at,
        reasons=tuple(reasons),
        steps=steps,
        rejected=rejected,
        evaluations=evaluations,
    )


def sample_steps(
    steps: BatchSteps, variants: NDArray[np.intp], t_out: Vector
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Which steps cover the output times of ``variants`` (each with at least one step).

    Returns ``(index, count)``: the steps of the variants in order (indices into
    ``steps``) and how many consecutive samples each covers, so that
    ``np.repeat(index, count)`` is the step of every sample, variant-major:
    the last step of the variant that starts at or before the sample, as in the
    single-run dense output.
    """
    first = np.searchsorted(steps.variant, variants, side="left")
    last = np.searchsorted(steps.variant, variants, side="right")
    n = len(t_out)
    index = np.concatenate([np.arange(a, b) for a, b in zip(first.tolist(), last.tolist())])
    # First sample of each step: the first output time at or after its start.
    lo = np.searchsorted(t_out, steps.start[index], side="left")
    heads = np.cumsum(np.concatenate([[0], last - first]))[:-1]
    lo[heads] = 0
    nxt = np.append(lo[1:], n)
    nxt[heads[1:] - 1] = n  # the last step of a variant runs to the last sample
    return index, nxt - lo


def dense_output(
    steps: BatchSteps, index: NDArray[np.intp], count: NDArray[np.intp], t: Vector
) -> Matrix:
    """``x = (dq, v)`` (or ``(q, v)``) at times ``t``, columns of shape ``(2 nv, n)``.

    ``index, count`` from :func:`sample_steps`; ``t`` the matching sample times.
    """
    s = (t - np.repeat(steps.start[index], count)) / np.repeat(steps.size[index], count)
    np.clip(s, 0.0, 1.0, out=s)
    poly = steps.poly[:, :, index]
    x = np.repeat(poly[4], count, axis=1)
    x *= s
    for k in (3, 2, 1):
        x += np.repeat(poly[k], count, axis=1)
        x *= s
    x += np.repeat(poly[0], count, axis=1)
    return x
