"""Polishing a QP solution on its active set, so that it is reproducible to the bit.

ProxQP's dense kernels are vectorized, and how a vector's head and tail are
peeled off depends on where its internal buffers happen to lie in memory (their
address modulo the SIMD width). Two processes given the same QP therefore
return solutions that differ in the last bits (1e-15 rad after 50 ms of the
paper's maneuver): with every allocation of the process aligned to 32 bytes the
differences vanish, with the heap shifted by a few bytes they appear within one
process. The solver's answer is right to its tolerance either way; only its
last bits are not a function of the problem.

:func:`polish_on_active_set` makes them one: from the solver's solution it
reads the active set,

.. math::

    \\mathcal A^+ = \\{ i : z_i > \\epsilon_z,\\ u_i - C_i x \\le \\epsilon_s \\}, \\quad
    \\mathcal A^- = \\{ i : z_i < -\\epsilon_z,\\ C_i x - l_i \\le \\epsilon_s \\},

and solves the equality-constrained QP on it exactly (numpy, whose result is a
function of its inputs): with ``x_f = -H^{-1} g`` and ``A = C_{\\mathcal A}``,
``b`` the active bounds,

.. math::

    (A H^{-1} A^T) z_{\\mathcal A} = A x_f - b, \\qquad
    x = x_f - H^{-1} A^T z_{\\mathcal A} ,

which meets stationarity ``H x + g + C^T z = 0`` and the active bounds to
rounding. The decisions above compare the solver's values with thresholds far
from them (multipliers of active bounds are 1e-2 and more on the MPC's
problems, those of inactive ones 1e-40 and less), so the solver's last bits do
not reach the result. The polished pair is kept only if it is a KKT point to the
solver's tolerance (every bound met within ``eps_abs``, every multiplier of the
right sign); otherwise (a wrong or degenerate active set, dependent active rows)
the solver's own solution is returned, and that step is reproducible only to
the solver's last bits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Multipliers at or below this magnitude are those of inactive bounds (``epsilon_z``).
ACTIVE_MULTIPLIER: float = 1e-9
#: A bound is active only within this distance of ``C_i x``, relative to ``1 + |bound|``
#: (``epsilon_s``).
ACTIVE_SLACK: float = 1e-5


def polish_on_active_set(
    H_inv: Matrix,
    g: Vector,
    C: Matrix,
    lower: Vector,
    upper: Vector,
    x: Vector,
    z: Vector,
    eps_abs: float,
) -> tuple[Vector, Vector] | None:
    """The exact solution ``(x, z)`` of the QP on the active set of ``(x, z)``, or ``None``.

    Args:
        H_inv: inverse of the (constant) Hessian, shape ``(n, n)``.
        g, C, lower, upper: the rest of the problem (finite bounds, at most the solvers'
            infinity in magnitude).
        x, z: the solver's primal solution and multipliers (``z > 0``: upper bound active).
        eps_abs: the solver's absolute tolerance: the polished point must meet every
            bound within it and have no multiplier of the wrong sign beyond it.

    Returns:
        ``(x, z)`` polished, ``z`` zero off the active set; ``None`` when the polished
        point is not a KKT point to ``eps_abs`` (then keep the solver's).
    """
    x_free = -(H_inv @ g)
    z_out = np.zeros(z.shape)
    candidates = np.flatnonzero(np.abs(z) > ACTIVE_MULTIPLIER)
    if candidates.size == 0:
        x_out = x_free
    else:
        zc, Cc = z[candidates], C[candidates]
        Cx = Cc @ x
        up, lo = upper[candidates], lower[candidates]
        at_upper = (zc > 0.0) & (up - Cx <= ACTIVE_SLACK * (1.0 + np.abs(up)))
        at_lower = (zc < 0.0) & (Cx - lo <= ACTIVE_SLACK * (1.0 + np.abs(lo)))
        keep = at_upper | at_lower
        active = candidates[keep]
        if active.size == 0:
            x_out = x_free
        else:
            A = Cc[keep]
            b = np.where(at_upper[keep], up[keep], lo[keep])
            Y = A @ H_inv
            try:
                z_active = np.linalg.solve(Y @ A.T, A @ x_free - b)
            except np.linalg.LinAlgError:
                return None
            x_out = x_free - Y.T @ z_active
            z_out[active] = z_active
            sign = np.where(at_upper[keep], 1.0, -1.0)
            if (sign * z_active).min() < -eps_abs:
                return None
    if not np.isfinite(x_out).all():
        return None
    Cx = C @ x_out
    if (Cx - upper).max() > eps_abs or (lower - Cx).max() > eps_abs:
        return None
    return x_out, z_out


__all__ = ["ACTIVE_MULTIPLIER", "ACTIVE_SLACK", "polish_on_active_set"]
