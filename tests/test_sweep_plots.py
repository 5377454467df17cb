"""pareto.png and robustness.png: what they mark and name, and the worst case over plant axes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twolink_pin.studies.grid import Grid
from twolink_pin.studies.paper import paper_scenario
from twolink_pin.studies.sweep_report import (
    axis_label,
    paper_points,
    paper_rows_run,
    worst_case,
    worst_case_lines,
)
from twolink_pin.studies.sweep_results import SweepResult, SweepRow
from twolink_pin.visualization.figure_layout import format_number
from twolink_pin.visualization.sweep_plots import (
    ParetoSeries,
    RobustnessSeries,
    plot_pareto,
    plot_robustness,
)


def _result(axes: list[str], rows: list[tuple[str, str, dict, float, float]]) -> SweepResult:
    """Rows ``(controller, kind, values, peak_torque, settling_time)``; other metrics 0."""
    grid = Grid.parse([f"{a}=0" for a in axes])
    names = ("peak_torque", "settling_time", "overshoot", "steady_state_error")
    made = []
    for i, (label, kind, values, peak, settle) in enumerate(rows):
        metrics = (("peak_torque", peak), ("settling_time", settle), ("overshoot", 0.01 * i),
                   ("steady_state_error", 1e-3 * i))  # fmt: skip
        made.append(SweepRow(i, label, kind, tuple(values.items()), metrics, "ok"))
    return SweepResult(grid, tuple(axes), names, tuple(made))


def test_pareto_title_names_y_against_x():
    fig = plot_pareto([ParetoSeries("MPC", [1.0, 2.0], [2.0, 1.0], np.array([0, 1]))])
    assert fig.get_suptitle() == "Settling time against peak torque"
    ax = fig.axes[0]
    assert "[N m]" in ax.get_xlabel() and "[s]" in ax.get_ylabel()


def test_a_single_point_front_is_a_point_not_a_line():
    fig = plot_pareto([
        ParetoSeries("MPC", [10.0, 20.0, 30.0], [3.0, 2.0, 1.0], np.array([0, 1, 2])),
        ParetoSeries("LQ", [15.0, 25.0], [2.5, 2.6], np.array([0])),
    ])  # fmt: skip
    lines = fig.axes[0].get_lines()
    lq = [line for line in lines if line.get_color() == lines[-1].get_color()]
    assert [line.get_label() for line in lq] == ["LQ front"]  # no staircase
    (staircase,) = [line for line in lines if line.get_label().startswith("_")]
    assert max(staircase.get_xdata()) == 30.0  # it ends at the family's largest peak torque


def test_only_the_paper_rows_the_sweep_ran_are_marked():
    axes = ["controllers.MPC.w0"]
    result = _result(axes, [
        ("MPC", "mpc", {"controllers.MPC.w0": 3.5}, 97.0, 1.39),
        ("MPC", "mpc", {"controllers.MPC.w0": 5.0}, 120.0, 1.0),
        ("LQ", "lq", {}, 97.0, 1.77),
    ])  # fmt: skip
    marks = paper_rows_run(result, paper_scenario())
    assert [p.label for p in marks] == ["w0 = 3.5", "R = 1/150"]
    assert len(paper_points()) == 8


def test_paper_annotations_do_not_overlap_each_other():
    marks = paper_points()
    series = [ParetoSeries("MPC", [m.x for m in marks], [m.y for m in marks])]
    fig = plot_pareto(series, marks, budget=100.0)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    boxes = [t.get_window_extent(renderer) for t in fig.axes[0].texts]
    assert len(boxes) == 8
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not a.overlaps(b), (a, b)


def test_robustness_axis_is_named_with_its_unit_and_every_series_is_distinct():
    x = np.linspace(0.0, 1.5, 7)
    same = np.abs(x - 0.5)
    series = [RobustnessSeries(label, x, x + 1, x, same) for label in ("MPC", "LQ")]
    fig = plot_robustness(series, parameter=axis_label("plant.payload"), nominal=0.5, unit="kg")
    error_panel = fig.axes[2]
    assert error_panel.get_xlabel() == "payload [kg] (plant.payload) (dotted: nominal 0.5 kg)"
    mpc, lq = error_panel.get_lines()[:2]
    np.testing.assert_array_equal(mpc.get_ydata(), lq.get_ydata())  # they coincide...
    assert mpc.get_marker() != lq.get_marker()  # ...and stay told apart
    assert mpc.get_linewidth() > lq.get_linewidth() and mpc.get_color() != lq.get_color()


def test_worst_case_over_a_plant_axis():
    axes = ["plant.payload"]
    result = _result(axes, [
        ("MPC", "mpc", {"plant.payload": 0.0}, 90.0, math.inf),
        ("MPC", "mpc", {"plant.payload": 0.5}, 97.0, 1.39),
        ("MPC", "mpc", {"plant.payload": 1.0}, 95.0, 2.5),
        ("LQ", "lq", {"plant.payload": 0.0}, 90.0, 1.6),
        ("LQ", "lq", {"plant.payload": 0.5}, 97.0, 1.77),
    ])  # fmt: skip
    mpc = worst_case([r for r in result.rows if r.controller == "MPC"], axes)
    assert mpc["over"] == {"plant.payload": [0.0, 1.0]}
    assert mpc["never_settles"] == 1
    assert mpc["settling_time"] == {"value": None, "at": {"plant.payload": 0.0}, "row": 0}
    assert mpc["peak_torque"]["value"] == 97.0 and mpc["peak_torque"]["at"] == {
        "plant.payload": 0.5
    }
    lq = worst_case([r for r in result.rows if r.controller == "LQ"], axes)
    assert lq["settling_time"] == {"value": 1.77, "at": {"plant.payload": 0.5}, "row": 4}
    lines = worst_case_lines(result)
    assert lines[0].startswith("  MPC: over payload 0-1 kg: never settles for 1 of 3 plants")
    assert lines[1].startswith("  LQ: over payload 0-0.5 kg: settles in 1.770 s at worst")


@pytest.mark.parametrize(
    ("value", "text"), [(1 / 160, "1/160"), (0.00625, "1/160"), (3.5, "3.5"), (0.3, "0.3"),
                        (1.0, "1"), (-0.5, "-1/2"), (1 / 3, "1/3")],
)  # fmt: skip
def test_numbers_are_printed_as_the_readme_writes_them(value, text):
    assert format_number(value) == text
