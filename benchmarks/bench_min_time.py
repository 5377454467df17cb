"""Benchmark: the minimum-time bound of the paper's Section 5, as ``reproduce`` gets it.

Each figure is one fresh process (imports included: CasADi's alone is 0.3-0.6 s),
the three kinds interleaved, ``--repeats`` rounds, median with the smallest and
largest in brackets:

- **baseline**: the solver before this change, read from git (``--baseline-commit``):
  one start, 40 x 4 RK4 steps, Pinocchio's ABA and its derivatives through Python
  callbacks, a limited-memory Hessian;
- **reproduce**: ``section5_minimum_time()``, the call ``twolink-pin reproduce``
  makes (the modules reproduce imports anyway imported before the clock starts):
  the stored solution of this problem, replayed and checked
  (:mod:`twolink_pin.studies.min_time_cache`);
- **solve**: ``minimum_time(..., cache=False)``: the four starts on 40 x 1 and the
  refinement on 200 x 1, dynamics as CasADi expressions.

Printed: each median [min .. max] in seconds, the minimum time of each, and the
ratios ``baseline / reproduce`` and ``baseline / solve``.

Run: ``python benchmarks/bench_min_time.py [--repeats 3] [--baseline-commit REV]``
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_BASELINE = "273e444"  # the last commit with the callback solver

TIMED = """
import time, sys
sys.path.insert(0, {extra!r})
from twolink_pin.studies.paper import Q0, Q_REF, SECTION5_TAU_MAX, paper_robot
from twolink_pin.studies import paper_outputs  # imported by reproduce in any case
robot = paper_robot()
t = time.perf_counter()
{call}
print(time.perf_counter() - t, result.time)
"""
CALLS = {
    "baseline": "from old_min_time.min_time import minimum_time\n"
    "result = minimum_time(robot, Q0, Q_REF, SECTION5_TAU_MAX)",
    "reproduce": "from twolink_pin.studies.paper_outputs import section5_minimum_time\n"
    "result = section5_minimum_time()",
    "solve": "from twolink_pin.studies.min_time import minimum_time\n"
    "result = minimum_time(robot, Q0, Q_REF, SECTION5_TAU_MAX, cache=False)",
}


def old_package(commit: str, folder: Path) -> None:
    """The baseline's two modules from git, as the package ``old_min_time``."""
    package = folder / "old_min_time"
    package.mkdir()
    (package / "__init__.py").write_text("")
    for name in ("min_time.py", "shooting_callbacks.py"):
        text = subprocess.run(
            ["git", "show", f"{commit}:twolink_pin/studies/{name}"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        text = re.sub(r"from \.\.(\w)", r"from twolink_pin.\1", text)
        text = text.replace("from .. import", "from twolink_pin import")
        (package / name).write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline-commit", default=DEFAULT_BASELINE)
    args = parser.parse_args()
    times: dict[str, list[float]] = {k: [] for k in CALLS}
    bound: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        old_package(args.baseline_commit, Path(tmp))
        env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "0"}
        for _ in range(args.repeats):
            for name, call in CALLS.items():
                script = TIMED.format(extra=tmp, call=call)
                out = subprocess.run(
                    [sys.executable, "-c", script], capture_output=True, text=True, env=env
                )
                if out.returncode:
                    sys.exit(out.stderr)
                seconds, value = map(float, out.stdout.split())
                times[name].append(seconds)
                bound[name] = value
    median = {k: statistics.median(v) for k, v in times.items()}
    for name, values in times.items():
        print(
            f"{name}_s: {median[name]:.3f}  [{min(values):.3f} .. {max(values):.3f}]"
            f"    minimum time {bound[name]:.6f} s"
        )
    ratio = median["baseline"] / median["reproduce"]
    print(f"speedup_reproduce: {ratio:.1f}    baseline / reproduce")
    print(f"speedup_solve: {median['baseline'] / median['solve']:.2f}    baseline / solve")
    print(f"load: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
