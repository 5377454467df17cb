"""The benchmark scripts run and print their figures (no timing is asserted).

Each script runs in a process of its own for seconds and shares nothing with the others:
each test is a group of its own, spread over the workers (``tests/conftest.py``).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
# The largest metric difference allowed between ours and the reference (rad, s, N m).
METRIC_TARGET = 0.01
#: The held periods in compiled C against the plain path [rad, N m]: rounding only.
KERNEL_TAU_ATOL = 1e-8


def run_script(name: str, *args: str) -> dict[str, str]:
    """Run a benchmark script; its ``name: value`` lines as a dict (in order)."""
    proc = subprocess.run(
        [sys.executable, str(BENCHMARKS / name), *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    return dict(line.split(": ", 1) for line in lines)


def number(text: str) -> float:
    """The leading number of a value such as ``1.234 [1.1-1.5]``."""
    return float(text.split()[0])


@pytest.mark.slow
@pytest.mark.xdist_group("bench_simulator.py")
def test_simulator_benchmark_prints_its_figures_and_agrees_with_the_baseline():
    values = run_script("bench_simulator.py", "--quick")
    for key in ("ours_ms", "ours_no_ee_ms", "baseline_ms", "max_metric_difference", "speedup"):
        assert key in values
    assert list(values)[-1] == "speedup"  # the headline figure is the last line
    assert number(values["ours_ms"]) > 0 and number(values["ours_no_ee_ms"]) > 0
    assert number(values["user_ms"]) > 0 and number(values["baseline_user_ms"]) > 0
    assert number(values["speedup_user"]) > 0
    assert float(values["max_metric_difference"]) < METRIC_TARGET
    assert float(values["max_state_difference"]) < 1e-4


@pytest.mark.slow
@pytest.mark.xdist_group("bench_sampled.py")
def test_sampled_benchmark_quick_mode_prints_its_figures():
    values = run_script("bench_sampled.py", "--quick")
    assert list(values)[-1] == "speedup"
    for key in ("ours_ms", "ours_plain_ms", "baseline_ms", "speedup_vs_plain", "speedup"):
        assert number(values[key]) > 0
    # The fast path takes the plain path's steps: the same numbers.
    assert float(values["max_difference_vs_plain"]) < KERNEL_TAU_ATOL
    # DP5 at 1e-6 against RK4 at the control period: the same held-torque closed loop.
    assert float(values["max_state_difference_vs_baseline"]) < 1e-6


@pytest.mark.slow
@pytest.mark.xdist_group("bench_sweep.py")
def test_sweep_benchmark_quick_mode_prints_its_figures():
    values = run_script("bench_sweep.py", "--quick", "--jobs", "2")
    keys = list(values)
    assert keys[-1] == "speedup"  # the headline figure is the last line
    for key in ("ms_per_sim", "ms_per_sim_1proc", "baseline_ms_per_sim"):
        assert number(values[key]) > 0
    assert values["ok_rows"] == values["rows"] == values["rows_with_finite_torques"]
    # Batched rows against single simulate() runs, and against the reference: METRIC_TARGET.
    assert float(values["max_metric_difference"]) < METRIC_TARGET
    assert float(values["max_tau_difference_vs_baseline"]) < METRIC_TARGET


@pytest.mark.slow
@pytest.mark.xdist_group("bench_startup.py")
def test_startup_benchmark_prints_its_ratios():
    values = run_script("bench_startup.py", "--repeats", "3")
    assert list(values)[-1] == "startup_ratio"
    for key in ("bare_ms", "help_ms", "simulate_ms"):
        assert number(values[key]) > 0
    assert float(values["startup_ratio"]) > 0
