"""Argument parsing shared by the subcommands: the one place where typed numbers are read.

- :func:`number` reads decimals, e-notation and fractions through
  :func:`twolink_pin.numbers.parse_number` (the parser scenario files and sweep
  axes use), so huge fractions are refused, not overflowed, and ``1/2/3``,
  ``1_50`` or digits of other scripts are no number; :func:`whole` reads whole
  numbers (a seed) through :func:`twolink_pin.numbers.parse_integer`;
- :func:`positive`, :func:`number_in` and :func:`replay_speed` add a range,
  stated in the message (``--gravity 1e300``: "expected a number in [0, 1000]
  [m/s^2]");
- :class:`ArgumentParser` reads ``-1/2`` and ``-1e-3`` as negative numbers,
  not as options.

Scenario keys are named by the flags the user typed through the one table of
:mod:`twolink_pin.cli.scenario_args`.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable

from ..numbers import MAX_TEXT_LENGTH, NumberSyntaxError, parse_integer, parse_number


class UsageError(Exception):
    """A command-line mistake; reported as one line with exit status 2."""


#: What argparse must take for a negative number, not an option:
#: -1, -.5, -1e-3, -2.5E+1, -1/2, -3/-4.
_NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?(/-?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?)?$"
)


class ArgumentParser(argparse.ArgumentParser):
    """An ``argparse`` parser whose errors are one line (no usage dump).

    It also reads ``-1e-3`` and ``-1/2`` as negative numbers (plain argparse
    takes them for options and then complains that ``--q0`` got no value).
    Its ``description`` may be a function returning the text: it is called
    when the help is shown (a text that quotes the library's defaults then
    imports the library only for ``--help``).
    """

    def __init__(self, *args, **kwargs) -> None:
        self._building = False
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def add_argument(self, *args, **kwargs):
        return self._built(super().add_argument, *args, **kwargs)

    def add_subparsers(self, **kwargs):
        return self._built(super().add_subparsers, **kwargs)

    def _built(self, add, *args, **kwargs):
        self._building, building = True, self._building
        try:
            return add(*args, **kwargs)
        finally:
            self._building = building

    def _get_formatter(self):
        # Building the parser formats a new argument's metavar (to check it) and the
        # subcommands' prog ("twolink-pin"), neither of which a line width changes;
        # argparse's default width is the terminal's, read through shutil (which
        # loads zlib, bz2 and lzma): only a help or usage text that is shown reads it.
        if self._building:
            return self.formatter_class(prog=self.prog, width=80)
        return super()._get_formatter()

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: error: {message} (see {self.prog} --help)")

    def format_help(self) -> str:
        if callable(self.description):
            self.description = self.description()
        return super().format_help()


def number(text: str) -> float:
    """A finite float; fractions such as ``1/150`` and ``-1/2`` are accepted."""
    if len(text.strip()) > MAX_TEXT_LENGTH:  # not quoted whole: one short line
        raise argparse.ArgumentTypeError(
            f"expected a number of at most {MAX_TEXT_LENGTH} characters, got {_short(text)}"
        )
    try:
        return parse_number(text)
    except NumberSyntaxError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def whole(text: str) -> int:
    """A whole number: an optional sign and ASCII digits (``7``, ``-3``; not ``1_000``, ``1.0``)."""
    try:
        return parse_integer(text)
    except NumberSyntaxError as error:
        message = str(error)
        if len(text.strip()) > MAX_TEXT_LENGTH:
            message = f"expected a whole number of at most {MAX_TEXT_LENGTH} characters"
        expected = message.split(", got")[0]
        raise argparse.ArgumentTypeError(f"{expected}, got {_short(text)}") from None


whole.__name__ = "whole number"  # argparse: "invalid whole number value: ..."


def positive(text: str) -> float:
    """A finite float > 0."""
    value = number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {_short(text)}")
    return value


def number_in(
    low: float, high: float, unit: str = "", *, open_low: bool = False
) -> Callable[[str], float]:
    """An argparse type: a number in ``[low, high]`` (``(low, high]`` with ``open_low``).

    The message states the range and the unit: ``expected a number in
    [0, 1000] [m/s^2], got '1e300'``.
    """
    bracket = "(" if open_low else "["
    where = f"{bracket}{low:g}, {high:g}]" + (f" [{unit}]" if unit else "")

    def parse(text: str) -> float:
        try:
            value = number(text)
        except argparse.ArgumentTypeError:
            value = math.nan
        inside = (low < value if open_low else low <= value) and value <= high
        if not inside:
            raise argparse.ArgumentTypeError(f"expected a number in {where}, got {_short(text)}")
        return value

    parse.__name__ = "number"  # argparse names the type in some messages
    return parse


def replay_speed(text: str) -> float:
    """A replay speed in :data:`~twolink_pin.visualization.replay_limits.SPEED_RANGE`."""
    from ..visualization.replay_limits import SPEED_RANGE

    return number_in(*SPEED_RANGE)(text)


def _short(text: str, limit: int = 40) -> str:
    """``repr(text)``, cut in the middle when long (a 400-digit number is not quoted whole)."""
    if len(text) <= limit:
        return repr(text)
    return repr(text[: limit // 2] + "..." + text[-limit // 4 :]) + f" ({len(text)} characters)"
