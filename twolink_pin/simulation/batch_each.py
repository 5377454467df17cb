"""The plain path of :func:`~twolink_pin.simulation.batch.simulate_batch`: one run per variant.

With the fast paths off (:func:`twolink_pin.fast_paths.disabled`,
``TWOLINK_PIN_FAST_PATHS=0``) a batch is a loop of
:func:`~twolink_pin.simulation.simulator.simulate`, one variant at a time:
computed torque (Guechi et al., Eq. 8) on the controller's model around
``v = a_d + k1 e + k2 de`` (Eq. 11) with the variant's gains, its target or the
shared reference, its limits and viscous friction. The result has the form of
the lock-step engine's (:class:`~.batch_result.BatchResult`) and equals it to
the integrator's tolerance (a variant takes the steps it takes alone in both).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from twolink_pin.controllers import ComputedTorque, ConstantReference, Reference
from twolink_pin.controllers.outer_loop import LinearOuterLoop

from ..exceptions import SimulationDiverged
from ..models.robot_model import RobotModel
from .batch_metrics import BatchMetrics, batch_step_metrics
from .batch_result import STATUS_DIVERGED, STATUS_OK, BatchResult, SampleLaw
from .integrator import IntegrationCounters
from .plant import Friction, Plant
from .simulator import SimulationOptions, simulate

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


class _BatchGains(LinearOuterLoop):
    """``v = a_d + k1 e + k2 de`` with a batch's gains as given (finite; not range-checked:
    a batch accepts negative gains, which make unstable loops)."""

    def __init__(self, k1: Vector, k2: Vector) -> None:
        self.k1, self.k2 = np.array(k1, dtype=float), np.array(k2, dtype=float)
        self._gains = {}


def simulate_each(
    robot: RobotModel, model: RobotModel, cols: dict[str, Matrix], reference: Reference | None,
    t_out: Vector, options: SimulationOptions, band: float, metric_limits: Matrix | None,
    keep: bool, labels: Sequence[str],
) -> BatchResult:  # fmt: skip
    """The variants of ``cols`` (per-variant columns ``(n, B)``, as the engine takes them)
    simulated one at a time; diverged variants are flagged, as by the engine."""
    B, N, nq, nv = cols["k1"].shape[1], len(t_out), robot.nq, robot.nv
    status, reasons = [STATUS_OK] * B, [""] * B
    diverged_at = np.full(B, np.nan)
    work = np.zeros((3, B), dtype=np.int64)
    arrays = {name: np.full((B, N, n), np.nan) for name, n in (("q", nq), ("v", nv), ("tau", nv))}
    ee = np.full((B, N, 3), np.nan) if keep and options.record_ee else None
    errors = np.full((B, N, nv), np.nan)
    q_ref = np.empty((B, N, nq))
    for i in range(B):
        target = (
            reference if reference is not None else ConstantReference(cols["q_ref"][:, i], nv=nv)
        )
        viscous = cols.get("viscous")
        plant = Plant(robot) if viscous is None else Plant(robot, Friction(viscous[:, i]))
        limits = cols.get("torque_limits")
        single = SimulationOptions(
            duration=options.duration, output_dt=options.output_dt,
            torque_limits=None if limits is None else limits[:, i],
            integrator=options.integrator, record_ee=ee is not None,
        )  # fmt: skip
        controller = ComputedTorque(model, _BatchGains(cols["k1"][:, i], cols["k2"][:, i]))
        counters = IntegrationCounters()
        q_ref[i] = target.sample_batch(t_out)[0]
        try:
            run = simulate(
                plant, controller, target, cols["q0"][:, i], cols["v0"][:, i], single,
                counters=counters,
            )  # fmt: skip
        except SimulationDiverged as error:
            status[i], reasons[i], diverged_at[i] = STATUS_DIVERGED, error.reason, error.time
        else:
            for name, arr in arrays.items():
                arr[i] = getattr(run, name)
            errors[i] = run.error
            if ee is not None:
                ee[i] = run.ee
        work[:, i] = counters.steps, counters.rejected, counters.evaluations
    metrics = batch_step_metrics(t_out, errors, arrays["tau"], arrays["v"], band, metric_limits)
    ok = np.array([s == STATUS_OK for s in status])
    for name in BatchMetrics.names():
        getattr(metrics, name)[~ok] = np.nan
    law = None
    if keep:
        law = SampleLaw(
            plant=robot, model=model, k1=cols["k1"].T, k2=cols["k2"].T,
            v_ref=None if reference is None else reference.sample_batch(t_out)[1],
            a_ref=None if reference is None else reference.sample_batch(t_out)[2],
        )  # fmt: skip
    return BatchResult(
        t=t_out, status=tuple(status), reason=tuple(reasons), diverged_at=diverged_at,
        metrics=metrics, q=arrays["q"] if keep else None, v=arrays["v"] if keep else None,
        tau=arrays["tau"] if keep else None, q_ref=q_ref if keep else None, ee=ee,
        steps=work[0], rejected=work[1], evaluations=work[2], joint_names=robot.joint_names,
        labels=tuple(labels) if labels else ("",) * B, law=law,
        final_error=np.where(ok[:, None], errors[:, -1], np.nan),
    )  # fmt: skip
