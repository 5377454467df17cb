"""Figures 3-7: the drawn data is the trajectories' data; the PNGs are written whole."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from _browser import Q0, QD, synthetic_run

from twolink_pin.exceptions import OutputPathError, ParameterError
from twolink_pin.models.assets import load_two_link
from twolink_pin.visualization.plots import (
    FIGURE_FILES,
    plot_end_effector,
    plot_errors,
    plot_joint_angles,
    plot_synthetic_controls,
    plot_torques,
    save_paper_figures,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
KINEMATICS_ATOL = 1e-12  # [m] closed-form link positions vs Pinocchio


@pytest.fixture(scope="module")
def robot():
    return load_two_link(10.0)


@pytest.fixture(scope="module")
def runs(robot):
    return (
        synthetic_run(0.9, label="MPC", robot=robot),
        synthetic_run(math.sqrt(0.5), label="LQ", robot=robot),
    )


def _line(ax, label):
    (line,) = [line for line in ax.get_lines() if line.get_label() == label]
    return line


def _assert_line(ax, label, x, y):
    line = _line(ax, label)
    np.testing.assert_array_equal(line.get_xdata(), x)
    np.testing.assert_array_equal(line.get_ydata(), y)
    return line


def _rows(fig):
    """The figure's panels by row (joint): ``[[left, right], ...]`` in column order."""
    rows: dict[int, list] = {}
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        rows.setdefault(spec.rowspan.start, []).append((spec.colspan.start, ax))
    return [[ax for _, ax in sorted(row, key=lambda c: c[0])] for _, row in sorted(rows.items())]


def _legend_texts(fig) -> list[str]:
    return [t.get_text() for legend in fig.legends for t in legend.get_texts()]


@pytest.mark.parametrize(
    ("plot", "column", "unit"),
    [
        (plot_joint_angles, "q", "[rad]"),
        (plot_torques, "tau", "[N m]"),
        (plot_synthetic_controls, "v_cmd", "[rad/s\u00b2]"),
        (plot_errors, "error", "[rad]"),
    ],
)
def test_time_series_draw_each_joint_of_both_runs(runs, plot, column, unit):
    mpc, lq = runs
    fig = plot(mpc, lq)
    rows = _rows(fig)
    assert len(rows) == 2  # one row of panels per joint
    for j, row in enumerate(rows):
        linear = row[:1] if plot is plot_errors else row  # the errors' right panel is |e|
        for ax in linear:
            full = _assert_line(ax, "MPC", mpc.t, getattr(mpc, column)[:, j])
            dotted = _assert_line(ax, "LQ", lq.t, getattr(lq, column)[:, j])
            assert full.get_linestyle() == "-"
            assert dotted.get_linestyle() == ":"
            assert full.get_color() != dotted.get_color()
        assert row[0].get_ylabel().endswith(unit), row[0].get_ylabel()
    assert {"MPC", "LQ"} <= set(_legend_texts(fig))  # one legend names every run
    assert all("[s]" in ax.get_xlabel() for ax in rows[-1])


def test_time_axes_zoom_on_the_action_beside_the_whole_run(runs):
    """The left panel spans the first seconds where the runs move; the right one the run."""
    mpc, lq = runs
    long_mpc = synthetic_run(0.9, label="MPC", duration=10.0, n=1001)
    long_lq = synthetic_run(math.sqrt(0.5), label="LQ", duration=10.0, n=1001)
    rows = _rows(plot_torques(long_mpc, long_lq))
    for zoom, whole in rows:
        lo, hi = zoom.get_xlim()
        assert lo == 0.0 and 1.0 <= hi <= 4.0, (lo, hi)  # both settle by ~2.5 s
        assert whole.get_xlim()[1] >= 10.0
        for label, run in (("MPC", long_mpc), ("LQ", long_lq)):
            late = run.t > hi
            # past the window every torque stays within 2 % of its range of its final value
            tau = run.tau
            span = np.ptp(np.vstack([long_mpc.tau, long_lq.tau]), axis=0)
            assert np.all(np.abs(tau[late] - tau[-1]) <= 0.02 * span + 1e-12), label


