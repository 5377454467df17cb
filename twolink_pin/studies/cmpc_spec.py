"""``kind = "cmpc"``: the receding-horizon MPC with torque limits through a QP, as a spec.

See :class:`twolink_pin.controllers.ConstrainedMPC`: ``horizon`` steps of ``dt``
[s], weights ``q_weight`` [1/rad^2], ``v_weight`` [s^2/rad^2], ``a_weight``
[s^4/rad^2], ``terminal`` (``"lq"`` or ``"none"``), ``tau_max`` [N m] (default:
the model's URDF effort limits), ``v_max`` [rad/s], ``solver`` (``"proxsuite"``
or ``"osqp"``), ``torque_model`` (``"prediction"`` or ``"current"``),
``offset_free`` (``true``: a disturbance observer estimates the acceleration the
model fails to predict and the QP compensates it, so that a model error leaves no
steady-state offset) with ``disturbance_time_constant`` [s] (its low-pass filter,
default 0.05 s). It keeps
state between steps, so it runs at ``simulation.control_rate``, or at ``1/dt``
when the scenario gives none. Unset values take
:class:`twolink_pin.controllers.ConstrainedMPCSettings`' defaults.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import ScenarioError
from .controller_spec import ControllerSpec, Setting, format_tuning
from .fields import Tuning
from .law_constants import MAX_QP_UNKNOWNS


@dataclass(frozen=True)
class CMPCSpec(ControllerSpec):
    """``kind = "cmpc"``: receding-horizon MPC with torque limits through a QP."""

    horizon: int | None = None
    dt: float | None = None
    q_weight: Tuning | None = None
    v_weight: Tuning | None = None
    a_weight: Tuning | None = None
    tau_max: Tuning | None = None
    v_max: Tuning | None = None
    terminal: str | None = None
    solver: str | None = None
    torque_model: str | None = None
    offset_free: bool | None = None
    disturbance_time_constant: float | None = None
    kind: ClassVar[str] = "cmpc"
    summary: ClassVar[str] = "receding-horizon MPC that keeps |tau| within --tau-max through a QP"
    schema: ClassVar[tuple[Setting, ...]] = (
        Setting("horizon", "prediction steps (default 30)", "--horizon", "integer",
                minimum=1.0, maximum=MAX_QP_UNKNOWNS, metavar="N"),
        Setting("dt", "prediction step [s] (default 0.01)", "--mpc-dt", "number",
                above=0.0, maximum=10.0, metavar="S", flag_positive=True),
        Setting("q_weight", "[1/rad^2]", "--q-weight", above=0.0, maximum=1e12, metavar="W",
                flag_positive=True),
        Setting("v_weight", "[s^2/rad^2]", "--v-weight", minimum=0.0, maximum=1e12,
                metavar="W"),
        Setting("a_weight", "[s^4/rad^2]", "--a-weight", above=0.0, maximum=1e12, metavar="W",
                flag_positive=True),
        Setting("tau_max", "torque limits of the QP [N m] (default: the URDF's effort limits)",
                "--tau-max", above=0.0, maximum=1e9, metavar="NM", flag_positive=True),
        Setting("v_max", "joint speed limits [rad/s]", None, above=0.0, maximum=1e6),
        Setting("terminal", "terminal cost", None, "text", choices=("lq", "none")),
        Setting("solver", "QP solver", "--solver", "text", choices=("proxsuite", "osqp")),
        Setting("torque_model", "M and the bias along the prediction or at the measured state",
                None, "text", choices=("prediction", "current")),
        Setting("offset_free", "estimate and compensate the acceleration the model misses "
                "(no steady-state offset under a model error)", "--offset-free", "boolean"),
        Setting("disturbance_time_constant", "time constant of the disturbance observer [s] "
                "(default 0.05; with --offset-free)", "--disturbance-time-constant", "number",
                above=0.0, maximum=1e3, metavar="S", flag_positive=True),
    )  # fmt: skip
    #: Its messages on the command line are those of a file (``--horizon: expected a
    #: number >= 1``): its settings are checked without the robot, as a file's are.
    flags_checked_by_law: ClassVar[bool] = False

    def settings(self, model=None):
        """The ``ConstrainedMPCSettings`` of the spec (torque limits from ``model`` by default)."""
        from twolink_pin.controllers.constrained_mpc_settings import ConstrainedMPCSettings

        values = {s.key: getattr(self, s.key) for s in self.schema}
        values = {k: v for k, v in values.items() if v is not None}
        if "terminal" in values:
            values["terminal"] = None if values["terminal"] == "none" else values["terminal"]
        if "horizon" in values:
            values["horizon"] = int(values["horizon"])
        if "tau_max" not in values and model is not None:
            limits = getattr(model, "torque_limits", None)
            if limits is not None:
                values["tau_max"] = tuple(float(x) for x in limits)
        return ConstrainedMPCSettings(**values)

    def _make_law(self) -> object:
        return self.settings()

    def build(self, model):
        """The controller on ``model``; a ``RobotModel``'s stage dynamics call Pinocchio
        directly (:mod:`twolink_pin.models.stage_dynamics`, the same numbers)."""
        from twolink_pin.controllers.constrained_mpc import ConstrainedMPC

        from ..models.stage_dynamics import stage_dynamics_for

        try:
            return ConstrainedMPC(model, self.settings(model), stage_dynamics_for(model))
        except ControllerError as error:
            raise ScenarioError("<scenario>", f"controllers.{self.label}", str(error)) from error

    def own_period(self) -> tuple[str, float]:
        """It keeps state: it runs every ``dt`` when the scenario gives no control rate."""
        return "dt", self.settings().dt

    def check_run_cost(self, periods: int, nv: int, source: str, where: str, names) -> None:
        """The QP's size ``N nv`` and the closed loop's expected time
        (:mod:`twolink_pin.controllers.constrained_mpc_cost`)."""
        from twolink_pin.controllers.constrained_mpc_cost import check_qp_size, check_qp_time

        key = f"{where}.horizon"
        horizon = self.settings().horizon
        try:
            check_qp_size(horizon, nv, horizon_name=names(key))
            check_qp_time(periods, horizon, nv, horizon_name=names(key))
        except ControllerError as error:
            reason = f"expected {error.expected}, got {error.value}"
            raise ScenarioError(source, key, reason) from error

    def joint_report(self, report: dict, nv: int) -> dict:
        """The controller's own report (its settings and QP statistics)."""
        return report

    def default_label(self) -> str:
        parts = [
            f"N = {self.horizon}" if self.horizon else "",
            f"dt = {format_tuning(self.dt)}" if self.dt else "",
        ]
        if self.offset_free:
            parts.append("offset-free")
        detail = ", ".join(p for p in parts if p)
        return f"CMPC ({detail})" if detail else "CMPC"


__all__ = ["CMPCSpec"]
