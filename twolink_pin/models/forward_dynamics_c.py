"""A model's forward dynamics as straight-line C, traced from its RNEA with the constants folded.

``qdd = FD(q, qd, tau) = M(q)^-1 (tau - C(q, qd) - G(q))`` (the dynamics of Guechi
et al., Eq. 1, for any fixed-base tree of one-degree-of-freedom joints) is written
as a C function ``fd(x, u, qdd)`` of the state ``x = (q, qd)`` and the torque ``u``:

- the bias ``b = C(q, qd) + G(q)`` is the RNEA at ``qdd = 0``;
- column ``j`` of ``M(q)`` is the RNEA at ``qd = 0``, ``qdd = e_j``, without gravity
  (only the lower triangle is kept: ``M`` is symmetric);
- ``M qdd = u - b`` is solved by Cholesky (``M`` is positive definite).

The recursions are :class:`~.batch_dynamics.BatchInverseDynamics`' own, run once on
symbols of one :class:`~.tracing.Tape` with the model's kinematic numbers folded in
(a zero entry of a placement removes its products; the sines and cosines of ``q``
are shared by all of them), so the C function makes only the operations left.
The bodies' nonzero masses, levers and inertias are inputs (``prm``, in the order
:class:`InertialInputs` gives them; a zero stays folded): models that differ only
in them (a payload, a mismatched mass, every row of a payload sweep) share one
source, so one compiled library. Its
result is Pinocchio's ``aba`` to rounding: the same dynamics by another
factorisation (``tests/test_held_kernel.py`` compares them on random states of
several robots). Constants are written with Python's ``repr`` (the shortest text
that reads back as the same double).
"""

from __future__ import annotations

import re

import pinocchio as pin

from .batch_dynamics import BatchInverseDynamics
from .tracing import Tape


class InertialInputs:
    """The nonzero inertial numbers of a model as inputs ``p0, p1, ...`` of a tape, and
    their values (``values``, in that order); a zero stays the constant 0."""

    def __init__(self, tape: Tape) -> None:
        self.tape = tape
        self.values: list[float] = []

    def __call__(self, x: float):
        if x == 0.0:
            return 0.0
        self.values.append(float(x))
        return self.tape.input(f"p{len(self.values) - 1}")

    def declarations(self) -> list[str]:
        """The C declarations that read the inputs from ``prm``."""
        return [f"    const double p{k} = prm[{k}];" for k in range(len(self.values))]


def _recursion(model: pin.Model) -> tuple[BatchInverseDynamics, Tape, InertialInputs]:
    tape = Tape()
    inputs = InertialInputs(tape)
    return BatchInverseDynamics(model, compile_pass=False).with_inertias(inputs), tape, inputs


def structure_and_inputs(model: pin.Model) -> tuple[tuple, list[float]]:
    """``(structure, inputs)``: what the generated sources depend on (models with the same
    structure get the same sources) and the values of their inertial inputs ``prm``,
    without tracing (a fraction of a millisecond against ~10 ms to trace the two-link arm)."""
    rnea = BatchInverseDynamics(model, compile_pass=False)
    return rnea.structure(), [float(x) for x in rnea.inertial_numbers() if x != 0.0]


def supports(model: pin.Model) -> bool:
    """True when the model's joints are revolute or prismatic (``nq == nv``: the
    configuration is a vector, what the compiled integrator adds to)."""
    return BatchInverseDynamics.supports(model) and model.nq == model.nv


