"""``simulate``'s controller flags, read from the registry of controller kinds.

``--controller`` takes every kind of
:data:`twolink_pin.studies.controller_specs.CONTROLLER_KINDS`, and each kind's
declared settings with a flag become tuning flags (a flag two kinds declare,
``--w0``, is added once). :func:`controller_spec` turns the flags given into the
chosen kind's spec; a flag of another kind is refused by name.
"""

from __future__ import annotations

from collections.abc import Callable

from ..studies.controller_spec import ControllerSpec, Setting
from ..studies.controller_specs import CONTROLLER_KINDS
from ..studies.fields import Where
from ._args import UsageError, number, positive, whole

#: The controller's place in the scenario that ``simulate`` makes.
CONTROLLER_KEY: str = "controllers[0]"


def _flag_settings() -> dict[str, tuple[Setting, list[str]]]:
    """Every flag of the registry: its (first) declaration and the kinds that take it."""
    out: dict[str, tuple[Setting, list[str]]] = {}
    for kind, spec in CONTROLLER_KINDS.items():
        for setting in spec.schema:
            if setting.flag is not None:
                out.setdefault(setting.flag, (setting, []))[1].append(kind)
    return out


def _dest(flag: str) -> str:
    return flag.removeprefix("--").replace("-", "_")


def add_controller_arguments(parser, default: str = "mpc") -> None:
    """``--controller`` and the tuning flags of every registered kind."""
    parser.add_argument(
        "--controller", choices=tuple(CONTROLLER_KINDS), default=default,
        help=f"the controller kind (described above; default {default})",
    )  # fmt: skip
    tune = parser.add_argument_group("tuning (the flags of each --controller)")
    for flag, (setting, kinds_of) in _flag_settings().items():
        kwargs: dict = {"dest": _dest(flag), "help": f"{setting.help} ({', '.join(kinds_of)})"}
        if setting.metavar is not None:
            kwargs["metavar"] = setting.metavar
        if setting.value == "boolean":  # a flag without a value: true when given
            kwargs.update(action="store_const", const=True, default=None)
        elif setting.value == "text":
            kwargs["choices"] = setting.choices
        elif setting.value == "integer":
            kwargs["type"] = whole
        else:
            kwargs["type"] = positive if setting.flag_positive else number
            if setting.value == "tuning":
                kwargs["nargs"] = "+"
        tune.add_argument(flag, **kwargs)


def controller_flags(kind: str) -> dict[str, str]:
    """The keys of ``kind`` that have a flag, as ``{key: flag}``."""
    return {s.key: s.flag for s in CONTROLLER_KINDS[kind].schema if s.flag is not None}


def controller_spec(args, names: Callable[[str], str] | None = None) -> ControllerSpec:
    """The spec of ``--controller`` from its flags (checked as the kind checks them).

    ``names``: how scenario keys are named in its messages (the flags).

    Raises:
        UsageError: a tuning flag of another kind.
        ScenarioError: a value the kind refuses (at ``controllers[0].<key>``).
    """
    kind = args.controller
    own = controller_flags(kind)
    for flag in _flag_settings():
        if flag not in own.values() and getattr(args, _dest(flag), None) is not None:
            takes = ", ".join(sorted(own.values())) or "no tuning flag"
            raise UsageError(f"{flag} does not apply to --controller {kind} (it takes {takes})")
    values = {}
    for key, flag in own.items():
        value = getattr(args, _dest(flag), None)
        if isinstance(value, list):
            value = value[0] if len(value) == 1 else tuple(value)
        values[key] = value
    where = Where("<scenario>", CONTROLLER_KEY)
    return CONTROLLER_KINDS[kind].from_flags(values, where, names)


__all__ = [
    "CONTROLLER_KEY",
    "add_controller_arguments",
    "controller_flags",
    "controller_spec",
]
