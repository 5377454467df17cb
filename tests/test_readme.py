"""The README's commands stay true: the test command is the one .ci/run runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.+?)\n```", text, flags=re.S)


def test_readme_opens_with_the_two_commands():
    main, tests = readme_commands()[:2]
    assert main.startswith("python3 -m venv .venv") and "twolink-pin reproduce" in main
    assert tests.startswith("python3 -m venv .venv") and "pytest" in tests


def test_ci_runs_the_readme_test_command():
    tests = readme_commands()[1]
    assert tests in (ROOT / ".ci" / "run").read_text()


def test_readme_python_example_runs():
    block = re.search(
        r"From Python:\n\n```python\n(.+?)\n```", (ROOT / "README.md").read_text(), re.S
    )
    code = block.group(1).replace('traj.to_csv("mpc.csv")', "")
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert abs(namespace["traj"].duration - 10.0) < 1e-12


def test_readme_results_table_is_what_reproduce_computes():
    from twolink_pin.studies.paper import reproduce_table1, reproduce_table2

    text = (ROOT / "README.md").read_text()
    rows = [ln for ln in text.splitlines() if ln.startswith(("| MPC w0", "| LQ R"))]
    results = reproduce_table1() + reproduce_table2()
    assert len(rows) == len(results) == 8
    for line, result in zip(rows, results):
        cells = [c.strip() for c in line.strip("|").split("|")][1:]
        m, p = result.metrics, result.paper
        expected = []
        for key, scale in (
            ("tau_min", 1),
            ("tau_max", 1),
            ("settling_time", 1),
            ("overshoot", 100),
        ):
            for j in range(2):
                expected.append(
                    f"{getattr(m, key)[j] * scale:.2f} ({getattr(p, key)[j] * scale:.2f})"
                )
        assert cells == expected, line


def test_readme_quotes_the_settling_time_it_computes():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"From Python:\n\n```python\n(.+?)\n```", text, re.S).group(1)
    namespace: dict = {}
    exec(compile(block.replace('traj.to_csv("mpc.csv")', ""), "README.md", "exec"), namespace)
    quoted = re.search(r"settling_time\)\s+# \[([\d.]+), ([\d.]+)\]", block)
    got = namespace["step_metrics"](namespace["traj"]).settling_time
    assert [round(x, 4) for x in got] == [float(quoted.group(1)), float(quoted.group(2))]
