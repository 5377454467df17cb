"""``twolink-pin compare``: scenario files from the command line.

Every test here reads what the command makes of its runs (a table, JSON, a report), so
each scenario is simulated once per test process (``_shared_runs``); the example
scenarios' reports are spread over the workers, each in its own group with the tests
that read its runs (``tests/conftest.py``).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from _cli import assert_user_error, run, run_quietly
from _shared_runs import shared_runs

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
REPORT = {
    "metrics.csv", "metrics.json", "joint_angles.png", "torques.png", "errors.png",
    "end_effector.png", "replay.html", "index.html",
}  # fmt: skip


def example_group(name: str):
    """The xdist group of the example scenario ``name`` and of the tests that read its runs."""
    return pytest.mark.xdist_group(f"example {name}")


@pytest.fixture(scope="module", autouse=True)
def _each_scenario_simulated_once():
    with shared_runs():
        yield


@example_group("paper.toml")
def test_table_has_one_column_per_controller(capsys):
    status, out, err = run(capsys, "compare", str(EXAMPLES / "paper.toml"))
    assert status == 0, err
    header = out.splitlines()[3]
    assert header.split()[:2] == ["MPC", "LQ"] and header.split()[2] == "CMPC"
    line = next(x for x in out.splitlines() if x.startswith("t_settle joint1"))
    assert [float(x) for x in line.split()[3:5]] == pytest.approx([1.3855, 1.7702], abs=1e-4)


@example_group("paper.toml")
def test_json_holds_the_resolved_scenario(capsys):
    status, out, _ = run(capsys, "compare", str(EXAMPLES / "paper.toml"), "--format", "json")
    assert status == 0
    doc = json.loads(out)
    assert doc["scenario"]["robot"]["gravity"] == 10.0
    assert doc["scenario"]["controllers"][1]["R"] == pytest.approx(1 / 150)
    assert [r["label"] for r in doc["runs"]][:2] == ["MPC", "LQ"]
    assert doc["runs"][0]["controller"]["k1"] == pytest.approx(12.25)


@example_group("paper.toml")
def test_out_writes_the_whole_report(tmp_path, capsys):
    out_dir = tmp_path / "report"
    status, out, err = run(capsys, "compare", str(EXAMPLES / "paper.toml"), "--out", str(out_dir))
    assert status == 0, err
    csvs = {"mpc.csv", "lq.csv", "cmpc_n_30_tau_100.csv", "pid.csv", "pid_signals.csv"}
    assert {p.name for p in out_dir.iterdir()} == REPORT | csvs | {"controller_signals.png"}
    assert "wrote 14 files" in err
    rows = list(csv.DictReader(io.StringIO((out_dir / "metrics.csv").read_text())))
    assert [r["controller"] for r in rows][:4] == ["MPC", "MPC", "LQ", "LQ"]
    html = (out_dir / "replay.html").read_text()
    assert "MPC" in html and "LQ" in html
    assert (out_dir / "mpc.csv").read_text().startswith("t,q1,q2,v1,v2,tau1,tau2")


@example_group("sampled.toml")
def test_an_existing_report_is_kept_unless_force(tmp_path, capsys):
    out_dir = tmp_path / "report"
    out_dir.mkdir()
    (out_dir / "metrics.json").write_text("{}")
    args = ("compare", str(EXAMPLES / "sampled.toml"), "--out", str(out_dir), "--no-replay")
    status, _, err = run(capsys, *args)
    assert_user_error(status, err, "already holds a report", "--force")
    assert (out_dir / "metrics.json").read_text() == "{}"
    assert [p.name for p in out_dir.iterdir()] == ["metrics.json"]
    status, _, err = run(capsys, *args, "--force")
    assert status == 0, err
    assert json.loads((out_dir / "metrics.json").read_text())["runs"]


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ('[[controllers]]\nkind = "lq"\nR = -1\n', ["bad.toml: controllers[0].R", "got -1"]),
        ("[robot]\n", ["no controller"]),
        (  # noqa: E501
            '[plant]\nurdf = "nope.urdf"\n[[controllers]]\nkind = "pd"\n',
            ["plant.urdf", "nope.urdf"],
        ),
        ('[reference]\ntarget = [1, 2, 3]\n[[controllers]]\nkind = "pd"\n', ["reference.target"]),
    ],
)
def test_bad_scenarios_are_one_line_and_write_nothing(tmp_path, capsys, text, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out_dir = tmp_path / "out"
    status, out, err = run(capsys, "compare", str(path), "--out", str(out_dir))
    assert_user_error(status, err, *fragments)
    assert out == ""
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_missing_scenario_and_out_that_is_a_file(tmp_path, capsys):
    status, _, err = run(capsys, "compare", str(tmp_path / "none.toml"))
    assert_user_error(status, err, "none.toml", "no such file")
    target = tmp_path / "file"
    target.write_text("keep")
    status, _, err = run(capsys, "compare", str(EXAMPLES / "paper.toml"), "--out", str(target))
    assert_user_error(status, err, "not a folder")
    assert target.read_text() == "keep"


@pytest.fixture(scope="module")
def example_report(tmp_path_factory):
    """``compare FILE --out DIR --no-replay`` of an example scenario, run once per module
    (the adaptive law's report is read by two tests): ``(status, stderr, DIR)``."""
    made: dict[Path, tuple[int, str, Path]] = {}

    def report(path: Path) -> tuple[int, str, Path]:
        if path not in made:
            out_dir = tmp_path_factory.mktemp("examples") / path.stem
            status, _, err = run_quietly("compare", str(path), "--out", str(out_dir), "--no-replay")
            made[path] = status, err, out_dir
        return made[path]

    return report


@pytest.mark.slow
@pytest.mark.parametrize(
    "path",
    [
        pytest.param(path, id=path.name, marks=example_group(path.name))
        for path in sorted(EXAMPLES.glob("*.toml"))
    ],
)
def test_every_example_scenario_runs_and_writes_its_report(example_report, path):
    status, err, out_dir = example_report(path)
    assert status == 0, err
    names = {p.name for p in out_dir.iterdir()}
    assert REPORT - {"replay.html"} <= names
    doc = json.loads((out_dir / "metrics.json").read_text())
    assert all(r["status"] == "ok" for r in doc["runs"]), doc["runs"]
    signals = {n for n in names if n.endswith("_signals.csv")}
    assert len([n for n in names if n.endswith(".csv")]) == len(doc["runs"]) + 1 + len(signals)
    # a stateful law (adaptive, PID, LQI) writes its signals and their figure; no other run does
    stateful = [r for r in doc["runs"] if r["kind"] in ("adaptive", "pid", "lqi")]
    assert len(signals) == len(stateful)
    assert ("controller_signals.png" in names) == bool(stateful)


@pytest.mark.slow
@example_group("adaptive_payload.toml")
def test_adaptive_report_writes_the_estimate_and_its_figure(example_report):
    status, err, out_dir = example_report(EXAMPLES / "adaptive_payload.toml")
    assert status == 0, err
    doc = json.loads((out_dir / "metrics.json").read_text())
    final = doc["runs"][1]["controller"]["stats"]["estimate"]["payload.mass"]
    rows = list(csv.reader(io.StringIO((out_dir / "adaptive_payload_signals.csv").read_text())))
    assert rows[0] == ["t [s]", "payload.mass [kg]"]
    assert float(rows[-1][1]) == final
    assert (out_dir / "controller_signals.png").read_bytes().startswith(b"\x89PNG")
    assert not (out_dir / "mpc_w0_3_5_zeta_0_9_signals.csv").exists()


def test_every_controller_diverging_is_one_error_line_status_2_and_no_report(capsys, tmp_path):
    path = tmp_path / "diverge.toml"
    path.write_text(
        '[robot]\nname = "two_link"\ngravity = 10.0\n'
        "[simulation]\nduration = 2.0\ncontrol_rate = 10.0\n"
        '[[controllers]]\nkind = "pd"\nw0 = 60.0\n'
        '[[controllers]]\nkind = "pd"\nw0 = 70.0\n'
    )
    out = tmp_path / "report"
    status, stdout, err = run(capsys, "compare", str(path), "--out", str(out))
    assert_user_error(status, err, "every controller diverged", "diverged at t =")
    assert stdout == "" and not out.exists()


@example_group("robustness.toml")
def test_an_ignored_sweep_table_is_said_in_one_line(capsys):
    status, out, err = run(capsys, "compare", str(EXAMPLES / "robustness.toml"))
    assert status == 0, err
    notes = [line for line in err.splitlines() if "[sweep]" in line]
    assert len(notes) == 1 and "plant.payload" in notes[0] and "twolink-pin sweep" in notes[0]
    # effort is explained under the table that shows it
    assert out.splitlines()[-1].startswith("effort = integral of tau^2 dt over the whole run")
