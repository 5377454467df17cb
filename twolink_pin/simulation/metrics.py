"""Step-response metrics of a trajectory, per joint (the columns of Tables 1-2).

Conventions follow the paper's tables (see shared NOTES):

- ``settling_time`` [s]: the last time at which ``|e_i| = |q_ref,i - q_i|``
  exceeds ``band`` -- an *absolute* band, 0.05 rad by default ("5 %" of one
  radian in Tables 1-2) -- found by linear interpolation between samples;
  ``None`` when the error is still outside the band at the end of the run,
  0 when it never leaves it.
- ``overshoot`` [rad]: how far the joint goes past its reference in the
  direction of the step (``max(0, max_t(-sign(e(0)) e(t)))``); the tables'
  "D (%)" is ``100 * overshoot`` (per cent of one radian).
  ``overshoot_pct_of_step`` is the same as a percentage of ``|e(0)|``.
- ``max_error = max |e|`` and ``rms_error`` [rad]: the tracking errors, the
  measures that matter when the reference moves (a step's are set by ``e(0)``).
- ``iae = int |e| dt`` [rad s], ``ise = int e^2 dt`` [rad^2 s],
  ``effort = int tau^2 dt`` [N^2 m^2 s], ``work = int |tau qd| dt`` [J]
  (trapezoidal rule on the samples).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from .trajectory import Trajectory

Vector = NDArray[np.float64]

# numpy >= 2 names the trapezoidal rule ``trapezoid``; numpy 1.x ``trapz``.
_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # noqa: NPY201

#: Default settling band [rad]: Tables 1-2's "+-5 %" of one radian.
DEFAULT_BAND: float = 0.05


@dataclass(frozen=True)
class StepMetrics:
    """Per-joint metrics of one run (lists have one entry per joint).

    Attributes:
        tau_min, tau_max: extreme applied torques [N m].
        settling_time: see module docstring [s]; ``None`` if not settled.
        overshoot: past the reference in the step's direction [rad].
        overshoot_pct_of_step: overshoot as % of the step; ``None`` for a zero step.
        max_error, rms_error: tracking errors [rad].
        iae, ise, effort, work: integrals, see module docstring.
        peak_torque_fraction: ``max |tau| / limit`` per joint, ``None`` where no
            limit is known (or no limits were given).
        band: settling band used [rad].
    """

    tau_min: list[float]
    tau_max: list[float]
    settling_time: list[float | None]
    overshoot: list[float]
    overshoot_pct_of_step: list[float | None]
    max_error: list[float]
    rms_error: list[float]
    iae: list[float]
    ise: list[float]
    effort: list[float]
    work: list[float]
    peak_torque_fraction: list[float | None]
    band: float

    def as_dict(self) -> dict:
        """A JSON-serializable dict."""
        return asdict(self)


def settling_time(t: Vector, error: Vector, band: float = DEFAULT_BAND) -> float | None:
    """Last time [s] at which ``|error|`` exceeds ``band`` (linear interpolation).

    Returns ``None`` when the last sample is still outside the band and
    ``t[0]`` when no sample is.
    """
    outside = np.nonzero(np.abs(error) > band)[0]
    if outside.size == 0:
        return float(t[0])
    k = int(outside[-1])
    if k == len(t) - 1:
        return None
    a, b = abs(error[k]), abs(error[k + 1])
    frac = (a - band) / (a - b) if a != b else 0.0
    return float(t[k] + frac * (t[k + 1] - t[k]))


def overshoot(error: Vector) -> float:
    """Overshoot [rad] past the reference in the direction of the initial error."""
    direction = np.sign(error[0])
    if direction == 0.0:
        return 0.0
    return float(max(0.0, np.max(-direction * error)))


def step_metrics(
    trajectory: Trajectory,
    band: float = DEFAULT_BAND,
    torque_limits: ArrayLike | None = None,
) -> StepMetrics:
    """Metrics of every joint of ``trajectory``.

    Args:
        trajectory: a simulated run.
        band: settling band [rad] (> 0).
        torque_limits: per-joint limits [N m] for ``peak_torque_fraction``
            (``inf`` or ``None`` entries mean no limit).
    """
    if not (isinstance(band, (int, float)) and math.isfinite(band) and band > 0):
        raise ParameterError("settling_band", band, "a finite number > 0 [rad]")
    t, e, tau, v = trajectory.t, trajectory.error, trajectory.tau, trajectory.v
    nv = trajectory.nv
    if torque_limits is None:
        limits = np.full(nv, np.inf)
    else:
        limits = np.broadcast_to(np.asarray(torque_limits, dtype=float), (nv,))
    peak = np.max(np.abs(tau), axis=0)
    settle = [settling_time(t, e[:, i], band) for i in range(nv)]
    over = [overshoot(e[:, i]) for i in range(nv)]
    step = np.abs(e[0])
    return StepMetrics(
        tau_min=np.min(tau, axis=0).tolist(),
        tau_max=np.max(tau, axis=0).tolist(),
        settling_time=settle,
        overshoot=over,
        overshoot_pct_of_step=[
            100.0 * o / s if s > 0.0 else None for o, s in zip(over, step.tolist())
        ],
        max_error=np.max(np.abs(e), axis=0).tolist(),
        rms_error=np.sqrt(np.mean(e**2, axis=0)).tolist(),
        iae=_trapezoid(np.abs(e), t, axis=0).tolist(),
        ise=_trapezoid(e**2, t, axis=0).tolist(),
        effort=_trapezoid(tau**2, t, axis=0).tolist(),
        work=_trapezoid(np.abs(tau * v), t, axis=0).tolist(),
        peak_torque_fraction=[
            float(p / lim) if np.isfinite(lim) and lim > 0 else None
            for p, lim in zip(peak.tolist(), limits.tolist())
        ],
        band=float(band),
    )


def metrics_table(m: StepMetrics, joint_names: Sequence[str]) -> str:
    """The per-joint metrics as a text table (header, units, one line per joint).

    ``peak/lim`` is ``max |tau| / effort limit`` (``-`` where the URDF gives none).
    """
    width = max(12, max((len(n) for n in joint_names), default=0) + 2)
    lines = [
        f"{'joint':<{width}}{'tau_min':>10}{'tau_max':>10}{'t_settle':>10}{'overshoot':>11}"
        f"{'IAE':>9}{'ISE':>9}{'effort':>10}{'work':>9}{'peak/lim':>10}",
        f"{'':<{width}}{'[N m]':>10}{'[N m]':>10}{'[s]':>10}{'[rad]':>11}"
        f"{'[rad s]':>9}{'[rad2 s]':>9}{'[N2m2s]':>10}{'[J]':>9}{'[-]':>10}",
    ]
    for j, name in enumerate(joint_names):
        ts = m.settling_time[j]
        frac = m.peak_torque_fraction[j]
        lines.append(
            f"{name:<{width}}{m.tau_min[j]:>10.3f}{m.tau_max[j]:>10.3f}"
            f"{('never' if ts is None else f'{ts:.3f}'):>10}{m.overshoot[j]:>11.4f}"
            f"{m.iae[j]:>9.3f}{m.ise[j]:>9.3f}{m.effort[j]:>10.1f}{m.work[j]:>9.2f}"
            f"{('-' if frac is None else f'{frac:.3f}'):>10}"
        )
    return "\n".join(lines)
