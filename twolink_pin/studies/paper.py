"""The paper's scenario and its published numbers (Guechi et al., Tables 1-2, Section 5).

Scenario (Section 5): point masses ``M1 = M2 = 1 kg``, lengths ``L1 = L2 = 1 m``,
``q(0) = (-pi/2, pi/2)`` (tip at (-1, 1)), ``q_d = (pi/2, -pi/2)`` (tip at
(1, 1)), zero initial velocity. Gravity is 10 m/s^2: the tables' torques at
``t = 0`` (e.g. ``tau1 = 2 pi + 20 = 26.28 N m`` for ``w0 = 1``) need it.

Table 1: analytic MPC tuned with ``zeta = 0.9`` for ``w0 = 1, 2, 3.5, 4 rad/s``.
Table 2: LQ with ``Q = diag(1, 0)`` for ``R = 1, 1/100, 1/150, 1/200``.
Settling times use the absolute 0.05 rad band; overshoots ``D`` are printed as
100 x the overshoot in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from twolink_pin.controllers import AnalyticMPC, LQRegulator

from ..exceptions import SimulationDiverged
from ..models.assets import PAPER_GRAVITY, load_two_link
from ..models.robot_model import RobotModel
from ..simulation.metrics import DEFAULT_BAND, StepMetrics
from ..simulation.trajectory import Trajectory
from .comparison import Comparison, Run
from .controller_specs import CMPCSpec, ControllerSpec, LQSpec, MPCSpec
from .runner import run_scenario
from .scenario import ReferenceSection, RobotSection, Scenario, SimulationSection
from .specs_robust import PIDSpec

#: Initial configuration [rad] (Section 5).
Q0: np.ndarray = np.array([-np.pi / 2, np.pi / 2])
#: Desired configuration [rad] (Section 5).
Q_REF: np.ndarray = np.array([np.pi / 2, -np.pi / 2])
#: Damping used for Table 1 (Section 3.2).
ZETA: float = 0.9
#: Simulated time [s]: long enough for the slowest row (LQ, R = 1: 6.2 s).
DURATION: float = 10.0
#: The tuning chosen in Section 5 for the comparison (max |tau1| ~ 97 N m).
SECTION5_W0: float = 3.5
SECTION5_R: float = 1.0 / 150.0


@dataclass(frozen=True)
class PaperMetrics:
    """One row of Table 1 or 2 as printed (torques [N m], times [s], overshoot [rad]).

    ``overshoot`` is the printed ``D (%)`` divided by 100 (per cent of one radian).
    """

    tau_min: tuple[float, float]
    tau_max: tuple[float, float]
    settling_time: tuple[float, float]
    overshoot: tuple[float, float]

    def as_dict(self) -> dict:
        return {
            "tau_min": list(self.tau_min),
            "tau_max": list(self.tau_max),
            "settling_time": list(self.settling_time),
            "overshoot": list(self.overshoot),
        }


@dataclass(frozen=True)
class Table1Row:
    """Table 1: analytic MPC with ``zeta = 0.9``."""

    w0: float
    h: float
    rho: float
    metrics: PaperMetrics


@dataclass(frozen=True)
class Table2Row:
    """Table 2: LQ regulator with ``Q = diag(1, 0)``."""

    R: float
    R_label: str
    metrics: PaperMetrics


def _row(tmin1, tmax1, tmin2, tmax2, ts1, ts2, d1, d2) -> PaperMetrics:
    return PaperMetrics((tmin1, tmin2), (tmax1, tmax2), (ts1, ts2), (d1 / 100.0, d2 / 100.0))


#: Table 1 as printed.
TABLE1: tuple[Table1Row, ...] = (
    Table1Row(1.0, 0.6864, 0.3822, _row(-20.21, 26.28, -0.78, 1.43, 4.86, 4.86, 0.5, 0.5)),
    Table1Row(2.0, 0.3432, 0.0955, _row(-22.20, 45.14, -3.13, 5.64, 2.42, 2.42, 0.5, 0.5)),
    Table1Row(3.5, 0.1961, 0.0312, _row(-33.33, 96.97, -9.57, 17.54, 1.4, 1.4, 0.5, 0.5)),
    Table1Row(4.0, 0.1716, 0.0239, _row(-39.46, 120.49, -12.56, 22.92, 1.22, 1.22, 0.5, 0.5)),
)

#: Table 2 as printed.
TABLE2: tuple[Table2Row, ...] = (
    Table2Row(1.0, "1", _row(-21.15, 26.28, -1.21, 1.76, 6.19, 6.19, 13.56, 13.56)),
    Table2Row(1 / 100, "1/100", _row(-39.46, 82.83, -12.21, 17.80, 1.96, 1.96, 13.56, 13.56)),
    Table2Row(1 / 150, "1/150", _row(-44.88, 96.95, -14.75, 21.48, 1.78, 1.78, 13.56, 13.56)),
    Table2Row(1 / 200, "1/200", _row(-49.19, 108.85, -17.09, 25.03, 1.64, 1.64, 13.56, 13.56)),
)

#: Gains quoted in Section 5 (k1, k2).
SECTION5_MPC_GAINS: tuple[float, float] = (12.25, 6.30)
SECTION5_LQ_GAINS: tuple[float, float] = (12.24, 4.94)


@dataclass(frozen=True)
class RowResult:
    """Our simulation of one table row beside the paper's numbers.

    Attributes:
        parameters: the row's tuning (``w0, h, rho`` or ``R``) and gains ``k1, k2``.
        metrics: our metrics.
        paper: the printed metrics.
        trajectory: the simulated run.
    """

    parameters: dict
    metrics: StepMetrics
    paper: PaperMetrics
    trajectory: Trajectory = field(repr=False)
    paper_parameters: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """The JSON form of ``twolink-pin reproduce --format json``."""
        m = self.metrics
        return {
            **self.parameters,
            "tau_min": m.tau_min,
            "tau_max": m.tau_max,
            "settling_time": m.settling_time,
            "overshoot": m.overshoot,
            "paper": {**self.paper_parameters, **self.paper.as_dict()},
        }


def paper_robot() -> RobotModel:
    """The bundled arm with the tables' gravity (10 m/s^2)."""
    return load_two_link(gravity=PAPER_GRAVITY)


