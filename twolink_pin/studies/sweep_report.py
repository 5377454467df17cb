"""What a sweep's table says: ``summary.json`` and the two pictures, made from its rows.

- :func:`summarize`: counts per status, timing, and per controller its Pareto
  front of peak torque against settling time and its fastest row under each
  torque budget of :data:`BUDGETS`;
- :func:`pareto_figure`: every family's runs and front
  (:func:`twolink_pin.visualization.sweep_plots.plot_pareto`), with the paper's
  eight rows (:data:`~twolink_pin.studies.paper.TABLE1`,
  :data:`~twolink_pin.studies.paper.TABLE2`, printed numbers) marked when the
  scenario is the paper's maneuver;
- :func:`robustness_figure`: settling time, overshoot and steady-state error
  against the first grid axis that is not a controller's (a plant parameter);
- :func:`render_figures`: the pictures a sweep's folder gets (``pareto.png``
  when a family has two runs or more, ``robustness.png`` when a plant axis
  exists) and its page, ``index.html``
  (:func:`~twolink_pin.studies.report_page.sweep_page`).

Peak torque is ``max_j max_t |tau_j|`` and settling time the slowest joint's
(see :mod:`twolink_pin.studies.sweep_results`); for the paper's rows the same
is taken from the printed extremes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..visualization.figure_layout import format_value
from . import paths
from .paper import Q0, Q_REF, TABLE1, TABLE2, ZETA
from .scenario import Scenario
from .sweep_results import SweepResult, SweepRow

#: Torque budgets [N m] of the summary's "fastest under a budget" entries.
BUDGETS: tuple[float, ...] = (50.0, 100.0, 150.0)
#: The bundled arm's effort limit [N m], drawn as the Pareto plot's budget.
ARM_EFFORT_LIMIT: float = 100.0
#: Most lines in a robustness panel.
MAX_LINES: int = 12


def summarize(result: SweepResult) -> dict:
    """``summary.json``: counts, timing, and per controller its front and best rows.

    ``fastest_under`` gives, for each torque budget, the row that settles first
    among those whose ``peak_torque`` stays within it, and, when the grid has
    plant axes, ``worst_case`` the worst of each metric over the plant values
    (:func:`worst_case`).
    """
    fronts = result.pareto("peak_torque", "settling_time", by="controller")
    per_controller = {}
    for label in dict.fromkeys(r.controller for r in result.rows):
        rows = [r for r in result.rows if r.controller == label and r.ok]
        entry: dict[str, Any] = {"rows": sum(r.controller == label for r in result.rows)}
        entry["front"] = [brief(r) for r in fronts.get(label, ())]
        entry["fastest_under"] = {
            f"{budget:g}": brief(best) if (best := fastest_under(rows, budget)) else None
            for budget in BUDGETS
        }
        if plant_axes(result):
            entry["worst_case"] = worst_case(rows, plant_axes(result))
        per_controller[label] = entry
    run_time = float(result.extra.get("run_time", result.elapsed))
    return {
        "rows": len(result.rows),
        "status": result.status_counts(),
        "computed": result.computed,
        "reused": result.reused,
        "elapsed_s": round(result.elapsed, 3),
        "ms_per_run": round(1e3 * run_time / result.computed, 3) if result.computed else None,
        "grid": result.grid.to_dict(),
        "controllers": per_controller,
    }


def fastest_under(rows: list[SweepRow], budget: float) -> SweepRow | None:
    """The ``ok`` row that settles first with ``peak_torque <= budget`` (lowest id on ties).

    Over plant axes this is the most favourable plant; :func:`worst_case` gives
    the other end.
    """
    within = [
        r for r in rows
        if r.ok and r["peak_torque"] <= budget and math.isfinite(r["settling_time"])
    ]  # fmt: skip
    return min(within, key=lambda r: (r["settling_time"], r.id)) if within else None


def plant_axes(result: SweepResult) -> list[str]:
    """The grid's axes that address no controller (plant, reference, simulation)."""
    return [p for p in result.axes if paths.parse(p).controller is None]


#: Metrics of :func:`worst_case`, each worst at its largest value.
WORST_METRICS: tuple[str, ...] = ("settling_time", "overshoot", "steady_state_error",
                                  "peak_torque")  # fmt: skip


