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

Prints ``name: value`` lines; ``startup_ratio`` (last) is simulate / bare in
wall time (the target: at most 1.3), ``help_ratio`` help / bare; the ``cpu_``
ratios are the same in CPU time (user + system) of the processes, which other
load on the machine disturbs less than the wall time.

``--baseline-tree DIR`` also times both commands with another checkout of the
package (e.g. a ``git worktree`` of an older commit) run from that folder
(``python -m`` puts the working folder first on the path, so the commands of
this checkout run from its root, those of DIR from DIR, with ``PYTHONPATH=DIR``
too), interleaved with the others in the same rounds, and prints its ratios as
``baseline_help_ratio`` and ``baseline_startup_ratio``: a before / after
comparison under the same load. (``twolink_pin.controllers`` and
``twolink_pin.urdf`` come from DIR only where DIR/twolink_pin has them, e.g. as
links to ``../controllers`` and ``../urdf``; else from the installed package.)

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
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLI = [sys.executable, "-m", "twolink_pin.cli"]
COMMANDS = {
    "bare": [sys.executable, "-c", "import pinocchio"],
    "help": [*CLI, "simulate", "--controller", "mpc", "--help"],
    "simulate": [*CLI, "simulate", "--controller", "mpc", "--duration", "1"],
}
#: The commands also timed from ``--baseline-tree``.
BASELINE = ("help", "simulate")
#: The checkout this script belongs to (the working folder of its commands).
ROOT = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    """CPU time [s], user and system, of the finished child processes."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(
    command: list[str], env: dict[str, str] | None = None, cwd: Path = ROOT
) -> tuple[float, float]:
    """Wall and CPU time [s] of one fresh process; fails loudly if the command fails."""
    cpu, start = _children_cpu(), time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, env=env, cwd=cwd)
    elapsed, cpu = time.perf_counter() - start, _children_cpu() - cpu
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return elapsed, cpu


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
        commands = {name: (command, env, ROOT) for name, command in COMMANDS.items()}
        if args.baseline_tree is not None:
            tree = Path(args.baseline_tree).resolve()
            base_env = dict(os.environ if env is None else env)
            base_env["PYTHONPATH"] = str(tree)
            for name in BASELINE:
                commands[f"baseline_{name}"] = (COMMANDS[name], base_env, tree)
        wall, cpu = time_commands(args.repeats, commands)
    setting = os.environ.get("PYTHONDONTWRITEBYTECODE") and "no .pyc (PYTHONDONTWRITEBYTECODE)"
    print(f"runs: {args.repeats} of each, interleaved, median [min-max]")
    print(
        "bytecode: "
        + ("cached (a temporary PYTHONPYCACHEPREFIX)" if env else setting or "Python's default")
    )
    if args.baseline_tree is not None:
        print(f"baseline_tree: {args.baseline_tree}")
    med = {name: statistics.median(t) for name, t in wall.items()}
    cpu_med = {name: statistics.median(t) for name, t in cpu.items()}
    for name, t in wall.items():
        print(f"{name}_ms: {med[name] * 1e3:.0f} [{min(t) * 1e3:.0f}-{max(t) * 1e3:.0f}]")
    for name, t in cpu.items():
        print(f"{name}_cpu_ms: {cpu_med[name] * 1e3:.0f} [{min(t) * 1e3:.0f}-{max(t) * 1e3:.0f}]")
    for prefix, table in (("cpu_", cpu_med), ("", med)):
        if args.baseline_tree is not None:
            ratio = table["baseline_help"] / table["bare"]
            print(f"{prefix}baseline_help_ratio: {ratio:.2f}")
            ratio = table["baseline_simulate"] / table["bare"]
            print(f"{prefix}baseline_startup_ratio: {ratio:.2f}")
        print(f"{prefix}help_ratio: {table['help'] / table['bare']:.2f}")
        print(f"{prefix}startup_ratio: {table['simulate'] / table['bare']:.2f}")


def time_commands(
    repeats: int, commands: dict[str, tuple[list[str], dict[str, str] | None, Path]]
) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Wall and CPU times [s] of every ``name: (command, environment, folder)``,
    ``repeats`` rounds, interleaved."""
    for command, env, cwd in commands.values():  # warm the file cache and the .pyc files
        run_once(command, env, cwd)
    wall: dict[str, list[float]] = {name: [] for name in commands}
    cpu: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(repeats):
        for name, (command, env, cwd) in commands.items():
            elapsed, used = run_once(command, env, cwd)
            wall[name].append(elapsed)
            cpu[name].append(used)
    return wall, cpu


if __name__ == "__main__":
    main()
