"""The LQ optimal outer loop of Guechi et al., Section 4.

Per joint the error ``z = (e, de)`` obeys ``z' = A z + B v*`` with
``A = [[0, 1], [0, 0]]``, ``B = [0, 1]^T`` and ``v* = -v`` (Eqs. 29-32). The
control minimizing ``J = int z^T Q z + R v*^2 dt`` (Eq. 33) is
``v* = -R^-1 B^T P z`` with ``P`` the stabilizing solution of the
continuous-time algebraic Riccati equation (Eq. 35)

    P A + A^T P - P B R^-1 B^T P + Q = 0 ,

so ``v = k1 e + k2 de`` with ``[k1, k2] = R^-1 B^T P`` (Eq. 37).

For the paper's ``Q = diag(1, 0)`` the solution is Eq. (36),
``P = [[sqrt(2) R^(1/4), sqrt(R)], [sqrt(R), sqrt(2 R sqrt(R))]]``, hence
``k1 = R^(-1/2)`` and ``k2 = sqrt(2) R^(-1/4)``: a damping of ``sqrt(2)/2``
whatever ``R``. Any other positive semi-definite ``Q`` goes through
``scipy.linalg.solve_continuous_are``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidParameterError
from .outer_loop import LinearOuterLoop, _list, positive_array

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Double-integrator error dynamics (Eq. 32).
A: Matrix = np.array([[0.0, 1.0], [0.0, 0.0]])
B: Matrix = np.array([[0.0], [1.0]])
#: The paper's state weight (Eq. 33).
PAPER_Q: Matrix = np.diag([1.0, 0.0])


def riccati_solution(R: float, Q: ArrayLike = PAPER_Q) -> Matrix:
    """Stabilizing solution ``P`` of Eq. (35) for one joint (CARE solver).

    Raises:
        InvalidParameterError: ``R`` not > 0, ``Q`` not a symmetric positive
            semi-definite 2x2 matrix, or ``Q[0, 0] = 0`` (the position error is
            then not penalized and no stabilizing solution exists).
    """
    R = float(positive_array("R", R, "s^4"))
    Q = check_state_weight(Q)
    try:
        P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[R]]))
    except (np.linalg.LinAlgError, ValueError) as error:
        raise InvalidParameterError(
            "Q", Q.tolist(), f"a weight with a stabilizing solution ({error})"
        ) from error
    return P


def closed_form_solution(R: float) -> Matrix:
    """Eq. (36): ``P`` for ``Q = diag(1, 0)``."""
    R = float(positive_array("R", R, "s^4"))
    return np.array(
        [
            [np.sqrt(2.0) * R**0.25, np.sqrt(R)],
            [np.sqrt(R), np.sqrt(2.0 * R * np.sqrt(R))],
        ]
    )


def check_state_weight(Q: ArrayLike) -> Matrix:
    """``Q`` as a 2x2 symmetric positive semi-definite matrix with ``Q[0, 0] > 0``."""
    try:
        Q = np.asarray(Q, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidParameterError("Q", Q, "a 2x2 matrix of numbers") from error
    if Q.shape != (2, 2) or not np.all(np.isfinite(Q)):
        raise InvalidParameterError("Q", Q.tolist(), "a 2x2 matrix of finite numbers")
    if not np.allclose(Q, Q.T, rtol=0, atol=1e-12 * max(1.0, np.abs(Q).max())):
        raise InvalidParameterError("Q", Q.tolist(), "a symmetric matrix")
    if np.linalg.eigvalsh(Q).min() < -1e-12 * max(1.0, np.abs(Q).max()):
        raise InvalidParameterError("Q", Q.tolist(), "a positive semi-definite matrix")
    if Q[0, 0] <= 0.0:
        raise InvalidParameterError(
            "Q", Q.tolist(), "Q[0][0] > 0: the position error must be weighted"
        )
    return Q


class LQRegulator(LinearOuterLoop):
    """LQ optimal outer loop ``v = k1 e + k2 de`` with ``[k1, k2] = R^-1 B^T P`` (Eq. 37).

    Args:
        R: control weight [s^4] (the cost ``z^T Q z + R v*^2`` adds rad^2 to
            ``R`` (rad/s^2)^2), a scalar or one value per joint (> 0).
        Q: state weight, a 2x2 positive semi-definite matrix with ``Q[0,0] > 0``
            shared by all joints (default: the paper's ``diag(1, 0)``).

    Attributes:
        P: Riccati solutions, shape ``(n, 2, 2)`` (``n = 1`` for a scalar ``R``).
    """

    def __init__(self, R: ArrayLike, Q: ArrayLike = PAPER_Q) -> None:
        self.R = positive_array("R", R, "s^4")
        self.Q = check_state_weight(Q)
        self.P = np.array([riccati_solution(r, self.Q) for r in np.atleast_1d(self.R)])
        K = np.array([(B.T @ P)[0] / r for P, r in zip(self.P, np.atleast_1d(self.R))])
        k1, k2 = K[:, 0], K[:, 1]
        if self.R.ndim == 0:
            k1, k2 = k1[0], k2[0]
        super().__init__(k1, k2)

    @staticmethod
    def closed_form_gains(R: ArrayLike) -> tuple[Vector, Vector]:
        """``(k1, k2) = (R^-1/2, sqrt(2) R^-1/4)``: Eq. (37) with Eq. (36)."""
        R = positive_array("R", R, "s^4")
        return R**-0.5, np.sqrt(2.0) * R**-0.25

    def describe(self) -> dict:
        return {**super().describe(), "R": _list(self.R), "Q": self.Q.tolist()}
