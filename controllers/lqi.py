"""LQ regulator with integral action: the paper's LQ (Section 4) on the error and its integral.

Per joint the paper's error state ``(e, de)`` (Eqs. 29-32) is augmented with
the integral ``z = int e dt`` [rad s]: ``x = (z, e, de)`` obeys
``x' = A x + B v*`` with

.. math::

    A = \\begin{bmatrix} 0 & 1 & 0 \\\\ 0 & 0 & 1 \\\\ 0 & 0 & 0 \\end{bmatrix}, \\quad
    B = \\begin{bmatrix} 0 \\\\ 0 \\\\ 1 \\end{bmatrix}, \\quad v^* = -v ,

and the cost ``J = int x^T Q_a x + R v*^2 dt`` (Eq. 33 extended) with

.. math::

    Q_a = \\begin{bmatrix} q_i & 0 \\\\ 0 & Q \\end{bmatrix}, \\quad Q = \\mathrm{diag}(1, 0) ,

the paper's ``Q`` block unchanged and ``q_i`` [1/s^2] the weight of the
integral (``q_i z^2`` is rad^2 like ``e^2``). The optimal law is
``v* = -R^-1 B^T P x`` with ``P`` the stabilizing solution of the
continuous-time algebraic Riccati equation (Eq. 35 for the augmented system,
solved by ``scipy.linalg.solve_continuous_are``), so

.. math::

    v = a_d + k_p e + k_i z + k_d \\dot e , \\quad [k_i, k_p, k_d] = R^{-1} B^T P ,

a PID law (:class:`~twolink_pin.controllers.pid.PID`), run with anti-windup by
:class:`~twolink_pin.controllers.integral_computed_torque.IntegralComputedTorque`.

**Default integral weight** ``q_i = R^-1/2``: in the time ``tau = w t``
scaled by the LQ's natural frequency ``w = R^-1/4`` (Eq. 37) the weights are
then ``diag(1, 1, 0)`` whatever ``R``, so the closed-loop poles are ``w``
times those of ``R = 1``: ``-0.826`` and ``-0.659 +- 0.881 j`` (for
``R = 1/150``: ``-2.89`` and ``-2.31 +- 3.08 j`` rad/s). In general ``k_i =
sqrt(q_i / R)``.

**Zero integral weight.** With ``q_i = 0`` the integral is not weighted and
its mode (eigenvalue 0 of ``A``) is not detectable: the CARE has no
stabilizing solution. The gains tend, as ``q_i -> 0+``, to ``k_i = 0`` and
the paper's LQ gains ``k_p = R^-1/2``, ``k_d = sqrt(2) R^-1/4`` (Eq. 37 with
Eq. 36); ``q_i = 0`` is therefore defined as that limit and taken from the
paper's LQ (:class:`~twolink_pin.controllers.lq_regulator.LQRegulator`)
explicitly: ``lqi`` with ``q_i = 0`` is the paper's LQ.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidParameterError
from .lq_regulator import PAPER_Q, R_RANGE, LQRegulator, _weight_text
from .outer_loop import _list, positive_array, tuning_text
from .pid import MAX_KI, PID

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Augmented error dynamics, state ``(z, e, de)``.
A_AUG: Matrix = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
B_AUG: Matrix = np.array([[0.0], [0.0], [1.0]])
#: Accepted integral weights ``q_i`` [1/s^2] (0: the paper's LQ).
QI_RANGE: tuple[float, float] = (0.0, 1e16)


def augmented_weight(qi: float) -> Matrix:
    """``Q_a = diag(q_i, Q)`` with the paper's ``Q = diag(1, 0)``."""
    Qa = np.zeros((3, 3))
    Qa[0, 0] = qi
    Qa[1:, 1:] = PAPER_Q
    return Qa


