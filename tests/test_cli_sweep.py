"""twolink-pin sweep: its files and its user errors (one line, exit 2, no traceback)."""

from __future__ import annotations

import json
import socket

import pytest
from _cli import assert_user_error

from twolink_pin import cli
from twolink_pin.cli.sweep import add_sweep
from twolink_pin.studies import sweep_executors

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def run(monkeypatch, capsys):
    """``(status, stdout, stderr)`` of ``twolink-pin sweep ...`` in this process."""
    parser = cli.build_parser()
    if "sweep" not in parser._subparsers._group_actions[0].choices:  # until cli registers it
        add = cli._add_optional_commands
        monkeypatch.setattr(cli, "_add_optional_commands", lambda sub: (add(sub), add_sweep(sub)))

    def invoke(*argv):
        status = cli.main(["sweep", *map(str, argv)])
        out, err = capsys.readouterr()
        return status, out, err

    return invoke


def scenario_file(tmp_path, sweep_table: str = "", duration: float = 0.5):
    path = tmp_path / "s.toml"
    path.write_text(
        '[robot]\nname = "two_link"\ngravity = 10.0\n'
        f"[simulation]\nduration = {duration}\n"
        '[[controllers]]\nlabel = "MPC"\nkind = "mpc"\nw0 = 3.5\nzeta = 0.9\n'
        '[[controllers]]\nlabel = "LQ"\nkind = "lq"\nR = "1/150"\n' + sweep_table
    )
    return path


def test_sweep_writes_its_files_and_says_what_it_found(run, tmp_path):
    table = '[sweep]\n"controllers.MPC.w0" = "2:4:1"\n"plant.payload" = [0, 0.5]\n'
    out = tmp_path / "out"
    status, stdout, err = run(scenario_file(tmp_path, table, 3.0), "--out", out, "--jobs", "1")
    assert status == 0, err
    # No progress bar in a pipe: stderr only says what was written.
    assert err.splitlines() == [
        f"twolink-pin: wrote 6 files to {out} (sweep.json, results.csv, summary.json, "
        "pareto.png, robustness.png, index.html)"
    ]
    assert "sweep: 8 rows (6 MPC, 2 LQ): 8 ok; 8 computed, 0 reused" in stdout
    assert "MPC: fastest with peak |tau| <= 100 N m" in stdout
    for name in ("pareto.png", "robustness.png"):
        assert (out / name).read_bytes().startswith(PNG)
    rows = (out / "results.csv").read_text().splitlines()
    assert rows[0].startswith("row,controller,kind,controllers.MPC.w0,plant.payload,tau_min_1")
    assert rows[0].endswith("status,reason") and len(rows) == 9
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rows"] == 8 and summary["status"]["ok"] == 8
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["grid"] == {"controllers.MPC.w0": [2, 3, 4], "plant.payload": [0.0, 0.5]}
    # --param replaces the table's axis of the same path.
    status, stdout, err = run(
        scenario_file(tmp_path, table), "--out", tmp_path / "other", "--param",
        "controllers.MPC.w0=3", "--no-plots",
    )  # fmt: skip
    assert status == 0, err
    assert "sweep: 4 rows (2 MPC, 2 LQ)" in stdout
    assert not (tmp_path / "other/pareto.png").exists()


def test_resume_and_force(run, tmp_path):
    scenario = scenario_file(tmp_path)
    out = tmp_path / "out"
    grid = ("--param", "controllers.mpc.w0=2,3")
    assert run(scenario, *grid, "--out", out, "--no-plots")[0] == 0
    before = (out / "results.csv").read_bytes()
    status, stdout, err = run(scenario, *grid, "--out", out, "--resume", "--no-plots")
    assert status == 0, err
    assert "0 computed, 3 reused" in stdout
    assert (out / "results.csv").read_bytes() == before
    status, _, err = run(scenario, *grid, "--out", out, "--no-plots")
    assert_user_error(status, err, "holds this sweep's results", "--resume", "--force")
    other = ("--param", "controllers.mpc.w0=2,4")
    for extra in ((), ("--resume",)):
        status, _, err = run(scenario, *other, "--out", out, *extra)
        assert_user_error(status, err, "another sweep's results", "--force")
    assert (out / "results.csv").read_bytes() == before  # refused: nothing touched
    status, stdout, err = run(scenario, *other, "--out", out, "--force", "--no-plots")
    assert status == 0 and "3 computed" in stdout, err


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_is_one_line_and_writes_nothing(run, tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_executors, "CONNECT_TIMEOUT", 1.0)
    out = tmp_path / "never"
    address = f"tcp://127.0.0.1:{free_port()}"
    status, _, err = run(scenario_file(tmp_path), "--param", "controllers.mpc.w0=2", "--out", out,
                         "--scheduler", address)  # fmt: skip
    assert_user_error(status, err, "--scheduler", address, "cannot reach")
    assert not out.exists()


@pytest.mark.parametrize(
    "args, fragments",
    [
        (("--param", "plant.paylod=0,1"), ("plant.payload",)),
        (("--param", "controllers.mpc.w00=1"), ("controllers.mpc.w0",)),
        (("--param", "controllers.pd.kp=1"), ("controllers.pd.kp", "controllers.mpc.w0")),
        (("--param", "plant.payload=0:1:0"), ("--param plant.payload", "non-zero step")),
        (("--param", "plant.payload=1:0:0.5"), ("--param plant.payload", "sign")),
        (("--param", "plant.payload="), ("--param plant.payload", "values")),
        (("--param", "plant.payload"), ("PATH=VALUES",)),
        ((), ("at least one axis", "--param")),  # an empty grid
        (("--param", "plant.payload=0:999", "--param", "plant.mass_scale=1:1000"),
         ("2000000 rows", "--yes")),
        (("--param", "plant.payload=0", "--jobs", "0"), ("--jobs", "whole number >= 1")),
        (("--param", "plant.payload=0", "--jobs", "2", "--scheduler", "tcp://127.0.0.1:1"),
         ("--scheduler", "--jobs")),
        (("--param", "plant.payload=0", "--scheduler", "nowhere"), ("--scheduler", "HOST:PORT")),
        (("--param", "plant.payload=0", "--resume", "--force"), ("--force", "--resume")),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_2(run, tmp_path, args, fragments):
    out = tmp_path / "out"
    status, _, err = run(scenario_file(tmp_path), *args, "--out", out)
    assert_user_error(status, err, *fragments)
    assert not (out / "results.csv").exists()


def test_missing_scenario_and_missing_out(run, tmp_path):
    status, _, err = run(tmp_path / "none.toml", "--param", "plant.payload=0", "--out", tmp_path)
    assert_user_error(status, err, "none.toml")
    status, _, err = run(scenario_file(tmp_path), "--param", "plant.payload=0")
    assert_user_error(status, err, "--out")
