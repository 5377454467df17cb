"""``kind = "pid"`` and ``kind = "lqi"``: computed torque with integral action, as specs.

Both are :class:`twolink_pin.controllers.IntegralComputedTorque` around a PID
law ``v = a_d + kp e + ki z + kd de`` (``z = int e dt``):

- ``pid``: :class:`twolink_pin.controllers.PID`, tuned by ``w0`` [rad/s],
  ``zeta`` [-] (default 1) and the integral-pole ratio ``a`` [-] (default 1)
  with the poles of ``(s + a w0)(s^2 + 2 zeta w0 s + w0^2)``, or by ``kp``
  [1/s^2], ``ki`` [1/s^3] and ``kd`` [1/s] given together;
- ``lqi``: :class:`twolink_pin.controllers.LQI`, the paper's LQ (``Q = diag(1,
  0)``, control weight ``R`` [s^4], default 1/150) on the error augmented with
  its integral, weighted by ``qi`` [1/s^2] (default ``R^-1/2``; 0: the paper's LQ).

Common keys: ``tau_max`` [N m] (the law's torque limits, default the model's
URDF effort limits, as ``cmpc``; the torque is clipped there and the
anti-windup acts), ``anti_windup`` (``"clamping"``, the default, or
``"none"``), ``integral_band`` [rad] (integrate only within it; default:
always) and ``dt`` [s] (the control period when the scenario gives no
``simulation.control_rate``; default 1 ms). The integral is state, so the
law always runs sampled with a zero-order hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import ScenarioError
from .controller_spec import ControllerSpec, Setting, format_tuning
from .fields import Tuning, Where
from .law_constants import ANTI_WINDUP, DEFAULT_CONTROL_RATE, DEFAULT_INTEGRAL_RATIO

if TYPE_CHECKING:  # the laws are imported when one is built (start-up of the CLI)
    from twolink_pin.controllers import IntegralActionSettings, IntegralComputedTorque, OuterLoop

#: Defaults of ``pid``: the paper's natural frequency (Section 5) and a triple pole.
DEFAULT_PID_W0: float = 3.5
DEFAULT_PID_ZETA: float = 1.0
#: Default control weight of ``lqi``: the paper's R = 1/150 (Table 2).
DEFAULT_LQI_R: float = 1.0 / 150.0

#: The keys both kinds share: saturation, anti-windup, integral band, control period.
_COMMON: tuple[Setting, ...] = (
    Setting("tau_max", "torque limits of the law [N m] (default: the URDF's effort limits)",
            "--tau-max", above=0.0, maximum=1e9, metavar="NM", flag_positive=True),
    Setting("anti_windup", "anti-windup under torque limits (default clamping)",
            "--anti-windup", "text", choices=ANTI_WINDUP),
    Setting("integral_band", "integrate only while |e| <= band [rad] (default: always)",
            "--integral-band", "number", above=0.0, maximum=1e3, metavar="RAD",
            flag_positive=True),
    Setting("dt", f"control period without simulation.control_rate [s] (default "
            f"{1.0 / DEFAULT_CONTROL_RATE:g})", None, "number", above=0.0, maximum=10.0),
)  # fmt: skip


@dataclass(frozen=True)
class _IntegralSpec(ControllerSpec):
    """What ``pid`` and ``lqi`` share: the controller around the outer loop."""

    tau_max: Tuning | None = None
    anti_windup: str | None = None
    integral_band: float | None = None
    dt: float | None = None
    flags_checked_by_law: ClassVar[bool] = True
    report_keys: ClassVar[tuple[str, ...]] = ("kp", "ki", "kd")

    def settings(self, model=None) -> IntegralActionSettings:
        """The law's settings (torque limits from ``model``'s URDF efforts by default)."""
        from twolink_pin.controllers.integral_computed_torque import IntegralActionSettings

        tau_max = self.tau_max
        if tau_max is None and model is not None:
            limits = getattr(model, "torque_limits", None)
            if limits is not None:
                tau_max = tuple(float(x) for x in limits)
        values = {
            "tau_max": tau_max,
            "anti_windup": self.anti_windup,
            "integral_band": self.integral_band,
            "dt": self.dt,
        }
        return IntegralActionSettings(**{k: v for k, v in values.items() if v is not None})

    def _make_law(self) -> object:
        self.settings()
        return self.outer_loop()

    def build(self, model) -> IntegralComputedTorque:
        from twolink_pin.controllers.integral_computed_torque import IntegralComputedTorque

        try:
            return IntegralComputedTorque(model, self.outer_loop(), self.settings(model))
        except ControllerError as error:
            raise ScenarioError("<scenario>", f"controllers.{self.label}", str(error)) from error

    def own_period(self) -> tuple[str, float]:
        """The integral is state: it runs every ``dt`` when the scenario gives no rate."""
        return "dt", self.settings().dt


@dataclass(frozen=True)
class PIDSpec(_IntegralSpec):
    """``kind = "pid"``: ``v = a_d + kp e + ki int e + kd de`` (see the module docstring)."""

    kp: Tuning | None = None
    ki: Tuning | None = None
    kd: Tuning | None = None
    w0: Tuning | None = None
    zeta: Tuning | None = None
    a: Tuning | None = None
    kind: ClassVar[str] = "pid"
    summary: ClassVar[str] = (
        "PID with anti-windup, poles (s + a w0)(s^2 + 2 zeta w0 s + w0^2) "
        f"(default w0 = {DEFAULT_PID_W0:g}, zeta = {DEFAULT_PID_ZETA:g}, a = 1)"
    )
    schema: ClassVar[tuple[Setting, ...]] = (
        Setting("kp", "proportional gain [1/s^2]", "--kp", above=0.0, maximum=1e8),
        Setting("ki", "integral gain [1/s^3] (pid)", "--ki", minimum=0.0, maximum=1e12),
        Setting("kd", "derivative gain [1/s]", "--kd", above=0.0, maximum=1e6),
        Setting("w0", "natural frequency [rad/s]", "--w0", above=0.0, maximum=1e4),
        Setting("zeta", "damping [-] (mpc: > sqrt(2)/2)", "--zeta", above=0.0, maximum=1e3),
        Setting("a", "integral pole -a w0 [-] (pid, default 1)", "--integral-ratio",
                above=0.0, maximum=1e3, metavar="A"),
        *_COMMON,
    )  # fmt: skip

    def outer_loop(self) -> OuterLoop:
        from twolink_pin.controllers.pid import PID

        if self.kp is not None or self.ki is not None or self.kd is not None:
            return PID(self.kp, self.ki, self.kd)
        return PID.from_natural_frequency(
            DEFAULT_PID_W0 if self.w0 is None else self.w0,
            DEFAULT_PID_ZETA if self.zeta is None else self.zeta,
            DEFAULT_INTEGRAL_RATIO if self.a is None else self.a,
        )

    @classmethod
    def check_alternatives(cls, values: dict, where: Where, names=None) -> None:
        """``kp``, ``ki`` and ``kd`` go together and exclude ``w0``, ``zeta`` and ``a``."""

        def name(key: str) -> str:
            return key if names is None else names(where.child(key).key)

        direct = [k for k in ("kp", "ki", "kd") if values.get(k) is not None]
        tuned = [k for k in ("w0", "zeta", "a") if values.get(k) is not None]
        if direct and tuned:
            raise where.child(direct[0]).error(
                f"give either {name('kp')}/{name('ki')}/{name('kd')} or "
                f"{name('w0')}/{name('zeta')}/{name('a')}, not both "
                f"(got {name(direct[0])} and {name(tuned[0])})"
            )
        if direct and len(direct) < 3:
            missing = next(k for k in ("kp", "ki", "kd") if k not in direct)
            raise where.child(missing).error(
                f"missing: {name('kp')}, {name('ki')} and {name('kd')} go together"
            )

    def default_label(self) -> str:
        if self.kp is not None:
            gains = (format_tuning(x) for x in (self.kp, self.ki, self.kd))
            return "PID (kp = {}, ki = {}, kd = {})".format(*gains)
        w0 = DEFAULT_PID_W0 if self.w0 is None else self.w0
        zeta = DEFAULT_PID_ZETA if self.zeta is None else self.zeta
        text = f"PID (w0 = {format_tuning(w0)}, zeta = {format_tuning(zeta)}"
        return text + (f", a = {format_tuning(self.a)})" if self.a is not None else ")")


@dataclass(frozen=True)
class LQISpec(_IntegralSpec):
    """``kind = "lqi"``: the paper's LQ with integral action (see the module docstring)."""

    R: Tuning | None = None
    qi: Tuning | None = None
    kind: ClassVar[str] = "lqi"
    summary: ClassVar[str] = (
        "LQ with integral action, Q = diag(qi, 1, 0) on (int e, e, de) "
        "(default R = 1/150, qi = R^-1/2)"
    )
    schema: ClassVar[tuple[Setting, ...]] = (
        Setting("R", "LQ control weight [s^4]", "--R", above=0.0, maximum=1e12),
        Setting("qi", "LQI integral weight [1/s^2] (default R^-1/2; 0: the paper's LQ)",
                "--qi", minimum=0.0, maximum=1e16, metavar="QI"),
        *_COMMON,
    )  # fmt: skip
    report_keys: ClassVar[tuple[str, ...]] = ("kp", "ki", "kd", "R", "qi")

    def outer_loop(self) -> OuterLoop:
        from twolink_pin.controllers.lqi import LQI

        return LQI(DEFAULT_LQI_R if self.R is None else self.R, self.qi)

    def default_label(self) -> str:
        R = DEFAULT_LQI_R if self.R is None else self.R
        if isinstance(R, float) and R < 1 and abs(1 / R - round(1 / R)) < 1e-9:
            text = f"LQI (R = 1/{round(1 / R)}"
        else:
            text = f"LQI (R = {format_tuning(R)}"
        return text + (f", qi = {format_tuning(self.qi)})" if self.qi is not None else ")")


__all__ = ["DEFAULT_LQI_R", "DEFAULT_PID_W0", "DEFAULT_PID_ZETA", "LQISpec", "PIDSpec"]
