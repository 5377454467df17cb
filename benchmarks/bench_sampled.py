"""Benchmark: sampled control (zero-order hold at 1 kHz) against a plain Python loop.

Scenario (``--case``), 5 s of the paper's step (g = 10 m/s^2, q0 = (-pi/2, pi/2),
q_ref = (pi/2, -pi/2)), the law evaluated at ``--control-rate`` Hz (1000 by
default) and its torque held over the period, outputs every 1 ms: what
``twolink-pin simulate --control-rate 1000`` runs.

- ``mpc`` (default): the paper's MPC (w0 = 3.5 rad/s, zeta = 0.9) under computed torque;
- ``pid``: the PID of ``kind = "pid"`` (w0 = 3.5, triple pole) with anti-windup and
  torques clipped at 100 N m (``IntegralComputedTorque``), as in the robust scenarios;
- ``friction``: that PID on a plant with viscous 0.5 N m s/rad and Karnopp Coulomb
  0.5 N m friction (``examples/scenarios/robust_friction.toml``).

What is timed:

- **ours**: :func:`twolink_pin.simulate` with ``control_rate`` (adaptive
  Dormand-Prince 5(4) at its default tolerances, no step longer than a period),
  torques held, end effector recorded;
- **ours_plain**: the same call with every fast path off
  (``fast_paths.disabled()``: one ``integrate_interval`` call a period);
- **ours_python_held**: the same call with the held loop's periods in Python
  (the compiled periods of ``simulation/held_kernel.py`` off; ``compiled_periods``
  says whether the case has them);
- **baseline**: the zero-order-hold loop a user writes: per period, the law on
  plain numpy (``v = k1 (q_d - q) - k2 qd``, or the PID with its integral,
  clipping and clamping), ``tau = rnea(q, qd, v)`` (the same Pinocchio calls),
  then one classical RK4 step over the period with the plant's forward dynamics
  (``aba``, or the Karnopp law written in numpy with masks and block solves:
  ``user_friction``), four evaluations, the state stored at every period's start.

All are timed alternately in one process; each figure is the median of
``--repeats`` runs and the spread is the smallest and largest ratio of the
interleaved rounds. Prints ``name: value`` lines, the headline ``speedup``
(baseline / ours) last.

Run: ``python benchmarks/bench_sampled.py [--case mpc|pid|friction] [--repeats 9] [--quick]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial

import numpy as np
import pinocchio as pin
from twolink_pin.controllers import (
    PID,
    AnalyticMPC,
    ComputedTorque,
    IntegralActionSettings,
    IntegralComputedTorque,
)

from twolink_pin import PAPER_GRAVITY, SimulationOptions, fast_paths, load_two_link, simulate
from twolink_pin.simulation import intervals
from twolink_pin.simulation.held_kernel import held_kernel
from twolink_pin.simulation.plant import Friction, Plant

Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])
#: The torque limit of the PID cases [N m] (the URDF's effort limit).
TAU_MAX = 100.0
CASES = ("mpc", "pid", "friction")


def run_ours(robot, controller, duration: float, rate: float):
    options = SimulationOptions(duration=duration, control_rate=rate)
    return simulate(robot, controller, Q_REF, Q0, options=options)


def run_plain(robot, controller, duration: float, rate: float):
    with fast_paths.disabled():
        return run_ours(robot, controller, duration, rate)


def run_python_held(robot, controller, duration: float, rate: float):
    """The held loop with every period in Python (the compiled periods off)."""
    compiled = intervals.held_kernel
    intervals.held_kernel = lambda plant: None
    try:
        return run_ours(robot, controller, duration, rate)
    finally:
        intervals.held_kernel = compiled


def run_baseline(robot, k1: float, k2: float, duration: float, rate: float):
    """Zero-order hold with one RK4 step a period; ``(q, v, tau)`` at each period's start."""
    model, data = robot.model, robot.data
    rnea, aba = pin.rnea, pin.aba
    h = 1.0 / rate
    n = int(round(duration * rate))
    Q, V, T = np.empty((n + 1, 2)), np.empty((n + 1, 2)), np.empty((n + 1, 2))
    q, v = Q0.copy(), np.zeros(2)
    tau = np.zeros(2)
    for k in range(n):
        Q[k], V[k] = q, v
        tau = rnea(model, data, q, v, k1 * (Q_REF - q) - k2 * v)
        T[k] = tau
        a1 = aba(model, data, q, v, tau)
        q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
        a2 = aba(model, data, q2, v2, tau)
        q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = aba(model, data, q3, v3, tau)
        q4, v4 = q + h * v3, v + h * a3
        a4 = aba(model, data, q4, v4, tau)
        q = q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    Q[n], V[n], T[n] = q, v, tau
    return Q, V, T


