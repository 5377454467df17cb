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
