"""Straight-line numpy code from a computation traced once with its constants folded.

A recursion over a model (Pinocchio's RNEA in :mod:`.batch_dynamics`) is run
once on :class:`Symbol` values -- one per input row -- and on the model's
numbers as plain Python floats. The arithmetic below folds what the numbers
decide: a product with 0 is 0, with 1 the other factor, a sum with 0 the
other term, two constants their result, a negation is carried as a sign into
the next sum or product (``x - (-y) = x + y``, ``(-x) y = -(x y)``; all exact
in floating point). Each operation left on per-state values becomes one line
of a :class:`Tape`, repeats are reused, and :meth:`Tape.lines` keeps only what
the outputs need, deleting every local after its last use. Evaluated with
numpy arrays of ``N`` states, those lines compute the recursion for all of
them, with the same floating-point operations, in the same order, as the
recursion itself.

Three-vectors are tuples of three such scalars, 3x3 matrices tuples of rows.
"""

from __future__ import annotations

#: Three scalars (constants or symbols).
Vec3 = tuple


class Symbol:
    """A per-state value of the traced recursion: a local of the pass, or its negative.

    Negation is kept as a flag and folded into the next sum or product
    (``x - (-y) = x + y``, ``(-x) y = -(x y)``: exact in floating point), so it
    costs an operation only where a negative value itself is needed.
    """

    __slots__ = ("name", "tape", "negative")

    def __init__(self, name: str, tape: Tape, negative: bool = False) -> None:
        self.name, self.tape, self.negative = name, tape, negative


class Tape:
    """The lines of the compiled pass, one numpy operation each (repeats reused)."""

    def __init__(self) -> None:
        self.constants: dict[str, float] = {}
        self._constant_names: dict[float, str] = {}
        self._known: dict[str, Symbol] = {}
        self._steps: list[tuple[str, str, tuple[str, ...]]] = []  # (local, expression, operands)
        self._locals: set[str] = set()  # the locals made by steps (not inputs or constants)

    def lines(self, outputs: list[str]) -> list[str]:
        """The steps that ``outputs`` depend on (the others, such as the force on
        the base, are dropped), one line each, in order; every local is deleted
        after its last use, so that its memory is reused while it is in cache.
        Also returns the most locals alive at once."""
        needed = set(outputs)
        kept = []
        for step in reversed(self._steps):
            if step[0] in needed:
                needed.update(step[2])
                kept.append(step)
        kept.reverse()
        last_use: dict[str, int] = {}
        for i, (_, _, operands) in enumerate(kept):
            for x in operands:
                last_use[x] = i
        lines = []
        alive = most_alive = 0
        for i, (name, expression, operands) in enumerate(kept):
            lines.append(f"    {name} = {expression}")
            alive += 1
            most_alive = max(most_alive, alive)
            done = sorted(
                {x for x in operands if last_use[x] == i and x not in outputs and x in self._locals}
            )
            if done:
                lines.append(f"    del {', '.join(done)}")
                alive -= len(done)
        return lines, most_alive

    def input(self, name: str) -> Symbol:
        return Symbol(name, self)

    def value(self, x) -> str:
        """The name of ``x`` in the pass (a negative symbol is computed here)."""
        if type(x) is Symbol:
            return self.emit("-{}", Symbol(x.name, self)).name if x.negative else x.name
        name = self._constant_names.get(x)
        if name is None:
            name = self._constant_names[x] = f"k{len(self._constant_names)}"
            self.constants[name] = x
        return name

    def emit(self, template: str, *args) -> Symbol:
        operands = tuple(self.value(x) for x in args)
        expression = template.format(*operands)
        known = self._known.get(expression)
        if known is None:
            name = f"t{len(self._steps)}"
            self._steps.append((name, expression, operands))
            self._locals.add(name)
            known = self._known[expression] = Symbol(name, self)
        return known


def _tape(x, y) -> Tape:
    return x.tape if type(x) is Symbol else y.tape


def _magnitude(x):
    """``(|x| as a term, is negative)`` for a symbol; constants are kept as they are."""
    if type(x) is Symbol and x.negative:
        return Symbol(x.name, x.tape), True
    return x, False


# ----------------------------------------------------------------- folded scalars
def add(x, y):
    if type(x) is float:
        if x == 0.0:
            return y
        if type(y) is float:
            return x + y
    elif type(y) is float and y == 0.0:
        return x
    (bx, nx), (by, ny) = _magnitude(x), _magnitude(y)
    tape = _tape(x, y)
    if nx and ny:
        return neg(tape.emit("{} + {}", bx, by))
    if nx:
        return tape.emit("{} - {}", by, bx)
    if ny:
        return tape.emit("{} - {}", bx, by)
    return tape.emit("{} + {}", bx, by)


def sub(x, y):
    return add(x, neg(y))


def neg(x):
    if type(x) is float:
        return -x
    return Symbol(x.name, x.tape, not x.negative)


def mul(x, y):
    if type(x) is float:
        if x == 0.0:
            return 0.0
        if x == 1.0:
            return y
        if x == -1.0:
            return neg(y)
        if type(y) is float:
            return x * y
    elif type(y) is float:
        if y == 0.0:
            return 0.0
        if y == 1.0:
            return x
        if y == -1.0:
            return neg(x)
    (bx, nx), (by, ny) = _magnitude(x), _magnitude(y)
    product = _tape(x, y).emit("{} * {}", bx, by)
    return neg(product) if nx != ny else product


def cos(x):
    return x.tape.emit("cos({})", x)


def sin(x):
    return x.tape.emit("sin({})", x)


def vadd(a: Vec3, b: Vec3) -> Vec3:
    return (add(a[0], b[0]), add(a[1], b[1]), add(a[2], b[2]))


def vsub(a: Vec3, b: Vec3) -> Vec3:
    return (sub(a[0], b[0]), sub(a[1], b[1]), sub(a[2], b[2]))


def scale(u: Vec3, x) -> Vec3:
    return (mul(u[0], x), mul(u[1], x), mul(u[2], x))


def dot(a: Vec3, b: Vec3):
    return add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (
        sub(mul(a[1], b[2]), mul(a[2], b[1])),
        sub(mul(a[2], b[0]), mul(a[0], b[2])),
        sub(mul(a[0], b[1]), mul(a[1], b[0])),
    )


def rot(R, x: Vec3) -> Vec3:
    """``R x`` (``R`` given by rows)."""
    return (dot(R[0], x), dot(R[1], x), dot(R[2], x))


def rot_t(R, x: Vec3) -> Vec3:
    """``R^T x``."""
    return tuple(  # type: ignore[return-value]
        add(add(mul(R[0][j], x[0]), mul(R[1][j], x[1])), mul(R[2][j], x[2])) for j in range(3)
    )


def matmul(A, B):
    """``A B`` for 3x3 matrices of terms (rows)."""
    return tuple(
        tuple(
            add(add(mul(A[i][0], B[0][j]), mul(A[i][1], B[1][j])), mul(A[i][2], B[2][j]))
            for j in range(3)
        )
        for i in range(3)
    )
