"""The result of the minimum-time problem (:mod:`twolink_pin.studies.min_time`): the best
maneuver found and every start that searched for it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class ShootingStart:
    """One IPOPT solve of the minimum-time problem from one initial guess.

    Attributes:
        label: the initial guess (``"quintic, 0.7 T0"``, ``"bang-bang, T0"``, or
            ``"refined from ..."`` for the solve on the final grid).
        nodes: shooting intervals of the solve.
        substeps: RK4 steps per interval.
        time: the maneuver time it reached [s] (a bound only if ``success``).
        status: IPOPT's return status.
        success: True when IPOPT converged.
        iterations: IPOPT iterations.
    """

    label: str
    nodes: int
    substeps: int
    time: float
    status: str
    success: bool
    iterations: int

    def as_dict(self) -> dict:
        return {
            "label": self.label,
            "nodes": self.nodes,
            "substeps": self.substeps,
            "time": self.time,
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
        }


@dataclass(frozen=True)
class MinimumTimeResult:
    """The shortest maneuver found: a local optimum, an upper bound on the true minimum time.

    A converged solution is a feasible maneuver (it reaches the target at rest
    within the limits), so no controller needs more time than ``time`` to be
    optimal; the problem is not convex, and a better maneuver may exist that no
    start found (:attr:`starts`, :attr:`spread`).

    Attributes:
        time: the maneuver time ``T`` [s] of the best converged solve.
        t: node times [s], shape ``(nodes + 1,)``.
        q: configurations at the nodes [rad], ``(nodes + 1, nv)``.
        v: velocities at the nodes [rad/s], ``(nodes + 1, nv)``.
        tau: torque held on each interval [N m], ``(nodes, nv)``.
        tau_max: the limits [N m], ``(nv,)``.
        status: IPOPT's return status of that solve (``"Solve_Succeeded"``...).
        success: True when it converged.
        iterations: IPOPT iterations of all solves together.
        substeps: Runge-Kutta steps per interval.
        starts: every solve, in order: the starts on the search grid, then the
            refinement of the best one on the final grid (when the grids differ).
        cached: True when the result is the stored solution of this very problem
            (:mod:`~twolink_pin.studies.min_time_cache`), re-integrated and checked.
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
    substeps: int = 1
    starts: tuple[ShootingStart, ...] = ()
    cached: bool = False

    @property
    def nodes(self) -> int:
        """Number of shooting intervals."""
        return int(self.tau.shape[0])

    @property
    def saturation(self) -> float:
        """Share of the intervals on which some joint is at its limit (to 0.1 %)."""
        at = np.abs(self.tau) >= (1.0 - 1e-3) * self.tau_max
        return float(np.mean(np.any(at, axis=1)))

    @property
    def search(self) -> tuple[ShootingStart, ...]:
        """The starts on the search grid (the refinement left out)."""
        return tuple(s for s in self.starts if not s.label.startswith("refined"))

    @property
    def spread(self) -> float | None:
        """Largest minus smallest time of the converged starts on the search grid [s]:
        how far apart the local optima they reached lie (``None`` if none converged)."""
        times = [s.time for s in self.search if s.success]
        return max(times) - min(times) if times else None

    def as_dict(self) -> dict:
        """JSON form: time [s], status, the starts, node values and torques."""
        return {
            "time": self.time,
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "nodes": self.nodes,
            "substeps": self.substeps,
            "bound": "upper bound on the minimum time (the best local optimum found)",
            "spread": self.spread,
            "starts": [s.as_dict() for s in self.starts],
            "cached": self.cached,
            "tau_max": self.tau_max.tolist(),
            "saturation": self.saturation,
            "t": self.t.tolist(),
            "q": self.q.tolist(),
            "v": self.v.tolist(),
            "tau": self.tau.tolist(),
        }
