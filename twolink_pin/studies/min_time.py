"""The minimum-time rest-to-rest maneuver under torque limits: the physical bound.

Problem. For a robot ``M(q) qdd + C(q, qd) + G(q) = tau`` (Guechi et al.,
Eq. 6) find the shortest time ``T`` and torques ``|tau_i(t)| <= tau_max_i``
that take the robot from rest at ``q0`` to rest at ``q_target``:

.. math::

    \\min_{T, \\tau(\\cdot)} T \\quad \\text{s.t.} \\quad
    \\dot x = f(x, \\tau),\\ x(0) = (q_0, 0),\\ x(T) = (q_{target}, 0),\\
    |\\tau_i| \\le \\tau_{max,i} .

Method: direct multiple shooting with CasADi and IPOPT. The horizon is split
into ``nodes`` intervals of length ``h = T / nodes``; the torque is constant
on each interval (a zero-order hold, as the simulator applies it); each
interval is integrated by ``substeps`` classical Runge-Kutta steps of the
forward dynamics ``qdd = ABA(q, qd, tau)``; continuity of the state at the
nodes is an equality constraint.

Dynamics. ``pinocchio.casadi`` is not in the ``pin`` wheel, so the dynamics
enter CasADi as a callback: the shooting map is evaluated with Pinocchio's
ABA and differentiated exactly with its analytic derivatives
(``pinocchio.computeABADerivatives``) through the Runge-Kutta stages (chain
rule). IPOPT then uses a limited-memory (L-BFGS) Hessian. This works for any
robot of the registry whose configuration is a vector (``nq == nv``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from ..models.robot_model import RobotModel
from .shooting_callbacks import shooting_callback, stop_callback, stop_requests

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Most Runge-Kutta steps ``nodes x substeps`` of a minimum-time problem. Each IPOPT
#: iteration evaluates every step and its derivatives (~200 us a step here), and a
#: solve takes 30-60 iterations (the paper's maneuver: 40 x 4 steps in 1.8 s, 400 x 4
#: in 15 s), so 10000 steps take about two minutes.
MAX_SHOOTING_STEPS: int = 10_000

#: Default number of shooting intervals.
DEFAULT_NODES: int = 40
#: Default Runge-Kutta steps per interval.
DEFAULT_SUBSTEPS: int = 4


@dataclass(frozen=True)
class MinimumTimeResult:
    """The minimum-time maneuver.

    Attributes:
        time: the minimum time ``T`` [s].
        t: node times [s], shape ``(nodes + 1,)``.
        q: configurations at the nodes [rad], ``(nodes + 1, nv)``.
        v: velocities at the nodes [rad/s], ``(nodes + 1, nv)``.
        tau: torque held on each interval [N m], ``(nodes, nv)``.
        tau_max: the limits [N m], ``(nv,)``.
        status: IPOPT's return status (``"Solve_Succeeded"``...).
        success: True when IPOPT converged.
        iterations: IPOPT iterations.
        substeps: Runge-Kutta steps per interval.
    """

    time: float
    t: Vector = field(repr=False)
    q: Matrix = field(repr=False)
    v: Matrix = field(repr=False)
    tau: Matrix = field(repr=False)
    tau_max: Vector = field(repr=False)
    status: str = ""
    success: bool = False
    iterations: int = 0
    substeps: int = DEFAULT_SUBSTEPS

    @property
    def nodes(self) -> int:
        """Number of shooting intervals."""
        return int(self.tau.shape[0])

    @property
    def saturation(self) -> float:
        """Share of the intervals on which some joint is at its limit (to 0.1 %)."""
        at = np.abs(self.tau) >= (1.0 - 1e-3) * self.tau_max
        return float(np.mean(np.any(at, axis=1)))

    def as_dict(self) -> dict:
        """JSON form: time [s], status, node values and torques."""
        return {
            "time": self.time,
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "nodes": self.nodes,
            "substeps": self.substeps,
            "tau_max": self.tau_max.tolist(),
            "saturation": self.saturation,
            "t": self.t.tolist(),
            "q": self.q.tolist(),
            "v": self.v.tolist(),
            "tau": self.tau.tolist(),
        }


class _RK4Shooting:
    """``(x, tau, h) -> x(h)`` by RK4 substeps of Pinocchio's ABA, with its Jacobian."""

    #: A Ctrl-C (or SIGTERM/SIGHUP) raised inside a CasADi callback (by a signal
    #: handler other than those that ``shooting_callbacks.stop_requests`` holds).
    #: CasADi would catch it and let IPOPT report a failure: the callbacks keep it
    #: here and return NaN, IPOPT is stopped at its next iteration, and
    #: :func:`minimum_time` raises it.
    interrupt: BaseException | None = None

    def __init__(self, robot: RobotModel, substeps: int) -> None:
        self.model = robot.model
        self.data = robot.model.createData()
        n = self.n = robot.nv
        self.substeps = substeps
        m = 3 * n + 1
        self._jx = np.zeros((2 * n, 2 * n))
        self._jx[:n, n:] = np.eye(n)
        self._jt = np.zeros((2 * n, n))
        self._dtau = np.zeros((n, m))
        self._dtau[:, 2 * n : 3 * n] = np.eye(n)
        self._dx0 = np.zeros((2 * n, m))
        self._dx0[:, : 2 * n] = np.eye(2 * n)
        self._dhs = np.zeros(m)
        self._dhs[-1] = 1.0 / substeps

    def _f(self, x: Vector, tau: Vector) -> Vector:
        """``xdot = (v, ABA(q, v, tau))``."""
        n = self.n
        return np.concatenate([x[n:], pin.aba(self.model, self.data, x[:n], x[n:], tau)])

    def _df(self, x: Vector, tau: Vector, dx: Matrix) -> tuple[Vector, Matrix]:
        """``xdot`` and its derivative along ``dx = d x / d z`` (``tau``'s through ``_dtau``)."""
        n = self.n
        a_dq, a_dv, minv = pin.computeABADerivatives(self.model, self.data, x[:n], x[n:], tau)
        jx, jt = self._jx, self._jt
        jx[n:, :n], jx[n:, n:] = a_dq, a_dv
        jt[n:] = minv
        xdot = np.concatenate([x[n:], self.data.ddq])
        return xdot, jx @ dx + jt @ self._dtau

    def step(self, x: Vector, tau: Vector, h: float, jacobian: bool) -> tuple[Vector, Matrix]:
        """State after ``h`` and, if asked, ``d x(h) / d(x, tau, h)`` (``(2n, 3n + 1)``)."""
        hs = h / self.substeps
        if not jacobian:
            f = self._f
            for _ in range(self.substeps):
                k1 = f(x, tau)
                k2 = f(x + 0.5 * hs * k1, tau)
                k3 = f(x + 0.5 * hs * k2, tau)
                k4 = f(x + hs * k3, tau)
                x = x + hs / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            return x, None
        dhs = self._dhs
        dx = self._dx0
        for _ in range(self.substeps):
            k1, d1 = self._df(x, tau, dx)
            k2, d2 = self._df(x + 0.5 * hs * k1, tau, dx + 0.5 * (hs * d1 + np.outer(k1, dhs)))
            k3, d3 = self._df(x + 0.5 * hs * k2, tau, dx + 0.5 * (hs * d2 + np.outer(k2, dhs)))
            k4, d4 = self._df(x + hs * k3, tau, dx + hs * d3 + np.outer(k3, dhs))
            ksum = k1 + 2.0 * k2 + 2.0 * k3 + k4
            dx = dx + (hs * (d1 + 2.0 * d2 + 2.0 * d3 + d4) + np.outer(ksum, dhs)) / 6.0
            x = x + hs / 6.0 * ksum
        return x, dx


