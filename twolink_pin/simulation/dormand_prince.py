"""The Dormand-Prince 5(4) pair: the one tableau of both integrators.

:mod:`.integrator` (one run) and :mod:`.batch_integrator` (a lock-step batch)
take their stages, weights, error estimate and continuous extension from here,
so the two apply the same method to the same numbers.

For ``K`` the seven stage derivatives of a step of size ``h`` from ``x0`` (the
seventh at the step's end, first-same-as-last):

- stage ``i`` (``i = 2..6``) at ``t + C[i-1] h``: ``x_i = x0 + h sum_j A[i, j] K_j``;
- 5th-order solution ``x1 = x0 + h sum_j B_j K_j``;
- error estimate ``h sum_j E_j K_j`` (5th- minus 4th-order weights);
- continuous extension (4th order) ``x(t + s h) = x0 + h K^T P [s, s^2, s^3, s^4]``.

With the stages and the start stacked as ``[K_1 .. K_7; x0]`` (8 rows), every
stage value and the solution are one product with ``h STEP + START`` (rows 0-4:
``x_2 .. x_6``, row 5: ``x1``) and the error estimate with ``E8``.

References:
    J. R. Dormand, P. J. Prince, "A family of embedded Runge-Kutta formulae",
    J. Comp. Appl. Math. 6 (1980); L. F. Shampine, "Some practical Runge-Kutta
    formulas", Math. Comp. 46 (1986) for the dense output.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Matrix = NDArray[np.float64]

#: Stage times as fractions of the step (stages 1-6; the 7th is at ``s = 1``).
C: NDArray[np.float64] = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A_ROWS = (
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
)
#: Coefficients of stages 2-6, rows padded with zeros to the 7 stages, shape ``(5, 7)``.
A: Matrix = np.zeros((5, 7))
for _i, _row in enumerate(_A_ROWS):
    A[_i, : len(_row)] = _row
#: Weights of the 5th-order solution (stages 1-6; the 7th has weight 0).
B: NDArray[np.float64] = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
#: 5th- minus 4th-order weights over the 7 stages (first-same-as-last).
E: NDArray[np.float64] = np.array(
    [71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40]
)
#: ``h STEP + START`` over ``[K (7 stages); x0]``: rows 0-4 give ``x_2 .. x_6``, row 5 ``x1``.
STEP: Matrix = np.zeros((6, 8))
STEP[:5, :7] = A
STEP[5, :6] = B
START: Matrix = np.zeros((6, 8))
START[:, 7] = 1.0
#: :data:`E` over the 8 rows ``[K; x0]`` (the error estimate ignores ``x0``).
E8: NDArray[np.float64] = np.append(E, 0.0)
#: Continuous extension: ``x(t + s h) = x0 + h K^T P [s, s^2, s^3, s^4]``, shape ``(7, 4)``.
P: Matrix = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)
for _array in (C, A, B, E, STEP, START, E8, P):
    _array.flags.writeable = False  # shared by every integrator: never written

__all__ = ["A", "B", "C", "E", "E8", "P", "START", "STEP"]


# Step-size control (Hairer, Norsett and Wanner, Solving ODE I, II.4): after a step of
# scaled error norm ``err`` (<= 1: accepted), the next step is
# ``h * clip(SAFETY * err**ERROR_EXPONENT, MIN_FACTOR, MAX_FACTOR)``, the exponent
# -1/5 for the 4th-order error estimate; a non-finite error shrinks by MIN_FACTOR.
# The single, sampled and lock-step integrators all use these numbers.
SAFETY: float = 0.9
ERROR_EXPONENT: float = -0.2
MAX_FACTOR: float = 5.0
MIN_FACTOR: float = 0.2


def grown_step(h: float, err: float, max_step: float) -> float:
    """The step after an accepted one of error ``err`` (<= 1) [s], at most ``max_step``."""
    factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err**ERROR_EXPONENT)
    return min(h * factor, max_step)


def shrunk_step(h: float, err: float) -> float:
    """The retried step after a rejected one of error ``err`` (> 1, or not finite) [s]."""
    if not math.isfinite(err):
        return h * MIN_FACTOR
    return h * max(MIN_FACTOR, SAFETY * err**ERROR_EXPONENT)
