"""examples/: every script runs headless, quickly, and prints its metrics.

Each script runs in-process as Python runs a script (:func:`runpy.run_path` as
``__main__``, its folder first on ``sys.path``, ``sys.argv`` set, the exit
status from ``SystemExit``), with file descriptors 1 and 2 captured and every
warning Python would print appended to stderr: what a user of
``python examples/SCRIPT --headless`` sees, without a new interpreter per case.
"""

from __future__ import annotations

import importlib.util
import re
import runpy
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import pytest
from _cli import HIDDEN_WARNINGS

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

#: (script, joint names it must print, extra arguments)
CASES = [
    ("ur5_step.py", ["shoulder_pan_joint", "wrist_3_joint"], []),
    ("ur5_step.py", ["elbow_joint"], ["--controller", "lq", "--saturate"]),
    ("panda_step.py", ["panda_joint1", "panda_joint7"], []),
    ("panda_step.py", ["panda_joint6"], ["--lock", "panda_joint7"]),
    ("double_pendulum.py", ["joint1", "joint2"], []),
    ("double_pendulum.py", ["joint1", "joint2"], ["--revolute"]),
    ("arm_step.py", ["shoulder_pan_joint"], ["--robot", "ur10"]),
]


@dataclass(frozen=True)
class Finished:
    """How a script ended: its exit status and what it wrote."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def run_example(capfd, monkeypatch):
    """``run_example(script, *args)``: ``python examples/SCRIPT --headless *args``, in-process."""
    monkeypatch.syspath_prepend(str(EXAMPLES))  # a script's folder comes first
    monkeypatch.chdir(EXAMPLES.parent)
    capfd.readouterr()

    def run(script: str, *args: str) -> Finished:
        path = EXAMPLES / script
        monkeypatch.setattr(sys, "argv", [str(path), "--headless", *args])
        status: object = 0
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                runpy.run_path(str(path), run_name="__main__")
            except SystemExit as exit_:
                status = exit_.code
        out, err = capfd.readouterr()
        if isinstance(status, str):  # sys.exit("message"): the message on stderr, status 1
            err, status = err + status + "\n", 1
        for w in caught:
            if not issubclass(w.category, HIDDEN_WARNINGS):
                err += warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line)
        return Finished(0 if status is None else int(status), out, err)

    return run


@pytest.mark.parametrize("script,joints,args", CASES, ids=[" ".join([c[0], *c[2]]) for c in CASES])
def test_example_prints_its_metrics(run_example, script, joints, args):
    proc = run_example(script, "--duration", "1.5", *args)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    out = proc.stdout
    assert "t_settle" in out and "peak/lim" in out
    for name in joints:
        assert re.search(rf"^{name}\s+-?\d", out, re.MULTILINE), (name, out)
    if "--lock" in args:
        assert "panda_joint7" not in out


def test_every_example_has_a_docstring_main_and_argparse(run_example):
    scripts = sorted(EXAMPLES.glob("*.py"))
    assert {p.name for p in scripts} >= {c[0] for c in CASES}
    for path in scripts:
        text = path.read_text()
        assert text.startswith('"""'), path
        assert "def main(" in text and "argparse" in text, path
        usage = run_example(path.name, "--help")
        assert usage.returncode == 0 and "--headless" in usage.stdout, path


def test_continuous_pendulum_example_goes_the_short_way(run_example):
    proc = run_example("double_pendulum.py", "--duration", "4")
    assert proc.returncode == 0, proc.stderr
    assert "nq = 4, nv = 2" in proc.stdout
    assert "travelled [0.683" in proc.stdout


def test_bad_input_is_one_line_and_exit_2(run_example):
    proc = run_example("panda_step.py", "--lock", "no_such_joint", "--duration", "0.5")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no_such_joint" in lines[0] and "panda_joint1" in lines[0]


@pytest.mark.skipif(
    importlib.util.find_spec("twolink_pin.visualization.replay") is None,
    reason="twolink_pin.visualization.replay not present",
)
def test_html_replay(run_example, tmp_path):
    out = tmp_path / "pendulum.html"
    proc = run_example("double_pendulum.py", "--duration", "1", "--html", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.is_file() and out.stat().st_size > 10_000
    assert "<html" in out.read_text()[:2000].lower()


def test_compare_example_prints_the_steady_state_errors(run_example, tmp_path):
    proc = run_example("compare_mpc_lq.py", "--payload", "0.25", "--out", str(tmp_path / "r"))
    assert proc.returncode == 0, proc.stderr
    lines = [x for x in proc.stdout.splitlines() if "steady-state error" in x]
    assert [x.split(":")[0] for x in lines] == ["MPC", "LQ"]
    assert (tmp_path / "r" / "metrics.json").is_file()


def test_pareto_example_prints_fronts_and_the_fastest_tuning_under_the_budget(
    run_example, tmp_path
):
    out = tmp_path / "pareto.png"
    proc = run_example("pareto.py", "--coarse", "--jobs", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "20 runs of the paper's maneuver, 20 ok" in text
    assert "MPC front" in text and "LQ front" in text
    # Under 100 N m the LQ law with Q = diag(1, 0) cannot beat R = 1/150 (96.95 N m, 1.77 s).
    assert re.search(r"LQ\s+R = 1/150\s+peak \|tau\|\s+96.95 N m\s+settles in 1.77\d s", text)
    assert re.search(r"MPC w0 = 3, zeta = 0.8\s+peak \|tau\|\s+76.55 N m", text)
    assert out.read_bytes().startswith(b"\x89PNG")
