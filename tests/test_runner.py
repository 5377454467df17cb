"""twolink_pin.studies.runner: a scenario's models, plant, reference and runs."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from _shared_runs import shared_run_scenario

from twolink_pin.exceptions import ScenarioError
from twolink_pin.models.robots import robot_files
from twolink_pin.models.urdf_builder import TwoLinkParameters, write_two_link
from twolink_pin.studies.paper import reproduce_table1, reproduce_table2
from twolink_pin.studies.report import slug
from twolink_pin.studies.runner import prepare, run_scenario
from twolink_pin.studies.scenario import load_scenario, scenario_from_dict

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
#: The tests that run examples/scenarios/paper.toml share a worker with those of
#: tests/test_cli_compare.py, so that its runs are made once (``_shared_runs``).
PAPER_FILE_GROUP = pytest.mark.xdist_group("example paper.toml")
PAPER_STEP = {
    "q0": [-math.pi / 2, math.pi / 2],
    "target": [math.pi / 2, -math.pi / 2],
}
#: Two runs of the same closed loop through the same code path: equal to rounding.
SAME_PATH_RTOL = 1e-12
#: 1e-9 kg m^2 point-mass inertias scaled with the masses: a difference of ~1e-9 in M.
SCALED_INERTIA_ATOL = 1e-6


def scenario(**sections):
    data = {"robot": {"gravity": 10.0}, "reference": dict(PAPER_STEP)}
    data.update(sections)
    data.setdefault("controllers", [{"kind": "mpc", "w0": 3.5}])
    return scenario_from_dict(data)


@PAPER_FILE_GROUP
def test_paper_file_gives_the_metrics_of_reproduce():
    comparison = shared_run_scenario(load_scenario(EXAMPLES / "paper.toml"))
    mpc_row = next(r for r in reproduce_table1() if r.parameters["w0"] == 3.5)
    lq_row = next(r for r in reproduce_table2() if r.parameters["R_label"] == "1/150")
    for label, row in (("MPC", mpc_row), ("LQ", lq_row)):
        ours = comparison.run(label).metrics
        for key in ("tau_min", "tau_max", "settling_time", "overshoot", "iae", "effort"):
            np.testing.assert_allclose(
                getattr(ours, key), getattr(row.metrics, key), rtol=SAME_PATH_RTOL, err_msg=key
            )


def test_paper_file_is_the_scenario_reproduce_runs():
    from twolink_pin.studies.paper import paper_scenario

    assert load_scenario(EXAMPLES / "paper.toml").to_dict() == paper_scenario().to_dict()


@PAPER_FILE_GROUP
def test_constrained_mpc_of_section5_settles_in_0_6_s_within_the_torque_limit():
    """Both joints settle in <= 0.6 s, overshoot <= 0.05 rad, |tau| <= 100 N m."""
    comparison = shared_run_scenario(load_scenario(EXAMPLES / "paper.toml"))
    run = comparison.run("cmpc")
    assert max(run.metrics.settling_time) <= 0.6
    assert max(run.metrics.overshoot) <= 0.05
    assert np.max(np.abs(run.trajectory.tau)) <= 100.0 + 1e-9
    assert run.report["stats"]["fallbacks"] == 0


def test_mass_scale_equals_a_urdf_with_scaled_masses(tmp_path):
    heavy = tmp_path / "heavy.urdf"
    write_two_link(heavy, TwoLinkParameters(m1=1.5, m2=1.5))
    scaled = run_scenario(scenario(plant={"mass_scale": 1.5})).runs[0].trajectory
    from_urdf = run_scenario(scenario(plant={"urdf": str(heavy)})).runs[0].trajectory
    np.testing.assert_allclose(scaled.q, from_urdf.q, atol=SCALED_INERTIA_ATOL)
    np.testing.assert_allclose(scaled.tau, from_urdf.tau, atol=SCALED_INERTIA_ATOL)
    # The plant differs from the model: the heavier arm stops short of the target.
    assert np.max(np.abs(scaled.error[-1])) > 1e-2


def test_plant_changes_never_reach_the_model(tmp_path):
    prepared = prepare(scenario(plant={"payload": 0.5, "mass_scale": 1.2, "gravity": 9.0}))
    q = np.array([0.3, -0.2])
    assert prepared.model.gravity == 10.0
    assert prepared.plant.model.gravity == 9.0
    assert not np.allclose(
        prepared.model.mass_matrix(q), prepared.plant.model.mass_matrix(q), atol=1e-3
    )
    again = prepare(scenario())
    np.testing.assert_allclose(again.model.mass_matrix(q), prepared.model.mass_matrix(q))


def test_torque_limit_from_the_urdf_clips_the_applied_torque():
    s = scenario(plant={"torque_limit": "urdf"}, controllers=[{"kind": "mpc", "w0": 4.0}])
    run = run_scenario(s).runs[0]
    assert np.max(np.abs(run.trajectory.tau)) <= 100.0 + 1e-9
    assert run.metrics.tau_max[0] == pytest.approx(100.0, abs=1e-9)  # 120.5 unclipped
    assert run.metrics.peak_torque_fraction[0] == pytest.approx(1.0, abs=1e-9)


def test_torque_limit_urdf_without_efforts_is_refused():
    s = scenario_from_dict(
        {"robot": {"name": "double_pendulum"}, "plant": {"torque_limit": "urdf"},
         "controllers": [{"kind": "pd"}]}
    )  # fmt: skip
    with pytest.raises(ScenarioError, match=r"plant.torque_limit.*no effort limit"):
        prepare(s)


def test_plant_with_other_joints_is_refused_naming_them():
    ur5 = robot_files("ur5").urdf
    with pytest.raises(ScenarioError, match=r"plant.urdf: its joints \(shoulder_pan_joint"):
        prepare(scenario(plant={"urdf": str(ur5)}))


def test_reference_of_the_wrong_size_names_the_key():
    with pytest.raises(ScenarioError, match=r"reference.target: expected 2 values"):
        prepare(scenario(reference={"q0": [0.0, 0.0], "target": [1.0, 2.0, 3.0]}))


def test_per_joint_list_of_the_wrong_size_names_the_key():
    with pytest.raises(ScenarioError, match=r"plant.torque_limit: expected 1 value or 2"):
        prepare(scenario(plant={"torque_limit": [100.0, 100.0, 100.0]}))


def test_moving_reference_on_continuous_joints_is_refused():
    s = scenario_from_dict(
        {"robot": {"name": "double_pendulum_continuous"},
         "reference": {"kind": "sine", "amplitude": 0.1, "frequency": 1.0},
         "controllers": [{"kind": "pd"}]}
    )  # fmt: skip
    with pytest.raises(ScenarioError, match="continuous joints"):
        prepare(s)


def test_a_diverging_controller_is_a_run_status_and_the_others_go_on():
    s = scenario(
        simulation={"duration": 2.0, "control_rate": 10.0},
        controllers=[{"kind": "pd", "w0": 60.0}, {"kind": "mpc", "w0": 3.5}],
    )
    comparison = run_scenario(s)
    diverged, ok = comparison.runs
    assert diverged.status == "diverged" and "diverged" in diverged.reason
    assert diverged.trajectory is None
    assert ok.status == "ok" and ok.trajectory is not None
    doc = json.loads(comparison.to_json())
    assert [r["status"] for r in doc["runs"]] == ["diverged", "ok"]
    assert "diverged" in comparison.table()


def test_feedforward_per_controller_overrides_the_reference():
    s = scenario(
        reference={"kind": "sine", "q0": [0.0, 0.0], "target": [0.0, 0.0], "amplitude": 0.2,
                   "frequency": 0.5, "feedforward": False},
        controllers=[{"kind": "pd", "label": "a", "w0": 8.0},
                     {"kind": "pd", "label": "b", "w0": 8.0, "feedforward": True}],
        simulation={"duration": 6.0},
    )  # fmt: skip
    a, b = run_scenario(s).runs
    # Without feed-forward the law lags the sine; with it, an exact model tracks it.
    assert a.metric("tracking_peak")[0] > 1e-2
    assert b.metric("tracking_peak")[0] < 1e-5


@PAPER_FILE_GROUP
def test_metrics_csv_has_a_row_per_controller_and_joint():
    comparison = shared_run_scenario(load_scenario(EXAMPLES / "paper.toml"))
    rows = list(csv.reader(io.StringIO(comparison.metrics_csv().decode())))
    assert rows[0][:6] == ["controller", "kind", "status", "joint", "tau_min", "tau_max"]
    cmpc = "CMPC (N = 30, |tau| <= 100)"
    assert [r[0] for r in rows[1:]] == ["MPC", "MPC", "LQ", "LQ", cmpc, cmpc, "PID", "PID"]
    assert float(rows[1][5]) == comparison.run("MPC").metrics.tau_max[0]
    assert float(rows[6][5]) == comparison.run("cmpc").metrics.tau_max[1]


def test_per_joint_tuning_of_the_wrong_size_names_the_controller():
    s = scenario(controllers=[{"kind": "mpc", "w0": [3.0, 3.0, 3.0]}])
    with pytest.raises(ScenarioError, match=r"controllers\[0\].w0: expected 1 value .* or 2"):
        prepare(s)


def test_constrained_mpc_keeps_the_urdf_limits_and_reports_its_solver():
    s = scenario(
        controllers=[{"kind": "cmpc", "horizon": 20, "dt": 0.02}],
        simulation={"duration": 1.5},
    )
    run = run_scenario(s).runs[0]
    assert run.ok, run.reason
    # Sampled at 1/dt (no control rate in the file): one held torque every 20 ms.
    tau = run.trajectory.tau[:, 0]
    assert len(np.unique(tau[:20])) == 1 and tau[20] != tau[0]
    assert np.max(np.abs(run.trajectory.tau)) <= 100.0 + 1e-9  # the URDF's effort limits
    assert run.report["stats"]["steps"] == 75


def test_a_refused_run_carries_its_key_its_cause_and_the_callers_names():
    """The runner bounds every run once; its refusal names the key (structured), keeps the
    parameter error it came from, and words the advice with the names the caller gives."""
    from twolink_pin.exceptions import ParameterError

    flags = {"simulation.duration": "--duration", "controllers[0].w0": "--w0",
             "controllers[0].zeta": "--zeta"}  # fmt: skip
    stiff = scenario(
        simulation={"duration": 1000.0, "output_dt": 0.01},
        controllers=[{"kind": "mpc", "w0": 5000.0, "zeta": 1.0}],
    )
    with pytest.raises(ScenarioError) as caught:
        prepare(stiff, names=lambda key: flags.get(key, key))
    assert caught.value.key == "simulation.duration"
    assert isinstance(caught.value.__cause__, ParameterError)
    assert caught.value.__cause__.value == 1000.0
    assert "lower --duration (at most" in caught.value.reason
    assert "soften --w0, --zeta, got 1000" in caught.value.reason
    with pytest.raises(ScenarioError) as caught:
        prepare(stiff)  # a file's names: the keys themselves
    assert "soften controllers[0].w0, controllers[0].zeta" in caught.value.reason


#: A short run of the adaptive example (the estimate's path, not its convergence, is tested).
SIGNALS_DURATION = 1.0


def test_adaptive_runs_keep_their_estimate_as_signals_and_the_report_writes_them():
    from twolink_pin.studies.report import report_files

    base = load_scenario(EXAMPLES / "adaptive_payload.toml")
    short = base.replace("simulation.duration", SIGNALS_DURATION)
    comparison = run_scenario(short)
    mpc, payload, inertia = comparison.runs
    assert mpc.signals is None and mpc.summary == ""
    files = report_files(comparison, replay=False)
    doc = json.loads(files["metrics.json"])
    for run, doc_run in zip((payload, inertia), doc["runs"][1:], strict=True):
        sig = run.signals
        assert sig is not None and sig.title == "parameter estimate"
        estimate = doc_run["controller"]["stats"]["estimate"]
        assert sig.names == tuple(estimate)
        # one sample per control period (1 kHz), the last one period before the end
        np.testing.assert_allclose(sig.t, np.arange(1000 * SIGNALS_DURATION) * 1e-3, atol=1e-12)
        rows = list(csv.reader(io.StringIO(files[f"{slug(run.label)}_signals.csv"].decode())))
        assert rows[0][0] == "t [s]" and len(rows) == len(sig.t) + 1
        last = dict(zip(rows[0][1:], map(float, rows[-1][1:]), strict=True))
        assert last == {f"{n} [{u}]": estimate[n] for n, u in zip(sig.names, sig.units)}
        assert run.summary.startswith(f"adaptation: {len(sig.t) - 1} updates")
    header = files["adaptive_payload_signals.csv"].decode().splitlines()[0]
    assert header == "t [s],payload.mass [kg]"
    inertia_header = files["adaptive_inertia_signals.csv"].decode().splitlines()[0]
    assert "joint1.m [kg]" in inertia_header and "joint1.mcx [kg m]" in inertia_header
    assert "joint1.Ixx [kg m^2]" in inertia_header
    assert files["controller_signals.png"].startswith(b"\x89PNG")
    assert not any(name.startswith("mpc") and "signals" in name for name in files)


def test_runs_without_signals_write_no_signal_files():
    from twolink_pin.studies.report import report_files

    comparison = run_scenario(scenario(simulation={"duration": 0.5}))
    assert all(run.signals is None for run in comparison.runs)
    files = report_files(comparison, replay=False)
    assert not any("signals" in name for name in files), sorted(files)


def test_pid_records_its_error_integral_as_signals():
    comparison = run_scenario(scenario(simulation={"duration": 0.2}, controllers=[{"kind": "pid"}]))
    (run,) = comparison.runs
    sig = run.signals
    assert sig is not None and sig.title == "error integral"
    assert sig.header() == ["t [s]", "z1 [rad s]", "z2 [rad s]"]
    assert sig.values.shape == (len(sig.t), 2)
    assert sig.values[0].tolist() == [0.0, 0.0]  # nothing integrated before the first period
    assert run.summary.startswith(f"integral action: {len(sig.t)} steps")
