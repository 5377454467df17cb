"""Benchmark: the CLI's start-up against a bare ``python -c "import pinocchio"``.

Every command of ``twolink-pin`` needs Pinocchio (and numpy, which it
imports); anything else imported before the work starts is start-up overhead.
Timed, as fresh processes, alternately, ``--repeats`` times each (median):

- **bare**: ``python -c "import pinocchio"``;
- **help**: ``twolink-pin simulate --controller mpc --help`` (the parser
  and what building it imports);
- **simulate**: ``twolink-pin simulate --controller mpc --duration 0.01``,
  a whole command whose simulation is negligible (11 samples): imports,
  parser, loading the bundled arm, a 10-ms run, the metrics table.

Prints ``name: value`` lines; ``startup_ratio`` (last) is simulate / bare, the
issue's measure ("at most 1.5x"), ``help_ratio`` help / bare.

Run: ``python benchmarks/bench_startup.py [--repeats 15]``
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

CLI = [sys.executable, "-m", "twolink_pin.cli"]
COMMANDS = {
    "bare": [sys.executable, "-c", "import pinocchio"],
    "help": [*CLI, "simulate", "--controller", "mpc", "--help"],
    "simulate": [*CLI, "simulate", "--controller", "mpc", "--duration", "0.01"],
}


def run_once(command: list[str]) -> float:
    """Wall time [s] of one fresh process; fails loudly if the command fails."""
    start = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="runs of each command (median)")
    args = parser.parse_args()
    if args.repeats < 3:
        parser.error(f"--repeats {args.repeats}: expected at least 3")
    for command in COMMANDS.values():  # warm the file cache and the .pyc files
        run_once(command)
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.repeats):
        for name, command in COMMANDS.items():
            times[name].append(run_once(command))
    med = {name: statistics.median(t) for name, t in times.items()}
    spread = {name: (min(t), max(t)) for name, t in times.items()}
    print(f"runs: {args.repeats} of each, interleaved, median [min-max]")
    for name in COMMANDS:
        lo, hi = spread[name]
        print(f"{name}_ms: {med[name] * 1e3:.0f} [{lo * 1e3:.0f}-{hi * 1e3:.0f}]")
    print(f"help_ratio: {med['help'] / med['bare']:.2f}")
    print(f"startup_ratio: {med['simulate'] / med['bare']:.2f}")


if __name__ == "__main__":
    main()
