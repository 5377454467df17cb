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

    def own_period(self) -> tuple[str, float]:
        """The estimate is state: the law runs every ``dt`` when the scenario gives no rate."""
        return "dt", DEFAULT_DT if self.dt is None else self.dt

    def joint_report(self, report: dict, nv: int) -> dict:
        """The controller's own report (its gains and the estimate's statistics)."""
        return report

    def default_label(self) -> str:
        lam = DEFAULT_LAMBDA if self.lam is None else self.lam
        return f"Adaptive ({self.estimate or 'payload'}, lam = {format_tuning(lam)})"


__all__ = ["AdaptiveSpec", "DEFAULT_GAMMA", "DEFAULT_LAMBDA", "DEFAULT_PAYLOAD_MAX"]
