"""studies/sweep.py: rows equal the runner's single runs; 1 job, 2 jobs and Dask agree row for
row; an interrupted sweep resumes to the same results.csv without computing a row twice; the
paper's eight rows lie on or above our fronts; the progress bar shows on a terminal only."""

from __future__ import annotations

import collections
import json
import math
import multiprocessing
import os
import pty
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _signals import STOP_SIGNAL_DEFAULTS

from twolink_pin.studies.controller_specs import LQSpec, MPCSpec, PDSpec
from twolink_pin.studies.grid import Grid
from twolink_pin.studies.paper import TABLE1, TABLE2
from twolink_pin.studies.pareto import dominated_by_front
from twolink_pin.studies.runner import run_scenario
from twolink_pin.studies.scenario import (
    ReferenceSection,
    RobotSection,
    Scenario,
    SimulationSection,
)
from twolink_pin.studies.sweep import CHUNK_ROWS, ROW_LOG_ENV, sweep
from twolink_pin.studies.sweep_report import fastest_under, paper_points

REPO = Path(__file__).resolve().parent.parent
#: Batched rows against single runs: the engine keeps each variant's own steps.
ROW_RTOL = 1e-6
#: Our reproduction against the printed tables (NOTES: torques to +-0.04 N m, settling
#: times to 0.015 s; w0 = 4's max tau1 is printed 0.04 low).
PAPER_ATOL = (0.05, 0.015)


def paper_scenario(duration: float, *controllers) -> Scenario:
    return Scenario(
        robot=RobotSection(name="two_link", gravity=10.0),
        reference=ReferenceSection(
            q0=(-math.pi / 2, math.pi / 2), target=(math.pi / 2, -math.pi / 2)
        ),
        simulation=SimulationSection(duration=duration),
        controllers=controllers
        or (MPCSpec(label="MPC", w0=3.5, zeta=0.9), LQSpec(label="LQ", R=1 / 150)),
    )


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "batched"])
def test_rows_equal_single_runs_of_the_runner(compiled, monkeypatch):
    """A mixed grid: MPC, LQ, PD, two plants, sampled control, two diverging rows; its
    continuous rows run alone in C, or (compiled code off) in lock-step batches."""
    if not compiled:
        monkeypatch.setenv("TWOLINK_PIN_NATIVE", "0")
    scenario = paper_scenario(
        2.0,
        MPCSpec(label="MPC", w0=3.5, zeta=0.9),
        LQSpec(label="LQ"),
        PDSpec(label="PD", kp=9.0, kd=6.0),
    )
    grid = Grid.parse([
        "controllers.mpc.w0=2,20",       # with 10 Hz sampling, w0 = 20 diverges
        "simulation.control_rate=0,10",
        "plant.payload=0,0.3",
        "controllers.lq.R=1/100",
    ])  # fmt: skip
    result = sweep(scenario, grid, jobs=1)
    assert len(result) == 8 + 4 + 4
    statuses = collections.Counter(r.status for r in result.rows)
    assert statuses == {"ok": 14, "diverged": 2}
    for row in result.rows:
        # Independently: the scenario made by Scenario.replace, run by the runner alone.
        variant = scenario.with_controllers(
            tuple(s for s in scenario.controllers if s.label == row.controller)
        )
        for path, value in row.values:
            variant = variant.replace(path, value)
        run = run_scenario(variant).runs[0]
        assert row.status == run.status, (row, run.reason)
        if not run.ok:
            assert row.reason == run.reason
            assert math.isnan(row["peak_torque"])
            continue
        m = run.metrics
        nv = len(m.tau_min)
        for name in ("tau_min", "tau_max", "settling_time", "overshoot", "iae", "effort", "work"):
            ours = [row[f"{name}_{j + 1}"] for j in range(nv)]
            theirs = [math.inf if x is None else x for x in getattr(m, name)]  # never settled
            np.testing.assert_allclose(ours, theirs, rtol=ROW_RTOL, atol=1e-9, err_msg=name)
        final = np.abs(run.trajectory.error[-1])
        np.testing.assert_allclose([row["final_error_1"], row["final_error_2"]], final,
                                   rtol=ROW_RTOL, atol=1e-9)  # fmt: skip
        peak = np.max(np.abs(run.trajectory.tau))
        np.testing.assert_allclose(row["peak_torque"], peak, rtol=ROW_RTOL)
        settle = [math.inf if x is None else x for x in m.settling_time]
        np.testing.assert_allclose(row["settling_time"], max(settle), rtol=ROW_RTOL)
        np.testing.assert_allclose(row["steady_state_error"], final.max(), rtol=ROW_RTOL, atol=1e-9)


def test_invalid_values_are_rows_not_errors():
    result = sweep(paper_scenario(0.5), ["controllers.mpc.zeta=0.7,0.9"], jobs=1)
    mpc = result.where(controller="MPC")
    assert [r.status for r in mpc] == ["invalid", "ok"]
    assert "zeta" in mpc[0].reason and "0.7" in mpc[0].reason


