"""The multiple-shooting transcription of the minimum-time problem and its first guesses.

:class:`Transcription` is the nonlinear program of :mod:`.min_time` on one grid
(``nodes`` intervals of ``substeps`` RK4 steps), built once and solved by
IPOPT from any number of first guesses. Decision variables: the states at the
nodes ``X`` ``(2 nv, nodes + 1)``, the held torques ``U`` ``(nv, nodes)`` and
``T``; constraints: ``X[:, k+1] = step(X[:, k], U[:, k], T / nodes)``,
``X[:, 0] = (q0, 0)``, ``X[:, -1] = (q_target, 0)``; bounds
``|U| <= tau_max``, ``1e-3 <= T <= 1e3`` s; cost ``T``. The end points are
parameters, so one build serves every maneuver of the robot.

:func:`guesses` makes the starts: a quintic rest-to-rest blend
``s^3 (10 - 15 s + 6 s^2)`` over each ``factor x T0`` with its inverse-dynamics
torques clipped to the limits, and the bang-bang double integrator over ``T0``
(each joint at ``+-tau_max`` towards its target for the first half, against it
for the second; positions ``2 s^2`` then ``1 - 2 (1 - s)^2`` of the step).
:func:`resample` carries a solution to another grid (states interpolated at
the new nodes, each new interval holding the torque of the old interval around
its middle).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .min_time_result import MinimumTimeResult, ShootingStart

Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class Guess:
    """A first guess: the time [s], the states at the nodes ``(nodes + 1, 2 nv)`` and the
    torques ``(nodes, nv)``."""

    time: float
    states: Matrix
    torques: Matrix


@dataclass(frozen=True)
class Solved:
    """One solve: its report and its solution (a :class:`Guess` on its grid)."""

    start: ShootingStart
    solution: Guess

    def result(self, tau_max: NDArray[np.float64]) -> MinimumTimeResult:
        n = self.solution.torques.shape[1]
        X, T = self.solution.states, self.solution.time
        return MinimumTimeResult(
            time=T,
            t=np.linspace(0.0, T, X.shape[0]),
            q=X[:, :n],
            v=X[:, n:],
            tau=self.solution.torques,
            tau_max=tau_max,
            status=self.start.status,
            success=self.start.success,
            iterations=self.start.iterations,
            substeps=self.start.substeps,
        )


class Transcription:
    """The nonlinear program on one grid, with IPOPT (see the module docstring).

    Args:
        robot: the robot (:func:`.shooting_dynamics.supports` it).
        nodes, substeps: the grid.
        tol: IPOPT's tolerance; max_iter: its iteration cap.
        stop: a :class:`~.shooting_callbacks.StopState`: IPOPT stops at the next
            iteration once it is true.
    """

    def __init__(self, robot, nodes: int, substeps: int, tol: float, max_iter: int, stop) -> None:
        import casadi as ca

        from .shooting_callbacks import stop_callback
        from .shooting_dynamics import shooting_step

        n = self.n = robot.nv
        self.nodes, self.substeps = nodes, substeps
        step = shooting_step(robot.model, substeps)
        X = ca.MX.sym("X", 2 * n, nodes + 1)
        U = ca.MX.sym("U", n, nodes)
        T = ca.MX.sym("T")
        ends = ca.MX.sym("ends", 4 * n)  # (q0, 0, q_target, 0)
        X_next = step.map(nodes)(X[:, :-1], U, ca.repmat(T / nodes, 1, nodes))
        g = ca.vertcat(ca.vec(X[:, 1:] - X_next), X[:, 0] - ends[: 2 * n], X[:, -1] - ends[2 * n :])
        w = ca.vertcat(ca.vec(X), ca.vec(U), T)
        self._stop = stop_callback(stop, {"x": w.numel(), "g": g.numel(), "p": 4 * n})
        opts = {
            "ipopt.hessian_approximation": "limited-memory",
            "ipopt.tol": tol,
            "ipopt.bound_relax_factor": 0.0,  # torques strictly within the limits
            "ipopt.max_iter": max_iter,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "show_eval_warnings": False,  # a NaN in a trial step is IPOPT's to handle, not a line
            "iteration_callback": self._stop,  # kept alive by this object
        }
        self._solver = ca.nlpsol("min_time", "ipopt", {"x": w, "f": T, "g": g, "p": ends}, opts)

    def solve(self, q0, q_target, tau_max, guess: Guess, label: str) -> Solved:
        """IPOPT from ``guess``; the report and the solution."""
        n, nodes = self.n, self.nodes
        nx = 2 * n * (nodes + 1)
        w0 = np.concatenate([guess.states.ravel(), guess.torques.ravel(), [guess.time]])
        lbw = np.concatenate([np.full(nx, -np.inf), np.tile(-tau_max, nodes), [1e-3]])
        ubw = np.concatenate([np.full(nx, np.inf), np.tile(tau_max, nodes), [1e3]])
        ends = np.concatenate([q0, np.zeros(n), q_target, np.zeros(n)])
        with np.errstate(all="ignore"):  # overflowing trial steps: IPOPT backs off or says
            sol = self._solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0, p=ends)
        stats = self._solver.stats()
        w = np.array(sol["x"]).reshape(-1)
        # CasADi's vec is column-major: one node per row.
        solution = Guess(float(w[-1]), w[:nx].reshape(nodes + 1, 2 * n),
                         w[nx : nx + n * nodes].reshape(nodes, n))  # fmt: skip
        start = ShootingStart(
            label=label,
            nodes=nodes,
            substeps=self.substeps,
            time=solution.time,
            status=str(stats.get("return_status", "")),
            success=bool(stats.get("success", False)),
            iterations=int(stats.get("iter_count", 0)),
        )
        return Solved(start, solution)


def guesses(
    robot, q0, q_target, tau_max, nodes: int, t0: float, factors: Sequence[float]
) -> Iterator[tuple[str, Guess]]:
    """``(label, guess)`` of each start (module docstring), on ``nodes`` intervals."""
    dq = q_target - q0
    s = np.linspace(0.0, 1.0, nodes + 1)
    for factor in factors:
        T = factor * t0
        blend = s**3 * (10 - 15 * s + 6 * s**2)
        Q = q0 + np.outer(blend, dq)
        V = np.outer(30 * s**2 * (1 - s) ** 2 / T, dq)
        A = np.outer(60 * s * (1 - s) * (1 - 2 * s) / T**2, dq)
        U = np.array([robot.inverse_dynamics(Q[k], V[k], A[k]) for k in range(nodes)])
        label = "quintic, T0" if factor == 1.0 else f"quintic, {factor:g} T0"
        yield label, Guess(T, np.hstack([Q, V]), np.clip(U, -tau_max, tau_max))
    position = np.where(s < 0.5, 2 * s**2, 1 - 2 * (1 - s) ** 2)
    speed = np.where(s < 0.5, 4 * s, 4 * (1 - s)) / t0
    middle = 0.5 * (s[:-1] + s[1:])
    U = np.where((middle < 0.5)[:, None], 1.0, -1.0) * np.sign(dq) * tau_max
    Q, V = q0 + np.outer(position, dq), np.outer(speed, dq)
    yield "bang-bang, T0", Guess(t0, np.hstack([Q, V]), U)


def resample(solved: Solved, nodes: int) -> Guess:
    """``solved``'s solution on ``nodes`` intervals (module docstring)."""
    X, U = solved.solution.states, solved.solution.torques
    old = U.shape[0]
    s, s_old = np.linspace(0.0, 1.0, nodes + 1), np.linspace(0.0, 1.0, old + 1)
    states = np.column_stack([np.interp(s, s_old, X[:, j]) for j in range(X.shape[1])])
    middle = 0.5 * (s[:-1] + s[1:])
    held = np.minimum((middle * old).astype(int), old - 1)
    return Guess(solved.solution.time, states, U[held])