def worst_case(rows: list[SweepRow], axes: list[str]) -> dict:
    """The worst of each metric over the plant values of ``rows`` (one controller).

    ``{"over": {axis: [min, max]}, "never_settles": n, "failed": n, metric:
    {"value": v, "at": {axis: value}, "row": id}}``: the largest value of each of
    :data:`WORST_METRICS` among the ``ok`` rows and the plant values where it
    occurs; a settling time is ``None`` when some plant never settles (then
    ``at`` is the first such plant).
    """
    ok = [r for r in rows if r.ok]
    out: dict[str, Any] = {
        "over": {
            axis: [min(dict(r.values)[axis] for r in rows), max(dict(r.values)[axis] for r in rows)]
            for axis in axes if rows
        },
        "never_settles": sum(1 for r in ok if not math.isfinite(r["settling_time"])),
        "failed": len(rows) - len(ok),
    }  # fmt: skip
    for key in WORST_METRICS:
        values = [(r[key] if math.isfinite(r[key]) else math.inf, -r.id, r) for r in ok
                  if not math.isnan(r[key])]  # fmt: skip
        if not values:
            out[key] = None
            continue
        value, _, row = max(values, key=lambda v: (v[0], v[1]))
        at = {axis: dict(row.values)[axis] for axis in axes}
        out[key] = {"value": value if math.isfinite(value) else None, "at": at, "row": row.id}
    return out


def worst_case_lines(result: SweepResult) -> list[str]:
    """One line per controller: its worst settling time and error over the plant axes."""
    axes = plant_axes(result)
    if not axes:
        return []
    lines = []
    for label in dict.fromkeys(r.controller for r in result.rows):
        rows = [r for r in result.rows if r.controller == label]
        worst = worst_case(rows, axes)
        over = ", ".join(
            f"{axis.rpartition('.')[2]} {format_value(axis, a)}-{format_value(axis, b)}"
            + _unit(axis)
            for axis, (a, b) in worst["over"].items()
        )
        settle = worst["settling_time"]
        if settle is None:
            lines.append(f"  {label}: over {over}: no run finished")
            continue
        at = ", ".join(f"{p.rpartition('.')[2]} = {format_value(p, v)}" for p, v in
                       settle["at"].items())  # fmt: skip
        if settle["value"] is None:
            text = f"never settles for {worst['never_settles']} of {len(rows)} plants (first: {at})"
        else:
            text = f"settles in {settle['value']:.3f} s at worst ({at})"
        error = worst["steady_state_error"]
        if error is not None:
            where = ", ".join(f"{p.rpartition('.')[2]} = {format_value(p, v)}"
                              for p, v in error["at"].items())  # fmt: skip
            text += f"; worst final error {error['value']:.3g} rad ({where})"
        lines.append(f"  {label}: over {over}: {text}")
    return lines


def _unit(axis: str) -> str:
    unit = axis_unit(axis)
    return f" {unit}" if unit else ""


#: Units of the scenario values a plant axis may vary, by the path's last name.
UNITS: dict[str, str] = {
    "payload": "kg", "gravity": "m/s\u00b2", "viscous": "N m s/rad", "coulomb": "N m",
    "q_std": "rad", "v_std": "rad/s", "rate": "Hz", "torque_limit": "N m", "duration": "s",
    "control_rate": "Hz", "settling_band": "rad", "amplitude": "rad", "frequency": "Hz",
    "velocity": "rad/s", "q0": "rad", "target": "rad", "w0": "rad/s", "kp": "1/s\u00b2",
    "kd": "1/s", "ki": "1/s\u00b3", "tau_max": "N m", "horizon": "steps", "dt": "s",
}  # fmt: skip


def axis_unit(path: str) -> str:
    """The unit of the value at ``path`` (``"kg"`` for ``plant.payload``; ``""`` if none)."""
    name = path.rpartition(".")[2].split("[")[0]
    return UNITS.get(name, "")


def axis_label(path: str) -> str:
    """``"payload [kg] (plant.payload)"``: the value's name, its unit and its path."""
    name = path.rpartition(".")[2].replace("_", " ")
    unit = axis_unit(path)
    return f"{name}{f' [{unit}]' if unit else ''} ({path})"


