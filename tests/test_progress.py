"""twolink_pin.progress: a run's progress callback and the terminal bar made from it."""

from __future__ import annotations

import contextlib
import io
import math

import numpy as np
import pytest
from twolink_pin.controllers import PID, AnalyticMPC, ComputedTorque

from twolink_pin import fast_paths, progress
from twolink_pin.exceptions import ParameterError
from twolink_pin.simulation.plant import MeasurementNoise, Plant
from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.studies.runner import prepare, run_controller
from twolink_pin.studies.scenario import scenario_from_dict

Q0 = np.array([-math.pi / 2, math.pi / 2])
Q_REF = np.array([math.pi / 2, -math.pi / 2])
MPC = AnalyticMPC.from_damping(0.9, 3.5)
DURATION = 0.6


class FakeStream(io.StringIO):
    """A text stream that says whether it is a terminal."""

    def __init__(self, tty: bool) -> None:
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


class Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple[float, float]] = []

    def __call__(self, t_done: float, t_end: float) -> None:
        self.calls.append((t_done, t_end))


def cases(arm):
    """Runs through each branch of the interval loop: (plant, controller, options)."""
    noisy = Plant(arm, noise=MeasurementNoise(q_std=1e-3, v_std=1e-3, seed=2, rate=200.0))
    return {
        "continuous": (arm, ComputedTorque(arm, MPC), SimulationOptions(duration=DURATION)),
        "continuous-noise": (noisy, ComputedTorque(arm, MPC), SimulationOptions(duration=DURATION)),
        "sampled": (
            arm, ComputedTorque(arm, PID(12.25, 4.0, 7.0)),
            SimulationOptions(duration=DURATION, control_rate=1000.0, torque_limits=40.0),
        ),
        "sampled-noise": (
            noisy, ComputedTorque(arm, MPC),
            SimulationOptions(duration=DURATION, control_rate=500.0),
        ),
    }  # fmt: skip


CASES = ["continuous", "continuous-noise", "sampled", "sampled-noise"]


def run(arm, case, callback=None):
    plant, controller, options = cases(arm)[case]
    return simulate(plant, controller, Q_REF, Q0, options=options, progress=callback)


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "plain"])
@pytest.mark.parametrize("case", CASES)
def test_callback_gets_increasing_times_ending_at_the_duration(paper_arm, monkeypatch, case, fast):
    monkeypatch.setattr(progress, "REPORT_INTERVAL", 0.0)  # every period or stage
    recorder = Recorder()
    if fast:
        run(paper_arm, case, recorder)
    else:
        with fast_paths.disabled():
            run(paper_arm, case, recorder)
    done = np.array([c[0] for c in recorder.calls])
    assert len(done) > 10
    assert all(c[1] == DURATION for c in recorder.calls)
    assert np.all(np.diff(done) > 0), "the times told are strictly increasing"
    assert done[0] >= 0.0
    assert done[-1] == DURATION
    assert np.all(done[:-1] < DURATION)


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "plain"])
@pytest.mark.parametrize("case", CASES)
def test_results_are_bit_identical_with_and_without_the_callback(
    paper_arm, monkeypatch, case, fast
):
    monkeypatch.setattr(progress, "REPORT_INTERVAL", 0.0)
    with fast_paths.disabled() if not fast else contextlib.nullcontext():
        without = run(paper_arm, case)
        with_callback = run(paper_arm, case, Recorder())
    for name in ("t", "q", "v", "tau", "v_cmd", "q_ref", "ee", "error"):
        np.testing.assert_array_equal(getattr(with_callback, name), getattr(without, name))


def test_callback_is_told_at_most_once_an_interval_of_wall_time():
    recorder = Recorder()
    reporter = progress.RunProgress(recorder, 2.0, interval=3600.0)
    for t in np.linspace(0.0, 2.0, 1001):
        reporter(float(t))
    reporter.finish()
    assert recorder.calls == [(0.0, 2.0), (2.0, 2.0)]


def test_runner_passes_the_callback_and_closes_a_terminal_bar():
    data = {
        "robot": {"gravity": 10.0},
        "reference": {"q0": Q0.tolist(), "target": Q_REF.tolist()},
        "simulation": {"duration": DURATION},
        "controllers": [{"kind": "mpc", "w0": 3.5}],
    }
    prepared = prepare(scenario_from_dict(data))
    spec = prepared.scenario.controllers[0]
    recorder = Recorder()
    assert run_controller(prepared, spec, progress=recorder).ok
    assert recorder.calls[-1] == (DURATION, DURATION)
    stream = FakeStream(tty=True)
    bar = progress.terminal_progress("simulate", stream=stream, show_after=0.0)
    assert run_controller(prepared, spec, progress=bar).ok
    assert not bar.shown


