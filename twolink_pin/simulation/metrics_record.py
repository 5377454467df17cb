"""The per-joint metrics of one run, as :func:`~.metrics.step_metrics` returns them.

A record of its own so that the single-run metrics (:mod:`.metrics`) and the
batch metrics (:mod:`.batch_metrics`, whose rows are these) share it without
importing each other: the definitions live once, in :mod:`.batch_metrics`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

#: Default settling band [rad]: Tables 1-2's "+-5 %" of one radian.
DEFAULT_BAND: float = 0.05


@dataclass(frozen=True)
class StepMetrics:
    """Per-joint metrics of one run (lists have one entry per joint).

    Attributes:
        tau_min, tau_max: extreme applied torques [N m].
        settling_time: see :mod:`.metrics` [s]; ``None`` if not settled.
        overshoot: past the reference in the step's direction [rad].
        overshoot_pct_of_step: overshoot as % of the step; ``None`` for a zero step.
        max_error, rms_error: tracking errors [rad].
        iae, ise, effort, work: integrals, see :mod:`.metrics`.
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
