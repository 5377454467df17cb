"""Step-response metrics of many runs at once: the one implementation of the metrics.

The definitions of :mod:`twolink_pin.simulation.metrics` -- settling time
as the last exit from the absolute band with linear interpolation (Tables 1-2's
``t_r +-5 %``), overshoot in the step's direction, extreme torques, IAE, ISE,
effort and work by the trapezoidal rule -- computed over arrays of shape
``(B, N, nv)`` (``B`` runs sharing the sample times ``t``) instead of one run.
Row ``i`` of a :class:`BatchMetrics` is ``step_metrics`` of run ``i``, which
is this computation on one row.

Missing values are NaN in the arrays (a settling time that never came, an
overshoot percentage of a zero step, a torque fraction without a limit, and
every metric of a run that diverged); :meth:`BatchMetrics.row` turns them back
into the ``None`` of :class:`~.metrics.StepMetrics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from .metrics_record import DEFAULT_BAND, StepMetrics

Array = NDArray[np.float64]

#: Metrics whose NaN means ``None`` in :class:`StepMetrics` (not "diverged").
OPTIONAL_METRICS: frozenset[str] = frozenset(
    {"settling_time", "overshoot_pct_of_step", "peak_torque_fraction"}
)


@dataclass(frozen=True, eq=False)
class BatchMetrics:
    """Per-run, per-joint metrics: every field has shape ``(B, nv)``.

    The fields are those of :class:`~.metrics.StepMetrics` (same names, units
    and definitions), NaN where that class has ``None``.
    """

    tau_min: Array
    tau_max: Array
    settling_time: Array
    overshoot: Array
    overshoot_pct_of_step: Array
    max_error: Array
    rms_error: Array
    iae: Array
    ise: Array
    effort: Array
    work: Array
    peak_torque_fraction: Array
    band: float

    @staticmethod
    def names() -> tuple[str, ...]:
        """The per-joint metric names, in :class:`StepMetrics` order."""
        return _METRIC_NAMES

    def __len__(self) -> int:
        return self.tau_min.shape[0]

    def row(self, i: int) -> StepMetrics:
        """The metrics of run ``i`` as a :class:`StepMetrics` (NaN -> ``None``)."""
        values = {}
        for name in self.names():
            row = getattr(self, name)[i].tolist()
            if name in OPTIONAL_METRICS:
                row = [None if math.isnan(x) else x for x in row]
            values[name] = row
        return StepMetrics(**values, band=self.band)

    def take(self, rows: ArrayLike) -> BatchMetrics:
        """The metrics of some runs (an index array or a boolean mask)."""
        return BatchMetrics(
            **{name: getattr(self, name)[rows] for name in self.names()}, band=self.band
        )

    @staticmethod
    def concatenate(parts: list[BatchMetrics]) -> BatchMetrics:
        """The runs of several batches, in order (all with the same band)."""
        band = parts[0].band
        if any(p.band != band for p in parts):
            raise ParameterError("band", [p.band for p in parts], "the same band in every part")
        return BatchMetrics(
            **{n: np.concatenate([getattr(p, n) for p in parts]) for n in BatchMetrics.names()},
            band=band,
        )

    @staticmethod
    def empty(rows: int, nv: int, band: float) -> BatchMetrics:
        """All-NaN metrics (filled in by parts)."""
        return BatchMetrics(
            **{n: np.full((rows, nv), np.nan) for n in BatchMetrics.names()}, band=band
        )


#: The per-joint fields of :class:`BatchMetrics` (all but the band), read once.
_METRIC_NAMES: tuple[str, ...] = tuple(f.name for f in fields(BatchMetrics) if f.name != "band")


def batch_settling_time(t: Array, error: Array, band: float = DEFAULT_BAND) -> Array:
    """Last time [s] at which ``|error|`` exceeds ``band``, shape ``(B, nv)``.

    ``error`` has shape ``(B, N, nv)``. NaN when the last sample is still outside
    the band, ``t[0]`` when no sample is (see :func:`~.metrics.settling_time`).
    """
    return _settling_time(np.asarray(t, dtype=float), np.abs(_joint_major(error)), band)


def batch_overshoot(error: Array) -> Array:
    """Overshoot [rad] past the reference in the direction of the initial error, ``(B, nv)``."""
    return _overshoot(_joint_major(error))


def batch_step_metrics(
    t: Array,
    error: Array,
    tau: Array,
    v: Array,
    band: float = DEFAULT_BAND,
    torque_limits: ArrayLike | None = None,
) -> BatchMetrics:
    """Metrics of ``B`` runs sampled at the same times.

    The samples are first copied joint-major, ``(B, nv, N)``, so that every
    reduction over time runs along contiguous memory: on ``(N, nv)`` row-major
    rows a reduction over the samples strides through memory and costs about
    20 times as much (190 against 10 us for 5001 samples of two joints).

    Args:
        t: sample times [s], shape ``(N,)``.
        error: tangent-space errors ``q_ref (-) q`` [rad], shape ``(B, N, nv)``.
        tau: applied torques [N m], shape ``(B, N, nv)``.
        v: joint velocities [rad/s], shape ``(B, N, nv)``.
        band: settling band [rad] (> 0).
        torque_limits: limits [N m] for ``peak_torque_fraction``: scalar,
            ``(nv,)`` or ``(B, nv)``; ``inf`` or ``None`` for no limit.
    """
    if not (isinstance(band, (int, float)) and math.isfinite(band) and band > 0):
        raise ParameterError("settling_band", band, "a finite number > 0 [rad]")
    t = np.asarray(t, dtype=float)
    B, n, nv = error.shape
    if torque_limits is None:
        limits = np.full((B, nv), np.inf)
    else:
        limits = np.broadcast_to(np.asarray(torque_limits, dtype=float), (B, nv))
    e, tau = _joint_major(error), _joint_major(tau)
    # The four integrands |e|, e^2, tau^2 and |tau qd| in one array, so that the
    # trapezoidal rule is four numpy calls for all of them (the same numbers as one
    # call each: the same operations on every element, each row reduced alone).
    integrands = np.empty((4, B, nv, n))
    abs_e, e2, tau2, power = integrands
    np.abs(e, abs_e)
    np.multiply(e, e, e2)  # e**2
    np.multiply(tau, tau, tau2)  # tau**2
    np.multiply(tau, _joint_major(v), power)
    np.abs(power, power)
    over = _overshoot(e)
    step = abs_e[:, :, 0]
    tau_min, tau_max = np.min(tau, axis=2), np.max(tau, axis=2)
    peak = np.maximum(tau_max, -tau_min)  # max |tau|, exactly
    iae, ise, effort, work = _trapezoid_last(integrands, np.diff(t))
    with np.errstate(invalid="ignore", divide="ignore"):
        pct = np.where(step > 0.0, 100.0 * over / step, np.nan)
        fraction = np.where(np.isfinite(limits) & (limits > 0), peak / limits, np.nan)
    return BatchMetrics(
        tau_min=tau_min,
        tau_max=tau_max,
        settling_time=_settling_time(t, abs_e, band),
        overshoot=over,
        overshoot_pct_of_step=pct,
        max_error=np.max(abs_e, axis=2),
        rms_error=np.sqrt(np.mean(e2, axis=2)),
        iae=iae,
        ise=ise,
        effort=effort,
        work=work,
        peak_torque_fraction=fraction,
        band=float(band),
    )


def _joint_major(samples: Array) -> Array:
    """``(B, N, nv)`` samples as a contiguous ``(B, nv, N)`` array (time along the last axis)."""
    return np.ascontiguousarray(np.swapaxes(np.asarray(samples, dtype=float), 1, 2))


def _trapezoid_last(y: Array, dt: Array) -> Array:
    """Trapezoidal rule over the last axis with steps ``dt = diff(t)`` (numpy's ``trapezoid``):
    ``sum(dt * (y[1:] + y[:-1]) / 2)``, in that order."""
    if y.shape[-1] < 2:
        return np.zeros(y.shape[:-1])
    terms = np.add(y[..., 1:], y[..., :-1])
    np.multiply(dt, terms, terms)
    np.divide(terms, 2.0, terms)
    return np.add.reduce(terms, axis=-1)


def _overshoot(e: Array) -> Array:
    """:func:`batch_overshoot` on joint-major errors ``(B, nv, N)``.

    ``max(-sign(e_0) e)`` is ``-min(e)`` for a positive first error and ``max(e)`` for a
    negative one (negation is exact), so no product over the samples is needed.
    """
    direction = np.sign(e[:, :, 0])
    past = np.where(direction > 0.0, -np.min(e, axis=2), np.max(e, axis=2))
    return np.where(direction == 0.0, 0.0, np.maximum(0.0, past))


def _settling_time(t: Array, mag: Array, band: float) -> Array:
    """:func:`batch_settling_time` on joint-major magnitudes ``|e|``, ``(B, nv, N)``."""
    outside = mag > band
    n = len(t)
    B, nv = mag.shape[:2]
    last = n - 1 - np.argmax(outside[:, :, ::-1], axis=2)  # (B, nv)
    # No sample outside: argmax found none and ``last`` is the last sample, inside.
    rows = np.arange(B * nv)
    flat_mag, flat_last = mag.reshape(B * nv, n), last.reshape(-1)
    never = ~outside.reshape(B * nv, n)[rows, flat_last].reshape(B, nv)
    k = np.minimum(last, n - 2) if n > 1 else last
    k1 = np.minimum(k + 1, n - 1)
    a = flat_mag[rows, k.reshape(-1)].reshape(B, nv)
    b = flat_mag[rows, k1.reshape(-1)].reshape(B, nv)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(a != b, (a - band) / (a - b), 0.0)
    tk = t[k]
    tk1 = t[k1]
    out = tk + frac * (tk1 - tk)
    out = np.where(last == n - 1, np.nan, out)
    return np.where(never, float(t[0]), out)
