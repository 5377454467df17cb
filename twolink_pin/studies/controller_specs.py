"""The registry of controller kinds: :data:`CONTROLLER_KINDS`, the one list of them.

Every kind wraps computed torque ``tau = M(q) v + C(q, qd) + G(q)`` (Guechi et
al., Eq. 8) around an outer loop that sets the synthetic acceleration ``v``, or
is a controller of its own:

- ``mpc``: the analytic one-step MPC (Eqs. 15-26), tuned by ``w0`` [rad/s] and
  ``zeta`` (> sqrt(2)/2; default 0.9), or directly by ``h`` [s] and ``rho`` [s^2];
- ``lq``: the LQ regulator (Eqs. 29-37) with control weight ``R`` [s^4] and the
  paper's ``Q = diag(1, 0)``;
- ``pd``: ``v = k1 e + k2 de`` with ``kp`` [1/s^2] and ``kd`` [1/s], or tuned by
  ``w0`` and ``zeta`` (default 1);
- ``cmpc``: the receding-horizon MPC with torque limits through a QP
  (:mod:`twolink_pin.studies.cmpc_spec`).

Tunings take one number for every joint or a list with one per joint. A spec is
data (it can be written back to TOML/JSON and varied by a sweep); ``build(model)``
makes the controller for the controller's model.

Adding a law
------------
Write the law once in ``controllers/`` (an ``OuterLoop`` with its own checks),
then declare its kind as a frozen dataclass deriving from
:class:`~twolink_pin.studies.controller_spec.ControllerSpec` (its fields are its
keys, ``None`` meaning "the default"; ``schema`` declares each key's bounds and
``simulate`` flag; ``outer_loop()`` builds the law; ``default_label()`` names it)
and register it with one line, ``register_kind(MySpec)`` (or add it to the tuple
below). ``simulate --controller``, its tuning flags, scenario files (``kind``),
``compare``, sweeps and reports read the registry; nothing else changes. A
flag that two kinds declare (``--w0``) is one flag for both.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from . import fields as f
from .cmpc_spec import CMPCSpec
from .controller_spec import COMMON_KEYS, ControllerSpec, Setting, format_tuning
from .controller_spec import with_default_label as with_default_label
from .fields import Tuning, Where
from .specs_adaptive import AdaptiveSpec
from .specs_robust import LQISpec, PIDSpec

if TYPE_CHECKING:  # each law is imported when it is built (start-up of the CLI)
    from twolink_pin.controllers import PD, AnalyticMPC, LQRegulator

#: Paper defaults (Section 5): MPC w0 = 3.5 rad/s, zeta = 0.9; LQ R = 1/150.
DEFAULT_W0: float = 3.5
DEFAULT_ZETA: float = 0.9
DEFAULT_R: float = 1.0 / 150.0

_W0 = Setting("w0", "natural frequency [rad/s]", "--w0", above=0.0, maximum=1e4)
_ZETA = Setting("zeta", "damping [-] (mpc: > sqrt(2)/2)", "--zeta", above=0.0, maximum=1e3)

#: Where a spec keeps the law it made (an attribute of the object, not a field).
_LAW = "_law"
_Law = TypeVar("_Law")


def _made_once(make: Callable[[Any], _Law]) -> Callable[[Any], _Law]:
    """``outer_loop`` made once per spec object when the law keeps no state.

    A frozen spec always makes an equal law, and a stateless outer loop
    (``stateless = True``: no state between calls, nothing to reset) is the same
    law wherever it is used: checking the spec (a scenario checks every spec it
    holds), bounding its run's cost and building its controller then share one
    law instead of making three (a sweep row's tuning, its numpy checks included,
    was about a third of the row's preparation).
    """

    @functools.wraps(make)
    def outer_loop(self: Any) -> _Law:
        law = self.__dict__.get(_LAW)
        if law is None:
            law = make(self)
            if getattr(law, "stateless", False) is True:
                object.__setattr__(self, _LAW, law)
        return law

    return outer_loop


class _LawKept:
    """A spec that keeps its law (:func:`_made_once`) pickles, copies and compares as
    its fields alone: the law is made again where it is needed."""

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop(_LAW, None)
        return state


@dataclass(frozen=True)
class MPCSpec(_LawKept, ControllerSpec):
    """``kind = "mpc"``: analytic MPC, ``k1 = w0^2``, ``k2 = 2 zeta w0`` (Eqs. 19-26)."""

    w0: Tuning | None = None
    zeta: Tuning | None = None
    h: Tuning | None = None
    rho: Tuning | None = None
    kind: ClassVar[str] = "mpc"
    summary: ClassVar[str] = (
        f"analytic MPC, Eqs. 15-26 (default w0 = {DEFAULT_W0:g}, zeta = {DEFAULT_ZETA:g})"
    )
    schema: ClassVar[tuple[Setting, ...]] = (
        _W0,
        _ZETA,
        Setting("h", "MPC horizon [s] (with --rho)", "--h", above=0.0, maximum=1e3),
        Setting("rho", "MPC velocity-error weight [s^2]", "--rho", above=0.0, maximum=1e6),
    )
    alternatives: ClassVar = (("h", "rho"), ("w0", "zeta"))
    report_keys: ClassVar[tuple[str, ...]] = ("h", "rho")

    @_made_once
    def outer_loop(self) -> AnalyticMPC:
        from twolink_pin.controllers.analytic_mpc import AnalyticMPC

        if self.h is not None or self.rho is not None:
            return AnalyticMPC(self.h, self.rho)
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        zeta = DEFAULT_ZETA if self.zeta is None else self.zeta
        return AnalyticMPC.from_damping(zeta=zeta, w0=w0)

    def default_label(self) -> str:
        if self.h is not None:
            return f"MPC (h = {format_tuning(self.h)}, rho = {format_tuning(self.rho)})"
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        zeta = DEFAULT_ZETA if self.zeta is None else self.zeta
        return f"MPC (w0 = {format_tuning(w0)}, zeta = {format_tuning(zeta)})"


@dataclass(frozen=True)
class LQSpec(_LawKept, ControllerSpec):
    """``kind = "lq"``: LQ regulator with ``Q = diag(1, 0)``, ``k1 = R^-1/2`` (Eq. 37)."""

    R: Tuning | None = None
    kind: ClassVar[str] = "lq"
    summary: ClassVar[str] = "LQ regulator, Eqs. 29-37 (default R = 1/150)"
    schema: ClassVar[tuple[Setting, ...]] = (
        Setting("R", "LQ control weight [s^4] (e.g. 1/150)", "--R", above=0.0, maximum=1e12),
    )
    report_keys: ClassVar[tuple[str, ...]] = ("R",)

    @_made_once
    def outer_loop(self) -> LQRegulator:
        from twolink_pin.controllers.lq_regulator import LQRegulator

        return LQRegulator(DEFAULT_R if self.R is None else self.R)

    def default_label(self) -> str:
        R = DEFAULT_R if self.R is None else self.R
        if isinstance(R, float) and R < 1 and abs(1 / R - round(1 / R)) < 1e-9:
            return f"LQ (R = 1/{round(1 / R)})"
        return f"LQ (R = {format_tuning(R)})"


@dataclass(frozen=True)
class PDSpec(_LawKept, ControllerSpec):
    """``kind = "pd"``: ``v = kp e + kd de``, or ``kp = w0^2``, ``kd = 2 zeta w0``."""

    kp: Tuning | None = None
    kd: Tuning | None = None
    w0: Tuning | None = None
    zeta: Tuning | None = None
    kind: ClassVar[str] = "pd"
    summary: ClassVar[str] = f"PD, Eq. 11 (default w0 = {DEFAULT_W0:g}, zeta = 1)"
    schema: ClassVar[tuple[Setting, ...]] = (
        Setting("kp", "PD position gain k1 [1/s^2]", "--kp", above=0.0, maximum=1e8),
        Setting("kd", "PD velocity gain k2 [1/s]", "--kd", minimum=0.0, maximum=1e6),
        _W0,
        _ZETA,
    )
    alternatives: ClassVar = (("kp", "kd"), ("w0", "zeta"))

    @_made_once
    def outer_loop(self) -> PD:
        from twolink_pin.controllers.pd import PD

        if self.kp is not None or self.kd is not None:
            return PD(self.kp, self.kd)
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        return PD.from_natural_frequency(w0, 1.0 if self.zeta is None else self.zeta)

    def default_label(self) -> str:
        if self.kp is not None:
            return f"PD (kp = {format_tuning(self.kp)}, kd = {format_tuning(self.kd)})"
        w0 = DEFAULT_W0 if self.w0 is None else self.w0
        zeta = 1.0 if self.zeta is None else self.zeta
        return f"PD (w0 = {format_tuning(w0)}, zeta = {format_tuning(zeta)})"


#: Every controller kind, by its ``kind`` name: the one list that ``simulate``,
#: scenario files, ``compare``, sweeps and reports read.
CONTROLLER_KINDS: dict[str, type[ControllerSpec]] = {
    spec.kind: spec for spec in (MPCSpec, LQSpec, PDSpec, CMPCSpec, PIDSpec, LQISpec, AdaptiveSpec)
}


def register_kind(spec: type[ControllerSpec]) -> type[ControllerSpec]:
    """Register a controller kind (usable as a class decorator); returns ``spec``.

    Raises:
        ValueError: ``spec.kind`` is empty or already registered by another class.
    """
    if not spec.kind or CONTROLLER_KINDS.get(spec.kind, spec) is not spec:
        raise ValueError(f"controller kind {spec.kind!r} is empty or already registered")
    CONTROLLER_KINDS[spec.kind] = spec
    return spec


def unregister_kind(kind: str) -> None:
    """Remove a registered kind (for tests that register one of their own)."""
    CONTROLLER_KINDS.pop(kind, None)


def controller_from_table(entry: dict, where: Where) -> ControllerSpec:
    """One ``[[controllers]]`` table as a typed spec of its kind (labels are filled in later)."""
    kind = f.text(entry, "kind", where, choices=tuple(CONTROLLER_KINDS))
    if kind is None:
        raise where.child("kind").error(f"missing (expected one of {', '.join(CONTROLLER_KINDS)})")
    return CONTROLLER_KINDS[kind].from_table(entry, where)


__all__ = [
    "COMMON_KEYS",
    "CONTROLLER_KINDS",
    "CMPCSpec",
    "ControllerSpec",
    "LQSpec",
    "MPCSpec",
    "PDSpec",
    "Setting",
    "controller_from_table",
    "register_kind",
    "unregister_kind",
    "with_default_label",
]
