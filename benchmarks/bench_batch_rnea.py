"""Benchmark: the traced RNEA against Pinocchio's batched RNEA, and the cost model's constants.

For each robot (the paper's arm, UR5, Panda) and a few batch sizes ``N``, times
on the same random states, alternately, in one process (best of ``--repeats``):

- ``pinocchio``: ``pin.rneaInParallel`` with one thread (``N`` states in one C++ call);
- ``traced``: :class:`~twolink_pin.models.batch_dynamics.BatchInverseDynamics`
  (Pinocchio's RNEA traced into straight-line numpy over the states).

It then fits the constants of :mod:`twolink_pin.measured_costs`: the cost of
one numpy operation of the traced pass, ``a + b N`` [us] (``a``: its fixed part,
``b``: per state), by least squares over every robot and size, and
Pinocchio's cost per state and joint, and prints them beside the values in use.
Prints ``name: value`` lines.

Run: ``python benchmarks/bench_batch_rnea.py [--repeats 7]``
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import numpy as np
import pinocchio as pin

from twolink_pin import load_robot, measured_costs
from twolink_pin.models.batch_dynamics import BatchInverseDynamics

ROBOTS = ("two_link", "ur5", "panda")
SIZES = (64, 512, 5001)


def best_time(call, repeats: int) -> float:
    """Shortest wall time of ``call()`` over ``repeats`` runs [s]."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - start)
    return best


def states(model: pin.Model, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    q = np.array(
        [pin.integrate(model, pin.neutral(model), rng.normal(size=model.nv)) for _ in range(n)]
    )
    return q, rng.normal(size=(n, model.nv)), rng.normal(size=(n, model.nv))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rows, pinocchio_per_state_joint = [], []
    for name in ROBOTS:
        model = load_robot(name).model
        traced = BatchInverseDynamics(model)
        pool = pin.ModelPool(model, 1)
        for n in SIZES:
            q, v, a = states(model, n)
            columns = tuple(np.ascontiguousarray(x.T) for x in (q, v, a))
            t_pin = best_time(partial(pin.rneaInParallel, 1, pool, *columns), args.repeats)
            t_traced = best_time(partial(traced, q, v, a), args.repeats)
            print(f"{name}_N{n}_pinocchio_us: {1e6 * t_pin:.1f}")
            print(f"{name}_N{n}_traced_us: {1e6 * t_traced:.1f}")
            rows.append((traced.array_ops, n, 1e6 * t_traced))
            if n == SIZES[-1]:
                pinocchio_per_state_joint.append(1e6 * t_pin / (n * model.nv))
    # traced time = ops * (a + b n): least squares over (ops, ops * n).
    A = np.array([[ops, ops * n] for ops, n, _ in rows], dtype=float)
    t = np.array([r[2] for r in rows])
    weights = 1.0 / t  # relative errors
    (a, b), *_ = np.linalg.lstsq(A * weights[:, None], t * weights, rcond=None)
    print(f"fitted_array_op_us: {a:.3f} (in use {measured_costs.TRACED_ARRAY_OP_US})")
    print(f"fitted_element_ns: {1e3 * b:.3f} (in use {measured_costs.TRACED_ELEMENT_NS})")
    print(
        f"pinocchio_us_per_state_joint: {max(pinocchio_per_state_joint):.3f} "
        f"(in use {measured_costs.PINOCCHIO_RNEA_US})"
    )


if __name__ == "__main__":
    main()
