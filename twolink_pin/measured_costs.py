"""Machine-measured costs that choose between a fast path and the plain one.

A fast path (see :mod:`twolink_pin.fast_paths`) computes what its plain path
computes; which of the two runs for a given size is decided by a cost model
whose constants were measured on one machine. They are collected here, each
with the machine, the benchmark and the date that measured it, so that a
reader knows what to re-measure on another machine (a wrong constant only
picks the slower of two paths that give the same numbers, to tolerance).

The machine, for every constant below: the project's shared build machine,
an Intel Xeon @ 2.00 GHz (x86_64) with 2 cores, Python 3.11, numpy 2.4,
Pinocchio 4.1.0 (its OpenMP build), the other core usually busy.

Traced RNEA against ``pin.rneaInParallel`` (used by
:meth:`twolink_pin.models.batch_dynamics.BatchInverseDynamics.pays_off`): a
pass over ``N`` states of ``ops`` numpy operations is expected to cost
``ops * (TRACED_ARRAY_OP_US + TRACED_ELEMENT_NS * 1e-3 * N)`` [us], Pinocchio's
batched RNEA ``PINOCCHIO_RNEA_US * N * nv`` [us]. With these values the paper's
arm (40 operations, ``nv = 2``) pays off from 84 states, a UR5 (579, 6) from
1110; a Panda (1230, 7) never does.

Dates: the values in use were measured on 2026-12-13, when the traced RNEA was
written (commit 84c7e5b; that timing script was not kept).
``benchmarks/bench_batch_rnea.py`` measures them again and prints its fits
beside them: on 2026-12-17, with a load average of 4 on the 2 cores, every
cost came out 1.6-2.9 times higher, Pinocchio's the most, so the values were
kept (under load they choose the same path, or the traced one where it is
faster still).
"""

from __future__ import annotations

import os

#: Fixed cost of one numpy operation of the traced RNEA pass, beside its
#: elements [us]. 2026-12-13 (``benchmarks/bench_batch_rnea.py``
#: 2026-12-17, loaded: 0.82).
TRACED_ARRAY_OP_US: float = 0.5
#: Cost of one element (one state) of a numpy operation of the traced pass [ns].
#: 2026-12-13 (``benchmarks/bench_batch_rnea.py`` 2026-12-17, loaded: 2.2).
TRACED_ELEMENT_NS: float = 1.0
#: Cost of ``pin.rneaInParallel`` with one thread per state and joint [us]
#: (N = 5001; the largest of the robots above). 2026-12-13
#: (``benchmarks/bench_batch_rnea.py`` 2026-12-17, loaded: 0.40).
PINOCCHIO_RNEA_US: float = 0.14
#: Fewest states for which the traced RNEA is considered at all (and built, on
#: first use): below, the cost model above picks it for no robot of the
#: registry (the paper's arm, the cheapest per state, needs 84). Derived from
#: the three constants above, 2026-12-13.
MIN_TRACED_STATES: int = 64
#: OpenMP threads of ``pin.rneaInParallel``/``abaInParallel``: half the cores.
#: Threads that wait for a busy core spin: 5001 states of the paper's arm took
#: 4.1 ms with two threads and 2.3 ms with one while the other core was busy
#: (measured when the batched RNEA was added, commit cbbb806, 2026-12-13).
BATCH_THREADS: int = max(1, (os.cpu_count() or 1) // 2)

__all__ = [
    "BATCH_THREADS",
    "MIN_TRACED_STATES",
    "PINOCCHIO_RNEA_US",
    "TRACED_ARRAY_OP_US",
    "TRACED_ELEMENT_NS",
]
