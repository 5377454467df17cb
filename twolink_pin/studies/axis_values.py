"""The values of one sweep axis, as typed: ``a:b:step``, ``a:b``, ``a,b,c`` or ``a``.

:func:`parse_values` reads them with the project's one number parser
(:func:`twolink_pin.numbers.parse_exact`: ASCII decimals, e-notation, one
fraction bar at most) in exact rational arithmetic, so that ``0:0.3:0.1`` ends
at 0.3, not 0.30000000000000004. A range is a :class:`ValueRange`: its length
is known at once and its values are made when first read, so that a grid too
large to run is refused from its axes' sizes before any value is computed
(:meth:`twolink_pin.studies.grid.Grid.count`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

from ..exceptions import ParameterError
from ..numbers import NumberSyntaxError, parse_exact, parse_integer

#: Values above which one axis is refused outright (a range's values are made only
#: when read, but an axis of more is no study: a grid of 1e6 rows is the limit).
MAX_AXIS_VALUES: int = 1_000_000
#: How close (in steps) ``b`` must be to ``a + k step`` to be included in ``a:b:step``.
RANGE_TOLERANCE: float = 1e-9

#: A grid value: ``int`` when typed as a whole number, else ``float``.
Value = int | float


def parse_values(spec: str, name: str = "--param") -> Sequence[Value]:
    """The values of ``a:b:step``, ``a:b``, ``a,b,c`` or ``a`` (see the module docstring).

    A range is a :class:`ValueRange`: its length is known at once and its values
    are made when first read, so a grid too large to run is refused from its axes'
    sizes (:meth:`Grid.count`) before any value is computed.
    """
    spec = spec.strip()
    if not spec:
        raise ParameterError(name, spec, "values: a:b:step, a:b, a,b,c or one number")
    if ":" in spec:
        parts = [p.strip() for p in spec.split(":")]
        if len(parts) not in (2, 3):
            raise ParameterError(name, spec, "a range a:b:step (or a:b, step 1)")
        start, stop = _exact(parts[0], name, spec), _exact(parts[1], name, spec)
        step = _exact(parts[2], name, spec) if len(parts) == 3 else Fraction(1)
        if step == 0:
            raise ParameterError(name, spec, "a non-zero step")
        if (stop - start) * step < 0:
            raise ParameterError(
                name,
                spec,
                f"a step whose sign goes from {parts[0]} to {parts[1]} (here {parts[-1]})",
            )
        ratio = (stop - start) / step
        count = math.floor(ratio + Fraction(RANGE_TOLERANCE)) + 1
        if count > MAX_AXIS_VALUES:
            raise ParameterError(name, spec, f"at most {MAX_AXIS_VALUES:.0e} values on one axis")
        return ValueRange(start, step, count, all(_is_whole_literal(p) for p in parts))
    items = [p.strip() for p in spec.split(",")]
    whole = all(_is_whole_literal(p) for p in items)
    return tuple(_value(_exact(p, name, spec), whole) for p in items)


class ValueRange(Sequence):
    """The values ``start + k step`` for ``k = 0 .. count - 1``, exact, made when first read.

    Each value is the float nearest the exact rational one (``int`` when every
    bound was typed as a whole number and the value is whole): the numerators
    over one common denominator, divided once. Equal to the tuple of its values.
    """

    def __init__(self, start: Fraction, step: Fraction, count: int, whole: bool) -> None:
        den = math.lcm(start.denominator, step.denominator)
        self._start = start.numerator * (den // start.denominator)
        self._step = step.numerator * (den // step.denominator)
        self._den, self._count, self._whole = den, int(count), whole
        self._values: tuple[Value, ...] | None = None

    def __len__(self) -> int:
        return self._count

    def _made(self) -> tuple[Value, ...]:
        if self._values is None:
            a, s, d = self._start, self._step, self._den
            if self._whole and d == 1:
                self._values = tuple(range(a, a + s * self._count, s))
            else:
                self._values = tuple((a + k * s) / d for k in range(self._count))
        return self._values

    def __getitem__(self, index):  # type: ignore[override]
        return self._made()[index]

    def __iter__(self):
        return iter(self._made())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, (ValueRange, tuple)):
            return len(self) == len(other) and self._made() == tuple(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self._made())

    def __repr__(self) -> str:
        return f"ValueRange({self._count} values)"


def _exact(text: str, name: str, spec: str) -> Fraction:
    """``text`` as an exact fraction (the project's one number parser)."""
    try:
        return parse_exact(text)
    except NumberSyntaxError as error:
        raise ParameterError(name, spec, str(error).removeprefix("expected ")) from None


def _is_whole_literal(text: str) -> bool:
    try:
        parse_integer(text)
    except NumberSyntaxError:
        return False
    return True


def _value(x: Fraction, whole: bool) -> Value:
    return int(x) if whole and x.denominator == 1 else float(x)


__all__ = ["MAX_AXIS_VALUES", "RANGE_TOLERANCE", "Value", "ValueRange", "parse_values"]
