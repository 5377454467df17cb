"""Errors raised by :mod:`twolink_pin`.

Every error of the package derives from :class:`TwoLinkPinError`; the CLI turns
any of them into one line on stderr and exit status 2. Subclasses also derive
from the matching built-in (``ValueError``, ``FileNotFoundError``...) so that
callers who do not know this package can still catch them.
"""

from __future__ import annotations

from typing import Any

from twolink_pin.controllers.exceptions import InvalidParameterError

from .messages import printable


class TwoLinkPinError(Exception):
    """Root of every error raised by twolink_pin.

    Its text is one printable line whatever the user typed: control characters,
    line breaks and undecodable bytes of the values it quotes are escaped
    (:func:`twolink_pin.messages.printable`).
    """

    def __str__(self) -> str:
        return printable(super().__str__())


class ParameterError(TwoLinkPinError, InvalidParameterError):
    """A parameter has a value outside what is accepted.

    The same error as :class:`twolink_pin.controllers.InvalidParameterError` (so either
    ``except`` clause catches it), raised by this package.

    Attributes:
        name: the parameter, as the user spelled it (``"--w0"``, ``"q0"``).
        value: the offending value.
        expected: what would have been accepted, in words.
    """


class UrdfError(TwoLinkPinError, ValueError):
    """A URDF file is missing, does not parse, or describes an unusable robot.

    Attributes:
        path: the file at fault.
        reason: what is wrong with it, naming the link or joint where known.
    """

    def __init__(self, path: Any, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"URDF {path}: {reason}")


class UrdfNotFoundError(UrdfError, FileNotFoundError):
    """The URDF file does not exist."""

    def __init__(self, path: Any) -> None:
        super().__init__(path, "no such file")


class SimulationDiverged(TwoLinkPinError, RuntimeError):
    """The closed loop left the region where the simulation is meaningful.

    Attributes:
        time: simulation time [s] at which divergence was detected.
        reason: which quantity was not finite or exceeded which bound.
    """

    def __init__(self, time: float, reason: str) -> None:
        self.time = time
        self.reason = reason
        super().__init__(f"closed loop diverged at t = {time:.4g} s: {reason}")


class TrajectoryFileError(TwoLinkPinError, ValueError):
    """A trajectory file (CSV/NPZ) cannot be read or does not have the expected columns."""

    def __init__(self, path: Any, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"trajectory file {path}: {reason}")


class OutputPathError(TwoLinkPinError, OSError):
    """An output file or folder cannot be written."""

    def __init__(self, path: Any, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"cannot write {path}: {reason}")


class ScenarioError(TwoLinkPinError, ValueError):
    """A scenario file (or a value set on a scenario) is not valid.

    The message names the file, the dotted key and what was expected:
    ``paper.toml: controllers[1].R: expected a number > 0, got -1``.

    Attributes:
        source: the scenario file (or ``"<scenario>"`` for one built in Python).
        key: the dotted key at fault (``"plant.friction.viscous"``), or ``""``.
        reason: what was expected and what was found.
    """

    def __init__(self, source: Any, key: str, reason: str) -> None:
        self.source = source
        self.key = key
        self.reason = reason
        where = f"{source}: {key}: " if key else f"{source}: "
        super().__init__(f"{where}{reason}")
