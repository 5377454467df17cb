"""The ``[[controllers]]`` entries of a scenario: one typed spec per controller kind.

Every kind wraps computed torque ``tau = M(q) v + C(q, qd) + G(q)`` (Guechi et
al., Eq. 8) around an outer loop that sets the synthetic acceleration ``v``:

- ``mpc``: the analytic one-step MPC (Eqs. 15-26), tuned by ``w0`` [rad/s] and
  ``zeta`` (> sqrt(2)/2; default 0.9), or directly by ``h`` [s] and ``rho`` [s^2];
- ``lq``: the LQ regulator (Eqs. 29-37) with control weight ``R`` [s^4] and the
  paper's ``Q = diag(1, 0)``;
- ``pd``: ``v = k1 e + k2 de`` with ``kp`` [1/s^2] and ``kd`` [1/s], or tuned by
  ``w0`` and ``zeta`` (default 1).

Tunings take one number for every joint or a list with one per joint. A spec is
data (it can be written back to TOML/JSON and varied by a sweep); ``build(model)``
makes the controller for the controller's model.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import ClassVar

from twolink_pin.controllers import (
    PD,
    AnalyticMPC,
    ComputedTorque,
    Controller,
    LinearOuterLoop,
    LQRegulator,
)
from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import ScenarioError
from . import fields as f
from .fields import Tuning, Where

#: Paper defaults (Section 5): MPC w0 = 3.5 rad/s, zeta = 0.9; LQ R = 1/150.
DEFAULT_W0: float = 3.5
DEFAULT_ZETA: float = 0.9
DEFAULT_R: float = 1.0 / 150.0


def _fmt(value: Tuning | None) -> str:
    try:
        if isinstance(value, tuple):
            return "[" + ", ".join(f"{x:.4g}" for x in value) + "]"
        return f"{value:.4g}"
    except (TypeError, ValueError):  # a value not checked yet (a spec built in Python)
        return str(value)


@dataclass(frozen=True)
class ControllerSpec:
    """Common part of every controller entry.

    Attributes:
        label: the name shown in tables, plots and replays (unique in a scenario).
        feedforward: use the reference's velocity and acceleration in the outer
            loop; ``None``: as ``[reference].feedforward`` says.
    """

    label: str = ""
    feedforward: bool | None = None
    kind: ClassVar[str] = ""

    #: Keys of the TOML table besides ``label`` and ``kind``.
    tuning_keys: ClassVar[tuple[str, ...]] = ()

    def build(self, model) -> Controller:
        """The controller acting on the controller's ``model`` (a ``RobotDynamics``)."""
        try:
            return ComputedTorque(model, self.outer_loop())
        except ControllerError as error:
            raise ScenarioError("<scenario>", f"controllers.{self.label}", str(error)) from error

    def outer_loop(self) -> LinearOuterLoop:
        raise NotImplementedError

    def default_label(self) -> str:
        return self.kind.upper()

    def to_dict(self) -> dict:
        """The TOML/JSON form (``kind`` first, absent tunings left out)."""
        out: dict = {"kind": self.kind}
        if self.label and self.label != self.default_label():  # a default one follows the tuning
            out["label"] = self.label
        for key, value in asdict(self).items():
            if key not in ("label", "kind") and value is not None:
                out[key] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def numeric_keys(cls) -> tuple[str, ...]:
        return tuple(fl.name for fl in fields(cls) if fl.name not in ("label", "feedforward"))


@dataclass(frozen=True)
class MPCSpec(ControllerSpec):
    """``kind = "mpc"``: analytic MPC, ``k1 = w0^2``, ``k2 = 2 zeta w0`` (Eqs. 19-26)."""

    w0: Tuning | None = None
    zeta: Tuning | None = None
    h: Tuning | None = None
    rho: Tuning | None = None
    kind: ClassVar[str] = "mpc"
    tuning_keys: ClassVar[tuple[str, ...]] = ("w0", "zeta", "h", "rho")

    def outer_loop(self) -> AnalyticMPC:
        if self.h is not None or self.rho is not None:
            return AnalyticMPC(self.h, self.rho)
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        zeta = DEFAULT_ZETA if self.zeta is None else self.zeta
        return AnalyticMPC.from_damping(zeta=zeta, w0=w0)

    def default_label(self) -> str:
        if self.h is not None:
            return f"MPC (h = {_fmt(self.h)}, rho = {_fmt(self.rho)})"
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        zeta = DEFAULT_ZETA if self.zeta is None else self.zeta
        return f"MPC (w0 = {_fmt(w0)}, zeta = {_fmt(zeta)})"


