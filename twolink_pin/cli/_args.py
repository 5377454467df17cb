"""Argument parsing helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math
import re
from fractions import Fraction


class UsageError(Exception):
    """A command-line mistake; reported as one line with exit status 2."""


#: What argparse must take for a negative number, not an option: -1, -.5, -1e-3, -2.5E+1.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


class ArgumentParser(argparse.ArgumentParser):
    """An ``argparse`` parser whose errors are one line (no usage dump).

    It also reads ``-1e-3`` as a negative number (plain argparse takes it for an
    option and then complains that ``--q0`` got no value).
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: error: {message} (see {self.prog} --help)")


def number(text: str) -> float:
    """A finite float; fractions such as ``1/150`` are accepted."""
    try:
        value = float(Fraction(text)) if "/" in text else float(text)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite float > 0."""
    value = number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def one_or_list(values: list[float] | None) -> float | list[float] | None:
    """A scalar when one value was given, else the list."""
    if values is None:
        return None
    return values[0] if len(values) == 1 else list(values)