def run_pid_baseline(robot, forward, gains, duration: float, rate: float):
    """The PID loop a user writes: per period ``v = kp e + ki z + kd (-qd)``, ``tau =
    rnea(q, qd, v)`` clipped at ``TAU_MAX`` (the integral held while clipped and
    ``e z >= 0``), ``z += h e``, then one RK4 step of ``forward(q, qd, tau)``."""
    model, data = robot.model, robot.data
    rnea = pin.rnea
    kp, ki, kd = gains
    h = 1.0 / rate
    n = int(round(duration * rate))
    Q, V, T = np.empty((n + 1, 2)), np.empty((n + 1, 2)), np.empty((n + 1, 2))
    q, v, z = Q0.copy(), np.zeros(2), np.zeros(2)
    tau = np.zeros(2)
    for k in range(n):
        Q[k], V[k] = q, v
        e = Q_REF - q
        tau = rnea(model, data, q, v, kp * e + ki * z - kd * v)
        if np.any(np.abs(tau) > TAU_MAX):
            tau = np.clip(tau, -TAU_MAX, TAU_MAX)
            e = np.where(e * z >= 0.0, 0.0, e)
        z = z + h * e
        T[k] = tau
        a1 = forward(q, v, tau)
        q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
        a2 = forward(q2, v2, tau)
        q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = forward(q3, v3, tau)
        q4, v4 = q + h * v3, v + h * a3
        a4 = forward(q4, v4, tau)
        q = q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    Q[n], V[n], T[n] = q, v, tau
    return Q, V, T


def user_friction(robot, friction: Friction):
    """The Karnopp law as a user writes it in numpy (masks, block solves with ``M``), as
    ``forward(q, qd, tau) -> qdd``: the baseline's plant, the same law as ours."""
    model, data = robot.model, robot.model.createData()
    b, tau_c = friction.per_joint(robot.nv)
    band, rate = friction.stick_velocity, 1.0 / friction.stick_time

    def forward(q, v, tau):
        viscous = b * v
        stuck = (tau_c > 0.0) & (np.abs(v) < band)
        coulomb = tau_c * np.sign(v)
        if not np.any(stuck):
            return pin.aba(model, data, q, v, tau - viscous - coulomb)
        M = pin.crba(model, data, q)
        u = tau - pin.nonLinearEffects(model, data, q, v) - viscous
        while np.any(stuck):
            S, F = np.flatnonzero(stuck), np.flatnonzero(~stuck)
            qdd = np.empty_like(v)
            qdd[S] = -v[S] * rate
            if F.size:
                rhs = u[F] - coulomb[F] - M[np.ix_(F, S)] @ qdd[S]
                qdd[F] = np.linalg.solve(M[np.ix_(F, F)], rhs)
            hold = u[S] - M[S] @ qdd
            excess = np.abs(hold) / tau_c[S]
            worst = int(np.argmax(excess))
            if excess[worst] <= 1.0:
                return qdd
            stuck[S[worst]] = False
            coulomb[S[worst]] = tau_c[S[worst]] * np.sign(hold[worst])
        return np.linalg.solve(M, u - coulomb)

    return forward