def test_two_jobs_equal_one_job_row_for_row(tmp_path):
    grid = ["controllers.mpc.w0=1:11:0.25", "controllers.lq.R=1/100,1/150"]  # 41 + 2 rows
    one = sweep(paper_scenario(1.0), grid, jobs=1, out=tmp_path / "one")
    two = sweep(paper_scenario(1.0), grid, jobs=2, out=tmp_path / "two")
    assert len(one) == 43 and 43 > CHUNK_ROWS  # several chunks
    assert one.to_csv() == two.to_csv()
    assert (tmp_path / "one/results.csv").read_bytes() == (
        tmp_path / "two/results.csv"
    ).read_bytes()
    assert not multiprocessing.active_children()


def test_dask_local_cluster_equals_the_local_pool():
    distributed = pytest.importorskip("distributed")
    grid = ["controllers.mpc.w0=1:9:0.25", "controllers.lq.R=1/100"]
    local = sweep(paper_scenario(1.0), grid, jobs=1)
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, host="127.0.0.1",
        dashboard_address=None, protocol="tcp://",
    )  # fmt: skip
    try:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        with distributed.Client(cluster, set_as_default=False) as client:
            on_client = sweep(paper_scenario(1.0), grid, client=client)
        by_address = sweep(paper_scenario(1.0), grid, client=cluster.scheduler_address)
    finally:
        cluster.close()
    assert cluster.status.name == "closed"
    assert on_client.to_csv() == local.to_csv()
    assert by_address.to_csv() == local.to_csv()
    assert not multiprocessing.active_children()


def test_resume_drops_a_torn_chunk_and_ends_with_the_same_file(tmp_path):
    grid = ["controllers.mpc.w0=1:11:0.25"]  # 41 MPC rows (chunks of 32 and 9) + 1 LQ row
    full = sweep(paper_scenario(0.5), grid, jobs=1, out=tmp_path / "full")
    part = tmp_path / "part"
    part.mkdir()
    shutil.copy(tmp_path / "full/sweep.json", part)
    lines = (tmp_path / "full/results.csv").read_text().splitlines(keepends=True)
    # The header, the first chunk, 5 rows of the second and half a line (a write cut short).
    (part / "results.csv").write_text("".join(lines[: 1 + 32 + 5]) + lines[38][:20])
    resumed = sweep(paper_scenario(0.5), grid, jobs=1, out=part, resume=True)
    assert (resumed.reused, resumed.computed) == (32, 10)
    assert (part / "results.csv").read_bytes() == (tmp_path / "full/results.csv").read_bytes()
    assert resumed.to_csv() == full.to_csv()


