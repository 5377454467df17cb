"""Resource limits: estimates against measured memory, refusals before any allocation or parse."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _cli import deadline, peak_traced_bytes
from twolink_pin.controllers import AnalyticMPC, ComputedTorque

from twolink_pin import (
    ParameterError,
    RobotModel,
    SimulationOptions,
    Trajectory,
    TrajectoryFileError,
    UrdfError,
    limits,
    load_robot,
    load_two_link,
    simulate,
)
from twolink_pin.models import robots
from twolink_pin.visualization import replay_limits

#: A refusal must come before the samples exist: far below one array of the run.
REFUSAL_PEAK_BYTES = 2_000_000
#: A refusal takes no work [s] (the bound keeps a regression from hanging the suite).
REFUSAL_SECONDS = 20.0
#: The estimate may exceed the measured peak (it is rounded up) but not by more than this.
ESTIMATE_SLACK = 1.35


def _run(robot, duration, output_dt=1e-3, **kw):
    spec = robots.robot_spec(robot.name) if robot.name in robots.robot_names() else None
    q0 = robot.neutral() if spec is None else robots.default_q0(spec, robot)
    q_ref = robot.integrate(q0, np.full(robot.nv, 0.3))
    ct = ComputedTorque(robot, AnalyticMPC.from_damping(zeta=0.9, w0=3.5))
    options = SimulationOptions(duration=duration, output_dt=output_dt, **kw)
    return simulate(robot, ct, q_ref, q0, options=options)


# ------------------------------------------------------------------ samples
@pytest.mark.parametrize("compiled", [False, True], ids=["python", "compiled"])
@pytest.mark.parametrize("name", ["two_link", "double_pendulum_continuous", "ur5"])
def test_sample_estimate_covers_the_measured_peak(name, compiled, monkeypatch):
    """The estimate is an upper bound of tracemalloc's peak of simulate(), and a tight one
    for the Python path; the compiled loop (which has no numpy pass over the samples'
    torques) stays under it."""
    if not compiled:
        monkeypatch.setenv("TWOLINK_PIN_NATIVE", "0")
    robot = load_two_link() if name == "two_link" else load_robot(name)
    _run(robot, 0.5)  # warm caches (pool, layouts, the compiled library) outside the measurement
    with peak_traced_bytes() as peak:
        traj = _run(robot, 8.0)
    estimate = limits.sample_bytes(traj.n_samples, robot.nq, robot.nv)
    assert peak() <= estimate, (peak(), estimate)
    if not compiled:
        assert estimate <= ESTIMATE_SLACK * peak(), (peak(), estimate)


def test_csv_estimate_covers_the_measured_peak():
    traj = _run(load_two_link(), 4.0)
    with peak_traced_bytes() as peak:
        traj.csv_bytes()
    csv_part = limits.sample_bytes(traj.n_samples, 2, 2, ".csv") - limits.sample_bytes(
        traj.n_samples, 2, 2
    )
    assert peak() <= csv_part <= ESTIMATE_SLACK * peak(), (peak(), csv_part)


def test_simulate_refuses_a_run_above_the_budget_before_allocating():
    """9000 s of the two-link arm at 1 ms: 9e6 samples, within MAX_SAMPLES but ~4 GB."""
    robot = load_two_link()
    ct = ComputedTorque(robot, AnalyticMPC.from_damping(zeta=0.9, w0=3.5))
    options = SimulationOptions(duration=9000.0)
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        with pytest.raises(ParameterError) as caught:
            simulate(robot, ct, [1.0, 0.0], [0.0, 0.0], options=options)
    assert peak() < REFUSAL_PEAK_BYTES
    assert caught.value.name == "duration"
    assert "GB" in caught.value.expected and "output_dt" in caught.value.expected


def test_the_longest_duration_quoted_fits():
    """The duration the message suggests is accepted, a little more is not."""
    with pytest.raises(ParameterError) as caught:
        limits.check_sample_memory(9999.0, 1e-3, 7, 7)
    longest = float(caught.value.expected.split("at most ")[2].split(" s")[0])
    assert limits.check_sample_memory(longest, 1e-3, 7, 7) <= limits.MAX_SAMPLE_BYTES
    with pytest.raises(ParameterError):
        limits.check_sample_memory(1.01 * longest, 1e-3, 7, 7)


def test_panda_9999_s_is_refused_with_the_flags_named():
    with pytest.raises(ParameterError) as caught:
        limits.check_sample_memory(
            9999.0, 1e-3, 7, 7, duration_name="--duration", step_name="--output-step"
        )
    text = str(caught.value)
    assert text.startswith("--duration = 9999")
    assert "7 joints" in text and "~8.2 GB" in text and "at most 2 GB" in text
    assert "raise --output-step" in text


# ------------------------------------------------------------ control periods
def test_a_period_longer_than_the_run_is_an_error_not_an_index_error():
    with pytest.raises(ParameterError, match="at least one control period") as caught:
        SimulationOptions(duration=1.0, control_rate=1e-10)
    assert caught.value.name == "control_rate"


def test_control_periods_are_counted_and_bounded():
    assert limits.check_control_periods(1.0, 1.0) == 1
    assert limits.check_control_periods(2.5, 1000.0) == 2500
    with pytest.raises(ParameterError, match="1e\\+06 control periods"):
        limits.check_control_periods(10.0, 1e6)


def test_a_single_period_run_holds_the_first_torque(paper_arm):
    """One period exactly as long as the run: the torque held from t = 0 to the end."""
    traj = _run(paper_arm, 1.0, control_rate=1.0)
    np.testing.assert_array_equal(traj.tau, np.broadcast_to(traj.tau[0], traj.tau.shape))


# -------------------------------------------------------------------- replays
def _two_rows(t_end: float, label: str = "long") -> Trajectory:
    n = 2
    q = np.zeros((n, 2))
    return Trajectory(
        t=np.array([0.0, t_end]), q=q, v=q, tau=q, v_cmd=q, q_ref=q,
        ee=np.full((n, 3), np.nan), label=label,
    )  # fmt: skip


@pytest.mark.parametrize("speed", [1e-6, 1e-300, 0.0, -1.0, 1e4, float("nan"), True])
def test_speed_outside_the_range_is_refused(speed):
    with pytest.raises(ParameterError, match=r"\[0.001, 1000\]"):
        replay_limits.check_speed(speed)


@pytest.mark.parametrize("span", [1e7, 1e300])
def test_a_replay_longer_than_a_day_is_refused_before_any_scene(span):
    from twolink_pin.visualization.replay import replay_page

    with deadline(REFUSAL_SECONDS), pytest.raises(TrajectoryFileError, match="long") as caught:
        replay_page(_two_rows(span))
    assert "86400 s" in str(caught.value)


def test_long_replays_are_decimated_to_the_key_budget():
    """1e4 s of animation: 300000 frames at 30 frames/s, capped at the key budget."""
    import meshcat.animation  # noqa: F401 - imported before the clock starts

    from twolink_pin.visualization.meshcat_server import MeshcatServer
    from twolink_pin.visualization.replay_scene import build_replay_scene

    robot = load_two_link()
    with deadline(60.0), MeshcatServer(port=0) as server:
        scene = build_replay_scene(server.visualizer(), _two_rows(1e5), robot, speed=10.0)
    keys_per_frame = len(scene.link_paths[0])
    assert scene.n_frames * keys_per_frame <= replay_limits.MAX_ANIMATION_KEYS
    assert scene.n_frames <= replay_limits.MAX_ANIMATION_FRAMES
    np.testing.assert_allclose(scene.duration, 1e4, rtol=1e-12)
    # Key frames still span the whole animation: the last one is at its end.
    np.testing.assert_allclose((scene.n_frames - 1) / scene.fps, scene.duration, rtol=1e-9)


def test_short_replays_keep_their_frame_rate():
    assert replay_limits.animation_fps(10.0, 30.0, keys_per_frame=8) == 30.0
    fps = replay_limits.animation_fps(1e4, 30.0, keys_per_frame=8)
    assert (1e4 * fps + 1) * 8 == pytest.approx(replay_limits.MAX_ANIMATION_KEYS, rel=1e-9)


# ---------------------------------------------------------------------- URDFs
def _urdf_with_links(n_fixed: int) -> str:
    inertial = (
        '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
        'iyz="0"/></inertial>'
    )
    parts = [
        '<robot name="many">',
        '<link name="base"/>',
        f'<link name="l1">{inertial}</link>',
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><limit effort="10" velocity="1" lower="-3" upper="3"/></joint>',
    ]
    for i in range(n_fixed):
        parts.append(
            f'<link name="f{i}"/><joint name="fj{i}" type="fixed"><parent link="l1"/>'
            f'<child link="f{i}"/></joint>'
        )
    return "\n".join([*parts, "</robot>"])


@pytest.fixture
def parsers_forbidden(monkeypatch):
    """Fail the test if Pinocchio's or yourdfpy's parser is reached."""

    def forbidden(*args, **kwargs):
        raise AssertionError("a URDF parser was called")

    monkeypatch.setattr(pin, "buildModelFromUrdf", forbidden)
    import twolink_pin.models.urdf_check as urdf_check

    monkeypatch.setattr(urdf_check, "validate_urdf", forbidden)


def test_too_many_links_are_refused_before_parsing(tmp_path, parsers_forbidden):
    path = tmp_path / "many.urdf"
    path.write_text(_urdf_with_links(limits.MAX_URDF_LINKS))  # + base and l1
    with deadline(REFUSAL_SECONDS), pytest.raises(UrdfError, match="5002 <link> elements"):
        RobotModel.from_urdf(path)


def test_a_file_above_the_size_limit_is_refused_unread(tmp_path, parsers_forbidden):
    path = tmp_path / "huge.urdf"
    with path.open("wb") as f:  # a sparse file: nothing of it is ever read
        f.write(b"<robot name='huge'>")
        f.truncate(limits.MAX_URDF_BYTES + 1)
    with deadline(REFUSAL_SECONDS), peak_traced_bytes() as peak:
        with pytest.raises(UrdfError, match="at most 10 MB"):
            RobotModel.from_urdf(path)
    assert peak() < REFUSAL_PEAK_BYTES


def test_a_robot_within_the_limits_loads(tmp_path):
    path = tmp_path / "some.urdf"
    path.write_text(_urdf_with_links(100))
    assert limits.check_urdf_file(path) == path.stat().st_size
    assert RobotModel.from_urdf(path).nv == 1


def test_every_registry_robot_is_within_the_urdf_limits():
    for name in robots.robot_names():
        path = robots.robot_files(name).urdf
        assert limits.check_urdf_file(path) < limits.MAX_URDF_BYTES / 10, name


# --------------------------------------------------------- integration steps
@pytest.mark.parametrize(
    ("k1", "k2"), [(12.25, 6.3), (1e8, 1.8e4), (1.0, 2e4), ([4.0, 9.0], [1.0, 30.0])]
)
def test_fastest_pole_is_the_largest_root_of_the_closed_loops(k1, k2):
    k1s, k2s = np.broadcast_arrays(np.asarray(k1, float), np.asarray(k2, float))
    roots = [np.abs(np.roots([1.0, b, a])).max() for a, b in zip(k1s.ravel(), k2s.ravel())]
    np.testing.assert_allclose(limits.fastest_pole(k1, k2), max(roots), rtol=1e-12)


@pytest.mark.parametrize(
    ("w0", "zeta", "duration"), [(1e4, 0.9, 0.2), (1e3, 0.9, 2.0), (1.0, 1e4, 0.5)]
)
def test_step_estimate_is_within_a_factor_two_of_the_integrator(paper_arm, w0, zeta, duration):
    """For stiff tunings the stable step sets the count: the estimate is that count, roughly."""
    from twolink_pin.controllers import PD

    from twolink_pin import IntegrationCounters

    outer = PD.from_natural_frequency(w0, zeta)
    counters = IntegrationCounters()
    ct = ComputedTorque(paper_arm, outer)
    options = SimulationOptions(duration=duration)
    simulate(paper_arm, ct, [0.01, 0.0], [0.0, 0.0], options=options, counters=counters)
    estimate = limits.check_integration_steps(duration, limits.fastest_pole(outer.k1, outer.k2))
    assert 0.5 <= counters.steps / estimate <= 2.0, (counters.steps, estimate)


def test_a_run_of_too_many_steps_is_refused_with_what_fits():
    with pytest.raises(ParameterError, match=r"lower --duration \(at most 330 s\) or soften --w0"):
        limits.check_integration_steps(1000.0, 1e4, duration_name="--duration", tuning="--w0")
    assert limits.check_integration_steps(330.0, 1e4) <= limits.MAX_INTEGRATION_STEPS