def brief(row: SweepRow) -> dict:
    """A row's grid values and summary metrics (``None`` for never settled)."""
    out: dict[str, Any] = {"row": row.id, **dict(row.values)}
    for key in ("peak_torque", "settling_time", "overshoot", "steady_state_error"):
        value = row[key]
        out[key] = value if value is not None and math.isfinite(value) else None
    return out


# ------------------------------------------------------------------ the paper
def paper_points():
    """The eight rows of Tables 1-2 as printed: ``(peak |tau|, slowest settling time)``."""
    from ..visualization.sweep_plots import MarkedPoint

    def peak(m) -> float:
        return max(max(abs(x) for x in m.tau_min), max(abs(x) for x in m.tau_max))

    points = [
        MarkedPoint(f"w0 = {r.w0:g}", f"paper, Table 1 (MPC, ζ = {ZETA:g})", peak(r.metrics),
                    max(r.metrics.settling_time))
        for r in TABLE1
    ]  # fmt: skip
    points += [
        MarkedPoint(f"R = {r.R_label}", "paper, Table 2 (LQ)", peak(r.metrics),
                    max(r.metrics.settling_time))
        for r in TABLE2
    ]  # fmt: skip
    return points


def is_paper_maneuver(scenario: Scenario) -> bool:
    """The paper's arm, g = 10 m/s^2, the step ``q0 -> q_ref`` of Section 5, nominal plant."""
    robot, plant, ref = scenario.robot, scenario.plant, scenario.reference
    if robot.urdf is not None or robot.name not in (None, "two_link") or robot.gravity != 10.0:
        return False
    if ref.kind != "step":
        return False
    for given, paper in ((ref.q0, Q0), (ref.target, Q_REF)):
        if given is not None and not np.allclose(given, paper, atol=1e-9):
            return False
    return (
        plant.urdf is None and plant.payload == 0.0 and plant.mass_scale == 1.0
        and plant.gravity in (None, 10.0) and not plant.friction.active
        and not plant.noise.active
    )  # fmt: skip


# ------------------------------------------------------------------ figures
def pareto_figure(
    result: SweepResult,
    *,
    paper: bool = False,
    by: str = "controller",
    scenario: Scenario | None = None,
):
    """Settling time against peak torque per family, fronts drawn, paper rows if asked.

    With ``scenario`` (the sweep's base scenario), only the paper's rows whose
    tuning the sweep ran are marked (:func:`paper_rows_run`).
    """
    from ..visualization.sweep_plots import ParetoSeries, plot_pareto

    series = []
    fronts = result.pareto(by=by)
    for label in dict.fromkeys(str(r[by]) for r in result.rows):
        rows = [r for r in result.rows if str(r[by]) == label and r.ok]
        if not rows:
            continue
        x = result.column("peak_torque", rows)
        y = result.column("settling_time", rows)
        front_rows = fronts.get(label, ())
        index = {r.id: i for i, r in enumerate(rows)}
        series.append(ParetoSeries(label, x, y, np.array([index[r.id] for r in front_rows])))
    marks = paper_points() if paper else []
    if paper and scenario is not None:
        marks = paper_rows_run(result, scenario)
    return plot_pareto(
        series, marks, budget=ARM_EFFORT_LIMIT,
        title="Settling time against peak torque" + (" (paper's rows marked)" if marks else ""),
    )  # fmt: skip


def _tuning(row: SweepRow, scenario: Scenario, key: str) -> float | None:
    """The value of ``key`` (``"w0"``, ``"zeta"``, ``"R"``) the row's controller ran with."""
    for path, value in row.values:
        parsed = paths.parse(path)
        if parsed.controller is not None and path.rpartition(".")[2] == key:
            return float(value)
    try:
        value = paths.get(scenario, f"controllers.{row.controller}.{key}")
    except paths.PathError:
        return None
    if value is None:
        from .controller_specs import DEFAULT_R, DEFAULT_W0, DEFAULT_ZETA

        value = {"w0": DEFAULT_W0, "zeta": DEFAULT_ZETA, "R": DEFAULT_R}.get(key)
    if isinstance(value, (tuple, list)):
        return float(value[0]) if len(set(value)) == 1 else None
    return None if value is None else float(value)


