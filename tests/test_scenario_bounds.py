"""Scenario files and ``compare`` refuse physically absurd values, labels and folders.

Refused with the range they break: a joint target of 1e300 rad, a quintic of
1e-300 s, a mass scale of 1e-300, tolerances of 1e-300, a seed of 1e300, labels
of 100000 characters or with control characters, 2000 controllers, a 1 kHz sine
for 1e5 s (hours of integration); ``--speed`` is checked before the run, and a
failed run leaves no ``--out`` folder behind.
"""

from __future__ import annotations

import warnings

import pytest
from _cli import assert_user_error, deadline

from twolink_pin.cli import main
from twolink_pin.exceptions import ScenarioError
from twolink_pin.studies.report import MAX_SLUG, slug, trajectory_names
from twolink_pin.studies.runner import prepare, run_scenario
from twolink_pin.studies.scenario import (
    MAX_ANGLE,
    MAX_CONTROLLERS,
    MAX_LABEL,
    MAX_SEED,
    scenario_from_dict,
)
from twolink_pin.visualization.comparison_plots import (
    MAX_LEGEND_LABEL,
    legend_label,
    render_comparison_figures,
)

REFUSAL_SECONDS = 20.0


def data(**sections) -> dict:
    out = {
        "robot": {"name": "two_link", "gravity": 10.0},
        "simulation": {"duration": 0.5},
        "controllers": [{"kind": "mpc", "label": "MPC"}],
    }
    out.update(sections)
    return out


@pytest.mark.parametrize(
    ("sections", "key", "fragment"),
    [
        ({"reference": {"target": [1e300, 0.0]}}, "reference.target[0]", f"<= {MAX_ANGLE:g}"),
        ({"reference": {"q0": [0.0, -2000.0]}}, "reference.q0[1]", f">= {-MAX_ANGLE:g}"),
        ({"reference": {"kind": "quintic", "duration": 1e-300}}, "reference.duration", ">= 0.001"),
        ({"plant": {"mass_scale": 1e-300}}, "plant.mass_scale", ">= 0.001"),
        ({"plant": {"noise": {"q_std": 1e-3, "seed": 1e300}}}, "plant.noise.seed", str(MAX_SEED)),
        ({"simulation": {"duration": 1.0, "rtol": 1e-300}}, "simulation.rtol", ">= 1e-12"),
        ({"simulation": {"duration": 1.0, "atol": 1e-300}}, "simulation.atol", ">= 1e-14"),
    ],
)
def test_physically_absurd_values_are_refused_with_the_range(sections, key, fragment):
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data(**sections))
    assert caught.value.key == key
    assert fragment in caught.value.reason


def test_values_at_the_bounds_are_accepted():
    scenario = scenario_from_dict(
        data(
            reference={"q0": [-MAX_ANGLE, 0.0], "target": [MAX_ANGLE, 0.0]},
            plant={"mass_scale": 1e-3, "noise": {"q_std": 1e-3, "seed": MAX_SEED}},
            simulation={"duration": 0.5, "rtol": 1e-12, "atol": 1e-14},
        )
    )
    assert scenario.plant.noise.seed == MAX_SEED


@pytest.mark.parametrize(
    ("label", "fragment"),
    [
        ("x" * (MAX_LABEL + 1), f"at most {MAX_LABEL} characters"),
        ("a\x01b", "control character '\\x01'"),
        ("two\nlines", "control character '\\n'"),
        ("bidi\u202eoverride", "control character"),
    ],
)
def test_labels_are_short_printable_lines(label, fragment):
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data(controllers=[{"kind": "mpc", "label": label}]))
    assert caught.value.key == "controllers[0].label"
    assert fragment in caught.value.reason


def test_at_most_max_controllers():
    entries = [{"kind": "mpc", "label": f"c{i}"} for i in range(MAX_CONTROLLERS + 1)]
    with pytest.raises(ScenarioError, match=f"at most {MAX_CONTROLLERS} controllers"):
        scenario_from_dict(data(controllers=entries))
    scenario_from_dict(data(controllers=entries[:MAX_CONTROLLERS]))


