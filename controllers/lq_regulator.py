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
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidParameterError
from .outer_loop import LinearOuterLoop, _list, check_gains, positive_array, tuning_text

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Double-integrator error dynamics (Eq. 32).
A: Matrix = np.array([[0.0, 1.0], [0.0, 0.0]])
B: Matrix = np.array([[0.0], [1.0]])
#: The paper's state weight (Eq. 33).
PAPER_Q: Matrix = np.diag([1.0, 0.0])
#: Accepted control weights ``R`` [s^4]: ``k1 = R^-1/2`` (Eq. 37) from 1e-8 to 1e8 1/s^2.
R_RANGE: tuple[float, float] = (1e-16, 1e16)


def _weight(R: ArrayLike) -> Vector:
    return positive_array("R", R, "s^4", low=R_RANGE[0], high=R_RANGE[1])


def riccati_solution(R: float, Q: ArrayLike = PAPER_Q) -> Matrix:
    """Stabilizing solution ``P`` of Eq. (35) for one joint (CARE solver).

    The equation is solved in scaled time ``tau = w t`` with ``w = R^(-1/4)``
    and state ``(e, de / w)``, where the control weight becomes 1: then
    ``P = S^-1 P~ S^-1 / w`` with ``S = diag(1, w)`` and ``P~`` the solution for
    ``Q~ = S Q S``, ``R~ = 1``. The same ``P``, but accurate to 1e-15 over the
    whole of :data:`R_RANGE`, where the unscaled solver returns ``P = 0`` at
    ``R = 1e-16``.

    Raises:
        InvalidParameterError: ``R`` not in :data:`R_RANGE`, ``Q`` not a
            symmetric positive semi-definite 2x2 matrix, or ``Q[0, 0] = 0`` (the
            position error is then not penalized and no stabilizing solution exists).
    """
    R = float(_weight(R))
    Q = check_state_weight(Q)
    w = R**-0.25
    S = np.diag([1.0, w])
    S_inv = np.diag([1.0, 1.0 / w])
    import scipy.linalg  # lazy: 150-220 ms of start-up that an MPC or PD run never needs

    try:
        P_scaled = scipy.linalg.solve_continuous_are(A, B, S @ Q @ S, np.array([[1.0]]))
    except (np.linalg.LinAlgError, ValueError) as error:
        raise InvalidParameterError(
            "R, Q", [R, Q.tolist()], f"weights with a stabilizing solution ({error})"
        ) from error
    return S_inv @ P_scaled @ S_inv / w


def closed_form_solution(R: float) -> Matrix:
    """Eq. (36): ``P`` for ``Q = diag(1, 0)``."""
    R = float(_weight(R))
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
        self.R = _weight(R)
        self.Q = check_state_weight(Q)
        self.P = np.array([riccati_solution(r, self.Q) for r in np.atleast_1d(self.R)])
        K = np.array([(B.T @ P)[0] / r for P, r in zip(self.P, np.atleast_1d(self.R))])
        k1, k2 = K[:, 0], K[:, 1]
        if self.R.ndim == 0:
            k1, k2 = k1[0], k2[0]
        names = "R" if np.array_equal(self.Q, PAPER_Q) else "R, Q"
        values = _list(self.R) if names == "R" else [_list(self.R), self.Q.tolist()]
        check_gains(np.asarray(k1), np.asarray(k2), names, values)
        super().__init__(k1, k2)

    @property
    def label(self) -> str:
        """``"LQ (R = 1/150)"`` (with ``Q`` when it is not the paper's ``diag(1, 0)``)."""
        text = "R = " + _weight_text(self.R)
        if not np.array_equal(self.Q, PAPER_Q):
            text += f", Q = {self.Q.tolist()}"
        return f"LQ ({text})"

    @staticmethod
    def closed_form_gains(R: ArrayLike) -> tuple[Vector, Vector]:
        """``(k1, k2) = (R^-1/2, sqrt(2) R^-1/4)``: Eq. (37) with Eq. (36)."""
        R = _weight(R)
        return R**-0.5, np.sqrt(2.0) * R**-0.25

    def describe(self) -> dict:
        return {**super().describe(), "R": _list(self.R), "Q": self.Q.tolist()}


def _weight_text(R: Vector) -> str:
    """``1/150`` for weights that are the inverse of a whole number, else ``%.4g``."""
    values = np.atleast_1d(R)
    if values.size > 1 and np.all(values == values[0]):
        values = values[:1]
    parts = []
    for r in values:
        inverse = 1.0 / r
        if r < 1.0 and abs(inverse - round(inverse)) <= 1e-9 * inverse:
            parts.append(f"1/{round(inverse)}")
        else:
            parts.append(tuning_text(R=r).removeprefix("R = "))
    return parts[0] if len(parts) == 1 else "[" + ", ".join(parts) + "]"
