"""The result of :func:`~twolink_pin.simulation.batch.simulate_batch`: one row per variant.

The sampled arrays have a leading batch axis and otherwise the shapes of a
:class:`~twolink_pin.simulation.trajectory.Trajectory` (``(B, N, nq or nv)``).
The configurations, velocities and applied torques are stored; the tracking
error ``q_ref (-) q`` and the synthetic control ``v = a_d + k1 e + k2 de``
(Eq. 11, :func:`~twolink_pin.controllers.outer_loop.linear_law`) follow from
them and the gains, and are computed when first asked
for (the full arrays) or per row (:meth:`BatchResult.trajectory`), with the
formulas the engine and ``simulate`` use.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from twolink_pin.controllers.outer_loop import linear_law

from ..exceptions import ParameterError
from ..models.robot_model import RobotModel
from .batch_metrics import BatchMetrics
from .metrics import StepMetrics
from .trajectory import Trajectory

Array = NDArray[np.float64]

#: Status of a variant that ran to the end.
STATUS_OK = "ok"
#: Status of a variant whose closed loop diverged (see ``BatchResult.reason``).
STATUS_DIVERGED = "diverged"


@dataclass(frozen=True, eq=False)
class SampleLaw:
    """What the derived sample arrays need: the models and the outer loop's terms.

    Attributes:
        plant: the simulated robot (its ``difference`` gives the tracking error).
        model: the controller's model (its ``difference`` gives the law's error).
        k1, k2: gains per variant [1/s^2, 1/s], shape ``(B, nv)``.
        v_ref, a_ref: the shared reference's velocity and acceleration at the
            samples ``(N, nv)``, or ``None`` for constant targets (both zero).
    """

    plant: RobotModel
    model: RobotModel
    k1: Array
    k2: Array
    v_ref: Array | None = None
    a_ref: Array | None = None

    def error(self, robot: RobotModel, q: Array, q_ref: Array) -> Array:
        """``q_ref (-) q`` over the last axis, any leading shape."""
        if robot.is_euclidean:
            return q_ref - q
        flat = robot.difference_batch(q.reshape(-1, q.shape[-1]), q_ref.reshape(-1, q.shape[-1]))
        return flat.reshape(*q.shape[:-1], robot.nv)

    def v_cmd(self, q: Array, v: Array, q_ref: Array, rows: slice | int) -> Array:
        """The synthetic control at the samples (``rows`` selects the gains)."""
        k1, k2 = self.k1[rows], self.k2[rows]
        if np.ndim(k1) == 2:  # a block of variants: broadcast over the samples
            k1, k2 = k1[:, None, :], k2[:, None, :]
        e = self.error(self.model, q, q_ref)
        if self.v_ref is None:
            return linear_law(k1, k2, e, qd=v)
        return linear_law(k1, k2, e, self.v_ref - v, self.a_ref)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The runs of a batch: row ``i`` is variant ``i``.

    Attributes:
        t: sample times [s], shape ``(N,)``.
        status: ``"ok"`` or ``"diverged"`` per variant.
        reason: why a variant diverged (``""`` for ``"ok"``).
        diverged_at: time of divergence [s], NaN for ``"ok"``.
        metrics: per-variant, per-joint metrics (NaN rows where diverged).
        q, v, tau: configurations [rad], velocities [rad/s] and applied torques
            [N m] at the samples, ``(B, N, nq or nv)``, NaN for diverged
            variants; ``None`` when ``samples=False``.
        q_ref: the reference at the samples ``(B, N, nq)`` (a broadcast view).
        ee: end-effector positions ``(B, N, 3)`` [m], or ``None``.
        steps, rejected, evaluations: integrator work per variant.
        joint_names: names of the joints.
        labels: one label per variant (may be empty strings).
        law: how ``error`` and ``v_cmd`` follow from the samples (``None``
            without samples).
        final_error: the tracking error ``q_ref (-) q`` [rad] at the last
            sample, ``(B, nv)`` (NaN for diverged variants), kept with or
            without samples; ``None`` where the engine did not record it.
    """

    t: Array
    status: tuple[str, ...]
    reason: tuple[str, ...]
    diverged_at: Array
    metrics: BatchMetrics
    q: Array | None
    v: Array | None
    tau: Array | None
    q_ref: Array | None
    ee: Array | None
    steps: NDArray[np.int64]
    rejected: NDArray[np.int64]
    evaluations: NDArray[np.int64]
    joint_names: tuple[str, ...]
    labels: tuple[str, ...]
    law: SampleLaw | None = field(default=None, repr=False)
    final_error: Array | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> NDArray[np.bool_]:
        """True for the variants that ran to the end."""
        return np.array([s == STATUS_OK for s in self.status], dtype=bool)

    @cached_property
    def error(self) -> Array | None:
        """Tracking errors ``q_ref (-) q`` [rad], ``(B, N, nv)`` (computed on first use)."""
        if self.law is None:
            return None
        return self.law.error(self.law.plant, self.q, self.q_ref)

    @cached_property
    def v_cmd(self) -> Array | None:
        """Synthetic controls [rad/s^2], ``(B, N, nv)`` (computed on first use)."""
        if self.law is None:
            return None
        return self.law.v_cmd(self.q, self.v, self.q_ref, slice(None))

    def message(self, i: int) -> str:
        """``""``, or the divergence as :class:`~twolink_pin.SimulationDiverged` words it."""
        if self.status[i] == STATUS_OK:
            return ""
        return f"closed loop diverged at t = {self.diverged_at[i]:.4g} s: {self.reason[i]}"

    def step_metrics(self, i: int) -> StepMetrics | None:
        """The metrics of variant ``i`` (``None`` if it diverged)."""
        return self.metrics.row(i) if self.status[i] == STATUS_OK else None

    def trajectory(self, i: int) -> Trajectory:
        """Variant ``i`` as a :class:`Trajectory`.

        Raises:
            ParameterError: the variant diverged, or the samples were not kept.
        """
        if self.q is None or self.law is None:
            raise ParameterError("samples", False, "samples=True to get trajectories")
        if self.status[i] != STATUS_OK:
            raise ParameterError(f"variant {i}", self.status[i], f"'ok' ({self.message(i)})")
        q, v, q_ref = self.q[i], self.v[i], self.q_ref[i]
        ee = self.ee[i] if self.ee is not None else np.full((len(self.t), 3), np.nan)
        return Trajectory(
            t=self.t, q=q, v=v, tau=self.tau[i], v_cmd=self.law.v_cmd(q, v, q_ref, i),
            q_ref=q_ref, ee=ee, error=self.law.error(self.law.plant, q, q_ref),
            joint_names=self.joint_names, label=self.labels[i],
        )  # fmt: skip
