"""Inverse dynamics of many states at once (numpy over the states, no Python loop per state).

A simulation records the torque at every output sample: 5001 states for a 5-s
run at 1 ms. Pinocchio's RNEA costs about 0.4 us per state for the two-link arm
even in its batched form (``pin.rneaInParallel``), most of it in the
generality of its joint and spatial-algebra types. For fixed-base trees of
one-degree-of-freedom joints (revolute, continuous or prismatic, about any
axis) the same recursion is a few dozen operations on arrays of ``N`` states
once the model's constants are folded in: a zero entry of a placement, a lever
or an axis removes its products, a unit entry its multiplication.

The recursion is Pinocchio's RNEA in its own conventions (local joint frames,
motions ``(linear, angular)`` at the joint origin, ``a_0 = -gravity``):

.. math::

    v_i &= {}^iX_{\\lambda(i)} v_{\\lambda(i)} + S_i \\dot q_i , \\qquad
    a_i = {}^iX_{\\lambda(i)} a_{\\lambda(i)} + S_i \\ddot q_i + v_i \\times S_i \\dot q_i ,\\\\
    f_i &= I_i a_i + v_i \\times^* I_i v_i , \\qquad
    \\tau_i = S_i^T f_i + \\mathrm{armature}_i \\, \\ddot q_i , \\qquad
    f_{\\lambda(i)} \\mathrel{+}= {}^{\\lambda(i)}X_i^* f_i ,

with ``^{lambda}M_i = jointPlacement_i * M_J(q_i)``, ``M_J = (R(u, q), 0)`` for
a revolute joint of axis ``u`` (``(cos, sin)`` read from ``q`` for a continuous
one) and ``(I, u q)`` for a prismatic one, and the inertia
``I (nu, w) = (m (nu - c x w), I_c w + c x m (nu - c x w))`` of a body of mass
``m``, centre of mass ``c`` and rotational inertia ``I_c`` about it
(R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008, Table 5.1).
The results agree with ``pin.rnea`` to rounding (``tests/test_batch_dynamics.py``).

The recursion is run once per model on symbols, with the model's numbers
folded in, and what is left -- the operations on per-state values, 65 of them
for the paper's arm -- is compiled into one straight-line function of the rows
of ``q``, ``v`` and ``a`` (kept as :attr:`BatchInverseDynamics.source`). A pass
then costs those numpy operations and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError
from .kinematics import CONTINUOUS, PRISMATIC, joint_kind

Matrix = NDArray[np.float64]
#: Three scalars of the recursion, each a model constant (a Python float, folded
#: into the arithmetic) or an array of one value per state.
Vec3 = tuple
#: Memory of the arrays alive at once in a pass [bytes]: states are taken in
#: chunks of ``PASS_BYTES / (8 * most arrays alive)`` (within :data:`CHUNK_RANGE`).
PASS_BYTES: int = 2**20
#: Fewest and most states per pass.
CHUNK_RANGE: tuple[int, int] = (1024, 8192)
#: Cost of one numpy operation on per-state arrays [us], beside its elements.
ARRAY_OP_US: float = 0.5
#: Cost of one element of a numpy operation [ns].
ELEMENT_NS: float = 1.0
#: Cost of Pinocchio's batched RNEA per state and joint [us].
PINOCCHIO_US: float = 0.14


@dataclass(frozen=True, eq=False)
class _Joint:
    """The constants of one joint: its kind, axis, indices, placement in its parent, body."""

    kind: str
    axis: Vec3
    parent: int
    idx_q: int
    idx_v: int
    rotation: tuple[Vec3, Vec3, Vec3]  # placement rotation in the parent joint, rows
    translation: Vec3
    mass: float
    lever: Vec3
    inertia: tuple[Vec3, Vec3, Vec3]  # about the centre of mass
    armature: float


class BatchInverseDynamics:
    """``tau = M(q) a + C(q, v) + G(q)`` for ``N`` states of a model, in one numpy pass.

    The model's constants (placements, inertias, gravity, armature) are read
    when this object is made, like ``pin.ModelPool`` copies its model.

    Args:
        model: the Pinocchio model; every joint revolute, continuous or
            prismatic (see :meth:`supports`).

    Raises:
        ParameterError: a joint of another kind (spherical, free-flyer,
            planar...), or no joint at all.
    """

    def __init__(self, model: pin.Model) -> None:
        if not self.supports(model):
            kinds = [model.joints[i].shortname() for i in range(1, model.njoints)]
            raise ParameterError(
                "model", kinds, "joints that are revolute, continuous or prismatic (at least one)"
            )
        self.nq, self.nv = model.nq, model.nv
        joints = []
        for i in range(1, model.njoints):
            kind, axis = joint_kind(model.joints[i])  # type: ignore[misc]
            placement, body = model.jointPlacements[i], model.inertias[i]
            joints.append(
                _Joint(
                    kind=kind,
                    axis=_vec(axis),
                    parent=int(model.parents[i]),
                    idx_q=int(model.joints[i].idx_q),
                    idx_v=int(model.joints[i].idx_v),
                    rotation=_mat(placement.rotation),
                    translation=_vec(placement.translation),
                    mass=float(body.mass),
                    lever=_vec(body.lever),
                    inertia=_mat(body.inertia),
                    armature=float(np.asarray(model.armature)[model.joints[i].idx_v]),
                )
            )
        self._joints = tuple(joints)
        # Each frame's joint and offset in it (for torques_and_position).
        self._frames = tuple(
            (int(f.parentJoint), _vec(f.placement.translation)) for f in model.frames
        )
        self._frame_passes: dict[int, tuple] = {}
        # a_0 = -gravity (Pinocchio's trick: gravity as an acceleration of the base).
        self._base_acceleration = (
            _vec(-np.asarray(model.gravity.linear)),
            _vec(-np.asarray(model.gravity.angular)),
        )
        #: The compiled pass: states per chunk, its Python source and its
        #: number of array operations (what the pass costs per state, against
        #: Pinocchio's ~0.15 us per state and joint).
        self.chunk: int
        self.source: str
        self.array_ops: int
        self._pass, self.chunk, self.source, self.array_ops = self._compile()

    def pays_off(self, n: int) -> bool:
        """True when a pass over ``n`` states is expected to beat Pinocchio's batched RNEA.

        Cost model measured on the project's machine (x86_64, numpy 2): an array
        operation costs :data:`ARRAY_OP_US` plus :data:`ELEMENT_NS` per state,
        Pinocchio :data:`PINOCCHIO_US` per state and joint. The paper's arm
        (40 operations) pays off from about 80 states, a UR5 (579) from about
        1100; a Panda (1230) never does under this model.
        """
        numpy_us = self.array_ops * (ARRAY_OP_US + ELEMENT_NS * 1e-3 * n)
        return numpy_us < PINOCCHIO_US * n * self.nv

    @staticmethod
    def supports(model: pin.Model) -> bool:
        """True when every joint is revolute, continuous or prismatic (one degree of freedom)."""
        return model.njoints > 1 and all(
            model.joints[i].nv == 1 and joint_kind(model.joints[i]) is not None
            for i in range(1, model.njoints)
        )

    def __call__(self, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
        """Torques ``(N, nv)`` for configurations ``q`` ``(N, nq)``, velocities and
        accelerations ``(N, nv)`` (shapes are the caller's to check).

        States are taken :attr:`chunk` at a time, which bounds the memory of
        the intermediate arrays (:data:`PASS_BYTES`).
        """
        n = q.shape[0]
        tau = np.empty((n, self.nv))
        for start in range(0, n, self.chunk):
            rows = slice(start, min(start + self.chunk, n))
            # The pass reads and writes columns (strided views: no copies).
            self._pass(q[rows].T, v[rows].T, a[rows].T, tau[rows].T)
        return tau

    def torques_and_position(
        self, q: Matrix, v: Matrix, a: Matrix, frame_id: int
    ) -> tuple[Matrix, Matrix]:
        """:meth:`__call__`'s torques and the world position ``(N, 3)`` [m] of a frame.

        One pass: the joint placements and their sines and cosines serve both
        (``oM_i = oM_lambda(i) liM_i``, the frame at ``oM_j X_f``, as
        Pinocchio's ``forwardKinematics`` + ``updateFramePlacement``). The
        torques are the same numbers as :meth:`__call__`'s.
        """
        cached = self._frame_passes.get(frame_id)
        if cached is None:
            if not 0 <= frame_id < len(self._frames):
                raise ParameterError("frame_id", frame_id, f"an index below {len(self._frames)}")
            cached = self._frame_passes[frame_id] = self._compile(self._frames[frame_id])
        run, chunk = cached[0], cached[1]
        n = q.shape[0]
        tau, position = np.empty((n, self.nv)), np.empty((n, 3))
        for start in range(0, n, chunk):
            rows = slice(start, min(start + chunk, n))
            run(q[rows].T, v[rows].T, a[rows].T, tau[rows].T, position[rows].T)
        return tau, position

    def _compile(self, frame: tuple | None = None) -> tuple:
        """Trace the recursion on symbols and compile what is left (module docstring).

        Returns ``(pass, chunk, source, array operations)``; with a frame
        ``(joint, offset)`` the pass also writes the frame's world position.
        """
        tape = _Tape()
        q = [tape.input(f"q{i}") for i in range(self.nq)]
        v = [tape.input(f"v{i}") for i in range(self.nv)]
        a = [tape.input(f"a{i}") for i in range(self.nv)]
        tau, placements = self._recursion(q, v, a)
        torques = [tape.value(t) for t in tau]
        position = [] if frame is None else [tape.value(x) for x in self._world(placements, frame)]
        body, most_alive = tape.lines(torques + position)
        operations = sum(not line.lstrip().startswith("del ") for line in body)
        low, high = CHUNK_RANGE
        chunk = max(low, min(high, PASS_BYTES // (8 * max(1, most_alive))))
        lines = [
            f"def rnea_pass(q, v, a, tau{', position' if frame is not None else ''}):",
            f"    {', '.join(x.name for x in q)}, = q",
            f"    {', '.join(x.name for x in v)}, = v",
            f"    {', '.join(x.name for x in a)}, = a",
            *body,
            *(f"    tau[{i}] = {t}" for i, t in enumerate(torques)),
            *(f"    position[{i}] = {x}" for i, x in enumerate(position)),
        ]
        source = "\n".join(lines) + "\n"
        namespace = {"cos": np.cos, "sin": np.sin, **tape.constants}
        exec(compile(source, "<BatchInverseDynamics>", "exec"), namespace)  # noqa: S102
        return namespace["rnea_pass"], chunk, source, operations

    def _world(self, placements: list, frame: tuple) -> Vec3:
        """World position of the frame ``(joint, offset)``: ``oM_i = oM_parent liM_i``
        from the world to its joint, then ``oM_j`` applied to the offset."""
        joint, offset = frame
        path = []
        while joint > 0:
            path.append(joint)
            joint = self._joints[joint - 1].parent
        R: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        p: Vec3 = (0.0, 0.0, 0.0)
        for k in reversed(path):
            R_k, p_k = placements[k]
            R, p = _matmul(R, R_k), _vadd(p, _rot(R, p_k))
        return _vadd(p, _rot(R, offset))

    def _recursion(self, q: list, v: list, a: list) -> tuple[list, list]:
        """The RNEA of the module docstring on scalars (constants or symbols).

        Returns ``tau`` by degree of freedom and the joint placements ``(R, p)``
        in their parents, by joint index (0: the world, ``None``).
        """
        count = len(self._joints)
        vel: list = [None] * (count + 1)
        acc: list = [None] * (count + 1)
        force: list = [None] * (count + 1)
        vel[0] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        acc[0] = self._base_acceleration
        placements: list = [None] * (count + 1)
        for k, joint in enumerate(self._joints, start=1):
            R, p = _joint_placement(joint, q)
            placements[k] = (R, p)
            # Motion subspace times the joint rates: S qd = (u qd, 0) or (0, u qd).
            s_qd = _scale(joint.axis, v[joint.idx_v])
            s_qdd = _scale(joint.axis, a[joint.idx_v])
            lin, ang = _act_inv(R, p, vel[joint.parent])
            alin, aang = _act_inv(R, p, acc[joint.parent])
            if joint.kind == PRISMATIC:
                lin = _vadd(lin, s_qd)
                alin = _vadd(alin, s_qdd)
                # v x (S qd) for S qd = (u qd, 0): (w x u qd, 0).
                alin = _vadd(alin, _cross(ang, s_qd))
            else:
                ang = _vadd(ang, s_qd)
                aang = _vadd(aang, s_qdd)
                # v x (S qd) for S qd = (0, u qd): (nu x u qd, w x u qd).
                alin = _vadd(alin, _cross(lin, s_qd))
                aang = _vadd(aang, _cross(ang, s_qd))
            vel[k], acc[k] = (lin, ang), (alin, aang)
            # f = I a + v x* (I v).
            flin, fang = _inertia_times(joint, alin, aang)
            hlin, hang = _inertia_times(joint, lin, ang)
            flin = _vadd(flin, _cross(ang, hlin))
            fang = _vadd(fang, _vadd(_cross(ang, hang), _cross(lin, hlin)))
            force[k] = (flin, fang)
        tau: list = [0.0] * self.nv
        for k in range(count, 0, -1):
            joint = self._joints[k - 1]
            flin, fang = force[k]
            t = _dot(joint.axis, flin if joint.kind == PRISMATIC else fang)
            tau[joint.idx_v] = _add(t, _mul(joint.armature, a[joint.idx_v]))
            if joint.parent > 0:
                R, p = placements[k]
                plin, pang = force[joint.parent]
                # Force of the child in the parent: (R f, R n + p x R f).
                rf = _rot(R, flin)
                rn = _vadd(_rot(R, fang), _cross(p, rf))
                force[joint.parent] = (_vadd(plin, rf), _vadd(pang, rn))
        return tau, placements


# ------------------------------------------------------------------ the tracing
class _Symbol:
    """A per-state value of the traced recursion: a local of the pass, or its negative.

    Negation is kept as a flag and folded into the next sum or product
    (``x - (-y) = x + y``, ``(-x) y = -(x y)``: exact in floating point), so it
    costs an operation only where a negative value itself is needed.
    """

    __slots__ = ("name", "tape", "negative")

    def __init__(self, name: str, tape: _Tape, negative: bool = False) -> None:
        self.name, self.tape, self.negative = name, tape, negative


class _Tape:
    """The lines of the compiled pass, one numpy operation each (repeats reused)."""

    def __init__(self) -> None:
        self.constants: dict[str, float] = {}
        self._constant_names: dict[float, str] = {}
        self._known: dict[str, _Symbol] = {}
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

    def input(self, name: str) -> _Symbol:
        return _Symbol(name, self)

    def value(self, x) -> str:
        """The name of ``x`` in the pass (a negative symbol is computed here)."""
        if type(x) is _Symbol:
            return self.emit("-{}", _Symbol(x.name, self)).name if x.negative else x.name
        name = self._constant_names.get(x)
        if name is None:
            name = self._constant_names[x] = f"k{len(self._constant_names)}"
            self.constants[name] = x
        return name

    def emit(self, template: str, *args) -> _Symbol:
        operands = tuple(self.value(x) for x in args)
        expression = template.format(*operands)
        known = self._known.get(expression)
        if known is None:
            name = f"t{len(self._steps)}"
            self._steps.append((name, expression, operands))
            self._locals.add(name)
            known = self._known[expression] = _Symbol(name, self)
        return known


def _tape(x, y) -> _Tape:
    return x.tape if type(x) is _Symbol else y.tape


def _magnitude(x):
    """``(|x| as a term, is negative)`` for a symbol; constants are kept as they are."""
    if type(x) is _Symbol and x.negative:
        return _Symbol(x.name, x.tape), True
    return x, False


# ----------------------------------------------------------------- folded scalars
def _add(x, y):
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
        return _neg(tape.emit("{} + {}", bx, by))
    if nx:
        return tape.emit("{} - {}", by, bx)
    if ny:
        return tape.emit("{} - {}", bx, by)
    return tape.emit("{} + {}", bx, by)


def _sub(x, y):
    return _add(x, _neg(y))


def _neg(x):
    if type(x) is float:
        return -x
    return _Symbol(x.name, x.tape, not x.negative)


def _mul(x, y):
    if type(x) is float:
        if x == 0.0:
            return 0.0
        if x == 1.0:
            return y
        if x == -1.0:
            return _neg(y)
        if type(y) is float:
            return x * y
    elif type(y) is float:
        if y == 0.0:
            return 0.0
        if y == 1.0:
            return x
        if y == -1.0:
            return _neg(x)
    (bx, nx), (by, ny) = _magnitude(x), _magnitude(y)
    product = _tape(x, y).emit("{} * {}", bx, by)
    return _neg(product) if nx != ny else product


def _cos(x):
    return x.tape.emit("cos({})", x)


def _sin(x):
    return x.tape.emit("sin({})", x)


def _vadd(a: Vec3, b: Vec3) -> Vec3:
    return (_add(a[0], b[0]), _add(a[1], b[1]), _add(a[2], b[2]))


def _vsub(a: Vec3, b: Vec3) -> Vec3:
    return (_sub(a[0], b[0]), _sub(a[1], b[1]), _sub(a[2], b[2]))


def _scale(u: Vec3, x) -> Vec3:
    return (_mul(u[0], x), _mul(u[1], x), _mul(u[2], x))


def _dot(a: Vec3, b: Vec3):
    return _add(_add(_mul(a[0], b[0]), _mul(a[1], b[1])), _mul(a[2], b[2]))


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (
        _sub(_mul(a[1], b[2]), _mul(a[2], b[1])),
        _sub(_mul(a[2], b[0]), _mul(a[0], b[2])),
        _sub(_mul(a[0], b[1]), _mul(a[1], b[0])),
    )


def _rot(R, x: Vec3) -> Vec3:
    """``R x`` (``R`` given by rows)."""
    return (_dot(R[0], x), _dot(R[1], x), _dot(R[2], x))


def _rot_t(R, x: Vec3) -> Vec3:
    """``R^T x``."""
    return tuple(  # type: ignore[return-value]
        _add(_add(_mul(R[0][j], x[0]), _mul(R[1][j], x[1])), _mul(R[2][j], x[2])) for j in range(3)
    )


def _matmul(A, B):
    """``A B`` for 3x3 matrices of terms (rows)."""
    return tuple(
        tuple(
            _add(_add(_mul(A[i][0], B[0][j]), _mul(A[i][1], B[1][j])), _mul(A[i][2], B[2][j]))
            for j in range(3)
        )
        for i in range(3)
    )


# ------------------------------------------------------------ spatial algebra
def _act_inv(R, p: Vec3, motion):
    """``M^-1 m`` for the placement ``M = (R, p)``: ``(R^T (nu - p x w), R^T w)``."""
    lin, ang = motion
    return _rot_t(R, _vsub(lin, _cross(p, ang))), _rot_t(R, ang)


def _inertia_times(joint: _Joint, lin: Vec3, ang: Vec3):
    """``I (nu, w) = (m (nu - c x w), I_c w + c x m (nu - c x w))``."""
    c = joint.lever
    m = joint.mass
    f = tuple(_mul(m, x) for x in _vsub(lin, _cross(c, ang)))
    return f, _vadd(_rot(joint.inertia, ang), _cross(c, f))


def _joint_placement(joint: _Joint, q: list):
    """``(R, p)`` of ``jointPlacement * M_J(q)`` (scalars)."""
    E, p0 = joint.rotation, joint.translation
    u = joint.axis
    x = q[joint.idx_q]
    if joint.kind == PRISMATIC:
        return E, _vadd(p0, _rot(E, _scale(u, x)))
    if joint.kind == CONTINUOUS:
        c, s = x, q[joint.idx_q + 1]
    else:
        c, s = _cos(x), _sin(x)
    return _matmul(E, _axis_rotation(u, c, s)), p0


def _axis_rotation(u: Vec3, c, s):
    """``R(u, theta) = c I + s [u]x + (1 - c) u u^T`` from ``c = cos``, ``s = sin``.

    For the coordinate axes (``u = e_k``) the entries are the exact
    ``1, 0, c, +-s``, as in Pinocchio's ``JointModelR{X,Y,Z}``.
    """
    for k in range(3):
        if u[k] == 1.0 and u[(k + 1) % 3] == 0.0 and u[(k + 2) % 3] == 0.0:
            i, j = (k + 1) % 3, (k + 2) % 3
            R = [[0.0] * 3 for _ in range(3)]
            R[k][k] = 1.0
            R[i][i], R[j][j] = c, c
            R[i][j], R[j][i] = _neg(s), s
            return tuple(tuple(row) for row in R)
    ux, uy, uz = u
    one_c = _sub(1.0, c)
    return (
        (_add(c, _mul(one_c, ux * ux)), _sub(_mul(one_c, ux * uy), _mul(s, uz)),
         _add(_mul(one_c, ux * uz), _mul(s, uy))),
        (_add(_mul(one_c, ux * uy), _mul(s, uz)), _add(c, _mul(one_c, uy * uy)),
         _sub(_mul(one_c, uy * uz), _mul(s, ux))),
        (_sub(_mul(one_c, ux * uz), _mul(s, uy)), _add(_mul(one_c, uy * uz), _mul(s, ux)),
         _add(c, _mul(one_c, uz * uz))),
    )  # fmt: skip


def _vec(x) -> Vec3:
    arr = np.asarray(x, dtype=float).reshape(3)
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _mat(x) -> tuple[Vec3, Vec3, Vec3]:
    arr = np.asarray(x, dtype=float).reshape(3, 3)
    return tuple(_vec(row) for row in arr)  # type: ignore[return-value]