def forward_dynamics_c(model: pin.Model, prefix: str = "") -> tuple[str, list[float]]:
    """C source of ``static void {prefix}fd(const double *prm, const double *x,
    const double *u, double *qdd)`` for ``model`` (``x`` holds ``q`` then ``qd``;
    :func:`supports` must hold), with ``#define NV`` its number of joints, and the
    values of its ``prm``; ``prefix`` names the function and its constants (two
    models in one source)."""
    rnea, tape, inputs = _recursion(model)
    nv = model.nv
    q = [tape.input(f"q{i}") for i in range(nv)]
    v = [tape.input(f"v{i}") for i in range(nv)]
    zeros = [0.0] * nv
    bias = [tape.value(x) for x in rnea.traced_torques(q, v, zeros)]
    mass: list[list[str]] = []
    for j in range(nv):
        unit = [1.0 if i == j else 0.0 for i in range(nv)]
        column = rnea.traced_torques(q, zeros, unit, gravity=False)
        mass.append([tape.value(column[i]) for i in range(j, nv)])  # M[i][j], i >= j
    body = _c_lines(tape, bias + [name for column in mass for name in column], prefix)
    lines = [
        *_c_header(tape, nv, prefix),
        f"static void {prefix}fd(const double *prm, const double *x, const double *u,",
        "                        double *qdd) {",
        *inputs.declarations(),
        *(f"    const double q{i} = x[{i}];" for i in range(nv)),
        *(f"    const double v{i} = x[{nv + i}];" for i in range(nv)),
        "    double M[NV][NV], r[NV];",
        *body,
        *(f"    r[{i}] = u[{i}] - {_name(b, tape, prefix)};" for i, b in enumerate(bias)),
    ]
    for j, column in enumerate(mass):
        lines += [f"    M[{j + k}][{j}] = {_name(m, tape, prefix)};" for k, m in enumerate(column)]
    lines += ["    cholesky_solve(M, r, qdd);", "}"]
    return "\n".join(lines) + "\n", inputs.values


def mass_matrix_c(model: pin.Model, prefix: str = "") -> tuple[str, list[float]]:
    """C source of ``static void {prefix}mass(const double *prm, const double *x,
    double M[NV][NV])``: the lower triangle of ``M(q)`` (the RNEA at ``qd = 0``,
    ``qdd = e_j``, no gravity), and the values of its ``prm``."""
    rnea, tape, inputs = _recursion(model)
    nv = model.nv
    q = [tape.input(f"q{i}") for i in range(nv)]
    zeros = [0.0] * nv
    mass: list[list[str]] = []
    for j in range(nv):
        unit = [1.0 if i == j else 0.0 for i in range(nv)]
        column = rnea.traced_torques(q, zeros, unit, gravity=False)
        mass.append([tape.value(column[i]) for i in range(j, nv)])
    lines = [
        *_c_header(tape, nv, prefix),
        f"static void {prefix}mass(const double *prm, const double *x, double M[NV][NV]) {{",
        *inputs.declarations(),
        *(f"    const double q{i} = x[{i}];" for i in range(nv)),
        *_c_lines(tape, [name for column in mass for name in column], prefix),
    ]
    for j, column in enumerate(mass):
        lines += [f"    M[{j + k}][{j}] = {_name(m, tape, prefix)};" for k, m in enumerate(column)]
    lines.append("}")
    return "\n".join(lines) + "\n", inputs.values


def inverse_dynamics_c(model: pin.Model, prefix: str = "") -> tuple[str, list[float]]:
    """C source of ``static void {prefix}rnea(const double *prm, const double *x,
    const double *a, double *tau)``: ``tau = M(q) a + C(q, qd) + G(q)`` (the RNEA traced,
    ``x`` holds ``q`` then ``qd``), and the values of its ``prm``."""
    rnea, tape, inputs = _recursion(model)
    nv = model.nv
    q = [tape.input(f"q{i}") for i in range(nv)]
    v = [tape.input(f"v{i}") for i in range(nv)]
    a = [tape.input(f"a{i}") for i in range(nv)]
    tau = [tape.value(x) for x in rnea.traced_torques(q, v, a)]
    lines = [
        *_c_header(tape, nv, prefix),
        f"static void {prefix}rnea(const double *prm, const double *x, const double *acc,",
        "                          double *tau) {",
        *inputs.declarations(),
        *(f"    const double q{i} = x[{i}];" for i in range(nv)),
        *(f"    const double v{i} = x[{nv + i}];" for i in range(nv)),
        *(f"    const double a{i} = acc[{i}];" for i in range(nv)),
        *_c_lines(tape, tau, prefix),
        *(f"    tau[{i}] = {_name(t, tape, prefix)};" for i, t in enumerate(tau)),
        "}",
    ]
    return "\n".join(lines) + "\n", inputs.values


