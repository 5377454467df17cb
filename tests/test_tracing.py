"""Traced straight-line code against the same arithmetic evaluated directly."""

from __future__ import annotations

import numpy as np

from twolink_pin.models.tracing import Tape, add, cos, cross, matmul, mul, neg, rot_t, sin, sub


def compile_outputs(tape, outputs, inputs):
    """The tape's lines as a function of the named inputs (as BatchInverseDynamics does)."""
    names = [tape.value(x) for x in outputs]
    body, _ = tape.lines(names)
    source = "\n".join([f"def f({', '.join(inputs)}):", *body, f"    return [{', '.join(names)}]"])
    namespace = {"cos": np.cos, "sin": np.sin, **tape.constants}
    exec(compile(source, "<test>", "exec"), namespace)  # noqa: S102
    return namespace["f"], body


R = ((0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0))  # a rotation of 0 and +-1 entries


def traced(a, b):
    c, s = cos(a), sin(a)
    u = (mul(c, 2.5), sub(0.0, s), add(mul(b, -1.0), 0.0))
    w = cross(u, (b, 1.0, neg(neg(a))))
    M = matmul(R, ((c, neg(s), 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))
    return [*rot_t(M, w), sub(w[0], neg(w[1])), mul(neg(u[0]), neg(b))]


def direct(a, b):
    """The same computation in plain numpy, every product and sum written out."""
    c, s = np.cos(a), np.sin(a)
    u = (c * 2.5, 0.0 - s, b * -1.0 + 0.0)
    z = (b, 1.0, np.negative(-a))
    w = (u[1] * z[2] - u[2] * z[1], u[2] * z[0] - u[0] * z[2], u[0] * z[1] - u[1] * z[0])
    Rz = ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))
    M = [[R[i][0] * Rz[0][j] + R[i][1] * Rz[1][j] + R[i][2] * Rz[2][j] for j in range(3)]
         for i in range(3)]  # fmt: skip
    rotated = [M[0][j] * w[0] + M[1][j] * w[1] + M[2][j] * w[2] for j in range(3)]
    return [*rotated, w[0] - (-w[1]), (-u[0]) * (-b)]


def test_folded_code_computes_the_same_bits_as_the_direct_arithmetic():
    """Folding 0, 1, -1 and signs leaves the floating-point results unchanged."""
    rng = np.random.default_rng(0)
    x, y = 3 * rng.normal(size=200), 3 * rng.normal(size=200)
    tape = Tape()
    f, body = compile_outputs(tape, traced(tape.input("a"), tape.input("b")), ["a", "b"])
    for got, want in zip(f(x, y), direct(x, y)):
        np.testing.assert_array_equal(got, want)
    operations = sum(not line.lstrip().startswith("del ") for line in body)
    assert operations < 20  # the direct form makes about 60 array operations


def test_constants_fold_and_repeats_are_reused():
    tape = Tape()
    a = tape.input("a")
    assert mul(a, 0.0) == 0.0 and mul(1.0, a) is a and add(0.0, a) is a
    assert add(2.0, 3.0) == 5.0 and mul(-1.0, 4.0) == -4.0
    first, again = mul(cos(a), a), mul(cos(a), a)
    assert first.name == again.name  # one line for both
    negative = neg(first)
    assert negative.negative and neg(negative).name == first.name
    f, body = compile_outputs(tape, [sub(first, negative)], ["a"])  # x - (-x): one addition
    assert sum(not line.lstrip().startswith("del ") for line in body) == 3  # cos, *, +
    x = np.linspace(-2.0, 2.0, 11)
    np.testing.assert_array_equal(f(x)[0], np.cos(x) * x + np.cos(x) * x)


def test_unused_steps_are_dropped_and_locals_deleted_after_their_last_use():
    tape = Tape()
    a = tape.input("a")
    used = mul(a, a)
    mul(used, 3.0)  # never an output
    f, body = compile_outputs(tape, [add(used, a)], ["a"])
    assert not any("3.0" in line or "k0" in line for line in body)
    assert any(line.strip().startswith("del ") for line in body)
    np.testing.assert_array_equal(f(np.arange(4.0))[0], np.arange(4.0) ** 2 + np.arange(4.0))
