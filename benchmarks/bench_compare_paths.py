"""Benchmark: ``twolink-pin compare`` of the example scenarios against another checkout.

The offset-free constrained MPC (``robust_mismatch.toml``: its disturbance
observer's RK4 prediction, 40 solves of ``M a = tau - C - G`` a control period)
and the adaptive laws (``adaptive_payload.toml``, ``adaptive_ur5.toml``: the
regressor and the projection of the estimate every period) and the PID and LQI
at 1 kHz on the Karnopp friction plant (``robust_friction.toml``) are the costs of
these commands. Each is run as a fresh process with this checkout and with
``--baseline-tree DIR`` (another checkout, e.g. ``git worktree add DIR HEAD``
before a change, with links ``DIR/twolink_pin/controllers -> ../controllers``
and ``DIR/twolink_pin/urdf -> ../urdf``), alternately, ``--repeats`` times each,
from a folder outside both (``PYTHONPATH`` picks the checkout).

Prints per scenario the median CPU time (user + system of the child, which the
other load on a shared machine disturbs less than the wall time) of each, their
spread (min-max), ``ratio`` = baseline / this checkout, and whether the two
printed tables are byte-identical (``same_output``), then the load (``uptime``).

Run: ``python benchmarks/bench_compare_paths.py --baseline-tree DIR [--repeats 3]
[--scenario NAME ...]``
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("robust_mismatch", "robust_friction", "adaptive_payload", "adaptive_ur5")


def _run(tree: Path, scenario: Path, cwd: str) -> tuple[float, bytes]:
    """CPU seconds (user + system) of one ``compare`` run with ``tree`` first on the path."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    code = "import sys; from twolink_pin.cli import main; sys.exit(main())"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(
        [sys.executable, "-c", code, "compare", str(scenario)],
        cwd=cwd, env=env, capture_output=True, check=True,
    ).stdout  # fmt: skip
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-tree", type=Path, required=True)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenario", action="append", choices=SCENARIOS)
    args = parser.parse_args()
    trees = {"baseline": args.baseline_tree.resolve(), "new": ROOT}
    with tempfile.TemporaryDirectory() as cwd:
        for name in args.scenario or SCENARIOS:
            path = ROOT / "examples" / "scenarios" / f"{name}.toml"
            times: dict[str, list[float]] = {"baseline": [], "new": []}
            outputs: dict[str, set[bytes]] = {"baseline": set(), "new": set()}
            for _ in range(args.repeats):
                for which, tree in trees.items():
                    cpu, out = _run(tree, path, cwd)
                    times[which].append(cpu)
                    outputs[which].add(out)
            median = {k: statistics.median(v) for k, v in times.items()}
            for which in trees:
                spread = f"{min(times[which]):.2f}-{max(times[which]):.2f}"
                print(f"{name}.{which}_cpu_s: {median[which]:.2f} (spread {spread})")
            print(f"{name}.ratio: {median['baseline'] / median['new']:.2f}")
            same = len(outputs["baseline"] | outputs["new"]) == 1
            print(f"{name}.same_output: {same}", flush=True)
    print("load:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