def samples_c(model: pin.Model, frame_id: int, prefix: str = "") -> tuple[str, list[float]]:
    """C source of ``static void {prefix}torques_and_position(const double *prm,
    const double *x, const double *acc, double *tau, double *position)`` (and the values
    of its ``prm``): the RNEA's torques and the
    world position [m] of frame ``frame_id`` in one traced pass (they share the joint
    placements, as :meth:`~.batch_dynamics.BatchInverseDynamics.torques_and_position`)."""
    rnea, tape, inputs = _recursion(model)
    nv = model.nv
    q = [tape.input(f"q{i}") for i in range(nv)]
    v = [tape.input(f"v{i}") for i in range(nv)]
    a = [tape.input(f"a{i}") for i in range(nv)]
    tau, position = rnea.traced_torques_and_position(q, v, a, frame_id)
    tau = [tape.value(x) for x in tau]
    position = [tape.value(x) for x in position]
    lines = [
        *_c_header(tape, nv, prefix),
        f"static void {prefix}torques_and_position(const double *prm, const double *x,",
        "        const double *acc, double *tau, double *position) {",
        *inputs.declarations(),
        *(f"    const double q{i} = x[{i}];" for i in range(nv)),
        *(f"    const double v{i} = x[{nv + i}];" for i in range(nv)),
        *(f"    const double a{i} = acc[{i}];" for i in range(nv)),
        *_c_lines(tape, tau + position, prefix),
        *(f"    tau[{i}] = {_name(t, tape, prefix)};" for i, t in enumerate(tau)),
        *(f"    position[{i}] = {_name(x, tape, prefix)};" for i, x in enumerate(position)),
        "}",
    ]
    return "\n".join(lines) + "\n", inputs.values


def _name(name: str, tape: Tape, prefix: str) -> str:
    """A tape's name in C: its constants carry the prefix (they are file-level)."""
    return prefix + name if name in tape.constants else name


def _c_header(tape: Tape, nv: int, prefix: str) -> list[str]:
    return [
        "#include <math.h>",
        f"#define NV {nv}",
        *(f"static const double {prefix}{k} = {x!r};" for k, x in tape.constants.items()),
        CHOLESKY,
    ]


def _c_lines(tape: Tape, outputs: list[str], prefix: str) -> list[str]:
    """The tape's operations that ``outputs`` need, one C declaration each."""
    body, _ = tape.lines(outputs)
    constants = {name: prefix + name for name in tape.constants}
    lines = []
    for line in body:
        if line.lstrip().startswith("del "):
            continue
        name, expression = line.strip().split(" = ", 1)
        if prefix:
            expression = re.sub(r"\bk\d+\b", lambda m: constants.get(m.group(0), m.group(0)),
                                expression)  # fmt: skip
        lines.append(f"    const double {name} = {expression};")
    return lines


#: ``M x = r`` for a symmetric positive-definite ``M`` given by its lower triangle, or
#: for a block of it (Cholesky ``L L^T``, then the two triangular solves).
CHOLESKY = """\
#ifndef CHOLESKY_SOLVE
#define CHOLESKY_SOLVE
/* M x = r on the rows and columns `rows` (n of them, increasing) of M's lower triangle:
   Cholesky L L^T of that block, then the two triangular solves. */
static void cholesky_solve_rows(double M[NV][NV], const int *rows, int n, const double *r,
                                double *x) {
    double L[NV][NV], y[NV];
    for (int j = 0; j < n; ++j) {
        double d = M[rows[j]][rows[j]];
        for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
        d = sqrt(d);
        L[j][j] = d;
        for (int i = j + 1; i < n; ++i) {
            double s = M[rows[i]][rows[j]];
            for (int k = 0; k < j; ++k) s -= L[i][k] * L[j][k];
            L[i][j] = s / d;
        }
    }
    for (int i = 0; i < n; ++i) {
        double s = r[i];
        for (int k = 0; k < i; ++k) s -= L[i][k] * y[k];
        y[i] = s / L[i][i];
    }
    for (int i = n - 1; i >= 0; --i) {
        double s = y[i];
        for (int k = i + 1; k < n; ++k) s -= L[k][i] * x[k];
        x[i] = s / L[i][i];
    }
}
static void cholesky_solve(double M[NV][NV], const double *r, double *x) {
    int rows[NV];
    for (int i = 0; i < NV; ++i) rows[i] = i;
    cholesky_solve_rows(M, rows, NV, r, x);
}
#endif"""

__all__ = [
    "InertialInputs",
    "forward_dynamics_c",
    "structure_and_inputs",
    "inverse_dynamics_c",
    "mass_matrix_c",
    "samples_c",
    "supports",
]