def test_error_figure_has_a_log_panel_of_the_magnitude_with_the_band(runs):
    mpc, lq = runs
    fig = plot_errors(mpc, lq, band=0.05)
    for j, (linear, log) in enumerate(_rows(fig)):
        assert linear.get_yscale() == "linear" and log.get_yscale() == "log"
        _assert_line(log, "LQ", lq.t, np.abs(lq.error[:, j]))
        band = _line(log, "settling band 0.05 rad")
        assert set(band.get_ydata()) == {0.05}
        # labelled decades: every major tick a power of ten
        ticks = [t for t in log.get_yticks() if log.get_ylim()[0] <= t <= log.get_ylim()[1]]
        assert ticks and all(math.log10(t) == round(math.log10(t)) for t in ticks)


def test_every_run_is_distinct_in_colour_and_line_style():
    from twolink_pin.visualization.figure_layout import COLORS, LINESTYLES

    runs = [synthetic_run(0.6 + 0.05 * k, label=f"run {k}") for k in range(6)]
    fig = plot_torques(runs[0], runs[1], extra=runs[2:])
    lines = [_line(_rows(fig)[0][0], f"run {k}") for k in range(6)]
    assert len({line.get_color() for line in lines}) == 6
    # each run's dash pattern differs from every other's (full line: no pattern)
    assert len({str(line._unscaled_dash_pattern) for line in lines}) == 6
    assert len(set(COLORS)) == len(COLORS) and len(set(map(str, LINESTYLES))) == len(LINESTYLES)


def test_joint_angles_show_the_reference(runs):
    mpc, lq = runs
    fig = plot_joint_angles(mpc, lq)
    for j, row in enumerate(_rows(fig)):
        for ax in row:
            # Both runs share the reference: drawn once.
            _assert_line(ax, "reference", mpc.t, np.full(mpc.n_samples, QD[j]))


def test_errors_are_reference_minus_angle(runs):
    mpc, lq = runs
    fig = plot_errors(mpc, lq)
    for j, row in enumerate(_rows(fig)):
        np.testing.assert_allclose(_line(row[0], "LQ").get_ydata(), QD[j] - lq.q[:, j], atol=1e-15)


def test_end_effector_path_poses_and_target(runs, robot):
    mpc, lq = runs
    fig = plot_end_effector(mpc, lq, robot=robot)
    full, zoom = fig.axes
    for ax in (full, zoom):
        _assert_line(ax, "MPC", mpc.ee[:, 0], mpc.ee[:, 2])
        _assert_line(ax, "LQ", lq.ee[:, 0], lq.ee[:, 2])
        assert _line(ax, "LQ").get_linestyle() == ":"
        target = _line(ax, "target")
        # Closed form: x = sin q1 + sin(q1 + q2), z = cos q1 + cos(q1 + q2) at q_d.
        np.testing.assert_allclose(target.get_xydata(), [[1.0, 1.0]], atol=KINEMATICS_ATOL)
        assert "[m]" in ax.get_xlabel() and "[m]" in ax.get_ylabel()
    # The arm: base, elbow (sin q1, cos q1), tip.
    for name, q in (("initial pose", Q0), ("final pose", mpc.q[-1])):
        elbow = [math.sin(q[0]), math.cos(q[0])]
        tip = [elbow[0] + math.sin(q[0] + q[1]), elbow[1] + math.cos(q[0] + q[1])]
        np.testing.assert_allclose(
            _line(full, name).get_xydata(), [[0, 0], elbow, tip], atol=KINEMATICS_ATOL
        )
    # The zoomed panel is centred on the target and much smaller than the whole path.
    x0, x1 = zoom.get_xlim()
    z0, z1 = zoom.get_ylim()
    assert (x0 + x1) / 2 == pytest.approx(1.0) and (z0 + z1) / 2 == pytest.approx(1.0)
    assert x1 - x0 < 0.5 * (full.get_xlim()[1] - full.get_xlim()[0])
    # ...and wide enough for LQ's overshoot after it first came near the goal.
    dist = np.linalg.norm(lq.ee[:, [0, 2]] - [1.0, 1.0], axis=1)
    after = dist[np.flatnonzero(dist <= 0.2)[0] :]
    assert (x1 - x0) / 2 >= after.max()


def test_single_run_is_accepted(runs):
    fig = plot_torques(runs[0])
    assert [line.get_label() for line in _rows(fig)[0][0].get_lines()] == ["MPC"]


def test_runs_with_different_joint_counts_are_rejected(runs):
    mpc = runs[0]
    other = type(mpc)(
        t=mpc.t, q=mpc.q[:, :1], v=mpc.v[:, :1], tau=mpc.tau[:, :1],
        v_cmd=mpc.v_cmd[:, :1], q_ref=mpc.q_ref[:, :1], ee=mpc.ee, label="one",
    )  # fmt: skip
    with pytest.raises(ParameterError):
        plot_torques(mpc, other)


