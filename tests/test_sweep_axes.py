"""Sweep axes: list values, default labels, and axes that cannot run.

A controller whose label equals its default label can be swept; an axis whose
every value the scenario refuses (``--param reference.q0=0,1``) is refused up
front; one element of a list value (one joint's gain, one joint's target) is an
axis of its own.
"""

from __future__ import annotations

import numpy as np
import pytest
from _cli import assert_user_error

from twolink_pin.cli import main
from twolink_pin.exceptions import ParameterError
from twolink_pin.studies.runner import run_scenario
from twolink_pin.studies.scenario import load_scenario, scenario_from_dict
from twolink_pin.studies.sweep import sweep

#: Sweep rows and single runs go through the same runner (rows without end-effector
#: recording); batched rows agree with single runs to the README's 2.2e-8.
SAME_RUN_RTOL = 1e-6

Q0 = [-np.pi / 2, np.pi / 2]
TARGET = [np.pi / 2, -np.pi / 2]


def scenario(controllers, duration=1.0, **extra):
    data = {
        "robot": {"name": "two_link", "gravity": 10.0},
        "reference": {"kind": "step", "q0": Q0, "target": TARGET},
        "simulation": {"duration": duration},
        "controllers": controllers,
        **extra,
    }
    return scenario_from_dict(data)


def test_a_cmpc_labelled_as_its_default_label_can_be_swept(tmp_path):
    """The label "CMPC" is also the default label of an untuned CMPC; varying the
    horizon changes the default ("CMPC (N = 10)"), which ended the sweep in a traceback."""
    base = scenario([{"kind": "cmpc", "label": "CMPC", "tau_max": 100.0}])
    result = sweep(base, ["controllers.CMPC.horizon=10,20"], jobs=1)
    assert [r.status for r in result.rows] == ["ok", "ok"]
    single = run_scenario(base.replace("controllers.CMPC.horizon", 20)).runs[0].metrics
    np.testing.assert_allclose(
        result.rows[1]["settling_time"], max(single.settling_time), rtol=SAME_RUN_RTOL
    )


def test_one_element_of_a_list_is_a_path_of_its_own():
    base = scenario([{"kind": "mpc", "label": "MPC", "w0": [3.5, 4.0]}])
    paths = base.numeric_paths()
    for path in ("reference.q0[0]", "reference.target[1]", "controllers.MPC.w0[1]",
                 "controllers[0].w0[0]", "controllers.mpc.w0[1]"):  # fmt: skip
        assert path in paths
    assert "controllers.MPC.w0[2]" not in paths  # two joints
    assert base.replace("reference.target[1]", -1.0).reference.target == (TARGET[0], -1.0)
    assert base.replace("controllers.mpc.w0[1]", 5.0).controllers[0].w0 == (3.5, 5.0)


def test_a_sweep_of_one_joints_gain_equals_the_runs_of_the_replaced_scenario():
    base = scenario([{"kind": "mpc", "label": "MPC", "w0": [3.5, 4.0]}], duration=3.0)
    result = sweep(base, ["controllers.mpc.w0[1]=3,5"], jobs=1)
    assert result.axes == ("controllers.mpc.w0[1]",)
    for row, w0 in zip(result.rows, (3.0, 5.0)):
        assert row.ok and row["controllers.mpc.w0[1]"] == w0
        single = run_scenario(base.replace("controllers.MPC.w0[1]", w0)).runs[0]
        np.testing.assert_allclose(
            [row["settling_time_1"], row["settling_time_2"], row["tau_max_2"]],
            [*single.metrics.settling_time, single.metrics.tau_max[1]],
            rtol=SAME_RUN_RTOL,
        )


def test_a_sweep_of_one_element_of_the_target():
    base = scenario([{"kind": "pd", "label": "PD"}])
    result = sweep(base, ["reference.target[1]=-1,-0.5"], jobs=1)
    for row, target in zip(result.rows, (-1.0, -0.5)):
        single = run_scenario(base.replace("reference.target[1]", target)).runs[0]
        np.testing.assert_allclose(single.trajectory.q_ref[-1, 1], target, rtol=0, atol=0)
        np.testing.assert_allclose(row["tau_max_1"], single.metrics.tau_max[0], rtol=SAME_RUN_RTOL)


def test_an_axis_whose_every_value_is_refused_is_refused_with_its_elements(tmp_path):
    base = scenario([{"kind": "mpc", "label": "MPC"}])
    with pytest.raises(ParameterError, match=r"reference\.q0\[0\], reference\.q0\[1\]"):
        sweep(base, ["reference.q0=0,1"], jobs=1, out=tmp_path / "q0")
    with pytest.raises(ParameterError, match="zeta"):
        sweep(base, ["controllers.MPC.zeta=0.1,0.5"], jobs=1, out=tmp_path / "zeta")
    assert not (tmp_path / "q0").exists() and not (tmp_path / "zeta").exists()


def test_an_axis_with_some_refused_values_keeps_them_as_invalid_rows():
    base = scenario([{"kind": "mpc", "label": "MPC"}])
    result = sweep(base, ["controllers.MPC.zeta=0.5,0.9"], jobs=1)
    assert [r.status for r in result.rows] == ["invalid", "ok"]
    assert "zeta" in result.rows[0].reason


def test_cli_refuses_a_list_axis_in_one_line_writing_nothing(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(
        "[reference]\nq0 = [-1.5707963267948966, 1.5707963267948966]\n"
        '[simulation]\nduration = 0.5\n[[controllers]]\nkind = "mpc"\n'
    )
    status = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet",
                   "--param", "reference.q0=0,1"])  # fmt: skip
    _, err = capsys.readouterr()
    assert_user_error(status, err, "--param reference.q0", "vary one element")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_every_example_scenario_sweeps_on_a_small_grid(tmp_path):
    """Each file of examples/scenarios on a two-value grid of its first numeric plant or
    simulation value: no traceback, every row ok or diverged with a reason."""
    from dataclasses import replace
    from pathlib import Path

    folder = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
    for path in sorted(folder.glob("*.toml")):
        s = load_scenario(path)
        duration = min(s.simulation.duration, 0.3)
        s = replace(s.replace("simulation.duration", duration), sweep=())  # not its own grid
        result = sweep(s, ["simulation.settling_band=0.05,0.1"], jobs=1)
        assert len(result) == 2 * len(s.controllers), path.name
        for row in result.rows:
            assert row.status in ("ok", "diverged"), (path.name, row.status, row.reason)


def test_figures_of_a_sweep_whose_rows_all_diverged_draw_without_warnings():
    """Every MPC row diverges (w0 = 1e4 rad/s): robustness.png had an all-NaN warning."""
    import warnings

    from twolink_pin.studies.sweep_report import render_figures

    base = scenario([{"kind": "mpc", "label": "MPC", "w0": 1e4}], duration=0.5)
    result = sweep(base, ["plant.payload=0,0.5", "controllers.MPC.zeta=0.9,1"], jobs=1)
    assert {r.status for r in result.rows} == {"diverged"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        figures = render_figures(result, base)
    assert "robustness.png" in figures and figures["robustness.png"].startswith(b"\x89PNG")
