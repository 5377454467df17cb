"""Stored solutions of the minimum-time problem: never a stale result.

A solution is stored under the SHA-256 of everything that changes the answer
(:func:`problem_key`): the robot's model as Pinocchio serializes it (every
placement, inertia, armature, joint and the gravity, to 17 digits), the
maneuver and the limits (exact, as hexadecimal floats), the transcription
(intervals, RK4 steps), IPOPT's tolerance and iteration cap, the first guess
of the time, the source of the modules that solve it (:data:`SOURCES`: the
search, the transcription and its first guesses, the symbolic dynamics, the
traced RNEA) and the versions of
CasADi (with its IPOPT), Pinocchio and numpy. A change of any of them changes
the key, and the problem is solved again.

A stored solution keeps the torques of the best solve, its time and IPOPT's
report. It is used only after it is checked here, on this machine: the torques
within the limits, and ``nodes x substeps`` RK4 steps of Pinocchio's ABA from
``q0`` at rest landing at ``q_target`` at rest within :data:`LANDING_ATOL`;
the states of the result are those of this integration.

The stored solutions live in :mod:`.min_time_solutions` (the paper's
Section 5 problem, which ``twolink-pin reproduce`` asks for), written by
``python -m twolink_pin.studies.min_time --write-solutions``;
``tests/test_min_time_cache.py`` checks that each still has the key of its
problem and equals a fresh solve. A cache is a fast path
(:mod:`twolink_pin.fast_paths`): ``TWOLINK_PIN_FAST_PATHS=0`` solves every time.
"""

from __future__ import annotations

import hashlib
import json
from importlib import metadata
from pathlib import Path

import numpy as np

from .min_time_result import MinimumTimeResult, ShootingStart

#: Version of the key's layout.
FORMAT = 1
#: The modules whose source fixes the answer (relative to the package root).
SOURCES: tuple[str, ...] = (
    "studies/min_time.py",
    "studies/min_time_transcription.py",
    "studies/shooting_dynamics.py",
    "models/batch_dynamics.py",
    "models/tracing.py",
)
#: A stored solution replayed here must land this close to the target [rad, rad/s]:
#: IPOPT's constraint tolerance, with room for another machine's last bits.
LANDING_ATOL = 1e-6

_PACKAGE = Path(__file__).resolve().parent.parent


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "none"


def problem_key(robot, q0, q_target, tau_max, settings: dict) -> str:
    """SHA-256 of everything that changes the solution (module docstring).

    ``settings``: the solver's arguments (nodes, substeps, tol, max_iter, initial_time).
    """
    import pinocchio as pin

    sources = hashlib.sha256()
    for name in SOURCES:
        sources.update((_PACKAGE / name).read_bytes())
    doc = {
        "format": FORMAT,
        "model": hashlib.sha256(robot.model.saveToString().encode()).hexdigest(),
        "q0": [float(x).hex() for x in q0],
        "q_target": [float(x).hex() for x in q_target],
        "tau_max": [float(x).hex() for x in tau_max],
        "settings": {
            k: (float(v).hex() if isinstance(v, float) else v) for k, v in settings.items()
        },
        "sources": sources.hexdigest(),
        "versions": [_version("casadi"), pin.__version__, np.__version__],
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def entry(result: MinimumTimeResult) -> dict:
    """What is stored of a result: its time, torques and IPOPT's report."""
    return {
        "time": result.time,
        "tau": result.tau.tolist(),
        "status": result.status,
        "success": result.success,
        "iterations": result.iterations,
        "substeps": result.substeps,
        "starts": [s.as_dict() for s in result.starts],
    }


def lookup(key: str, robot, q0, q_target, tau_max) -> MinimumTimeResult | None:
    """The stored solution of the problem ``key``, checked here, or ``None``.

    ``None`` also when a stored solution does not pass the checks of the module
    docstring: the problem is then solved.
    """
    from .min_time_solutions import SOLUTIONS_JSON

    stored = json.loads(SOLUTIONS_JSON).get(key)
    if stored is None:
        return None
    tau = np.asarray(stored["tau"], dtype=float)
    time, substeps = float(stored["time"]), int(stored["substeps"])
    n = robot.nv
    if tau.ndim != 2 or tau.shape[1] != n or np.any(np.abs(tau) > tau_max):
        return None
    states = replay(robot, q0, tau, time, substeps)
    target = np.concatenate([q_target, np.zeros(n)])
    if not np.all(np.abs(states[-1] - target) <= LANDING_ATOL):
        return None
    return MinimumTimeResult(
        time=time,
        t=np.linspace(0.0, time, tau.shape[0] + 1),
        q=states[:, :n],
        v=states[:, n:],
        tau=tau,
        tau_max=np.asarray(tau_max, dtype=float),
        status=str(stored["status"]),
        success=bool(stored["success"]),
        iterations=int(stored["iterations"]),
        substeps=substeps,
        starts=tuple(ShootingStart(**s) for s in stored["starts"]),
        cached=True,
    )


def replay(robot, q0, tau, time: float, substeps: int) -> np.ndarray:
    """States ``(nodes + 1, 2 nv)`` at the nodes: RK4 steps of Pinocchio's ABA from rest
    at ``q0``, the torque ``tau[k]`` held on interval ``k`` (the problem's transcription)."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    nodes = tau.shape[0]
    hs = time / nodes / substeps
    q, v = np.asarray(q0, dtype=float).copy(), np.zeros(robot.nv)
    states = [np.concatenate([q, v])]
    for u in np.asarray(tau, dtype=float):
        for _ in range(substeps):
            a1 = pin.aba(model, data, q, v, u).copy()
            q2, v2 = q + 0.5 * hs * v, v + 0.5 * hs * a1
            a2 = pin.aba(model, data, q2, v2, u).copy()
            q3, v3 = q + 0.5 * hs * v2, v + 0.5 * hs * a2
            a3 = pin.aba(model, data, q3, v3, u).copy()
            q4, v4 = q + hs * v3, v + hs * a3
            a4 = pin.aba(model, data, q4, v4, u).copy()
            q = q + hs / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + hs / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        states.append(np.concatenate([q, v]))
    return np.array(states)


def solutions_source(entries: dict[str, dict]) -> str:
    """The text of :mod:`.min_time_solutions` holding ``entries`` (key: :func:`entry`)."""
    text = json.dumps(entries, indent=1, sort_keys=True)
    return "\n".join(
        [
            '"""Stored minimum-time solutions (:mod:`.min_time_cache`): JSON, keyed by problem.',
            "",
            "Written by ``python -m twolink_pin.studies.min_time --write-solutions``; do not edit.",
            '"""',
            "",
            f'SOLUTIONS_JSON = """{text}"""',
            "",
        ]
    )
