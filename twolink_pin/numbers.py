"""Reading numbers typed by a user: decimals, e-notation and fractions (``1/150``).

One parser for the command line and for scenario files, so that ``--R 1/150``
and ``R = "1/150"`` mean the same and fail the same way. Huge fractions
(``1`` followed by 400 zeros over 1) are refused as out of range instead of
overflowing.
"""

from __future__ import annotations

import math
from fractions import Fraction

#: Largest magnitude accepted for any typed number (beyond it nothing physical remains).
MAX_MAGNITUDE: float = 1e15
#: Longest numeric text accepted (a fraction with thousands of digits is not a tuning).
MAX_TEXT_LENGTH: int = 64


class NumberSyntaxError(ValueError):
    """The text is not a number (the message says what was expected)."""


def parse_number(text: str) -> float:
    """A finite float from ``text``: ``3.5``, ``-1e-3``, ``1/150``, ``-1/2``.

    Raises:
        NumberSyntaxError: not a number, a zero denominator, not finite, or a
            magnitude above :data:`MAX_MAGNITUDE`.
    """
    stripped = text.strip()
    if not stripped or len(stripped) > MAX_TEXT_LENGTH:
        raise NumberSyntaxError(f"expected a number, got {text!r}")
    try:
        if "/" in stripped:
            num, _, den = stripped.partition("/")
            fraction = Fraction(num.strip()) / Fraction(den.strip())
            if abs(fraction) > MAX_MAGNITUDE:
                raise NumberSyntaxError(f"expected a number of magnitude <= 1e15, got {text!r}")
            value = float(fraction)
        else:
            value = float(stripped)
    except ZeroDivisionError:
        raise NumberSyntaxError(f"expected a number, got {text!r} (division by zero)") from None
    except (ValueError, OverflowError):
        raise NumberSyntaxError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise NumberSyntaxError(f"expected a finite number, got {text!r}")
    if abs(value) > MAX_MAGNITUDE:
        raise NumberSyntaxError(f"expected a number of magnitude <= 1e15, got {text!r}")
    return value
