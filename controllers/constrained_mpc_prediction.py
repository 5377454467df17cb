"""The prediction of :class:`~twolink_pin.controllers.ConstrainedMPC` along its warm start.

Two pieces of each control step that are not the QP:

- :func:`shifted_warm_start`: the previous solution shifted by the steps elapsed,
  continued by the discrete LQ law (or zeros), and its multipliers shifted alike;
- the stage dynamics: ``M(q_k)`` and the bias ``C(q_k, qd_k) + G(q_k)`` of stages
  ``1 .. N-1`` along that prediction, which the torque constraints use
  (``torque_model="prediction"``). :class:`StageDynamics` is the capability of
  computing them over all stages in one call; :class:`ModelStageDynamics` is the
  plain form, one :class:`~twolink_pin.controllers.dynamics.RobotDynamics` call per
  stage and quantity. An implementation with fewer Python calls (``twolink_pin``'s,
  calling Pinocchio directly) must return the same numbers.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .dynamics import RobotDynamics

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@runtime_checkable
class StageDynamics(Protocol):
    """``M`` and the bias at configurations reached from one ``q`` along many steps."""

    def stage_dynamics(self, q: Vector, dq: Matrix, v: Matrix) -> tuple[Matrix, Matrix]:
        """``M(q (+) dq_k)`` (shape ``(K, nv, nv)``) and ``C + G`` at ``(q (+) dq_k, v_k)``
        (shape ``(K, nv)``) for the ``K`` rows of ``dq`` and ``v`` (shape ``(K, nv)``)."""
        ...


class ModelStageDynamics:
    """:class:`StageDynamics` of any :class:`RobotDynamics`, one call per stage.

    The configurations are ``model.integrate(q, dq_k)`` when the model has that
    method, else ``q + dq_k`` (robots whose configuration is a vector).
    """

    def __init__(self, model: RobotDynamics) -> None:
        self.model = model

    def stage_dynamics(self, q: Vector, dq: Matrix, v: Matrix) -> tuple[Matrix, Matrix]:
        model = self.model
        n = int(model.nv)
        integrate = getattr(model, "integrate", None)
        Ms = np.empty((len(dq), n, n))
        bs = np.empty((len(dq), n))
        for k in range(len(dq)):
            qk = integrate(q, dq[k]) if integrate is not None else q + dq[k]
            Ms[k] = model.mass_matrix(qk)
            bs[k] = model.nonlinear_effects(qk, v[k])
        return Ms, bs


def shifted_warm_start(
    u_prev: Matrix | None,
    z_prev: Vector | None,
    shift: int,
    p0: Vector,
    w0: Vector,
    *,
    Gp: Matrix,
    Gw: Matrix,
    tk: Vector,
    K: Matrix | None,
    dt: float,
) -> tuple[Matrix, Vector | None]:
    """The previous solution ``u_prev`` (shape ``(N, nv)``) shifted by ``shift`` steps.

    The last ``shift`` steps continue with the discrete LQ law ``u = -K_j (p_j, w_j)``
    from the end of the shifted prediction (``K``: the gains, shape ``(nv, 2)``), or
    are zero (``K = None``); ``Gp``, ``Gw``: the condensed prediction of positions and
    velocities from the accelerations, ``tk`` the stage times [s]. The multipliers
    ``z_prev`` (constraint groups of ``N nv`` rows each) are shifted alike, zeros
    appended. Returns zeros and ``None`` without a previous solution.
    """
    N, n = len(tk), len(p0)
    if u_prev is None:
        return np.zeros((N, n)), None
    shift = min(shift, N)
    m = N - shift
    u = np.empty((N, n))
    u[:m] = u_prev[shift:]
    if K is not None:
        if m > 0:
            p = p0 + w0 * tk[m - 1] + Gp[m - 1, :m] @ u[:m]
            w = w0 + Gw[m - 1, :m] @ u[:m]
        else:
            p, w = p0, w0
        kp, kw = K[:, 0], K[:, 1]
        for k in range(m, N):
            u[k] = -(kp * p + kw * w)
            p, w = p + dt * w + 0.5 * dt * dt * u[k], w + dt * u[k]
    else:
        u[m:] = 0.0
    if z_prev is None:
        return u, None
    blocks = z_prev.reshape(-1, N, n)  # (constraint groups, N, n)
    zs = np.zeros(blocks.shape)
    zs[:, :m] = blocks[:, shift:]
    return u, zs.ravel()


__all__ = ["ModelStageDynamics", "StageDynamics", "shifted_warm_start"]
