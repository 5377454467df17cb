"""Reading numbers typed by a user: decimals, e-notation and fractions (``1/150``).

One parser for the command line, scenario files (numbers written as strings)
and sweep axes, so that ``--R 1/150``, ``R = "1/150"`` and
``--param controllers.lq.R=1/150`` mean the same and fail the same way.

The syntax is strict: an optional sign, ASCII digits with at most one decimal
point, an optional exponent (``e-3``), and at most one fraction bar with a
number of that form on each side (``-3/-4``); spaces around the text and the
bar are ignored. Nothing else is a number: no digit separators (``1_50``), no
digits of other scripts (``\u0661\u0665\u0660``), no second bar (``1/2/3``), no
``inf``/``nan``, no hexadecimal. A magnitude above :data:`MAX_MAGNITUDE` is
refused before anything large is computed (``1e999999999`` costs nothing).
"""

from __future__ import annotations

import decimal
import re

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:
    from fractions import Fraction

#: Largest magnitude accepted for any typed number (beyond it nothing physical remains).
MAX_MAGNITUDE: float = 1e15
#: Longest numeric text accepted (a fraction with thousands of digits is not a tuning).
MAX_TEXT_LENGTH: int = 64
#: Below this decimal exponent a typed number is 0, as ``float()`` reads it (below 5e-324).
_UNDERFLOW_EXPONENT: int = -400
#: Above this decimal exponent a denominator is refused (its exact value is not computed).
_OVERFLOW_EXPONENT: int = 400

_DECIMAL = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_NUMBER = re.compile(rf"\s*({_DECIMAL})\s*(?:/\s*({_DECIMAL})\s*)?", re.ASCII)
_INTEGER = re.compile(r"\s*([+-]?[0-9]+)\s*", re.ASCII)
_NON_FINITE = re.compile(r"\s*[+-]?(inf|infinity|nan)\s*", re.IGNORECASE)
#: Decimal arithmetic for the magnitude checks: exponents of any size, no traps.
_CONTEXT = decimal.Context(
    prec=80, Emax=decimal.MAX_EMAX, Emin=decimal.MIN_EMIN, traps=[decimal.InvalidOperation]
)
_LIMIT = decimal.Decimal(MAX_MAGNITUDE)


class NumberSyntaxError(ValueError):
    """The text is not a number (the message says what was expected)."""


def _parts(text: str) -> tuple[decimal.Decimal, decimal.Decimal | None]:
    """The numerator and the denominator (``None``: no bar) of ``text``, checked."""
    if not isinstance(text, str):
        raise NumberSyntaxError(f"expected a number, got {text!r}")
    if len(text.strip()) > MAX_TEXT_LENGTH:
        raise NumberSyntaxError(
            f"expected a number of at most {MAX_TEXT_LENGTH} characters, got {len(text)}"
        )
    match = _NUMBER.fullmatch(text)
    if match is None:
        if _NON_FINITE.fullmatch(text):
            raise NumberSyntaxError(f"expected a finite number, got {text!r}")
        raise NumberSyntaxError(f"expected a number, got {text!r}")
    num = decimal.Decimal(match.group(1))
    den = None if match.group(2) is None else decimal.Decimal(match.group(2))
    if den is not None and den.is_zero():
        raise NumberSyntaxError(f"expected a number, got {text!r} (division by zero)")
    if den is not None and den.adjusted() > _OVERFLOW_EXPONENT:
        raise NumberSyntaxError(
            f"expected a fraction of numbers below 1e{_OVERFLOW_EXPONENT}, got {text!r}"
        )
    bound = _LIMIT if den is None else _CONTEXT.multiply(_LIMIT, den.copy_abs())
    if _CONTEXT.compare(num.copy_abs(), bound) > 0:
        raise NumberSyntaxError(f"expected a number of magnitude <= 1e15, got {text!r}")
    return num, den


def _exact(value: decimal.Decimal) -> Fraction:
    from fractions import Fraction  # only for a fraction bar or an exact value (start-up)

    if value.is_zero() or value.adjusted() < _UNDERFLOW_EXPONENT:
        return Fraction(0)
    return Fraction(value)


def parse_exact(text: str) -> Fraction:
    """The exact rational value of ``text`` (the module docstring's syntax).

    Raises:
        NumberSyntaxError: not a number, a zero denominator, or a magnitude
            above :data:`MAX_MAGNITUDE`.
    """
    num, den = _parts(text)
    if den is None:
        return _exact(num)
    divisor = _exact(den)
    if divisor == 0:  # a denominator below 1e-400
        raise NumberSyntaxError(f"expected a number, got {text!r} (division by zero)")
    return _exact(num) / divisor


def parse_number(text: str) -> float:
    """A finite float from ``text``: ``3.5``, ``-1e-3``, ``1/150``, ``-1/2``.

    The float nearest the exact value (``float()`` of a decimal, the correctly
    rounded quotient of a fraction).

    Raises:
        NumberSyntaxError: not a number (the module docstring's syntax), a zero
            denominator, or a magnitude above :data:`MAX_MAGNITUDE`.
    """
    num, den = _parts(text)
    if den is None:
        return 0.0 if num.adjusted() < _UNDERFLOW_EXPONENT else float(num)
    return float(parse_exact(text))


def parse_integer(text: str) -> int:
    """A whole number from ``text``: an optional sign and ASCII digits (``42``, ``-3``).

    Raises:
        NumberSyntaxError: anything else (``1.5``, ``1_000``, digits of other scripts),
            or more than :data:`MAX_TEXT_LENGTH` characters.
    """
    if not isinstance(text, str):
        raise NumberSyntaxError(f"expected a whole number, got {text!r}")
    if len(text.strip()) > MAX_TEXT_LENGTH:
        raise NumberSyntaxError(
            f"expected a whole number of at most {MAX_TEXT_LENGTH} characters, got {len(text)}"
        )
    match = _INTEGER.fullmatch(text)
    if match is None:
        raise NumberSyntaxError(f"expected a whole number, got {text!r}")
    return int(match.group(1))


__all__ = [
    "MAX_MAGNITUDE",
    "MAX_TEXT_LENGTH",
    "NumberSyntaxError",
    "parse_exact",
    "parse_integer",
    "parse_number",
]