def test_file_names_from_labels_are_bounded_and_unique():
    long_a, long_b = "A" * MAX_LABEL, "A" * (MAX_LABEL - 1) + "B"
    assert len(slug(long_a)) == MAX_SLUG
    scenario = scenario_from_dict(
        data(controllers=[{"kind": "mpc", "label": long_a}, {"kind": "lq", "label": long_b}])
    )
    comparison = run_scenario(scenario)
    names = trajectory_names(comparison)
    assert len(set(names.values())) == 2
    assert all(len(name) <= MAX_SLUG + len("_2.csv") for name in names.values())


def test_a_sine_too_fast_for_its_duration_is_refused_up_front():
    """1 kHz for 1e4 s: ~2e8 integrator steps at 18 a period; refused naming the frequency."""
    sections = {
        "reference": {"kind": "sine", "amplitude": 0.1, "frequency": 1000.0},
        "simulation": {"duration": 1e4, "output_dt": 0.01},
    }
    with deadline(REFUSAL_SECONDS):
        with pytest.raises(ScenarioError) as caught:
            prepare(scenario_from_dict(data(**sections)))
    assert caught.value.key == "reference.frequency"
    assert "at most 5.555 Hz" in caught.value.reason
    sampled = {**sections, "simulation": {**sections["simulation"], "control_rate": 100.0}}
    prepare(scenario_from_dict(data(**sampled)))  # sampled control: the law is not in the steps