def mpc_outer_loop(w0: float, zeta: float = ZETA) -> AnalyticMPC:
    """Table 1's controller for natural frequency ``w0`` [rad/s]."""
    return AnalyticMPC.from_damping(zeta=zeta, w0=w0)


def lq_outer_loop(R: float) -> LQRegulator:
    """Table 2's controller for control weight ``R``."""
    return LQRegulator(R)


#: The constrained receding-horizon MPC shown beside the paper's two laws in
#: ``reproduce``: what a real MPC does with the same 100 N m. Tuning measured on
#: this maneuver (30 steps of 10 ms, LQ terminal cost, light velocity weights).
SECTION5_CMPC = CMPCSpec(
    label="CMPC (N = 30, |tau| <= 100)",
    horizon=30,
    dt=0.01,
    q_weight=1.0,
    v_weight=(0.006, 0.01),
    a_weight=1e-6,
    terminal="lq",
    tau_max=100.0,
)
#: The PID that the paper compares with (David and Robles [24]), tuned to the same
#: torque budget: the poles of ``(s + w0)(s^2 + 2 zeta w0 s + w0^2)`` with ``zeta = 0.9``
#: and ``w0 = 3.5 / sqrt(1 + 2 zeta)`` [rad/s], so that its proportional gain
#: ``kp = w0^2 (1 + 2 zeta) = 12.25`` [1/s^2] is the MPC's ``k1`` and its torque at
#: ``t = 0`` the MPC's 96.97 N m; ``kd = w0 (2 zeta + 1) = 5.86`` [1/s], ``ki = w0^3 =
#: 9.15`` [1/s^3]. It integrates only within the 0.05-rad settling band (the integral
#: of the 3-rad step would otherwise overshoot by 0.5 rad). Measured on the maneuver:
#: settled after 1.185 / 1.184 s with 0.027 rad overshoot, peak 96.97 N m.
SECTION5_PID_W0: float = SECTION5_W0 / math.sqrt(1.0 + 2.0 * ZETA)
SECTION5_PID = PIDSpec(label="PID", w0=SECTION5_PID_W0, zeta=ZETA, integral_band=DEFAULT_BAND)
#: Section 5's comparison: MPC (w0 = 3.5) against LQ (R = 1/150), the constrained MPC
#: and the PID.
SECTION5_CONTROLLERS: tuple[ControllerSpec, ...] = (
    MPCSpec(label="MPC", w0=SECTION5_W0, zeta=ZETA),
    LQSpec(label="LQ", R=SECTION5_R),
    SECTION5_CMPC,
    SECTION5_PID,
)
#: Torque budget of the constrained MPC and of the minimum-time bound [N m].
SECTION5_TAU_MAX: float = 100.0


