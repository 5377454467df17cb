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

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .batch_metrics import batch_overshoot, batch_settling_time, batch_step_metrics
from .metrics_record import DEFAULT_BAND, StepMetrics
from .trajectory import Trajectory

Vector = NDArray[np.float64]


def settling_time(t: Vector, error: Vector, band: float = DEFAULT_BAND) -> float | None:
    """Last time [s] at which ``|error|`` exceeds ``band`` (linear interpolation).

    Returns ``None`` when the last sample is still outside the band and
    ``t[0]`` when no sample is. The one-run, one-joint case of
    :func:`~.batch_metrics.batch_settling_time`.
    """
    t = np.asarray(t, dtype=float)
    value = float(batch_settling_time(t, np.asarray(error, dtype=float)[None, :, None], band)[0, 0])
    return None if np.isnan(value) else value


def overshoot(error: Vector) -> float:
    """Overshoot [rad] past the reference in the direction of the initial error.

    The one-run, one-joint case of :func:`~.batch_metrics.batch_overshoot`.
    """
    return float(batch_overshoot(np.asarray(error, dtype=float)[None, :, None])[0, 0])


def step_metrics(
    trajectory: Trajectory,
    band: float = DEFAULT_BAND,
    torque_limits: ArrayLike | None = None,
) -> StepMetrics:
    """Metrics of every joint of ``trajectory``: the one-row case of
    :func:`~.batch_metrics.batch_step_metrics` (the same definitions and numbers).

    Args:
        trajectory: a simulated run.
        band: settling band [rad] (> 0).
        torque_limits: per-joint limits [N m] for ``peak_torque_fraction``
            (``inf`` or ``None`` entries mean no limit).

    Raises:
        ParameterError: ``band`` is not a finite number > 0.
    """
    rows = (trajectory.error[None], trajectory.tau[None], trajectory.v[None])
    return batch_step_metrics(trajectory.t, *rows, band, torque_limits).row(0)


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


__all__ = [
    "DEFAULT_BAND",
    "StepMetrics",
    "metrics_table",
    "overshoot",
    "settling_time",
    "step_metrics",
]
