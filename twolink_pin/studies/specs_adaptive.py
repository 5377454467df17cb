"""``kind = "adaptive"``: the adaptive computed torque of Slotine and Li (1987), as a spec.

See :class:`twolink_pin.controllers.adaptive.AdaptiveComputedTorque`:
``tau = Y(q, qd, v_r, a_r) theta^ + tau_0 + K_D s`` with ``s = de + Lambda e``,
``theta^' = Gamma Y^T s``, and the regressor of
:class:`twolink_pin.models.regressor.PinocchioRegressor`. Keys:

- ``estimate``: ``"payload"`` (default; the mass [kg] of a point at the
  end-effector frame, added to the model) or ``"inertia"`` (the ten inertial
  parameters of every link, kept physically consistent);
- ``lam`` (``Lambda``) [1/s], per joint, default 5;
- ``sliding_gain`` (``K_D``) [N m s/rad], per joint; default
  ``2 lam M_ii(q_n)``, the diagonal of the model's mass matrix at its neutral
  configuration, so that ``s`` decays at about ``2 Lambda`` on every robot;
- ``gamma`` [(parameter unit)^2/(N m)], default 1: ``Gamma = gamma P^-1``
  (for the payload ``Gamma = gamma`` [kg^2/(N m)]);
- ``dt`` [s]: the control period when the scenario gives no control rate
  (default 1 ms: the estimate is state, the law runs sampled);
- ``payload0`` [kg]: the initial payload estimate (default 0);
- ``payload_max`` [kg]: the payload estimate's upper bound (default 100).

The estimate at the last control period, by parameter name, reaches the
controller's report (``metrics.json``: ``controller.stats.estimate``) through
the controller's ``stats``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import ParameterError, ScenarioError
from ..limits import MAX_PAYLOAD
from .controller_spec import ControllerSpec, Setting, format_tuning
from .fields import Tuning
from .law_constants import DEFAULT_ADAPTIVE_DT as DEFAULT_DT

if TYPE_CHECKING:  # the law is imported when it is built (start-up of the CLI)
    from twolink_pin.controllers.adaptive import AdaptiveSettings

#: Defaults of the adaptive law: Lambda [1/s], gamma, the payload bound [kg].
DEFAULT_LAMBDA: float = 2.5
DEFAULT_GAMMA: float = 1.0
DEFAULT_PAYLOAD_MAX: float = 100.0


#: Seconds of one control period of the adaptive law: ``base + per parameter * n`` for
#: ``n`` estimated parameters (regressor, update, projection, bookkeeping). Measured with
#: ``twolink-pin simulate`` on this project's 2-core machine on 2026-12-17 (load ~1): the
#: two-link arm's payload ~0.77 ms a period, the UR5's ~0.55 ms, the Panda's 70 inertial
#: parameters ~1.8 ms.
ADAPTIVE_STEP_SECONDS: tuple[float, float] = (6e-4, 2e-5)
#: Longest closed loop of the adaptive law accepted [s] (as the constrained MPC's).
MAX_ADAPTIVE_SECONDS: float = 600.0


def adaptive_step_seconds(n_parameters: int) -> float:
    """Expected seconds of one control period estimating ``n_parameters`` parameters."""
    base, per_parameter = ADAPTIVE_STEP_SECONDS
    return base + per_parameter * n_parameters


@dataclass(frozen=True)
class AdaptiveSpec(ControllerSpec):
    """``kind = "adaptive"``: Slotine-Li adaptive computed torque (see the module docstring)."""

    estimate: str | None = None
    lam: Tuning | None = None
    sliding_gain: Tuning | None = None
    gamma: float | None = None
    dt: float | None = None
    payload0: float | None = None
    payload_max: float | None = None
    kind: ClassVar[str] = "adaptive"
    summary: ClassVar[str] = (
        "Slotine-Li adaptive computed torque (IJRR 1987) that learns the payload or the inertias"
    )
    schema: ClassVar[tuple[Setting, ...]] = (
        Setting("estimate", "parameters learnt online", "--estimate", "text",
                choices=("payload", "inertia")),
        Setting("lam", f"sliding-variable bandwidth Lambda [1/s] (default {DEFAULT_LAMBDA:g})",
                "--lambda", above=0.0, maximum=1e4, metavar="L", flag_positive=True),
        Setting("sliding_gain", "K_D [N m s/rad] (default 2 Lambda M_ii at the neutral pose)",
                "--sliding-gain", above=0.0, maximum=1e9, metavar="K", flag_positive=True),
        Setting("gamma", f"adaptation gain [(parameter unit)^2/(N m)] (default "
                f"{DEFAULT_GAMMA:g})", "--gamma", "number", above=0.0, maximum=1e12,
                metavar="G", flag_positive=True),
        Setting("dt", "control period without simulation.control_rate [s] (default 0.001)",
                None, "number", above=0.0, maximum=10.0),
        Setting("payload0", "initial payload estimate [kg] (default 0)", None, "number",
                minimum=0.0, maximum=MAX_PAYLOAD),
        Setting("payload_max", f"payload estimate bound [kg] (default {DEFAULT_PAYLOAD_MAX:g})",
                None, "number", above=0.0, maximum=MAX_PAYLOAD),
    )  # fmt: skip
    flags_checked_by_law: ClassVar[bool] = False

    def settings(self, model=None) -> AdaptiveSettings:
        """The law's gains; the default ``sliding_gain`` needs the controller's ``model``."""
        import numpy as np

        from twolink_pin.controllers.adaptive import AdaptiveSettings

        lam = DEFAULT_LAMBDA if self.lam is None else self.lam
        gain = self.sliding_gain
        if gain is None and model is not None:
            diag = np.diag(model.mass_matrix(model.neutral()))
            gain = tuple(float(x) for x in 2.0 * np.broadcast_to(lam, diag.shape) * diag)
        values = {
            "lam": lam,
            "gamma": DEFAULT_GAMMA if self.gamma is None else self.gamma,
            "dt": DEFAULT_DT if self.dt is None else self.dt,
        }
        if gain is not None:
            values["sliding_gain"] = gain
        return AdaptiveSettings(**values)

    def _make_law(self) -> object:
        payload_max = DEFAULT_PAYLOAD_MAX if self.payload_max is None else self.payload_max
        if self.payload0 is not None and self.payload0 > payload_max:
            expected = f"at most payload_max = {payload_max:g} [kg]"
            raise ParameterError("payload0", self.payload0, expected)
        return self.settings()

    def regressor(self, model):
        """The :class:`~twolink_pin.models.regressor.PinocchioRegressor` of ``model``."""
        from ..models.regressor import PinocchioRegressor

        return PinocchioRegressor(
            model,
            self.estimate or "payload",
            payload=0.0 if self.payload0 is None else self.payload0,
            payload_max=DEFAULT_PAYLOAD_MAX if self.payload_max is None else self.payload_max,
        )

    def build(self, model):
        from twolink_pin.controllers.adaptive import AdaptiveComputedTorque

        try:
            return AdaptiveComputedTorque(self.regressor(model), self.settings(model))
        except ControllerError as error:
            raise ScenarioError("<scenario>", f"controllers.{self.label}", str(error)) from error

    def check_run_cost(self, periods: int, nv: int, source: str, where: str, names) -> None:
        """Refuse a run whose estimate trajectory would not fit in memory, or that is
        expected to take more than :data:`MAX_ADAPTIVE_SECONDS` (:func:`adaptive_step_seconds`
        per control period), before anything is built. Both are named by ``dt``."""
        from ..limits import CSV_BYTES_PER_VALUE, MAX_SAMPLE_BYTES

        key = f"{where}.dt"
        fix = (
            f"lower {names('simulation.control_rate')} (or raise {names(key)} without one) "
            f"or shorten {names('simulation.duration')}"
        )
        n = 1 if (self.estimate or "payload") == "payload" else 10 * nv
        signal_bytes = periods * n * (8 + CSV_BYTES_PER_VALUE)  # recorded, then its CSV text
        seconds = periods * adaptive_step_seconds(n)
        if signal_bytes > MAX_SAMPLE_BYTES:
            reason = (
                f"an estimate trajectory of at most {MAX_SAMPLE_BYTES / 1e9:g} GB: {periods} "
                f"control periods of {n} parameters need ~{signal_bytes / 1e9:.3g} GB; {fix}"
            )
        elif seconds > MAX_ADAPTIVE_SECONDS:
            reason = (
                f"a closed loop of at most ~{MAX_ADAPTIVE_SECONDS:g} s: {periods} control periods "
                f"of {n} parameters take ~{seconds / periods:.2g} s each here, ~{seconds:.3g} s "
                f"in all; {fix}"
            )
        else:
            return
        raise ScenarioError(source, key, f"expected {reason}")

    def own_period(self) -> tuple[str, float]:
        """The estimate is state: the law runs every ``dt`` when the scenario gives no rate."""
        return "dt", DEFAULT_DT if self.dt is None else self.dt

    def joint_report(self, report: dict, nv: int) -> dict:
        """The controller's own report (its gains and the estimate's statistics)."""
        return report

    def default_label(self) -> str:
        lam = DEFAULT_LAMBDA if self.lam is None else self.lam
        return f"Adaptive ({self.estimate or 'payload'}, lam = {format_tuning(lam)})"


__all__ = [
    "ADAPTIVE_STEP_SECONDS",
    "DEFAULT_GAMMA",
    "DEFAULT_LAMBDA",
    "DEFAULT_PAYLOAD_MAX",
    "MAX_ADAPTIVE_SECONDS",
    "AdaptiveSpec",
    "adaptive_step_seconds",
]