def case_runs(case: str, duration: float, rate: float):
    """``(name -> run)`` of the case: ours, ours_plain and the baseline."""
    robot = load_two_link(gravity=PAPER_GRAVITY)
    if case == "mpc":
        outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
        controller = ComputedTorque(robot, outer)
        k1, k2 = float(outer.k1), float(outer.k2)
        plant = robot

        def baseline():
            return run_baseline(robot, k1, k2, duration, rate)

    else:
        robot_data = (robot.model, robot.model.createData())
        pid = PID.from_natural_frequency(3.5)
        controller = IntegralComputedTorque(robot, pid, IntegralActionSettings(tau_max=TAU_MAX))
        friction = Friction(viscous=0.5, coulomb=0.5) if case == "friction" else None
        plant = Plant(robot, friction)
        forward = user_friction(robot, friction) if friction else partial(pin.aba, *robot_data)
        gains = pid.gains(2)

        def baseline():
            return run_pid_baseline(robot, forward, gains, duration, rate)

    return plant, {
        "ours": lambda: run_ours(plant, controller, duration, rate),
        "ours_plain": lambda: run_plain(plant, controller, duration, rate),
        "ours_python_held": lambda: run_python_held(plant, controller, duration, rate),
        "baseline": baseline,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="interleaved rounds (median)")
    parser.add_argument("--control-rate", type=float, default=1000.0, help="[Hz]")
    parser.add_argument("--case", choices=CASES, default="mpc", help="law and plant (docstring)")
    parser.add_argument(
        "--quick", action="store_true", help="a 0.5-s run, 3 rounds (a smoke test, not a figure)"
    )
    args = parser.parse_args()
    duration, repeats = (0.5, 3) if args.quick else (5.0, args.repeats)
    if not args.quick and repeats < 5:
        parser.error(f"--repeats {repeats}: expected at least 5 (a median of fewer is noise)")
    rate = args.control_rate
    if abs(rate * 1e-3 - round(rate * 1e-3)) > 1e-9 and abs(1e3 / rate - round(1e3 / rate)) > 1e-9:
        parser.error(f"--control-rate {rate:g}: expected a multiple or divisor of 1000 Hz")

    case_plant, runs = case_runs(args.case, duration, rate)
    if not isinstance(case_plant, Plant):
        case_plant = Plant(case_plant)
    results = {name: run() for name, run in runs.items()}  # warm-up
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            results[name] = run()
            times[name].append(time.perf_counter() - start)

    ours, plain = results["ours"], results["ours_plain"]
    Qb, Vb, _ = results["baseline"]
    step = max(1, int(round(1e-3 * rate)))  # baseline rows at the 1-ms samples
    n = min(len(ours.t), len(Qb[::step]))
    state_diff = max(
        np.abs(ours.q[:n] - Qb[::step][:n]).max(), np.abs(ours.v[:n] - Vb[::step][:n]).max()
    )
    plain_diff = max(np.abs(ours.q - plain.q).max(), np.abs(ours.tau - plain.tau).max())
    med = {name: statistics.median(t) for name, t in times.items()}
    ratios = [b / o for b, o in zip(times["baseline"], times["ours"])]
    ratios_plain = [p / o for p, o in zip(times["ours_plain"], times["ours"])]
    ratios_python = [p / o for p, o in zip(times["ours_python_held"], times["ours"])]
    periods = int(round(duration * rate))
    print(
        f"scenario: {args.case}, {duration:g} s, control at {rate:g} Hz "
        f"(zero-order hold), outputs every 1 ms, median of {repeats} interleaved rounds"
    )
    print(f"periods: {periods}")
    print(f"ours_ms: {med['ours'] * 1e3:.2f}")
    print(f"ours_plain_ms: {med['ours_plain'] * 1e3:.2f}")
    print(f"ours_python_held_ms: {med['ours_python_held'] * 1e3:.2f}")
    print(f"compiled_periods: {held_kernel(case_plant) is not None}")
    print(f"baseline_ms: {med['baseline'] * 1e3:.2f}")
    print(f"ours_us_per_period: {med['ours'] / periods * 1e6:.2f}")
    print(f"baseline_us_per_period: {med['baseline'] / periods * 1e6:.2f}")
    print(f"max_state_difference_vs_baseline: {state_diff:.3e}")
    print(f"max_difference_vs_plain: {plain_diff:.3e}")
    print(
        f"speedup_vs_python_held: {statistics.median(ratios_python):.2f} "
        f"[{min(ratios_python):.2f} .. {max(ratios_python):.2f}]"
    )
    print(
        f"speedup_vs_plain: {statistics.median(ratios_plain):.2f} "
        f"[{min(ratios_plain):.2f} .. {max(ratios_plain):.2f}]"
    )
    print(f"speedup: {statistics.median(ratios):.2f} [{min(ratios):.2f} .. {max(ratios):.2f}]")


if __name__ == "__main__":
    main()
