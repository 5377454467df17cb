"""Benchmark: our closed-loop simulator against scipy's DOP853 on the same dynamics.

Scenario: the paper's MPC run (w0 = 3.5 rad/s, zeta = 0.9, g = 10 m/s^2,
q0 = (-pi/2, pi/2), q_ref = (pi/2, -pi/2)), 5 s, outputs every 1 ms.

- **ours**: :func:`twolink_pin.simulate` with its default settings (adaptive
  Dormand-Prince 5(4), control law inside every stage, dense output, torques
  and end-effector positions at the samples from one vectorized RNEA pass);
  ``ours_no_ee`` is the same call with ``record_ee=False`` (the end effector
  is not part of the metrics, and the baseline does not record it).
- **baseline**: ``scipy.integrate.solve_ivp(method="DOP853", rtol=1e-10,
  atol=1e-12, t_eval=...)`` on the same Pinocchio model, with the control law
  ``v = k1 (q_d - q) - k2 qd``, ``tau = rnea(q, qd, v)``, ``qdd = aba(q, qd, tau)``
  written inline in the right-hand side, then the torque at every sample, which
  the metrics need: one ``rnea`` call per sample as a solve_ivp user writes it
  (``baseline``), and also with ``RobotModel.inverse_dynamics_batch``, the
  vectorized RNEA that ours uses (``baseline_batched``), which isolates the
  integration.

All three are timed alternately in the same process (median of ``--repeats``
runs, at least 5) and every metric of :class:`~twolink_pin.StepMetrics` is
compared. Prints ``name: value`` lines; ``speedup`` is baseline time / our time for
the default call, ``speedup_no_ee`` the same without the end effector, and
``speedup_batched`` the default call against ``baseline_batched``.

Run: ``python benchmarks/bench_simulator.py [--repeats 15]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from twolink_pin.controllers import AnalyticMPC, ComputedTorque

from twolink_pin import PAPER_GRAVITY, SimulationOptions, Trajectory, load_two_link, simulate
from twolink_pin.simulation.metrics import step_metrics

DURATION = 5.0
OUTPUT_DT = 1e-3
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])


def run_ours(robot, controller, record_ee: bool = True) -> Trajectory:
    options = SimulationOptions(duration=DURATION, output_dt=OUTPUT_DT, record_ee=record_ee)
    return simulate(robot, controller, Q_REF, Q0, options=options)


def run_baseline(robot, k1: float, k2: float, batched: bool = False) -> Trajectory:
    model, data = robot.model, robot.data
    rnea, aba = pin.rnea, pin.aba

    def rhs(t, y):
        q, v = y[:2], y[2:]
        v_cmd = k1 * (Q_REF - q) - k2 * v
        tau = rnea(model, data, q, v, v_cmd)
        return np.concatenate([v, aba(model, data, q, v, tau)])

    t_eval = np.arange(int(round(DURATION / OUTPUT_DT)) + 1) * OUTPUT_DT
    y0 = np.concatenate([Q0, np.zeros(2)])
    sol = solve_ivp(
        rhs, (0.0, DURATION), y0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval
    )
    q, v = sol.y[:2].T, sol.y[2:].T
    v_cmd = k1 * (Q_REF - q) - k2 * v
    if batched:
        tau = robot.inverse_dynamics_batch(q, v, v_cmd)
    else:
        tau = np.array([rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, v_cmd)])
    n = len(t_eval)
    return Trajectory(
        t=t_eval, q=q, v=v, tau=tau, v_cmd=v_cmd, q_ref=np.tile(Q_REF, (n, 1)),
        ee=np.full((n, 3), np.nan),
    )  # fmt: skip


def metric_difference(a: Trajectory, b: Trajectory) -> dict[str, float]:
    """Largest difference between the two runs, for every per-joint metric."""
    ma, mb = step_metrics(a).as_dict(), step_metrics(b).as_dict()
    out = {}
    for key, values in ma.items():
        if not isinstance(values, list) or key == "peak_torque_fraction":
            continue  # the band; peak fractions are None without limits
        out[key] = float(np.max(np.abs(np.asarray(values, float) - np.asarray(mb[key], float))))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed runs of each (median)")
    args = parser.parse_args()
    if args.repeats < 5:
        parser.error(f"--repeats {args.repeats}: expected at least 5 (a median of fewer is noise)")

    robot = load_two_link(gravity=PAPER_GRAVITY)
    outer = AnalyticMPC.from_damping(zeta=0.9, w0=3.5)
    controller = ComputedTorque(robot, outer)
    k1, k2 = float(outer.k1), float(outer.k2)
    runs = {
        "ours": lambda: run_ours(robot, controller),
        "ours_no_ee": lambda: run_ours(robot, controller, record_ee=False),
        "baseline": lambda: run_baseline(robot, k1, k2),
        "baseline_batched": lambda: run_baseline(robot, k1, k2, batched=True),
    }
    results = {name: run() for name, run in runs.items()}  # warm-up
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            results[name] = run()
            times[name].append(time.perf_counter() - start)

    ours, base = results["ours"], results["baseline"]
    diffs = metric_difference(ours, base)
    state_err = max(np.abs(ours.q - base.q).max(), np.abs(ours.v - base.v).max())
    med = {name: statistics.median(t) for name, t in times.items()}
    print(
        f"scenario: paper MPC w0=3.5 zeta=0.9, {DURATION:g} s, "
        f"output every {OUTPUT_DT * 1e3:g} ms, median of {args.repeats}; "
        "ours = the default call (end effector recorded), ours_no_ee = record_ee=False"
    )
    print(f"ours_ms: {med['ours'] * 1e3:.2f}")
    print(f"ours_no_ee_ms: {med['ours_no_ee'] * 1e3:.2f}")
    print(f"baseline_ms: {med['baseline'] * 1e3:.2f}")
    print(f"baseline_batched_ms: {med['baseline_batched'] * 1e3:.2f}")
    print(f"max_state_difference: {state_err:.3e}")
    for key, value in diffs.items():
        print(f"max_{key}_difference: {value:.3e}")
    print(f"max_metric_difference: {max(diffs.values()):.3e}")
    print(f"speedup: {med['baseline'] / med['ours']:.2f}")
    print(f"speedup_no_ee: {med['baseline'] / med['ours_no_ee']:.2f}")
    print(f"speedup_batched: {med['baseline_batched'] / med['ours']:.2f}")


if __name__ == "__main__":
    main()
