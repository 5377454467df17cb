"""The benchmark script runs and its two simulators agree (no timing is asserted)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_simulator.py"
# The target for the largest metric difference between ours and the baseline.
METRIC_TARGET = 0.01


def test_benchmark_prints_its_figures_and_agrees_with_the_baseline():
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--repeats", "5"], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    values = dict(line.split(": ", 1) for line in proc.stdout.strip().splitlines())
    for key in ("ours_ms", "baseline_ms", "max_metric_difference", "speedup"):
        assert key in values
    assert float(values["max_metric_difference"]) < METRIC_TARGET
    assert float(values["max_state_difference"]) < 1e-4