def paper_rows_run(result: SweepResult, scenario: Scenario):
    """The paper's rows (:func:`paper_points`) whose tuning some ``ok`` row of the sweep ran:
    an analytic MPC at the row's ``w0`` with ``zeta = 0.9``, an LQ at the row's ``R``."""
    points = paper_points()
    ran = []
    mpc = [r for r in result.rows if r.ok and r.kind == "mpc"]
    lq = [r for r in result.rows if r.ok and r.kind == "lq"]
    for point, row in zip(points[: len(TABLE1)], TABLE1, strict=True):
        if any(math.isclose(_tuning(r, scenario, "w0") or -1, row.w0, rel_tol=1e-9)
               and math.isclose(_tuning(r, scenario, "zeta") or -1, ZETA, rel_tol=1e-9)
               for r in mpc):  # fmt: skip
            ran.append(point)
    for point, row in zip(points[len(TABLE1) :], TABLE2, strict=True):
        if any(math.isclose(_tuning(r, scenario, "R") or -1, row.R, rel_tol=1e-9) for r in lq):
            ran.append(point)
    return ran


def plant_axis(result: SweepResult) -> str | None:
    """The first grid axis that addresses no controller, or ``None``."""
    for path in result.axes:
        if paths.parse(path).controller is None:
            return path
    return None


def nominal_value(scenario: Scenario, path: str) -> float | None:
    """The base scenario's value at a non-controller ``path`` (``None`` if not a number)."""
    try:
        node = paths.get(scenario, path)
    except paths.PathError:
        return None
    return float(node) if isinstance(node, (int, float)) and not isinstance(node, bool) else None


def robustness_figure(result: SweepResult, scenario: Scenario, parameter: str | None = None):
    """Settling time, overshoot and steady-state error against a plant ``parameter``.

    One line per controller and combination of the other axes' values (the
    first :data:`MAX_LINES`).
    """
    from ..visualization.sweep_plots import RobustnessSeries, plot_robustness

    parameter = parameter or plant_axis(result)
    if parameter is None:
        raise ValueError("the grid has no plant axis")
    groups: dict[tuple, list[SweepRow]] = {}
    for r in result.rows:
        others = tuple((p, v) for p, v in r.values if p != parameter)
        groups.setdefault((r.controller, others), []).append(r)
    series = []
    for (label, others), rows in list(groups.items())[:MAX_LINES]:
        rows = sorted(rows, key=lambda r: r[parameter])
        text = label + "".join(
            f", {p.rpartition('.')[2]} = {format_value(p, v)}" for p, v in others
        )
        series.append(
            RobustnessSeries(
                text, result.column(parameter, rows), result.column("settling_time", rows),
                result.column("overshoot", rows), result.column("steady_state_error", rows),
            )
        )  # fmt: skip
    unit = axis_unit(parameter)
    return plot_robustness(
        series, parameter=axis_label(parameter), nominal=nominal_value(scenario, parameter),
        title=f"Robustness to the plant: {parameter.rpartition('.')[2].replace('_', ' ')}"
        + (f" [{unit}]" if unit else ""), unit=unit,
    )  # fmt: skip


def render_figures(result: SweepResult, scenario: Scenario) -> dict[str, bytes]:
    """``{file name: bytes}``: ``pareto.png`` and/or ``robustness.png`` where they apply,
    and ``index.html``, the page that shows them with the summary."""
    from ..visualization.sweep_plots import figure_png

    out = {}
    counts: dict[str, int] = {}
    for r in result.rows:
        counts[r.controller] = counts.get(r.controller, 0) + r.ok
    if any(n >= 2 for n in counts.values()) and any(
        paths.parse(p).controller is not None for p in result.axes
    ):
        out["pareto.png"] = figure_png(
            pareto_figure(result, paper=is_paper_maneuver(scenario), scenario=scenario)
        )
    if plant_axis(result) is not None:
        out["robustness.png"] = figure_png(robustness_figure(result, scenario))
    from .report_page import INDEX, sweep_page

    title = f"sweep of {scenario.name}" if scenario.name else "sweep"
    out[INDEX] = sweep_page(title, scenario.to_dict(), summarize(result), list(out))
    return out
