"""Benchmark: the CLI's start-up against a bare ``python -c "import pinocchio"``.

Every command of ``twolink-pin`` needs Pinocchio (and numpy, which it
imports); anything else imported before the work starts is start-up overhead.
Timed, as fresh processes, alternately, ``--repeats`` times each (median):

- **bare**: ``python -c "import pinocchio"``;
- **help**: ``twolink-pin simulate --controller mpc --help`` (the parser
  and what building it imports: no numpy, no Pinocchio);
- **simulate**: ``twolink-pin simulate --controller mpc --duration 1``,
  a whole command whose simulation is small (1001 samples, ~2 ms): imports,
  parser, loading the bundled arm, the run, the metrics table.

Prints ``name: value`` lines; ``startup_ratio`` (last) is simulate / bare (the
target: at most 1.3), ``help_ratio`` help / bare.

``--baseline-tree DIR`` also times both commands with another checkout of the
package first on the path (``PYTHONPATH=DIR``: e.g. a ``git worktree`` of an
older commit), interleaved with the others in the same rounds, and prints its
ratios as ``baseline_help_ratio`` and ``baseline_startup_ratio``: a before /
after comparison under the same load.

Bytecode: an installed package runs from compiled ``.pyc`` files (pip writes
them at install time). By default the children run with Python's bytecode
cache on, in a temporary folder (``PYTHONPYCACHEPREFIX``, removed afterwards;
``PYTHONDONTWRITEBYTECODE`` is dropped from their environment), and the first,
untimed run of each command fills it. ``--bytecode as-is`` keeps the caller's
environment: with ``PYTHONDONTWRITEBYTECODE=1`` and no cache, every run
compiles every module it imports from source, the whole package included,
which is then most of the difference to the bare import.

Run: ``python benchmarks/bench_startup.py [--repeats 15] [--bytecode cache|as-is]
[--baseline-tree DIR]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

CLI = [sys.executable, "-m", "twolink_pin.cli"]
COMMANDS = {
    "bare": [sys.executable, "-c", "import pinocchio"],
    "help": [*CLI, "simulate", "--controller", "mpc", "--help"],
    "simulate": [*CLI, "simulate", "--controller", "mpc", "--duration", "1"],
}
#: The commands also timed from ``--baseline-tree``.
BASELINE = ("help", "simulate")


def run_once(command: list[str], env: dict[str, str] | None = None) -> float:
    """Wall time [s] of one fresh process; fails loudly if the command fails."""
    start = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, env=env)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="runs of each command (median)")
    parser.add_argument(
        "--bytecode",
        choices=("cache", "as-is"),
        default="cache",
        help="cache: compiled modules reused, as installed (default); as-is: the caller's setting",
    )
    parser.add_argument(
        "--baseline-tree",
        metavar="DIR",
        help="also time help and simulate with this checkout first on PYTHONPATH",
    )
    args = parser.parse_args()
    if args.repeats < 3:
        parser.error(f"--repeats {args.repeats}: expected at least 3")
    if args.baseline_tree is not None and not os.path.isdir(
        os.path.join(args.baseline_tree, "twolink_pin")
    ):
        parser.error(f"--baseline-tree {args.baseline_tree}: expected a folder with twolink_pin/")
    with tempfile.TemporaryDirectory(prefix="bench-startup-pyc-") as cache:
        env = None
        if args.bytecode == "cache":
            env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
            env["PYTHONPYCACHEPREFIX"] = cache
        commands = {name: (command, env) for name, command in COMMANDS.items()}
        if args.baseline_tree is not None:
            base_env = dict(os.environ if env is None else env)
            base_env["PYTHONPATH"] = os.path.abspath(args.baseline_tree)
            for name in BASELINE:
                commands[f"baseline_{name}"] = (COMMANDS[name], base_env)
        times = time_commands(args.repeats, commands)
    med = {name: statistics.median(t) for name, t in times.items()}
    spread = {name: (min(t), max(t)) for name, t in times.items()}
    setting = os.environ.get("PYTHONDONTWRITEBYTECODE") and "no .pyc (PYTHONDONTWRITEBYTECODE)"
    print(f"runs: {args.repeats} of each, interleaved, median [min-max]")
    print(
        "bytecode: "
        + ("cached (a temporary PYTHONPYCACHEPREFIX)" if env else setting or "Python's default")
    )
    for name in times:
        lo, hi = spread[name]
        print(f"{name}_ms: {med[name] * 1e3:.0f} [{lo * 1e3:.0f}-{hi * 1e3:.0f}]")
    if args.baseline_tree is not None:
        print(f"baseline_tree: {args.baseline_tree}")
        print(f"baseline_help_ratio: {med['baseline_help'] / med['bare']:.2f}")
        print(f"baseline_startup_ratio: {med['baseline_simulate'] / med['bare']:.2f}")
    print(f"help_ratio: {med['help'] / med['bare']:.2f}")
    print(f"startup_ratio: {med['simulate'] / med['bare']:.2f}")


def time_commands(
    repeats: int, commands: dict[str, tuple[list[str], dict[str, str] | None]]
) -> dict[str, list[float]]:
    """Wall times [s] of every ``name: (command, environment)``, ``repeats`` rounds,
    interleaved."""
    for command, env in commands.values():  # warm the file cache and the .pyc files
        run_once(command, env)
    times: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(repeats):
        for name, (command, env) in commands.items():
            times[name].append(run_once(command, env))
    return times


if __name__ == "__main__":
    main()