def test_summary_names_the_fastest_row_under_each_budget(tmp_path):
    grid = [
        "controllers.mpc.w0=2:5:0.5",
        "controllers.mpc.zeta=0.8,0.9,1",
        "controllers.lq.R=1/100,1/200",
    ]
    result = sweep(paper_scenario(4.0), grid, jobs=1, out=tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["rows"] == len(result) == 7 * 3 + 2
    assert summary["status"]["ok"] == len(result)
    for label in ("MPC", "LQ"):
        rows = result.where(controller=label)
        within = [r for r in rows if r["peak_torque"] <= 100.0]
        best = min(within, key=lambda r: r["settling_time"])  # brute force
        entry = summary["controllers"][label]["fastest_under"]["100"]
        assert entry["row"] == best.id == fastest_under(list(rows), 100.0).id
        assert entry["settling_time"] == best["settling_time"]
        front = summary["controllers"][label]["front"]
        assert [p["row"] for p in front] == [r.id for r in result.pareto()[label]]


@pytest.mark.slow
def test_paper_rows_lie_on_or_above_our_fronts():
    grid = ["controllers.mpc.w0=1,2,3.5,4", "controllers.mpc.zeta=0.8,0.9",
            "controllers.lq.R=1,1/100,1/150,1/200"]  # fmt: skip
    result = sweep(paper_scenario(10.0), grid, jobs=1)
    assert result.status_counts()["ok"] == len(result) == 12
    fronts = result.pareto()
    points = paper_points()
    assert len(points) == len(TABLE1) + len(TABLE2) == 8
    for point in points:
        label = "MPC" if "MPC" in point.group else "LQ"
        front = fronts[label]
        fx = [r["peak_torque"] for r in front]
        fy = [r["settling_time"] for r in front]
        assert dominated_by_front((point.x, point.y), fx, fy, atol=PAPER_ATOL), (point, fx, fy)
    # The MPC at zeta = 0.8 beats every paper row of its torque: the paper's rows are not
    # all on our front (w0 = 3.5: 1.09 s against 1.39 s at 97 N m).
    mpc35 = [r for r in result.where(controller="MPC") if r["controllers.mpc.w0"] == 3.5]
    assert min(r["settling_time"] for r in mpc35) < 1.2


# ------------------------------------------------------------------ the command, in a process
RUN_CLI = (
    "import sys\n"
    "from twolink_pin import cli\n"
    "from twolink_pin.cli.sweep import add_sweep\n"
    "if 'sweep' not in cli.build_parser()._subparsers._group_actions[0].choices:\n"
    "    _add = cli._add_optional_commands\n"
    "    cli._add_optional_commands = lambda sub: (_add(sub), add_sweep(sub))\n"
    "sys.exit(cli.main(sys.argv[1:]))\n"
)


def write_scenario(path: Path, duration: float, sweep_table: str = "") -> Path:
    path.write_text(
        '[robot]\nname = "two_link"\ngravity = 10.0\n'
        f"[simulation]\nduration = {duration}\n"
        '[[controllers]]\nlabel = "MPC"\nkind = "mpc"\nw0 = 3.5\nzeta = 0.9\n'
        '[[controllers]]\nlabel = "LQ"\nkind = "lq"\nR = "1/150"\n' + sweep_table
    )
    return path


def cli_command(*args: str) -> list[str]:
    return [sys.executable, "-c", RUN_CLI, "sweep", *args]


def data_rows(path: Path) -> int:
    try:
        return max(0, len(path.read_text().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def run_in_this_process(capsys, *args: str) -> tuple[int, str, str]:
    """``(status, stdout, stderr)`` of ``twolink-pin sweep *args`` run in this process."""
    from twolink_pin import cli

    status = cli.main(["sweep", *args])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.slow
@pytest.mark.xdist_group("sweep interrupted and resumed")
def test_sigint_then_resume_gives_the_same_file_and_no_row_twice(tmp_path, capsys, monkeypatch):
    """Ctrl-C reaches a real process; the resume and the uninterrupted sweep it is compared
    with are the same command run in this process (what they write is the subject)."""
    scenario = write_scenario(tmp_path / "s.toml", 0.5)
    # Enough rows (35 chunks, ~2 s of work) that the sweep cannot end between its first
    # row and the signal (a 242-row sweep once did).
    grid = ["--param", "controllers.mpc.w0=1:12:0.01", "--param", "controllers.lq.R=1/100"]
    n_rows = 1101 + 1
    log = tmp_path / "rows.log"
    env = {**os.environ, ROW_LOG_ENV: str(log), "MPLBACKEND": "Agg"}
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        cli_command(str(scenario), *grid, "--out", str(out), "--jobs", "2", "--no-plots"),
        env=env,
        preexec_fn=STOP_SIGNAL_DEFAULTS,  # Ctrl-C reaches it even when this run ignores SIGINT
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while data_rows(out / "results.csv") == 0 and proc.poll() is None:
            assert time.monotonic() < deadline, "no row was written"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    kept = data_rows(out / "results.csv")
    assert 0 < kept < n_rows, (kept, err)
    assert err.splitlines() == [
        f"twolink-pin: interrupted: {kept} rows kept in {out / 'results.csv'}; "
        "run the same command with --resume to finish"
    ]  # one line, as every interrupted command
    computed_first = log.read_text().split()
    assert len(computed_first) == kept  # the chunks running at SIGINT were finished and kept

    monkeypatch.setenv(ROW_LOG_ENV, str(log))
    status, stdout, stderr = run_in_this_process(
        capsys, str(scenario), *grid, "--out", str(out), "--jobs", "2", "--resume", "--no-plots"
    )
    assert status == 0, stderr
    assert f"{kept} reused" in stdout
    counts = collections.Counter(log.read_text().split())
    assert len(counts) == n_rows and set(counts.values()) == {1}  # every row once, none twice

    monkeypatch.delenv(ROW_LOG_ENV)
    whole = tmp_path / "whole"
    status, _, stderr = run_in_this_process(
        capsys, str(scenario), *grid, "--out", str(whole), "--jobs", "1", "--no-plots"
    )
    assert status == 0, stderr
    assert (out / "results.csv").read_bytes() == (whole / "results.csv").read_bytes()


def read_pty(fd: int, proc: subprocess.Popen, timeout: float) -> str:
    chunks = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                data = os.read(fd, 4096)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        elif proc.poll() is not None:
            break
    return b"".join(chunks).decode(errors="replace")


@pytest.mark.slow
@pytest.mark.xdist_group("sweep progress bar")
def test_progress_bar_shows_on_a_terminal_and_not_in_a_pipe(tmp_path):
    scenario = write_scenario(tmp_path / "s.toml", 0.5)
    args = [str(scenario), "--param", "controllers.mpc.w0=1:4:0.5", "--jobs", "1", "--no-plots"]
    master, slave = pty.openpty()
    try:
        proc = subprocess.Popen(
            cli_command(*args, "--out", str(tmp_path / "tty")),
            stdout=subprocess.PIPE,
            stderr=slave,
            text=True,
        )
        os.close(slave)
        terminal = read_pty(master, proc, 60)
        proc.wait(timeout=60)
    finally:
        os.close(master)
    assert proc.returncode == 0, terminal
    assert "sweep:" in terminal and "8/8" in terminal and "run/s" in terminal, terminal

    piped = subprocess.run(
        cli_command(*args, "--out", str(tmp_path / "pipe")),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert piped.returncode == 0, piped.stderr
    assert piped.stderr.startswith("twolink-pin: wrote 3 files to"), piped.stderr
    assert len(piped.stderr.splitlines()) == 1 and "run/s" not in piped.stderr
    assert "8 rows" in piped.stdout
