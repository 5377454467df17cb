"""A receding-horizon MPC that respects joint torque limits (condensed QP).

Prediction model. Under computed torque ``tau = M(q) v + C(q, qd) + G(q)``
(Guechi et al., Eq. 8) each joint is a double integrator ``qdd = v``
(Eq. 10). Per joint, the deviation from the reference ``p = q (-) q_d``
[rad], ``w = qd - qd_d`` [rad/s] and the feedback acceleration
``u = v - a_d`` [rad/s^2] obey, with ``u`` held over each sample ``dt``
(zero-order hold),

.. math::

    x_{k+1} = A x_k + B u_k, \\quad x = (p, w), \\quad
    A = \\begin{bmatrix} 1 & dt \\\\ 0 & 1 \\end{bmatrix}, \\quad
    B = \\begin{bmatrix} dt^2/2 \\\\ dt \\end{bmatrix} ,

the reference being extrapolated over the horizon with its current velocity
and acceleration. Each control step minimizes, over ``u_0 .. u_{N-1}``,

.. math::

    J = \\sum_{k=0}^{N-1} \\left( x_k^T Q x_k + r u_k^2 \\right) + x_N^T P x_N ,
    \\quad Q = \\mathrm{diag}(q_w, v_w),\\ r = a_w ,

per joint (the discrete counterpart of the LQ cost, Eq. 33), with ``P`` the
discrete LQ Riccati solution (``terminal="lq"``: then an unconstrained
problem gives the infinite-horizon LQ law whatever ``N``) or ``P = Q``
(``terminal=None``). The joints are coupled by the torque limits

.. math::

    -\\tau_{max} \\le M(q_k) (a_d + u_k) + C(q_k, \\dot q_k) + G(q_k) \\le \\tau_{max},
    \\quad k = 0 .. N-1 ,

linear in ``u`` once ``M`` and the bias are fixed. **Approximation**: at stage
0 they are those of the measured state (so the torque applied now is within
the limit exactly, up to the QP tolerance); at stages ``k >= 1`` they are
taken along the predicted trajectory of the previous solution shifted by one
step (``torque_model="prediction"``) or, cruder, at the measured state for
all stages (``torque_model="current"``). Optional hard limits on the
predicted joint velocities ``|qd_k| <= v_max`` and positions
``q_min <= q_k <= q_max`` (``k = 1 .. N``) may make a step infeasible; torque
limits alone never do (``M`` is invertible, so any torque has an
acceleration).

The QP is condensed (the accelerations are the only unknowns, ``N nv`` of
them), has a constant Hessian (the cost is scaled by ``1 / max diag(H)``, which
leaves the minimizer unchanged), and is warm-started from the previous solution
shifted by one step. When the solver fails (infeasible step, iteration cap),
the step falls back to the saturated analytic law: ``v = a_d + w0^2 e +
2 zeta w0 de`` (Eq. 17 with Eqs. 19-21) with its torque clipped to the
limits; :attr:`ConstrainedMPC.stats` counts those events.

**Offset-free** (``offset_free=True``). A model error leaves the plain MPC
short of its target, like every law without integral action. The robot is
then ``qdd = v + d`` with ``d`` the acceleration the model failed to predict,
estimated by :class:`~twolink_pin.controllers.disturbance_observer.AccelerationDisturbanceObserver`
(the model's own prediction over the last period against the measured
velocity, low-pass filtered with ``disturbance_time_constant``). The QP then
predicts with ``d^``: its unknowns become the net feedback accelerations
``u = v + d^ - a_d`` that the joints really get (same prediction matrices,
same cost, so the cost vanishes at the target with ``v = -d^``), and the
torque constraints carry the compensation,

.. math::

    -\\tau_{max} \\le M(q_k) (a_d + u_k - \\hat d) + C + G \\le \\tau_{max} ,

so the applied torque ``tau = M (a_d + u_0 - d^) + C + G`` still respects the
limits. The steady-state error goes to zero whenever that torque is within
them. With model = plant, ``d^`` stays at the integrators' tolerance and the
controller is the plain one. The fallback law is compensated alike.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .analytic_mpc import AnalyticMPC
from .constrained_mpc_prediction import ModelStageDynamics, StageDynamics, shifted_warm_start
from .constrained_mpc_settings import (
    MAX_QP_UNKNOWNS,
    TERMINAL_COSTS,
    TORQUE_MODELS,
    ConstrainedMPCSettings,
    ConstrainedMPCStats,
    MPCStep,
    _joints,
)
from .controller import Controller, ControlOutput
from .disturbance_observer import AccelerationDisturbanceObserver
from .dynamics import RobotDynamics
from .exceptions import InvalidParameterError
from .qp import QPProblem, make_qp_solver
from .reference import ReferenceSample

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

__all__ = [
    "MAX_QP_UNKNOWNS",
    "TERMINAL_COSTS",
    "TORQUE_MODELS",
    "ConstrainedMPC",
    "ConstrainedMPCSettings",
    "ConstrainedMPCStats",
    "MPCStep",
]


class ConstrainedMPC(Controller):
    """Receding-horizon MPC of the feedback-linearized robot under torque limits.

    See the module docstring for the prediction model, the cost, the
    constraints and their approximation. The controller keeps state (warm
    start, statistics), so it runs with a control rate and a zero-order hold.

    Args:
        model: the controller's model of the robot (``mass_matrix``,
            ``nonlinear_effects``, ``difference``; ``integrate`` if present).
        settings: horizon, weights, limits and solver.
        stages: computes ``M`` and the bias along the prediction in one call
            (:class:`~twolink_pin.controllers.constrained_mpc_prediction.StageDynamics`),
            with the same numbers as ``model``; default: ``model`` itself if it has that
            capability, else one ``model`` call per stage
            (:class:`~twolink_pin.controllers.constrained_mpc_prediction.ModelStageDynamics`).

    Raises:
        InvalidParameterError: a per-joint setting has neither 1 nor ``nv``
            values, a QP of more than :data:`MAX_QP_UNKNOWNS` unknowns
            (``horizon x nv``), or position limits for a robot whose configuration is not a
            vector (``nq != nv``).
    """

    stateless = False

    def __init__(
        self,
        model: RobotDynamics,
        settings: ConstrainedMPCSettings,
        stages: StageDynamics | None = None,
    ) -> None:
        self.model = model
        if stages is None:
            stages = model if isinstance(model, StageDynamics) else ModelStageDynamics(model)
        self._stages = stages
        self.settings = settings
        s = settings
        n = self.nv = int(model.nv)
        self.N = int(s.horizon)
        if self.N * n > MAX_QP_UNKNOWNS:
            raise InvalidParameterError(
                "horizon",
                self.N,
                f"at most {MAX_QP_UNKNOWNS} QP unknowns (horizon x joints): "
                f"{self.N} x {n} = {self.N * n}; at most {MAX_QP_UNKNOWNS // n} steps "
                f"for {n} joints",
            )
        self._qw = _joints("q_weight", s.q_weight, n)
        self._vw = _joints("v_weight", s.v_weight, n)
        self._aw = _joints("a_weight", s.a_weight, n)
        self.tau_max = None if s.tau_max is None else _joints("tau_max", s.tau_max, n)
        self.v_max = None if s.v_max is None else _joints("v_max", s.v_max, n)
        self.q_min = self.q_max = None
        if s.q_min is not None:
            if model.nq != n:
                raise InvalidParameterError(
                    "q_min", list(s.q_min), f"no position limits for nq = {model.nq} != nv = {n}"
                )
            self.q_min = _joints("q_min", s.q_min, n, broadcast=False)
            self.q_max = _joints("q_max", s.q_max, n, broadcast=False)
        self._fallback = AnalyticMPC.from_damping(zeta=s.fallback_zeta, w0=s.fallback_w0)
        self.observer: AccelerationDisturbanceObserver | None = None
        if s.offset_free:
            self.observer = AccelerationDisturbanceObserver(
                model, s.disturbance_time_constant, stages
            )
        self._build_matrices()
        # Constants of each step: the torque room, the stage indices and times, the LQ
        # tail of the warm start, and whether M and the bias follow the prediction.
        self._dt = float(s.dt)
        self._room = None
        if self.tau_max is not None:
            self._room = np.maximum(self.tau_max - s.torque_margin - 2.0 * s.eps_abs, 0.0)
        self._stage_index = np.arange(self.N)
        self._tk_column = self._tk[:, None]
        self._tk_squared = self._tk_column**2
        self._K_tail = self.K if s.terminal == "lq" else None
        movable = getattr(model, "integrate", None) is not None or model.nq == n
        self._predicts = s.torque_model != "current" and self.N > 1 and movable
        self.reset()

    # ------------------------------------------------------------------ setup
    def _build_matrices(self) -> None:
        """Condensed prediction and cost matrices (constant over the run)."""
        s, n, N, dt = self.settings, self.nv, self.N, float(self.settings.dt)
        A = np.array([[1.0, dt], [0.0, 1.0]])
        B = np.array([[0.5 * dt * dt], [dt]])
        k = np.arange(1, N + 1)
        diff = k[:, None] - np.arange(N)[None, :]  # k - l for rows k = 1..N, columns l
        self._Gp = np.where(diff > 0, dt * dt * (diff - 0.5), 0.0)  # p_k from u_l
        self._Gw = np.where(diff > 0, dt, 0.0)  # w_k from u_l
        self._tk = k * dt  # times of stages 1..N
        self.P = np.empty((n, 2, 2))
        self.K = np.empty((n, 2))
        H = np.zeros((N, n, N, n))
        F = np.empty((n, N, 2))  # g_j = 2 F_j x0_j
        for j in range(n):
            Q = np.diag([self._qw[j], self._vw[j]])
            r = self._aw[j]
            if s.terminal == "lq":
                import scipy.linalg  # lazy: heavy, and only this terminal cost needs it

                P = scipy.linalg.solve_discrete_are(A, B, Q, np.array([[r]]))
            else:
                P = Q
            self.P[j] = P
            self.K[j] = np.linalg.solve(r + B.T @ P @ B, B.T @ P @ A)[0]
            # Stacked states x_1..x_N = Phi x0 + Gamma u (rows: p_1, w_1, p_2, ...).
            Gamma = np.empty((2 * N, N))
            Gamma[0::2], Gamma[1::2] = self._Gp, self._Gw
            Phi = np.empty((2 * N, 2))
            Phi[0::2] = np.column_stack([np.ones(N), self._tk])
            Phi[1::2] = [0.0, 1.0]
            Qbar = np.kron(np.eye(N), Q)
            Qbar[-2:, -2:] = P
            H[:, j, :, j] = 2.0 * (Gamma.T @ Qbar @ Gamma + r * np.eye(N))
            F[j] = Gamma.T @ Qbar @ Phi
        H = H.reshape(N * n, N * n)
        # Scale the cost so that max diag(H) = 1 (same minimizer, better-conditioned
        # tolerances: the solver's absolute eps then means the same for any weights).
        self.cost_scale = 1.0 / float(np.diag(H).max())
        self.H = 0.5 * (H + H.T) * self.cost_scale
        self._F = F * self.cost_scale
        # g = 2 F_j x0_j, stage-major (rows k, columns j): the position and velocity parts.
        self._g_p = np.ascontiguousarray(2.0 * self._F[:, :, 0].T)
        self._g_w = np.ascontiguousarray(2.0 * self._F[:, :, 1].T)
        eye = np.eye(n)
        rows = [np.zeros((N * n, N * n))]  # torque block, filled each step
        if self.v_max is not None:
            rows.append(np.kron(self._Gw, eye))
        if self.q_min is not None:
            rows.append(np.kron(self._Gp, eye))
        C = np.vstack(rows)
        # State rows scaled to a largest coefficient of 1 (their bounds alike).
        scale = np.ones(C.shape[0])
        state = np.abs(C[N * n :]).max(axis=1)
        scale[N * n :] = 1.0 / np.where(state > 0, state, 1.0)
        self._row_scale = scale
        self._C_template = C * scale[:, None]
        structure = self._C_template != 0.0
        for kk in range(N):
            structure[kk * n : (kk + 1) * n, kk * n : (kk + 1) * n] = True
        self._structure = structure

    def reset(self) -> None:
        s = self.settings
        self._solver = make_qp_solver(
            s.solver, eps_abs=s.eps_abs, max_iter=s.max_iter, structure=self._structure
        )
        self._solver.setup(self.H, self._C_template.shape[0])
        self._u_prev: Matrix | None = None
        self._z_prev: Vector | None = None
        self._t_prev: float | None = None
        self._steps = 0
        self._events: list[tuple[float, str]] = []
        self._clipped = 0
        self._times: list[float] = []
        self._iters: list[int] = []
        self.last_step: MPCStep | None = None
        if self.observer is not None:
            self.observer.reset()

    @property
    def stats(self) -> ConstrainedMPCStats:
        """Counts of steps, fallbacks and clipped torques, and the QP solve times."""
        return ConstrainedMPCStats(
            steps=self._steps,
            fallbacks=len(self._events),
            fallback_events=tuple(self._events),
            clipped=self._clipped,
            solve_times=np.array(self._times),
            iterations=np.array(self._iters, dtype=np.int64),
            disturbance=() if self.observer is None else tuple(self.disturbance.tolist()),
        )

    @property
    def disturbance(self) -> Vector:
        """The current estimate ``d^`` [rad/s^2] (zeros unless ``offset_free``)."""
        if self.observer is None:
            return np.zeros(self.nv)
        return self.observer.estimate.copy()

    def lq_gain(self) -> Matrix:
        """Discrete LQ gains ``K_j`` (shape ``(nv, 2)``): ``u = -K_j (p_j, w_j)``."""
        return self.K.copy()

    # ------------------------------------------------------------------ step
    def compute(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> ControlOutput:
        out = self._compute(t, q, v, ref)
        if self.observer is not None:
            self.observer.record(t, q, v, out.tau)
        return out

    def _compute(self, t: float, q: Vector, v: Vector, ref: ReferenceSample) -> ControlOutput:
        n, N = self.nv, self.N
        model = self.model
        e = model.difference(q, ref.q)
        p0, w0 = -e, v - ref.v
        a_d = np.asarray(ref.a, dtype=float)
        # The acceleration the model fails to predict; the unknowns are net accelerations.
        d_hat = np.zeros(n) if self.observer is None else self.observer.update(t, q, v)
        M0 = model.mass_matrix(q)
        b0 = model.nonlinear_effects(q, v)
        # Prediction steps elapsed since the last solution: none when the control rate is
        # faster than 1/dt (the last solution, unshifted, is then the better warm start).
        shift = 1 if self._t_prev is None else int(round((t - self._t_prev) / self._dt))
        u_ws, z_ws = shifted_warm_start(
            self._u_prev, self._z_prev, shift, p0, w0,
            Gp=self._Gp, Gw=self._Gw, tk=self._tk, K=self._K_tail, dt=self._dt,
        )  # fmt: skip
        # M and the bias of stages 0..N-1 along the warm start (for the torque model).
        Ms, bs = self._stage_dynamics(q, v, p0, w0, ref, u_ws, M0, b0)
        C = self._C_template.copy()
        diagonal = self._stage_index
        C[: N * n].reshape(N, n, N, n)[diagonal, :, diagonal, :] = Ms
        Ma = Ms @ (a_d - d_hat)
        if self._room is not None:
            lo_parts, hi_parts = [(-self._room - bs - Ma).ravel()], [(self._room - bs - Ma).ravel()]
        else:
            lo_parts, hi_parts = [np.full(N * n, -np.inf)], [np.full(N * n, np.inf)]
        tk = self._tk_column
        if self.v_max is not None:
            base = ref.v + a_d * tk + w0
            lo_parts.append((-self.v_max - base).ravel())
            hi_parts.append((self.v_max - base).ravel())
        if self.q_min is not None:
            base = ref.q + ref.v * tk + 0.5 * a_d * self._tk_squared + p0 + w0 * tk
            lo_parts.append((self.q_min - base).ravel())
            hi_parts.append((self.q_max - base).ravel())
        if len(lo_parts) == 1:  # torque rows only: their scale is 1
            lo, hi = lo_parts[0], hi_parts[0]
        else:
            lo = np.concatenate(lo_parts) * self._row_scale
            hi = np.concatenate(hi_parts) * self._row_scale
        g = (self._g_p * p0 + self._g_w * w0).ravel()  # 2 F_j x0_j, stage-major
        result = self._solver.solve(g, C, lo, hi, u_ws.ravel(), z_ws)
        self._steps += 1
        self._times.append(result.solve_time)
        self._iters.append(result.iterations)
        problem = QPProblem(self.H, g, C, lo, hi)
        self._t_prev = t
        if result.solved:
            u = result.x.reshape(N, n)
            v_cmd = a_d + u[0] - d_hat
            tau = M0 @ v_cmd + b0
            if self.tau_max is not None and (np.abs(tau) > self.tau_max).any():
                self._clipped += 1
                tau = np.clip(tau, -self.tau_max, self.tau_max)
                v_cmd = np.linalg.solve(M0, tau - b0)
            self._u_prev, self._z_prev = u, result.z
            tau_pred = np.einsum("kij,kj->ki", Ms, a_d - d_hat + u) + bs
            self.last_step = MPCStep(t, problem, result, False, u, tau_pred)
            return ControlOutput(tau=tau, v_cmd=v_cmd)
        # Fallback: the saturated analytic law; the next step starts cold.
        self._events.append((float(t), result.status))
        self._u_prev = self._z_prev = None
        v_cmd = self._fallback.synthetic_control(e, ref.v - v, a_d) - d_hat
        tau = M0 @ v_cmd + b0
        if self.tau_max is not None:
            tau = np.clip(tau, -self.tau_max, self.tau_max)
            v_cmd = np.linalg.solve(M0, tau - b0)
        self.last_step = MPCStep(t, problem, result, True, np.full((N, n), np.nan), np.nan * bs)
        return ControlOutput(tau=tau, v_cmd=v_cmd)

    def _stage_dynamics(self, q, v, p0, w0, ref, u_ws, M0, b0) -> tuple[Matrix, Matrix]:
        """``M_k`` (shape ``(N, n, n)``) and bias ``b_k`` (``(N, n)``) of stages 0..N-1."""
        N, n = self.N, self.nv
        Ms = np.empty((N, n, n))
        bs = np.empty((N, n))
        Ms[0], bs[0] = M0, b0
        if not self._predicts:
            Ms[1:], bs[1:] = M0, b0
            return Ms, bs
        tk = self._tk_column[: N - 1]
        a_d = ref.a
        # Displacement from q of the predicted configuration at stages 1..N-1.
        dp = w0 * tk + self._Gp[: N - 1] @ u_ws + ref.v * tk + 0.5 * a_d * self._tk_squared[: N - 1]
        qd = ref.v + a_d * tk + w0 + self._Gw[: N - 1] @ u_ws
        Ms[1:], bs[1:] = self._stages.stage_dynamics(q, dp, qd)
        return Ms, bs

    def describe(self) -> dict:
        return {"name": type(self).__name__, **self.settings.as_dict()}
