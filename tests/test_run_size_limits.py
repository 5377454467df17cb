"""Problem sizes are refused before anything is allocated, naming the key or flag.

The constrained MPC's QP size and run time, minimum-time problems of 1e9
intervals, sweeps of 1e7 rows with ``--yes`` and axes of millions of values
must be refused up front (not hang or fail with a traceback), and errors raised
by the models or the simulator must name the scenario file and key.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from _cli import assert_user_error, deadline, peak_traced_bytes
from _signals import STOP_SIGNAL_DEFAULTS
from twolink_pin.controllers import ConstrainedMPC, ConstrainedMPCSettings, InvalidParameterError
from twolink_pin.controllers import constrained_mpc_cost as qp_cost
from twolink_pin.controllers.constrained_mpc import MAX_QP_UNKNOWNS

from twolink_pin.cli import main
from twolink_pin.exceptions import ParameterError, ScenarioError
from twolink_pin.models import robots
from twolink_pin.studies import sweep_store
from twolink_pin.studies.grid import MAX_AXIS_VALUES, Grid, GridRow, parse_values
from twolink_pin.studies.min_time import MAX_SHOOTING_STEPS, minimum_time
from twolink_pin.studies.runner import prepare
from twolink_pin.studies.scenario import scenario_from_dict
from twolink_pin.studies.sweep import sweep
from twolink_pin.studies.sweep_results import SweepRow, metric_columns

#: A refusal must come well before any real work (seconds; generous on a shared machine).
REFUSAL_SECONDS = 20.0
#: Memory a refusal may use at most: nothing of the size it refuses [bytes].
REFUSAL_BYTES = 50e6


def base(**sections) -> dict:
    data = {
        "robot": {"name": "two_link", "gravity": 10.0},
        "simulation": {"duration": 1.0},
        "controllers": [{"kind": "mpc", "label": "MPC"}],
    }
    data.update(sections)
    return data


def cli(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


# ------------------------------------------------------------------ constrained MPC
def test_settings_refuse_a_horizon_above_the_qp_bound():
    ConstrainedMPCSettings(horizon=MAX_QP_UNKNOWNS)
    with pytest.raises(InvalidParameterError, match="horizon") as caught:
        ConstrainedMPCSettings(horizon=MAX_QP_UNKNOWNS + 1)
    assert caught.value.value == MAX_QP_UNKNOWNS + 1


def test_controller_refuses_horizon_times_joints_before_allocating():
    """Panda (7 joints) with N = 200: 1400 unknowns; refused with nothing of (1400)^2 made."""
    panda = robots.load_robot("panda")
    settings = ConstrainedMPCSettings(horizon=200, dt=0.01, tau_max=50.0)
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        with pytest.raises(InvalidParameterError, match=r"200 x 7 = 1400.*at most 142 steps"):
            ConstrainedMPC(panda, settings)
    assert peak() < REFUSAL_BYTES
    ConstrainedMPC(panda, ConstrainedMPCSettings(horizon=MAX_QP_UNKNOWNS // 7, tau_max=50.0))


def test_qp_step_estimate_is_the_documented_polynomial():
    a, b, c = qp_cost.QP_STEP_SECONDS
    for horizon, nv in ((1, 1), (30, 2), (500, 2), (142, 7)):
        expected = a + b * horizon + c * (horizon * nv) ** 3
        np.testing.assert_allclose(qp_cost.qp_step_seconds(horizon, nv), expected, rtol=1e-12)


def test_qp_time_refuses_exactly_above_its_budget():
    step = qp_cost.qp_step_seconds(300, 2)
    fits = math.floor(qp_cost.MAX_QP_SECONDS / step)
    assert qp_cost.check_qp_time(fits, 300, 2) <= qp_cost.MAX_QP_SECONDS
    with pytest.raises(InvalidParameterError, match="lower the horizon, the duration or the contr"):
        qp_cost.check_qp_time(fits + 1, 300, 2, horizon_name="controllers[0].horizon")


@pytest.mark.parametrize(
    ("entry", "simulation", "key", "fragment"),
    [
        ({"horizon": 1e6}, {}, "controllers[0].horizon", "<= 1000"),
        ({"horizon": 500}, {"duration": 10.0}, "controllers[0].horizon", "~300 s"),
        ({"dt": 1e-9}, {"duration": 2.0}, "controllers[0].dt", "control periods"),
    ],
)
def test_cmpc_scenarios_too_large_are_refused_naming_the_key(entry, simulation, key, fragment):
    data = base(
        simulation={"duration": 1.0, **simulation},
        controllers=[{"kind": "cmpc", "label": "C", "tau_max": 100.0, **entry}],
    )
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        with pytest.raises(ScenarioError) as caught:
            prepare(scenario_from_dict(data))
    assert caught.value.key == key
    assert fragment in caught.value.reason
    assert peak() < REFUSAL_BYTES


def test_cmpc_rate_above_its_own_names_the_control_rate(tmp_path, capsys):
    """0.3 s at 1 MHz: 300000 QPs of ~1.4 ms estimated, ~427 s; refused at the rate typed."""
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        status, out, err = cli(capsys, "simulate", "--controller", "cmpc", "--duration", "0.3",
                               "--control-rate", "1e6")  # fmt: skip
    assert_user_error(status, err, "--control-rate = 1000000.0 is invalid", "~427 s",
                      "at most ~300 s")  # fmt: skip
    assert out == "" and peak() < REFUSAL_BYTES
    path = tmp_path / "fast.toml"
    path.write_text(
        '[robot]\nname = "two_link"\n[simulation]\nduration = 0.3\ncontrol_rate = 1e6\n'
        '[[controllers]]\nkind = "cmpc"\n'
    )
    with deadline(REFUSAL_SECONDS):
        status, out, err = cli(capsys, "compare", path, "--no-replay")
    assert_user_error(status, err, "fast.toml: simulation.control_rate", "got 1000000.0")
    # At its own rate (1/dt = 100 Hz) the same horizon is accepted; the horizon stays named
    # when it is what costs (no control rate faster than 1/dt).
    qp_cost.check_qp_time(30, 30, 2)
    with deadline(REFUSAL_SECONDS):
        status, out, err = cli(capsys, "simulate", "--controller", "cmpc", "--duration", "0.3",
                               "--horizon", "500", "--mpc-dt", "0.001")  # fmt: skip
    assert_user_error(status, err, "--horizon = 500 is invalid", "~453 s")


@pytest.mark.parametrize("kind", ["cmpc", "pid", "lqi", "adaptive"])
def test_every_sampled_law_is_bounded_before_it_is_built(kind, capsys, monkeypatch):
    """A control rate that the run cannot afford is refused before the controller exists."""
    from twolink_pin.studies.controller_specs import CONTROLLER_KINDS

    def never(self, model):
        raise AssertionError(f"{kind} built before its run was bounded")

    monkeypatch.setattr(CONTROLLER_KINDS[kind], "build", never)
    with deadline(REFUSAL_SECONDS):
        status, out, err = cli(capsys, "simulate", "--controller", kind, "--duration", "2",
                               "--control-rate", "1e6")  # fmt: skip
    assert_user_error(status, err, "--control-rate", "1000000")
    assert out == ""


def test_cmpc_on_panda_names_the_horizon_that_fits(tmp_path, capsys):
    path = tmp_path / "panda.toml"
    path.write_text(
        '[robot]\nname = "panda"\n[simulation]\nduration = 1.0\n'
        '[[controllers]]\nkind = "cmpc"\nhorizon = 300\n'
    )
    with deadline(REFUSAL_SECONDS):
        status, out, err = cli(capsys, "compare", path, "--no-replay")
    assert_user_error(status, err, "panda.toml: controllers[0].horizon", "at most 142 steps")
    assert out == ""


# ------------------------------------------------------------------ min-time
def test_minimum_time_refuses_a_billion_intervals_before_casadi():
    robot = robots.load_robot("two_link", gravity=10.0)
    q0, q1 = np.array([-np.pi / 2, np.pi / 2]), np.array([np.pi / 2, -np.pi / 2])
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        with pytest.raises(ParameterError, match="nodes") as caught:
            minimum_time(robot, q0, q1, 100.0, nodes=10**9, substeps=4)
    assert peak() < REFUSAL_BYTES
    assert "at most 2500 intervals of 4 steps" in caught.value.expected
    with pytest.raises(ParameterError, match="substeps"):
        minimum_time(robot, q0, q1, 100.0, nodes=2, substeps=10**6)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (("--nodes", "1000000000"), "--nodes"),
        (("--substeps", "1000000000"), "--substeps"),
        (("--nodes", "5000", "--substeps", "4"), "at most 2500 intervals"),
    ],
)
def test_min_time_cli_refuses_problems_above_the_bound(capsys, argv, fragment):
    with deadline(REFUSAL_SECONDS):
        status, out, err = cli(capsys, "min-time", *argv)
    assert_user_error(status, err, fragment, f"at most {MAX_SHOOTING_STEPS}")
    assert out == ""


def test_min_time_that_ipopt_cannot_solve_is_exit_2_with_one_line(capsys):
    """A 1000-rad maneuver overflows the first trial step: no numpy or CasADi warnings."""
    with _no_warnings():
        status, out, err = cli(
            capsys, "min-time", "--qref", "1000", "-1000", "--tau-max", "100", "--nodes", "10"
        )
    assert_user_error(status, err, "IPOPT converged from none", "no bound")
    assert out == ""


class _no_warnings:
    """Fail on any Python warning in the block."""

    def __enter__(self):
        import warnings

        self._catch = warnings.catch_warnings()
        self._catch.__enter__()
        warnings.simplefilter("error")

    def __exit__(self, *exc):
        self._catch.__exit__(*exc)
        return False


# ------------------------------------------------------------------ sweeps
def test_sweep_row_memory_estimate_bounds_the_measured_rows():
    """SWEEP_ROW_BYTES against tracemalloc on 4000 rows of 1, 2 and 7 joints (the bytes
    per row measured on 4000 rows are within 1.5 % of those on 20000, in a fifth of the
    time: tracing every allocation is what takes the time)."""
    n_rows = 4000
    for nv in (1, 2, 7):
        names = metric_columns(nv)
        with peak_traced_bytes() as peak:
            rows = []
            for i in range(n_rows):
                grid_row = GridRow(i, "MPC", (("controllers.MPC.w0", 1.0 + i), ("x", 0.5 * i)))
                metrics = tuple((n, 0.1 * i + k) for k, n in enumerate(names))
                rows.append(SweepRow(i, "MPC", "mpc", grid_row.values, metrics))
                rows.append(grid_row)
        measured = peak() / n_rows
        a, b = sweep_store.SWEEP_ROW_BYTES
        estimate = a + b * len(names)
        assert measured <= estimate <= 1.6 * measured, (nv, measured, estimate)


def test_a_grid_of_ten_million_rows_is_refused_even_with_yes(tmp_path):
    data = base()
    scenario = scenario_from_dict(data)
    grid = ["plant.payload=0:1:0.0001", "controllers.MPC.w0=1:1000:1"]  # 10001 x 1000 rows
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        with pytest.raises(ParameterError, match="of rows in memory") as caught:
            sweep(scenario, grid, jobs=1, out=tmp_path / "out", yes=True)
    assert peak() < REFUSAL_BYTES
    assert "10001000 rows" in str(caught.value)
    assert not (tmp_path / "out").exists()


def test_an_axis_above_its_bound_is_refused_before_its_values_are_made():
    with deadline(REFUSAL_SECONDS):
        started = time.perf_counter()
        with pytest.raises(ParameterError, match="values on one axis"):
            parse_values("0:9:0.000001")
        assert time.perf_counter() - started < 1.0
    assert len(parse_values(f"1:{MAX_AXIS_VALUES}")) == MAX_AXIS_VALUES


def test_grid_count_equals_the_rows_it_plans():
    scenario = scenario_from_dict(base(controllers=[{"kind": "mpc", "label": "MPC"},
                                                    {"kind": "lq", "label": "LQ"}]))  # fmt: skip
    grid = Grid.parse(["controllers.MPC.w0=1:8:0.5", "plant.payload=0,0.5,1"])
    assert grid.count(scenario) == len(grid.plan(scenario)) == 15 * 3 + 3


# ------------------------------------------------------------------ keys in messages
@pytest.mark.parametrize(
    ("sections", "key"),
    [
        ({"robot": {"name": "two_lnk"}}, "robot.name"),
        ({"robot": {"name": "two_link", "ee_frame": "nope"}}, "robot.ee_frame"),
        (
            {"plant": {"noise": {"q_std": 1e-3, "rate": 1e6}}, "simulation": {"duration": 2.0}},
            "plant.noise.rate",
        ),
        ({"simulation": {"duration": 1e5}}, "simulation.duration"),
        ({"simulation": {"duration": 2.0, "control_rate": 1e-10}}, "simulation.control_rate"),
        ({"simulation": {"duration": 2.0, "output_dt": 1e-9}}, "simulation.duration"),
    ],
)
def test_errors_of_the_models_and_the_simulator_name_the_scenario_key(sections, key):
    with deadline(REFUSAL_SECONDS):
        with pytest.raises(ScenarioError) as caught:
            prepare(scenario_from_dict(base(**sections)))
    assert caught.value.key == key, str(caught.value)
    assert str(caught.value).startswith(f"<scenario>: {key}: ")


def test_continuous_runs_too_stiff_for_the_step_bound_are_refused_up_front():
    """w0 = 5000 rad/s for 1000 s: ~1.5e9 integrator steps, refused naming the duration."""
    data = base(
        simulation={"duration": 1000.0, "output_dt": 0.01},
        controllers=[{"kind": "mpc", "label": "MPC", "w0": 5000.0, "zeta": 1.0}],
    )
    with deadline(REFUSAL_SECONDS):
        with pytest.raises(ScenarioError, match="integrator steps") as caught:
            prepare(scenario_from_dict(data))
    assert caught.value.key == "simulation.duration"


# ------------------------------------------------------------------ Ctrl-C inside IPOPT
_CLI_SCRIPT = """
import sys
import casadi, twolink_pin.studies.min_time  # loaded before 'ready'
from twolink_pin.cli import main
print("ready", flush=True)
sys.exit(main(["min-time", "--gravity", "10", "--tau-max", "1", "--nodes", "60"]))
"""
_API_SCRIPT = """
import numpy as np
from twolink_pin.models import robots
from twolink_pin.studies.min_time import MAX_SHOOTING_STEPS, minimum_time
robot = robots.load_robot("two_link", gravity=10.0)
print("ready", flush=True)
minimum_time(robot, [-np.pi / 2, np.pi / 2], [np.pi / 2, -np.pi / 2], 1.0, nodes=60)
print("returned", flush=True)
"""
#: The infeasible maneuver above runs IPOPT to its 3000 iterations (~2 minutes).
#: Seconds after "ready": the problem is built and IPOPT iterates.
SIGNAL_DELAY = 2.0
#: Seconds a stop signal may take to end the solve (IPOPT stops at its next iteration).
STOP_SECONDS = 15.0


def _interrupt(script: str, signum):
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        preexec_fn=STOP_SIGNAL_DEFAULTS,  # the signal reaches it even when this run ignores it
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(SIGNAL_DELAY)
        proc.send_signal(signum)
        sent = time.perf_counter()
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err, time.perf_counter() - sent


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_a_stop_signal_inside_ipopt_ends_min_time_at_once(signame):
    """Exit 128 + signum with the one 'interrupted' line: no CasADi warning, no result."""
    import signal

    signum = getattr(signal, signame)
    status, out, err, took = _interrupt(_CLI_SCRIPT, signum)
    assert status == 128 + signum, err
    assert err.strip().splitlines() == ["twolink-pin: interrupted"], err
    assert out == ""
    assert took < STOP_SECONDS


def test_ctrl_c_inside_ipopt_from_python_raises_keyboard_interrupt():
    import signal

    status, out, err, took = _interrupt(_API_SCRIPT, signal.SIGINT)
    assert status != 0 and "KeyboardInterrupt" in err, err
    assert "returned" not in out and "CasADi" not in err
    assert took < STOP_SECONDS
