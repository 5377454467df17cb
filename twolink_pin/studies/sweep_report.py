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
- :func:`render_figures`: the PNGs a sweep's folder gets (``pareto.png`` when a
  family has two runs or more, ``robustness.png`` when a plant axis exists).

Peak torque is ``max_j max_t |tau_j|`` and settling time the slowest joint's
(see :mod:`twolink_pin.studies.sweep_results`); for the paper's rows the same
is taken from the printed extremes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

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
    among those whose ``peak_torque`` stays within it.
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
    """The ``ok`` row that settles first with ``peak_torque <= budget`` (lowest id on ties)."""
    within = [
        r for r in rows
        if r.ok and r["peak_torque"] <= budget and math.isfinite(r["settling_time"])
    ]  # fmt: skip
    return min(within, key=lambda r: (r["settling_time"], r.id)) if within else None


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
def pareto_figure(result: SweepResult, *, paper: bool = False, by: str = "controller"):
    """Peak torque against settling time per family, fronts drawn, paper rows if asked."""
    from ..visualization.sweep_plots import ParetoSeries, plot_pareto

    series = []
    for label in dict.fromkeys(str(r[by]) for r in result.rows):
        rows = [r for r in result.rows if str(r[by]) == label and r.ok]
        if not rows:
            continue
        x = result.column("peak_torque", rows)
        y = result.column("settling_time", rows)
        front_rows = result.pareto(by=by).get(label, ())
        index = {r.id: i for i, r in enumerate(rows)}
        series.append(ParetoSeries(label, x, y, np.array([index[r.id] for r in front_rows])))
    return plot_pareto(
        series, paper_points() if paper else (), budget=ARM_EFFORT_LIMIT,
        title="Peak torque against settling time" + (" (paper's rows marked)" if paper else ""),
    )  # fmt: skip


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
        text = label + "".join(f", {p.rpartition('.')[2]} = {v:g}" for p, v in others)
        series.append(
            RobustnessSeries(
                text, result.column(parameter, rows), result.column("settling_time", rows),
                result.column("overshoot", rows), result.column("steady_state_error", rows),
            )
        )  # fmt: skip
    return plot_robustness(series, parameter=parameter, nominal=nominal_value(scenario, parameter))


def render_figures(result: SweepResult, scenario: Scenario) -> dict[str, bytes]:
    """``{file name: PNG}``: ``pareto.png`` and/or ``robustness.png`` where they apply."""
    from ..visualization.sweep_plots import figure_png

    out = {}
    counts: dict[str, int] = {}
    for r in result.rows:
        counts[r.controller] = counts.get(r.controller, 0) + r.ok
    if any(n >= 2 for n in counts.values()) and any(
        paths.parse(p).controller is not None for p in result.axes
    ):
        out["pareto.png"] = figure_png(pareto_figure(result, paper=is_paper_maneuver(scenario)))
    if plant_axis(result) is not None:
        out["robustness.png"] = figure_png(robustness_figure(result, scenario))
    return out
