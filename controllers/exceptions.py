"""Errors raised by :mod:`controllers`.

:mod:`controllers` does not depend on :mod:`twolink_pin`, so it has its own
root error, :class:`ControllerError`. The ``twolink-pin`` CLI catches it beside
``twolink_pin.TwoLinkPinError`` and reports either as one line with exit
status 2.
"""

from __future__ import annotations

from typing import Any


class ControllerError(Exception):
    """Root of every error raised by the controllers package."""


class InvalidParameterError(ControllerError, ValueError):
    """A controller parameter (gain, weight, horizon...) is out of range.

    Attributes:
        name: the parameter (``"zeta"``, ``"R"``, ``"k1"``).
        value: the offending value.
        expected: what would have been accepted, in words.
    """

    def __init__(self, name: str, value: Any, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name} = {_short(value)} is invalid: expected {expected}")


class DimensionError(ControllerError, ValueError):
    """An array has the wrong length for the robot it is used with.

    Attributes:
        name: the array (``"q_ref"``, ``"k1"``).
        size: its length.
        expected: the expected length.
    """

    def __init__(self, name: str, size: int, expected: int) -> None:
        self.name = name
        self.size = size
        self.expected = expected
        super().__init__(f"{name} has {size} values, expected {expected}")


def _short(value: Any) -> str:
    """A compact ``repr`` for messages (numpy arrays as plain lists)."""
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        value = tolist()
    return repr(value)