def test_legend_labels_are_cut_and_many_runs_draw_without_warnings():
    assert legend_label("short") == "short"
    cut = legend_label("M" * MAX_LABEL)
    assert len(cut) == MAX_LEGEND_LABEL and cut.endswith("\u2026")
    entries = [{"kind": "mpc", "w0": 2.0 + 0.1 * i, "label": f"MPC {i} " + "x" * 90}
               for i in range(30)]  # fmt: skip
    scenario = scenario_from_dict(data(controllers=entries, simulation={"duration": 0.2}))
    comparison = run_scenario(scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "constrained_layout not applied", missing glyphs
        figures = render_comparison_figures(comparison.trajectories, comparison.prepared.model)
    assert all(png.startswith(b"\x89PNG") for png in figures.values())


def _scenario_file(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_compare_refuses_a_replay_speed_before_running(tmp_path, capsys):
    path = _scenario_file(tmp_path, '[simulation]\nduration = 1000.0\noutput_dt = 0.01\n'
                                    '[[controllers]]\nkind = "mpc"\n')  # fmt: skip
    with deadline(REFUSAL_SECONDS):  # a 1000-s run would take far longer than the refusal
        status = main(["compare", str(path), "--out", str(tmp_path / "out"), "--speed", "1e9"])
    out, err = capsys.readouterr()
    assert_user_error(status, err, "--speed", "[0.001, 1000]")
    assert not (tmp_path / "out").exists()


def test_compare_failing_after_making_its_folders_leaves_none(tmp_path, capsys):
    """The plant URDF is checked when the scenario is prepared, after --out was made."""
    from twolink_pin.models import robots

    ur5 = robots.load_robot("ur5").urdf_path
    path = _scenario_file(tmp_path, f'[plant]\nurdf = "{ur5}"\n[[controllers]]\nkind = "mpc"\n')
    out = tmp_path / "new" / "deeper" / "out"
    status = main(["compare", str(path), "--out", str(out), "--no-replay"])
    _, err = capsys.readouterr()
    assert_user_error(status, err, "plant.urdf", "differ from the model's")
    assert not (tmp_path / "new").exists()
    existing = tmp_path / "kept"
    existing.mkdir()
    status = main(["compare", str(path), "--out", str(existing / "sub"), "--no-replay"])
    capsys.readouterr()
    assert status == 2 and existing.is_dir() and not any(existing.iterdir())


# ------------------------------------------------------------------ scenarios built in Python
def _python_cases():
    """``(make, key)``: ``make()`` builds a section or a scenario in Python with one bad value."""
    from twolink_pin.studies.controller_specs import CMPCSpec, LQSpec, MPCSpec, PDSpec
    from twolink_pin.studies.scenario import (
        FrictionSection,
        NoiseSection,
        PlantSection,
        ReferenceSection,
        Scenario,
        SimulationSection,
    )

    mpc = (MPCSpec(),)
    return [
        (lambda: Scenario(plant=PlantSection(payload=-1.0), controllers=mpc), "plant.payload"),
        (lambda: Scenario(plant=PlantSection(payload=float("nan")), controllers=mpc),
         "plant.payload"),
        (lambda: PlantSection(friction=FrictionSection(viscous=-1.0)), "plant.friction.viscous"),
        (lambda: PlantSection(noise=NoiseSection(q_std=-1.0)), "plant.noise.q_std"),
        (lambda: PlantSection(torque_limit="abc"), "plant.torque_limit"),
        (lambda: ReferenceSection(kind="spline"), "reference.kind"),
        (lambda: ReferenceSection(kind="sine", amplitude=0.1), "reference.frequency"),
        (lambda: SimulationSection(settling_band=0.0), "simulation.settling_band"),
        (lambda: Scenario(controllers=(LQSpec(R=0.0),)), "controllers[0].R"),
        (lambda: Scenario(controllers=(MPCSpec(h=0.1),)), "controllers[0].rho"),
        (lambda: Scenario(controllers=(PDSpec(kp="a", kd=1.0),)), "controllers[0].kp"),
        (lambda: Scenario(controllers=(CMPCSpec(horizon=0),)), "controllers[0].horizon"),
    ]  # fmt: skip


@pytest.mark.parametrize(("make", "key"), _python_cases())
def test_a_scenario_built_in_python_is_checked_like_a_file(make, key):
    """A payload of -1 kg or negative friction must not run 'ok', and a gain of the wrong
    type must not end in TypeError or ZeroDivisionError inside the run: each section
    refuses its value as it is made, each controller when the scenario is made."""
    with pytest.raises(ScenarioError) as caught:
        make()
    assert caught.value.key == key, str(caught.value)


def test_a_section_checks_itself_when_replaced():
    """dataclasses.replace (a sweep's row) runs the same checks as the constructor."""
    from dataclasses import replace

    from twolink_pin.studies.scenario import PlantSection

    with pytest.raises(ScenarioError) as caught:
        replace(PlantSection(), payload=-2.0)
    assert caught.value.key == "plant.payload"
    assert replace(PlantSection(), payload=2).payload == 2.0


def test_a_scenario_built_in_python_takes_the_readers_types():
    from twolink_pin.studies.controller_specs import MPCSpec
    from twolink_pin.studies.scenario import RobotSection, Scenario

    scenario = Scenario(robot=RobotSection(gravity="10"), controllers=(MPCSpec(w0=[3.0, 4.0]),))
    assert scenario.robot.gravity == 10.0 and isinstance(scenario.robot.gravity, float)
    assert scenario.controllers[0].w0 == (3.0, 4.0)
    assert scenario.controllers[0].label == "MPC (w0 = [3, 4], zeta = 0.9)"


def test_sweep_rows_are_made_without_the_file_reader(monkeypatch):
    """A row sets values checked once each at their paths: no dict round-trip per row."""
    from twolink_pin.studies import scenario as scenario_module
    from twolink_pin.studies.grid import Grid
    from twolink_pin.studies.sweep import validate_values, variant

    base = scenario_from_dict(data(controllers=[{"kind": "mpc", "label": "MPC"}]))
    grid = Grid.parse(["controllers.MPC.w0=2,3", "plant.payload=0,0.5"])
    values = validate_values(base, grid)
    calls = []
    original = scenario_module.scenario_from_dict
    monkeypatch.setattr(
        scenario_module, "scenario_from_dict", lambda *a, **k: calls.append(1) or original(*a, **k)
    )
    rows = [variant(base, row, values) for row in grid.plan(base)]
    assert calls == []
    assert [(r.controllers[0].w0, r.plant.payload) for r in rows] == [
        (2.0, 0.0), (2.0, 0.5), (3.0, 0.0), (3.0, 0.5)
    ]  # fmt: skip


def test_payload_bound_is_one_constant_for_the_file_and_the_python_api():
    from twolink_pin.exceptions import ParameterError
    from twolink_pin.limits import MAX_PAYLOAD
    from twolink_pin.models import robots
    from twolink_pin.models.payload import add_payload

    arm = robots.load_robot("two_link")
    with pytest.raises(ParameterError, match="payload"):
        add_payload(arm, 1e300)  # a payload beyond the bound is refused from Python too
    heavy = add_payload(arm, MAX_PAYLOAD)
    assert heavy.model.inertias[2].mass == pytest.approx(arm.model.inertias[2].mass + MAX_PAYLOAD)
    with pytest.raises(ScenarioError, match=f"<= {MAX_PAYLOAD:g}"):
        scenario_from_dict(data(plant={"payload": 1.5 * MAX_PAYLOAD}))