def lqi_riccati_solution(R: float, qi: float) -> Matrix:
    """Stabilizing ``P`` (3x3) of the augmented CARE for one joint, ``q_i > 0``.

    Solved in the time ``tau = w t`` scaled by ``w = R^-1/4`` with the state
    ``S x``, ``S = diag(w, 1, 1/w)``, where the control weight becomes 1 and the
    state weight ``S^-1 Q_a S^-1 = diag(q_i / w^2, 1, 0)``: then
    ``P = S P~ S / w``. The same ``P`` as the unscaled equation, but accurate over
    all of :data:`~twolink_pin.controllers.lq_regulator.R_RANGE`.

    Raises:
        InvalidParameterError: ``R`` or ``q_i`` out of range (``q_i = 0`` has no
            stabilizing solution, see the module docstring).
    """
    R = float(positive_array("R", R, "s^4", low=R_RANGE[0], high=R_RANGE[1]))
    qi = float(positive_array("qi", qi, "1/s^2", high=QI_RANGE[1]))
    w = R**-0.25
    S = np.diag([w, 1.0, 1.0 / w])
    Qs = np.diag([qi / w**2, 1.0, 0.0])
    import scipy.linalg  # lazy: 150-220 ms of start-up that other laws never need

    try:
        P_scaled = scipy.linalg.solve_continuous_are(A_AUG, B_AUG, Qs, np.array([[1.0]]))
    except (np.linalg.LinAlgError, ValueError) as error:
        raise InvalidParameterError(
            "R, qi", [R, qi], f"weights with a stabilizing solution ({error})"
        ) from error
    return S @ P_scaled @ S / w


def lqi_gains(R: float, qi: float) -> tuple[float, float, float]:
    """``(k_i, k_p, k_d) = R^-1 B^T P`` [1/s^3, 1/s^2, 1/s] for one joint.

    ``q_i = 0`` gives the paper's LQ gains with ``k_i = 0`` (the limit ``q_i -> 0+``).
    """
    qi = float(positive_array("qi", qi, "1/s^2", allow_zero=True, high=QI_RANGE[1]))
    if qi == 0.0:
        k1, k2 = LQRegulator(R).gains(1)
        return 0.0, float(k1[0]), float(k2[0])
    P = lqi_riccati_solution(R, qi)
    K = (B_AUG.T @ P)[0] / float(R)
    return float(K[0]), float(K[1]), float(K[2])


class LQI(PID):
    """LQ outer loop with integral action, ``[k_i, k_p, k_d] = R^-1 B^T P`` (module docstring).

    Args:
        R: control weight [s^4], a scalar or one per joint, in ``R_RANGE``.
        qi: integral weight [1/s^2] (>= 0; 0: the paper's LQ), a scalar or one
            per joint; ``None``: ``R^-1/2`` (the module's default).

    Attributes:
        R, qi: the weights, as arrays.
    """

    def __init__(self, R: ArrayLike, qi: ArrayLike | None = None) -> None:
        self.R = positive_array("R", R, "s^4", low=R_RANGE[0], high=R_RANGE[1])
        self.default_qi = qi is None
        if qi is None:
            qi = self.R**-0.5
        self.qi = positive_array("qi", qi, "1/s^2", allow_zero=True, high=QI_RANGE[1])
        R_b, qi_b = np.broadcast_arrays(np.atleast_1d(self.R), np.atleast_1d(self.qi))
        K = np.array([lqi_gains(float(r), float(q)) for r, q in zip(R_b, qi_b)])
        ki, kp, kd = K[:, 0], K[:, 1], K[:, 2]
        if self.R.ndim == 0 and self.qi.ndim == 0:
            ki, kp, kd = ki[0], kp[0], kd[0]
        if np.any(np.asarray(ki) > MAX_KI):
            raise InvalidParameterError(
                "qi", _list(self.qi), f"a weight with k_i = sqrt(qi / R) <= {MAX_KI:g} 1/s^3"
            )
        super().__init__(kp, ki, kd)

    @property
    def label(self) -> str:
        """``"LQI (R = 1/150)"`` (default ``q_i``) or ``"LQI (R = 1/150, qi = 10)"``."""
        text = "R = " + _weight_text(self.R)
        if not self.default_qi:
            text += ", " + tuning_text(qi=self.qi)
        return f"LQI ({text})"

    def describe(self) -> dict:
        return {**super().describe(), "R": _list(self.R), "qi": _list(self.qi)}