def test_no_bar_in_a_pipe():
    stream = FakeStream(tty=False)
    bar = progress.terminal_progress("simulate", stream=stream, show_after=0.0)
    for t in (0.5, 1.0, 1.5):
        bar(t, 2.0)
    assert not bar.shown
    bar(2.0, 2.0)
    assert stream.getvalue() == ""


def test_bar_on_a_terminal_once_the_run_is_long_and_cleared_at_the_end():
    stream = FakeStream(tty=True)
    bar = progress.terminal_progress("simulate", stream=stream, show_after=0.0)
    bar(0.5, 2.0)
    assert bar.shown
    assert "simulate: 0.5/2 s simulated" in stream.getvalue()
    bar(2.0, 2.0)
    assert not bar.shown


def test_no_bar_for_a_short_run_or_with_quiet():
    stream = FakeStream(tty=True)
    short = progress.terminal_progress("simulate", stream=stream, show_after=3600.0)
    quiet = progress.terminal_progress("simulate", stream=stream, enabled=False, show_after=0.0)
    for callback in (short, quiet):
        callback(1.0, 2.0)
        callback(2.0, 2.0)
        assert not callback.shown
    assert stream.getvalue() == ""


def test_a_failed_run_clears_its_bar():
    stream = FakeStream(tty=True)
    bar = progress.terminal_progress("simulate", stream=stream, show_after=0.0)
    bar(1.0, 2.0)
    bar.close()
    assert not bar.shown
    bar(1.5, 2.0)  # a closed bar draws no second one
    assert not bar.shown


@pytest.mark.parametrize("rate", [1e-12, 1.0])
def test_noise_drawn_less_than_once_in_the_run_is_refused(paper_arm, rate):
    plant = Plant(paper_arm, noise=MeasurementNoise(q_std=1e-3, rate=rate))
    options = SimulationOptions(duration=0.5)
    with pytest.raises(ParameterError) as caught:
        simulate(plant, ComputedTorque(paper_arm, MPC), Q_REF, Q0, options=options)
    assert caught.value.name == "noise.rate"
    assert caught.value.value == rate
    message = str(caught.value)
    assert "noise.rate" in message and f"{rate:g}" in message
    assert "at least one noise draw in the run: a rate >= 1/duration = 2 Hz" in message


def test_noise_drawn_once_in_the_run_runs(paper_arm):
    plant = Plant(paper_arm, noise=MeasurementNoise(q_std=1e-3, rate=2.0))
    options = SimulationOptions(duration=0.5)
    traj = simulate(plant, ComputedTorque(paper_arm, MPC), Q_REF, Q0, options=options)
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.tau))


def test_steps_line_on_a_terminal_names_the_step_and_is_cleared():
    stream = FakeStream(tty=True)
    steps = progress.terminal_steps("sweep: checking 9 rows", 2, stream=stream)
    steps.step("rows and chunks")
    steps.step("tasks")
    assert steps.shown
    text = stream.getvalue()
    assert "sweep: checking 9 rows (tasks): 1/2" in text
    steps.close()
    assert not steps.shown


def test_steps_line_in_a_pipe_draws_nothing():
    stream = FakeStream(tty=False)
    steps = progress.terminal_steps("sweep: checking 9 rows", 2, stream=stream)
    steps.step("rows and chunks")
    steps.close()
    assert not steps.shown and stream.getvalue() == ""


@pytest.mark.parametrize(
    ("tty", "quiet"), [(True, False), (False, False), (True, True)],
    ids=["terminal", "pipe", "quiet"],
)  # fmt: skip
def test_sweep_shows_its_checks_on_a_terminal_only(monkeypatch, tty, quiet):
    from twolink_pin.studies import sweep as sweeps

    data = {
        "robot": {"gravity": 10.0},
        "reference": {"q0": Q0.tolist(), "target": Q_REF.tolist()},
        "simulation": {"duration": 0.2},
        "controllers": [{"kind": "mpc", "w0": 3.5}],
    }
    stream = FakeStream(tty=tty)
    monkeypatch.setattr("sys.stderr", stream)
    monkeypatch.setattr(sweeps, "CHECK_BAR_ROWS", 0)  # a line from the first row
    grid = ["controllers.mpc.w0=3,4"]
    shown = False if quiet else None
    result = sweeps.sweep(scenario_from_dict(data), grid, jobs=1, progress=shown)
    assert [r.status for r in result.rows] == ["ok", "ok"]
    if tty and not quiet:
        assert "sweep: checking 2 rows (rows and chunks): 1/4" in stream.getvalue()
    else:
        assert stream.getvalue() == ""