def test_save_paper_figures_writes_five_pngs(tmp_path, runs, robot):
    out = tmp_path / "new" / "figures"
    paths = save_paper_figures(*runs, out, robot=robot)
    assert [p.name for p in paths] == list(FIGURE_FILES)
    assert sorted(os.listdir(out)) == sorted(FIGURE_FILES)  # no temporary file left
    for path in paths:
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE)
        assert len(data) > 10_000


def test_save_into_a_file_is_an_output_path_error(tmp_path, runs):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputPathError):
        save_paper_figures(*runs, blocker)
    with pytest.raises(OutputPathError):
        save_paper_figures(*runs, blocker / "sub")


# ------------------------------------------------ labels from the controllers
@pytest.fixture(scope="module")
def api_runs(robot):
    """Runs made from the Python API with no label given: the labels are the controllers'."""
    from twolink_pin.controllers import AnalyticMPC, ComputedTorque, LQRegulator

    from twolink_pin import SimulationOptions, simulate

    options = SimulationOptions(duration=1.0)
    q0, q_ref = [-np.pi / 2, np.pi / 2], [np.pi / 2, -np.pi / 2]
    mpc = ComputedTorque(robot, AnalyticMPC.from_damping(zeta=0.9, w0=3.5))
    lq = ComputedTorque(robot, LQRegulator(1 / 150))
    return (
        simulate(robot, mpc, q_ref, q0, options=options),
        simulate(robot, lq, q_ref, q0, options=options),
    )


MPC_LABEL = "MPC (w0 = 3.5, \u03b6 = 0.9)"
LQ_LABEL = "LQ (R = 1/150)"


def test_api_runs_are_labelled_with_their_tunings(api_runs):
    assert [run.label for run in api_runs] == [MPC_LABEL, LQ_LABEL]


@pytest.mark.parametrize(
    "plot", [plot_joint_angles, plot_torques, plot_synthetic_controls, plot_errors]
)
def test_time_series_legends_and_titles_name_the_tunings(api_runs, plot):
    mpc, lq = api_runs
    fig = plot(mpc, lq)
    title = fig.get_suptitle()
    assert f"{MPC_LABEL} vs {LQ_LABEL}" in title, title
    for j, row in enumerate(_rows(fig)):
        _assert_line(
            row[0], MPC_LABEL, mpc.t,
            mpc.tau[:, j] if plot is plot_torques else _col(plot, mpc, j),
        )  # fmt: skip
    legend = _legend_texts(fig)
    assert MPC_LABEL in legend and LQ_LABEL in legend
    assert not any(text.startswith("trajectory") for text in legend)


def _col(plot, run, j):
    column = {plot_joint_angles: "q", plot_synthetic_controls: "v_cmd", plot_errors: "error"}
    return getattr(run, column[plot])[:, j]


def test_end_effector_figure_names_the_tunings(api_runs, robot):
    fig = plot_end_effector(*api_runs, robot=robot)
    assert f"{MPC_LABEL} vs {LQ_LABEL}" in fig.get_suptitle()
    labels = {line.get_label() for line in fig.axes[0].get_lines()}
    assert {MPC_LABEL, LQ_LABEL} <= labels


def test_an_unlabelled_trajectory_is_numbered(runs):
    mpc, lq = runs
    fig = plot_torques(mpc.with_label(""), lq.with_label(""))
    assert "run 1 vs run 2" in fig.get_suptitle()


def test_png_holds_the_pixels_savefig_writes(runs):
    """The PNG is Agg's image (RGB where every pixel is opaque), dpi and Software as savefig's."""
    import io

    from PIL import Image

    from twolink_pin.visualization.figure_layout import png_bytes

    fig = plot_errors(*runs)
    ours = Image.open(io.BytesIO(png_bytes(fig, 120)))
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    theirs = Image.open(io.BytesIO(buffer.getvalue()))
    assert ours.mode == "RGB" and theirs.mode == "RGBA"
    np.testing.assert_array_equal(np.asarray(ours.convert("RGBA")), np.asarray(theirs))
    assert ours.info["dpi"] == theirs.info["dpi"]
    assert ours.info["Software"] == theirs.info["Software"]
