"""What a controller kind declares: its keys, their bounds and flags, its label and its law.

A controller kind is one frozen dataclass deriving from :class:`ControllerSpec`.
Its fields are the keys of its ``[[controllers]]`` table (besides ``kind``,
``label`` and ``feedforward``), and its class variables declare everything
the rest of the package reads from it:

- ``kind``: the name in scenario files (``kind = "mpc"``) and in
  ``simulate --controller``;
- ``summary``: one line for ``simulate --help`` (the law and its source);
- ``schema``: one :class:`Setting` per field: the key's type (a per-joint
  ``tuning``, a ``number``, an ``integer``, a ``text`` with ``choices`` or a
  ``boolean``, ``true``/``false`` in a file and a flag without a value),
  its bounds in a scenario file, and its command-line flag with its help;
- ``alternatives``: two pairs of keys that tune the law in two exclusive ways
  (``h``/``rho`` or ``w0``/``zeta``), each pair given whole;
- ``report_keys``: the law's parameters that ``simulate`` reports per joint
  (besides the gains ``k1``, ``k2`` of a linear law).

and its methods: :meth:`ControllerSpec.outer_loop` (the outer loop wrapped in
computed torque ``tau = M(q) v + C(q, qd) + G(q)``, Guechi et al., Eq. 8) or
:meth:`ControllerSpec.build` for a controller of another form, and
:meth:`ControllerSpec.default_label`. Reading a table, checking a spec built
in Python, writing it back and the command-line flags all follow from these
declarations (:meth:`ControllerSpec.from_table`, :meth:`ControllerSpec.checked`,
:meth:`ControllerSpec.to_dict`); the registry of kinds is
:data:`twolink_pin.studies.controller_specs.CONTROLLER_KINDS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from twolink_pin.controllers.exceptions import ControllerError

from ..exceptions import ScenarioError
from . import fields as f
from .fields import Tuning, Where

if TYPE_CHECKING:  # the laws are imported when one is built, not to declare a kind
    from twolink_pin.controllers import Controller, OuterLoop

#: The keys every controller table has besides its settings.
COMMON_KEYS: tuple[str, ...] = ("kind", "label", "feedforward")


@dataclass(frozen=True)
class Setting:
    """One key of a controller kind, in a scenario file and on the command line.

    Attributes:
        key: the TOML key and the spec's field (``"w0"``).
        help: the flag's help (the quantity and its unit).
        flag: the ``simulate`` flag (``"--w0"``), or ``None`` for a key of files only.
        value: ``"tuning"`` (one number for every joint or one per joint),
            ``"number"``, ``"integer"`` (a whole number), ``"text"`` (one of ``choices``)
            or ``"boolean"`` (``true``/``false`` in a file; on the command line a flag
            that takes no value and sets ``true``).
        above: strict lower bound in a file, or ``None``.
        minimum: lower bound in a file, or ``None``.
        maximum: upper bound in a file, or ``None``.
        choices: the accepted texts of a ``"text"`` setting.
        metavar: the flag's value name in the help.
        flag_positive: the flag refuses values <= 0 as it is parsed (the law
            itself would only say so after the robot is loaded).
    """

    key: str
    help: str
    flag: str | None = None
    value: Literal["tuning", "number", "integer", "text", "boolean"] = "tuning"
    above: float | None = None
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    metavar: str | None = None
    flag_positive: bool = False

    def read(self, entry: dict, where: Where) -> Any:
        """The typed value of this key in ``entry`` (``None`` when absent), checked."""
        bounds = {"above": self.above, "minimum": self.minimum, "maximum": self.maximum}
        if self.value == "tuning":
            return f.tuning(entry, self.key, where, **bounds)
        if self.value == "text":
            return f.text(entry, self.key, where, choices=self.choices or None)
        if self.value == "boolean":
            return f.flag(entry, self.key, where, None)
        value = f.number(entry, self.key, where, None, **bounds)
        if self.value == "integer" and value is not None:
            if not float(value).is_integer():
                low = self.minimum if self.minimum is not None else 0
                raise where.child(self.key).error(
                    f"expected a whole number >= {low:g}, got {value:g}"
                )
            return int(value)
        return value


def format_tuning(value: Tuning | None) -> str:
    """``3.5`` -> ``"3.5"``, ``(3, 4)`` -> ``"[3, 4]"`` (for default labels)."""
    try:
        if isinstance(value, tuple):
            return "[" + ", ".join(f"{x:.4g}" for x in value) + "]"
        return f"{value:.4g}"
    except (TypeError, ValueError):  # a value not checked yet (a spec built in Python)
        return str(value)


@dataclass(frozen=True)
class ControllerSpec:
    """Common part of every controller entry (see the module docstring for a new kind).

    Attributes:
        label: the name shown in tables, plots and replays (unique in a scenario).
        feedforward: use the reference's velocity and acceleration in the outer
            loop; ``None``: as ``[reference].feedforward`` says.
    """

    label: str = ""
    feedforward: bool | None = None

    kind: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    schema: ClassVar[tuple[Setting, ...]] = ()
    alternatives: ClassVar[tuple[tuple[str, str], tuple[str, str]] | None] = None
    report_keys: ClassVar[tuple[str, ...]] = ()
    #: Command-line values are checked by the law first, whose messages state its
    #: ranges (``--w0 = 0.0 is invalid: expected ... in [0.0001, 10000] [rad/s]``);
    #: ``False``: by the declared bounds first, as in a file.
    flags_checked_by_law: ClassVar[bool] = True

    # ------------------------------------------------------------ the law
    def outer_loop(self) -> OuterLoop:
        """The outer loop of a computed-torque law (kinds that are one)."""
        raise NotImplementedError(f"{type(self).__name__} has no outer loop of its own")

    def build(self, model) -> Controller:
        """The controller acting on the controller's ``model`` (a ``RobotDynamics``)."""
        from twolink_pin.controllers.computed_torque import ComputedTorque

        try:
            return ComputedTorque(model, self.outer_loop())
        except ControllerError as error:
            raise ScenarioError("<scenario>", f"controllers.{self.label}", str(error)) from error

    def check_law(self, where: Where) -> None:
        """What the law itself refuses (``zeta <= sqrt(2)/2`` for the MPC), robot-free.

        Raises:
            ScenarioError: at ``where.<key>`` when the law names one of the keys, else at
                ``where``; the law's error is its ``__cause__`` (name, value, expected).
        """
        try:
            self._make_law()
        except ControllerError as error:
            name = getattr(error, "name", "")
            reason = getattr(error, "expected", None)
            if name in self.keys() and reason is not None:
                raise where.child(name).error(
                    f"expected {reason}, got {getattr(error, 'value', '')}"
                ) from error
            raise where.error(str(error)) from error

    def _make_law(self) -> object:
        """Construct what the law checks on its own (the outer loop by default)."""
        return self.outer_loop()

    def default_label(self) -> str:
        """The label of an entry without one (it follows the tuning)."""
        return self.kind.upper()

    # ------------------------------------------------------------ run costs
    def own_period(self) -> tuple[str, float] | None:
        """``(key, period [s])`` of a controller that keeps state and runs every period of
        its own when the scenario gives no control rate; ``None`` for a law evaluated
        wherever the simulator asks."""
        return None

    def check_run_cost(
        self, periods: int, nv: int, source: str, where: str, names: Callable[[str], str]
    ) -> None:
        """Refuse a run of ``periods`` control periods on ``nv`` joints that this kind
        bounds of its own (nothing by default).

        Raises:
            ScenarioError: at ``<where>.<key>``, named by ``names``.
        """

    # ------------------------------------------------------------ reports
    def joint_report(self, report: dict, nv: int) -> dict:
        """``simulate``'s controller report: ``name`` (the kind), the gains ``k1`` [1/s^2]
        and ``k2`` [1/s] and :attr:`report_keys`, one value per joint.

        ``report``: the controller's own (``Controller.describe()``).
        """
        import numpy as np

        out: dict = {"name": self.kind}
        for key in ("k1", "k2", *self.report_keys):
            if key in report:
                out[key] = np.broadcast_to(np.asarray(report[key], float), (nv,)).tolist()
        return out

    # ------------------------------------------------------------ the data
    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The keys of the kind's table besides ``kind``, ``label`` and ``feedforward``."""
        return tuple(s.key for s in cls.schema)

    @classmethod
    def numeric_keys(cls) -> tuple[str, ...]:
        """The keys a sweep may vary (numbers, not texts or booleans)."""
        return tuple(s.key for s in cls.schema if s.value in ("tuning", "number", "integer"))

    def to_dict(self) -> dict:
        """The TOML/JSON form (``kind`` first, absent settings left out)."""
        out: dict = {"kind": self.kind}
        if self.label and self.label != self.default_label():  # a default one follows the tuning
            out["label"] = self.label
        for key, value in asdict(self).items():
            if key not in ("label", "kind") and value is not None:
                out[key] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_table(cls, entry: dict, where: Where) -> ControllerSpec:
        """One ``[[controllers]]`` table of this kind, checked: keys, types and bounds,
        the alternatives, then the law."""
        f.check_keys(entry, (*COMMON_KEYS, *cls.keys()), where)
        values = {s.key: s.read(entry, where) for s in cls.schema}
        cls.check_alternatives(values, where)
        spec = cls(
            label=f.text(entry, "label", where, default=""),
            feedforward=f.flag(entry, "feedforward", where, None),
            **values,
        )
        spec.check_law(where)
        return spec

    def checked(self, where: Where) -> ControllerSpec:
        """This spec (built in Python) checked like a file's table, with the readers' types."""
        data = self.to_dict()
        if self.label:
            data["label"] = self.label
        return type(self).from_table(data, where)

    @classmethod
    def from_flags(
        cls, values: dict, where: Where, names: Callable[[str], str] | None = None
    ) -> ControllerSpec:
        """A spec from command-line values (already typed by the parser), checked.

        The law first when :attr:`flags_checked_by_law` (its messages state its
        ranges), then everything a file's table is checked for; a refusal of the law
        that names none of the keys comes after the declared bounds, which name one.
        ``names``: how the keys at ``where`` are named in messages (the flags).
        """
        if cls.flags_checked_by_law:
            cls.check_alternatives(values, where, names)
            try:
                cls(**values).check_law(where)
            except ScenarioError as error:
                if error.key == where.key:
                    cls(**values).checked(where)
                raise
        return cls(**values).checked(where)

    @classmethod
    def check_alternatives(
        cls, values: dict, where: Where, names: Callable[[str], str] | None = None
    ) -> None:
        """The two ways of tuning the law exclude each other, and each pair goes whole.

        ``names``: how the keys at ``where`` are named in the message (the keys themselves).
        """
        if cls.alternatives is None:
            return

        def name(key: str) -> str:
            return key if names is None else names(where.child(key).key)

        (a, b), (c, d) = cls.alternatives
        direct = [k for k in (a, b) if values.get(k) is not None]
        tuned = [k for k in (c, d) if values.get(k) is not None]
        if direct and tuned:
            raise where.child(direct[0]).error(
                f"give either {name(a)}/{name(b)} or {name(c)}/{name(d)}, not both "
                f"(got {name(direct[0])} and {name(tuned[0])})"
            )
        if len(direct) == 1:
            missing = b if direct[0] == a else a
            raise where.child(missing).error(f"missing: {name(a)} and {name(b)} go together")


def with_default_label(spec: ControllerSpec) -> ControllerSpec:
    """The spec with its label filled in from its tuning when it has none."""
    if spec.label:
        return spec
    values = {fl.name: getattr(spec, fl.name) for fl in fields(spec)}
    return type(spec)(**{**values, "label": spec.default_label()})


__all__ = [
    "COMMON_KEYS",
    "ControllerSpec",
    "Setting",
    "format_tuning",
    "with_default_label",
]