def paper_scenario(controllers: tuple[ControllerSpec, ...] = SECTION5_CONTROLLERS) -> Scenario:
    """Section 5 as a scenario (``examples/scenarios/paper.toml`` loads to the same one)."""
    return Scenario(
        robot=RobotSection(name="two_link", gravity=PAPER_GRAVITY),
        reference=ReferenceSection(
            kind="step", q0=tuple(Q0.tolist()), target=tuple(Q_REF.tolist())
        ),
        simulation=SimulationSection(duration=DURATION, settling_band=DEFAULT_BAND),
        controllers=tuple(controllers),
    )


def table1_specs() -> tuple[MPCSpec, ...]:
    """One analytic MPC per row of Table 1 (``zeta = 0.9``)."""
    return tuple(MPCSpec(label=f"MPC w0={row.w0:g}", w0=row.w0, zeta=ZETA) for row in TABLE1)


def table2_specs() -> tuple[LQSpec, ...]:
    """One LQ regulator per row of Table 2 (``Q = diag(1, 0)``)."""
    return tuple(LQSpec(label=f"LQ R={row.R_label}", R=row.R) for row in TABLE2)


def _row_result(
    run: Run, paper: PaperMetrics, parameters: dict, paper_parameters: dict
) -> RowResult:
    if not run.ok:  # pragma: no cover - the paper's rows are stable
        raise SimulationDiverged(float("nan"), f"{run.label}: {run.reason}")
    k1, k2 = run.report.get("k1"), run.report.get("k2")
    return RowResult(
        {**parameters, "k1": float(np.mean(k1)), "k2": float(np.mean(k2))},
        run.metrics,
        paper,
        run.trajectory,
        paper_parameters,
    )


def reproduce_table1() -> list[RowResult]:
    """Simulate every row of Table 1 (one scenario of its four analytic MPCs)."""
    comparison = run_scenario(paper_scenario(table1_specs()))
    rows = []
    for row, run in zip(TABLE1, comparison.runs, strict=True):
        outer = run.spec.outer_loop()
        params = {"w0": row.w0, "h": float(outer.h), "rho": float(outer.rho)}
        rows.append(_row_result(run, row.metrics, params, {"h": row.h, "rho": row.rho}))
    return rows


def reproduce_table2() -> list[RowResult]:
    """Simulate every row of Table 2 (one scenario of its four LQ regulators)."""
    comparison = run_scenario(paper_scenario(table2_specs()))
    return [
        _row_result(run, row.metrics, {"R": row.R, "R_label": row.R_label}, {})
        for row, run in zip(TABLE2, comparison.runs, strict=True)
    ]


def reproduce_tables() -> tuple[list[RowResult], list[RowResult]]:
    """Tables 1 and 2, each simulated once through the common runner."""
    return reproduce_table1(), reproduce_table2()


def section5_comparison() -> Comparison:
    """Section 5 (Figures 3-7): MPC ``w0 = 3.5``, LQ ``R = 1/150``, the constrained MPC
    and the PID."""
    return run_scenario(paper_scenario())