@dataclass(frozen=True)
class LQSpec(ControllerSpec):
    """``kind = "lq"``: LQ regulator with ``Q = diag(1, 0)``, ``k1 = R^-1/2`` (Eq. 37)."""

    R: Tuning | None = None
    kind: ClassVar[str] = "lq"
    tuning_keys: ClassVar[tuple[str, ...]] = ("R",)

    def outer_loop(self) -> LQRegulator:
        return LQRegulator(DEFAULT_R if self.R is None else self.R)

    def default_label(self) -> str:
        R = DEFAULT_R if self.R is None else self.R
        if isinstance(R, float) and R < 1 and abs(1 / R - round(1 / R)) < 1e-9:
            return f"LQ (R = 1/{round(1 / R)})"
        return f"LQ (R = {_fmt(R)})"


@dataclass(frozen=True)
class PDSpec(ControllerSpec):
    """``kind = "pd"``: ``v = kp e + kd de``, or ``kp = w0^2``, ``kd = 2 zeta w0``."""

    kp: Tuning | None = None
    kd: Tuning | None = None
    w0: Tuning | None = None
    zeta: Tuning | None = None
    kind: ClassVar[str] = "pd"
    tuning_keys: ClassVar[tuple[str, ...]] = ("kp", "kd", "w0", "zeta")

    def outer_loop(self) -> PD:
        if self.kp is not None or self.kd is not None:
            return PD(self.kp, self.kd)
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        return PD.from_natural_frequency(w0, 1.0 if self.zeta is None else self.zeta)

    def default_label(self) -> str:
        if self.kp is not None:
            return f"PD (kp = {_fmt(self.kp)}, kd = {_fmt(self.kd)})"
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        return f"PD (w0 = {_fmt(w0)}, zeta = {_fmt(1.0 if self.zeta is None else self.zeta)})"


@dataclass(frozen=True)
class CMPCSpec(ControllerSpec):
    """``kind = "cmpc"``: receding-horizon MPC with torque limits through a QP.

    See :class:`twolink_pin.controllers.ConstrainedMPC`: ``horizon`` steps of ``dt`` [s],
    weights ``q_weight`` [1/rad^2], ``v_weight`` [s^2/rad^2], ``a_weight``
    [s^4/rad^2], ``terminal`` (``"lq"`` or ``"none"``), ``tau_max`` [N m]
    (default: the model's URDF effort limits), ``v_max`` [rad/s], ``solver``
    (``"proxsuite"`` or ``"osqp"``). It keeps state between steps, so it runs
    at ``simulation.control_rate``, or at ``1/dt`` when the file gives none.
    Unset values take :class:`twolink_pin.controllers.ConstrainedMPCSettings`' defaults.
    """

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
    kind: ClassVar[str] = "cmpc"
    tuning_keys: ClassVar[tuple[str, ...]] = (
        "horizon", "dt", "q_weight", "v_weight", "a_weight", "tau_max", "v_max",
    )  # fmt: skip
    text_keys: ClassVar[tuple[str, ...]] = ("terminal", "solver", "torque_model")

    @classmethod
    def numeric_keys(cls) -> tuple[str, ...]:
        return cls.tuning_keys

    def settings(self, model=None):
        """The ``ConstrainedMPCSettings`` of the spec (limits from ``model`` by default)."""
        from twolink_pin.controllers import ConstrainedMPCSettings

        values = {k: getattr(self, k) for k in (*self.tuning_keys, *self.text_keys)}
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

    def build(self, model) -> Controller:
        from twolink_pin.controllers import ConstrainedMPC

        try:
            return ConstrainedMPC(model, self.settings(model))
        except ControllerError as error:
            raise ScenarioError("<scenario>", f"controllers.{self.label}", str(error)) from error

    def outer_loop(self) -> LinearOuterLoop:  # pragma: no cover - not a linear loop
        raise TypeError("cmpc is not a linear outer loop")

    def default_label(self) -> str:
        parts = [
            f"N = {self.horizon}" if self.horizon else "",
            f"dt = {_fmt(self.dt)}" if self.dt else "",
        ]
        detail = ", ".join(p for p in parts if p)
        return f"CMPC ({detail})" if detail else "CMPC"

    @classmethod
    def from_table(cls, entry: dict, where: Where) -> CMPCSpec:
        from twolink_pin.controllers.constrained_mpc import MAX_QP_UNKNOWNS

        f.check_keys(
            entry, ("kind", "label", "feedforward", *cls.tuning_keys, *cls.text_keys), where
        )
        horizon = f.number(entry, "horizon", where, None, minimum=1.0, maximum=MAX_QP_UNKNOWNS)
        if horizon is not None and not float(horizon).is_integer():
            raise where.child("horizon").error(f"expected a whole number >= 1, got {horizon:g}")
        spec = cls(
            label=f.text(entry, "label", where, default=""),
            feedforward=f.flag(entry, "feedforward", where, None),
            horizon=None if horizon is None else int(horizon),
            dt=f.number(entry, "dt", where, None, above=0.0, maximum=10.0),
            q_weight=f.tuning(entry, "q_weight", where, above=0.0, maximum=1e12),
            v_weight=f.tuning(entry, "v_weight", where, minimum=0.0, maximum=1e12),
            a_weight=f.tuning(entry, "a_weight", where, above=0.0, maximum=1e12),
            tau_max=f.tuning(entry, "tau_max", where, above=0.0, maximum=1e9),
            v_max=f.tuning(entry, "v_max", where, above=0.0, maximum=1e6),
            terminal=f.text(entry, "terminal", where, choices=("lq", "none")),
            solver=f.text(entry, "solver", where, choices=("proxsuite", "osqp")),
            torque_model=f.text(entry, "torque_model", where, choices=("prediction", "current")),
        )
        try:
            spec.settings()
        except ControllerError as error:
            name = getattr(error, "name", "")
            key = where.child(name) if name in (*cls.tuning_keys, *cls.text_keys) else where
            raise key.error(
                f"expected {getattr(error, 'expected', error)}, got {getattr(error, 'value', '')}"
            ) from None
        return spec