def check_shooting_size(
    nodes: int, substeps: int, *, nodes_name: str = "nodes", substeps_name: str = "substeps"
) -> int:
    """Refuse a minimum-time problem of more than :data:`MAX_SHOOTING_STEPS` RK4 steps.

    Checks ``nodes >= 2`` and ``substeps >= 1`` (whole numbers) too. Returns
    ``nodes x substeps``.

    Raises:
        ParameterError: named ``nodes_name`` or ``substeps_name``.
    """
    for name, value, lowest in ((nodes_name, nodes, 2), (substeps_name, substeps, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
            raise ParameterError(name, value, f"a whole number >= {lowest}")
    steps = nodes * substeps
    if steps <= MAX_SHOOTING_STEPS:
        return steps
    what = (
        f"at most {MAX_SHOOTING_STEPS} Runge-Kutta steps (intervals x steps per interval, "
        f"each evaluated with its derivatives at every IPOPT iteration): {nodes} x {substeps} "
        f"= {steps}"
    )
    if 2 * substeps > MAX_SHOOTING_STEPS:  # too many even for the fewest intervals
        raise ParameterError(
            substeps_name, substeps, f"{what}; at most {MAX_SHOOTING_STEPS // 2} steps per interval"
        )
    raise ParameterError(
        nodes_name, nodes, f"{what}; at most {MAX_SHOOTING_STEPS // substeps} intervals of "
        f"{substeps} steps",
    )  # fmt: skip


def minimum_time(
    robot: RobotModel,
    q0: ArrayLike,
    q_target: ArrayLike,
    tau_max: ArrayLike,
    *,
    nodes: int = DEFAULT_NODES,
    substeps: int = DEFAULT_SUBSTEPS,
    tol: float = 1e-8,
    max_iter: int = 3000,
    initial_time: float | None = None,
) -> MinimumTimeResult:
    """The shortest rest-to-rest maneuver from ``q0`` to ``q_target`` under ``|tau| <= tau_max``.

    Args:
        robot: the robot (its gravity included); ``nq == nv`` required.
        q0: initial configuration [rad], at rest.
        q_target: final configuration [rad], at rest.
        tau_max: torque limits [N m], one number or one per joint (> 0, finite).
        nodes: shooting intervals (>= 2).
        substeps: RK4 steps per interval (>= 1); ``nodes x substeps`` at most
            :data:`~twolink_pin.limits.MAX_SHOOTING_STEPS`.
        tol: IPOPT's convergence tolerance.
        max_iter: IPOPT's iteration cap.
        initial_time: first guess of ``T`` [s]; default from a bang-bang
            double integrator with the inertia at ``q0``.

    Raises:
        ParameterError: a bad size or value (naming the parameter), a problem
            of more than :data:`~twolink_pin.limits.MAX_SHOOTING_STEPS` RK4 steps,
            or a robot whose configuration is not a vector.
    """
    import casadi as ca

    n = robot.nv
    if robot.nq != n:
        raise ParameterError(
            "robot", robot.name, "a robot whose configuration is a vector (nq == nv): "
            f"{robot.name} has nq = {robot.nq}, nv = {n} (continuous joints)",
        )  # fmt: skip
    q0 = _vector("q0", q0, n)
    q_target = _vector("q_target", q_target, n)
    tau_max = _limits(tau_max, n)
    check_shooting_size(nodes, substeps)
    if not (math.isfinite(tol) and tol > 0):
        raise ParameterError("tol", tol, "a finite number > 0")
    dq = q_target - q0
    if initial_time is None:
        accel = tau_max / np.diag(robot.mass_matrix(q0))
        initial_time = float(max(2.0 * np.sqrt(np.abs(dq) / accel).max(), 1e-2))
    elif not (math.isfinite(initial_time) and initial_time > 0):
        raise ParameterError("initial_time", initial_time, "a finite number > 0 [s]")

    shooting = _RK4Shooting(robot, substeps)
    step = shooting_callback(shooting)
    X = ca.MX.sym("X", 2 * n, nodes + 1)
    U = ca.MX.sym("U", n, nodes)
    T = ca.MX.sym("T")
    h = T / nodes
    mapped = step.map(nodes, "serial")
    X_next = mapped(X[:, :-1], U, ca.repmat(h, 1, nodes))
    x0 = np.concatenate([q0, np.zeros(n)])
    xf = np.concatenate([q_target, np.zeros(n)])
    g = ca.vertcat(
        ca.vec(X[:, 1:] - X_next),
        X[:, 0] - x0,
        X[:, -1] - xf,
    )
    w = ca.vertcat(ca.vec(X), ca.vec(U), T)
    nlp = {"x": w, "f": T, "g": g}
    opts = {
        "ipopt.hessian_approximation": "limited-memory",
        "ipopt.tol": tol,
        "ipopt.bound_relax_factor": 0.0,  # torques strictly within the limits
        "ipopt.max_iter": max_iter,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "show_eval_warnings": False,  # a NaN in a trial step is IPOPT's to handle, not a line
    }
    stopped = {"requested": lambda: False}
    stop = stop_callback(lambda: stopped["requested"](), {"x": w.numel(), "g": g.numel(), "p": 0})
    opts["iteration_callback"] = stop  # kept alive by this frame for the solve
    solver = ca.nlpsol("min_time", "ipopt", nlp, opts)
    # Initial guess: a quintic rest-to-rest blend, its inverse-dynamics torques clipped.
    s = np.linspace(0.0, 1.0, nodes + 1)
    blend = s**3 * (10 - 15 * s + 6 * s**2)
    dblend = 30 * s**2 * (1 - s) ** 2 / initial_time
    ddblend = 60 * s * (1 - s) * (1 - 2 * s) / initial_time**2
    Qg = q0 + np.outer(blend, dq)
    Vg = np.outer(dblend, dq)
    Ag = np.outer(ddblend, dq)
    Ug = np.array([robot.inverse_dynamics(Qg[k], Vg[k], Ag[k]) for k in range(nodes)])
    Ug = np.clip(Ug, -tau_max, tau_max)
    w0 = np.concatenate([np.hstack([Qg, Vg]).ravel(), Ug.ravel(), [initial_time]])
    lbw = np.concatenate([np.full(2 * n * (nodes + 1), -np.inf), np.tile(-tau_max, nodes), [1e-3]])
    ubw = np.concatenate([np.full(2 * n * (nodes + 1), np.inf), np.tile(tau_max, nodes), [1e3]])
    with stop_requests(shooting) as requested, np.errstate(all="ignore"):
        stopped["requested"] = requested  # overflowing trial steps: IPOPT backs off or says
        sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0)
    stats = solver.stats()
    wopt = np.array(sol["x"]).reshape(-1)
    nx = 2 * n * (nodes + 1)
    Xo = wopt[:nx].reshape(nodes + 1, 2 * n)  # CasADi's vec is column-major: one node per row
    Uo = wopt[nx : nx + n * nodes].reshape(nodes, n)
    T_opt = float(wopt[-1])
    return MinimumTimeResult(
        time=T_opt,
        t=np.linspace(0.0, T_opt, nodes + 1),
        q=Xo[:, :n],
        v=Xo[:, n:],
        tau=Uo,
        tau_max=tau_max,
        status=str(stats.get("return_status", "")),
        success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", 0)),
        substeps=substeps,
    )


def _vector(name: str, value: ArrayLike, n: int) -> Vector:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ParameterError(name, value, f"{n} numbers [rad]") from error
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise ParameterError(name, arr.tolist(), f"{n} finite numbers [rad]")
    return arr


def _limits(value: ArrayLike, n: int) -> Vector:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ParameterError("tau_max", value, f"1 or {n} numbers > 0 [N m]") from error
    if arr.size == 1:
        arr = np.full(n, arr[0])
    if arr.size != n or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ParameterError("tau_max", arr.tolist(), f"1 or {n} finite numbers > 0 [N m]")
    return arr
