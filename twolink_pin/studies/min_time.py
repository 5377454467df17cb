"""The minimum-time rest-to-rest maneuver under torque limits: an upper bound for any controller.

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
forward dynamics, written as CasADi expressions from the project's traced RNEA
(:mod:`.shooting_dynamics`: exact derivatives, no Python in IPOPT's loop);
continuity of the state at the nodes is an equality constraint. IPOPT uses a
limited-memory (L-BFGS) Hessian.

**A local optimum, an upper bound.** The problem is not convex: IPOPT from one
initial guess stops at a local optimum, and another guess can reach a shorter
one. A converged solution is a feasible maneuver, so the true minimum time is
at most its ``T``: a controller can never settle faster than the true minimum,
but it may beat this bound by the gap between the two. The search therefore
starts from several guesses (:data:`START_TIME_FACTORS`: quintic rest-to-rest
blends over ``0.7, 1, 1.5`` times a bang-bang double-integrator estimate
``T0``, and the bang-bang double integrator over ``T0``) on a coarse grid of
:data:`SEARCH_NODES` intervals, then refines the best of them on the asked grid
when that has more intervals (its solution resampled as the first guess). The
result keeps every solve and the spread of the starts' local optima.

Grid. On the paper's maneuver (g = 10, 100 N m) the time falls with the grid:
0.436253 s on 40 x 4, 0.435888 on 100 x 1, 0.435845 on 200 x 1, 0.435834 on
400 x 1 and 800 x 1; the default 200 x 1 is within 1.1e-5 s of the finest at
the cost of 100 x 2. A stored solution of the same problem is used where one
exists (:mod:`.min_time_cache`: keyed on everything that changes the answer,
replayed and checked before use).

This works for any robot of the registry whose configuration is a vector
(``nq == nv``) of revolute or prismatic joints.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError, TwoLinkPinError
from ..models.robot_model import RobotModel
from .min_time_result import MinimumTimeResult, ShootingStart

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Most Runge-Kutta steps ``nodes x substeps`` of a minimum-time problem. Each IPOPT
#: iteration evaluates every step and its derivatives; a solve on 200 x 1 takes 20-60
#: iterations of 5-15 ms here (the whole search, five solves, about 2 s), and one of
#: 10000 steps about 50 times as long per iteration.
MAX_SHOOTING_STEPS: int = 10_000

#: Default number of shooting intervals.
DEFAULT_NODES: int = 200
#: Default Runge-Kutta steps per interval.
DEFAULT_SUBSTEPS: int = 1
#: Intervals (one RK4 step each) of the coarse grid on which the starts search.
SEARCH_NODES: int = 40
#: The starts: quintic blends over these multiples of ``T0``, and a bang-bang guess over ``T0``.
START_TIME_FACTORS: tuple[float, ...] = (1.0, 0.7, 1.5)
#: IPOPT iterations of one solve: converging solves take 15-90 here; a start that has not
#: converged by then is abandoned, so that a search that finds nothing (limits that cannot
#: hold the robot) ends in seconds (a Ctrl-C stops any solve at its next iteration).
MAX_ITER: int = 200


class MinimumTimeError(TwoLinkPinError, RuntimeError):
    """No start of the minimum-time search converged: no maneuver, so no bound.

    Attributes:
        result: the best attempt (``success`` False).
    """

    def __init__(self, message: str, result: MinimumTimeResult) -> None:
        self.result = result
        super().__init__(message)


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
    max_iter: int = MAX_ITER,
    initial_time: float | None = None,
    cache: bool = True,
) -> MinimumTimeResult:
    """The shortest rest-to-rest maneuver found from ``q0`` to ``q_target``, ``|tau| <= tau_max``.

    An upper bound on the true minimum time: the best local optimum of several
    starts (module docstring). ``success`` is False when no start converged
    (the returned attempt is then no bound).

    Args:
        robot: the robot (its gravity included); ``nq == nv`` required.
        q0: initial configuration [rad], at rest.
        q_target: final configuration [rad], at rest.
        tau_max: torque limits [N m], one number or one per joint (> 0, finite).
        nodes: shooting intervals (>= 2).
        substeps: RK4 steps per interval (>= 1); ``nodes x substeps`` at most
            :data:`MAX_SHOOTING_STEPS`.
        tol: IPOPT's convergence tolerance.
        max_iter: IPOPT's iteration cap, per solve.
        initial_time: ``T0`` [s], the time the starts scale; default from a
            bang-bang double integrator with the inertia at ``q0``.
        cache: use a stored solution of this very problem when there is one
            (:mod:`.min_time_cache`; also off with the fast paths).

    Raises:
        ParameterError: a bad size or value (naming the parameter), a problem
            of more than :data:`MAX_SHOOTING_STEPS` RK4 steps, or a robot whose
            configuration is not a vector of revolute or prismatic joints.
    """
    from .. import fast_paths
    from . import min_time_cache

    q0, q_target, tau_max, settings = _problem(
        robot, q0, q_target, tau_max, nodes, substeps, tol, max_iter, initial_time
    )
    if cache and fast_paths.enabled():
        key = min_time_cache.problem_key(robot, q0, q_target, tau_max, settings)
        stored = min_time_cache.lookup(key, robot, q0, q_target, tau_max)
        if stored is not None:
            return stored
    return _search(robot, q0, q_target, tau_max, settings)


def _problem(robot, q0, q_target, tau_max, nodes, substeps, tol, max_iter, initial_time):
    """The arguments of :func:`minimum_time` checked: ``(q0, q_target, tau_max, settings)``."""
    from . import shooting_dynamics

    n = robot.nv
    if not shooting_dynamics.supports(robot.model):
        raise ParameterError(
            "robot", robot.name, "a robot whose configuration is a vector (nq == nv) of "
            f"revolute or prismatic joints: {robot.name} has nq = {robot.nq}, nv = {n}",
        )  # fmt: skip
    q0 = _vector("q0", q0, n)
    q_target = _vector("q_target", q_target, n)
    tau_max = _limits(tau_max, n)
    check_shooting_size(nodes, substeps)
    if not (math.isfinite(tol) and tol > 0):
        raise ParameterError("tol", tol, "a finite number > 0")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ParameterError("max_iter", max_iter, "a whole number >= 1")
    if initial_time is None:
        accel = tau_max / np.diag(robot.mass_matrix(q0))
        initial_time = float(max(2.0 * np.sqrt(np.abs(q_target - q0) / accel).max(), 1e-2))
    elif not (math.isfinite(initial_time) and initial_time > 0):
        raise ParameterError("initial_time", initial_time, "a finite number > 0 [s]")
    settings = {"nodes": nodes, "substeps": substeps, "tol": float(tol), "max_iter": max_iter,
                "initial_time": float(initial_time)}  # fmt: skip
    return q0, q_target, tau_max, settings


def _search(robot, q0, q_target, tau_max, settings: dict) -> MinimumTimeResult:
    """The starts on the search grid, then the best one refined on the asked grid."""
    from .min_time_transcription import Transcription, guesses, resample
    from .shooting_callbacks import stop_requests

    nodes, substeps = settings["nodes"], settings["substeps"]
    tol, max_iter = settings["tol"], settings["max_iter"]
    coarse = nodes > SEARCH_NODES
    grid = (SEARCH_NODES, 1) if coarse else (nodes, substeps)
    starts: list[ShootingStart] = []
    best = None
    with stop_requests() as stopped:
        search = Transcription(robot, *grid, tol, max_iter, stopped)
        for label, guess in guesses(robot, q0, q_target, tau_max, grid[0],
                                    settings["initial_time"], START_TIME_FACTORS):  # fmt: skip
            if stopped():
                break
            solved = search.solve(q0, q_target, tau_max, guess, label)
            starts.append(solved.start)
            if best is None or _better(solved.start, best.start):
                best = solved
        if coarse and best is not None and best.start.success and not stopped():
            fine = Transcription(robot, nodes, substeps, tol, max_iter, stopped)
            best = fine.solve(q0, q_target, tau_max, resample(best, nodes),
                              f"refined from {best.start.label}")  # fmt: skip
            starts.append(best.start)
    if best is None or stopped():  # pragma: no cover - stop_requests has raised the signal
        raise KeyboardInterrupt
    total = sum(s.iterations for s in starts)
    return replace(best.result(tau_max), iterations=total, starts=tuple(starts))


def _better(a: ShootingStart, b: ShootingStart) -> bool:
    """Converged before not converged, then the shorter time."""
    if a.success != b.success:
        return a.success
    return a.time < b.time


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


def bundled_problems() -> list[tuple]:
    """The problems whose solutions ship in :mod:`.min_time_solutions`: ``(robot, q0,
    q_target, tau_max)`` with the default settings. The paper's Section 5 maneuver under
    its 100 N m budget, which ``twolink-pin reproduce`` (and ``min-time --gravity 10
    --tau-max 100``) ask for."""
    from .paper import Q0, Q_REF, SECTION5_TAU_MAX, paper_robot

    return [(paper_robot(), Q0, Q_REF, SECTION5_TAU_MAX)]


def write_solutions() -> Path:
    """Solve :func:`bundled_problems` afresh and write :mod:`.min_time_solutions`."""
    from .min_time_cache import entry, problem_key, solutions_source

    entries = {}
    for robot, *maneuver in bundled_problems():
        q0, q_target, tau_max, settings = _problem(
            robot, *maneuver, DEFAULT_NODES, DEFAULT_SUBSTEPS, 1e-8, MAX_ITER, None
        )
        result = _search(robot, q0, q_target, tau_max, settings)
        if not result.success:
            raise MinimumTimeError(f"no solution to store: {result.status}", result)
        entries[problem_key(robot, q0, q_target, tau_max, settings)] = entry(result)
    path = Path(__file__).with_name("min_time_solutions.py")
    path.write_text(solutions_source(entries))
    return path


if __name__ == "__main__":  # pragma: no cover - python -m twolink_pin.studies.min_time
    import sys

    if sys.argv[1:] != ["--write-solutions"]:
        sys.exit("usage: python -m twolink_pin.studies.min_time --write-solutions")
    print(f"wrote {write_solutions()}")