#: Every controller kind of a scenario file, by its ``kind`` name.
CONTROLLER_KINDS: dict[str, type[ControllerSpec]] = {
    spec.kind: spec for spec in (MPCSpec, LQSpec, PDSpec, CMPCSpec)
}


def register_kind(spec: type[ControllerSpec]) -> type[ControllerSpec]:
    """Add a controller kind (used by optional controllers such as ``cmpc``)."""
    CONTROLLER_KINDS[spec.kind] = spec
    return spec


# ------------------------------------------------------------------ reading
_BOUNDS = {
    # key: (strict lower bound, upper bound) -- physical ranges, see the README
    "w0": (0.0, 1e4),
    "zeta": (0.0, 1e3),
    "h": (0.0, 1e3),
    "rho": (0.0, 1e6),
    "R": (0.0, 1e12),
    "kp": (0.0, 1e8),
    "kd": (None, 1e6),
}


def controller_from_table(entry: dict, where: Where) -> ControllerSpec:
    """One ``[[controllers]]`` table as a typed spec (labels are filled in later)."""
    kind = f.text(entry, "kind", where, choices=tuple(CONTROLLER_KINDS))
    if kind is None:
        raise where.child("kind").error(f"missing (expected one of {', '.join(CONTROLLER_KINDS)})")
    cls = CONTROLLER_KINDS[kind]
    reader = getattr(cls, "from_table", None)
    if reader is not None:  # kinds with settings of their own
        return reader(entry, where)
    f.check_keys(entry, ("kind", "label", "feedforward", *cls.tuning_keys), where)
    values = {}
    for key in cls.tuning_keys:
        above, maximum = _BOUNDS.get(key, (None, None))
        minimum = 0.0 if key == "kd" else None
        values[key] = f.tuning(entry, key, where, above=above, maximum=maximum, minimum=minimum)
    _check_pairs(cls, values, where)
    spec = cls(
        label=f.text(entry, "label", where, default=""),
        feedforward=f.flag(entry, "feedforward", where, None),
        **values,
    )
    _check_builds(spec, where)
    return spec


def _check_pairs(cls: type[ControllerSpec], values: dict, where: Where) -> None:
    """Tunings that go together (h with rho, kp with kd) and exclude the others."""
    pairs = {MPCSpec: (("h", "rho"), ("w0", "zeta")), PDSpec: (("kp", "kd"), ("w0", "zeta"))}
    if cls not in pairs:
        return
    (a, b), (c, d) = pairs[cls]
    direct = [k for k in (a, b) if values[k] is not None]
    tuned = [k for k in (c, d) if values[k] is not None]
    if direct and tuned:
        raise where.child(direct[0]).error(
            f"give either {a}/{b} or {c}/{d}, not both (got {direct[0]} and {tuned[0]})"
        )
    if len(direct) == 1:
        missing = b if direct[0] == a else a
        raise where.child(missing).error(f"missing: {a} and {b} go together")


def _check_builds(spec: ControllerSpec, where: Where) -> None:
    """Tunings the controller itself refuses (e.g. zeta <= sqrt(2)/2 for the MPC)."""
    try:
        spec.outer_loop()
    except ControllerError as error:
        name = getattr(error, "name", "")
        key = name if isinstance(name, str) and name in spec.tuning_keys else ""
        reason = getattr(error, "expected", None)
        value = getattr(error, "value", None)
        if key and reason is not None:
            raise where.child(key).error(f"expected {reason}, got {value}") from None
        raise where.error(str(error)) from None


def with_default_label(spec: ControllerSpec) -> ControllerSpec:
    """The spec with its label filled in from its tuning when it has none."""
    if spec.label:
        return spec
    return type(spec)(**{**_plain_fields(spec), "label": spec.default_label()})


def _plain_fields(spec: ControllerSpec) -> dict:
    return {fl.name: getattr(spec, fl.name) for fl in fields(spec)}


__all__ = [
    "CONTROLLER_KINDS",
    "CMPCSpec",
    "ControllerSpec",
    "LQSpec",
    "MPCSpec",
    "PDSpec",
    "controller_from_table",
    "register_kind",
    "with_default_label",
]
