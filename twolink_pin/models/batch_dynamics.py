"""Inverse dynamics of many states at once (numpy over the states, no Python loop per state).

A simulation records the torque at every output sample: 5001 states for a 5-s
run at 1 ms. Pinocchio's RNEA costs about 0.3 us per state for the two-link arm
(:data:`~twolink_pin.measured_costs.PINOCCHIO_RNEA_US` per state and joint)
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

The recursion is run once per model on symbols, with the model's numbers
folded in, and what is left -- the operations on per-state values, 40 of them
for the paper's arm, 579 for a UR5 (:attr:`BatchInverseDynamics.array_ops`) --
is compiled into one straight-line function of the rows of ``q``, ``v`` and
``a`` (kept as :attr:`BatchInverseDynamics.source`). A pass then costs those
numpy operations and nothing else.

The torques agree with ``pin.rnea`` state by state to 1e-12 of the largest
torque (``RNEA_RTOL`` in ``tests/test_batch_dynamics.py``: UR5, Panda, Z1, the
pendulums and a random tree of unaligned, prismatic and continuous joints with
armature and an angular gravity); where the products come in another order
than Pinocchio's the last bits differ. On the paper's arm, whose joints turn
about coordinate axes, the pass makes the same floating-point operations in
the same order as Pinocchio 4.1.0 from PyPI, and the bits are identical; a
Pinocchio built with FMA contraction may differ in the last bits, which only
that separate, named test notices.

It is a fast path (:mod:`twolink_pin.fast_paths`): the robot's batch forms
(:class:`~twolink_pin.models.batch_forms.BatchForms`) take it only when the
fast paths are enabled and :meth:`BatchInverseDynamics.pays_off` (the cost
model of :mod:`twolink_pin.measured_costs`) expects it to beat
``pin.rneaInParallel``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError
from ..measured_costs import PINOCCHIO_RNEA_US, TRACED_ARRAY_OP_US, TRACED_ELEMENT_NS
from .kinematics import CONTINUOUS, PRISMATIC, joint_kind
from .tracing import (
    Tape,
    Vec3,
    add,
    cos,
    cross,
    dot,
    matmul,
    mul,
    neg,
    rot,
    rot_t,
    scale,
    sin,
    sub,
    vadd,
    vsub,
)

Matrix = NDArray[np.float64]
#: Memory of the arrays alive at once in a pass [bytes]: states are taken in
#: chunks of ``PASS_BYTES / (8 * most arrays alive)`` (within :data:`CHUNK_RANGE`).
PASS_BYTES: int = 2**20
#: Fewest and most states per pass.
CHUNK_RANGE: tuple[int, int] = (1024, 8192)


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
        compile_pass: compile the numpy pass (``False``: an object for the
            ``traced_*``, ``structure`` and ``with_inertias`` methods only).

    Raises:
        ParameterError: a joint of another kind (spherical, free-flyer,
            planar...), or no joint at all.
    """

    def __init__(self, model: pin.Model, *, compile_pass: bool = True) -> None:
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
        #: number of array operations (what the pass costs, see :meth:`pays_off`).
        self.chunk: int
        self.source: str
        self.array_ops: int
        if compile_pass:  # else only the traced_* methods serve (the C sources' tracing)
            self._pass, self.chunk, self.source, self.array_ops = self._compile()

    def pays_off(self, n: int) -> bool:
        """True when a pass over ``n`` states is expected to beat Pinocchio's batched RNEA.

        The cost model of :mod:`twolink_pin.measured_costs` (where its constants
        were measured): an array operation costs ``TRACED_ARRAY_OP_US`` plus
        ``TRACED_ELEMENT_NS`` per state, Pinocchio ``PINOCCHIO_RNEA_US`` per
        state and joint. The paper's arm (40 operations) pays off from 84
        states, a UR5 (579) from 1110; a Panda (1230) never does.
        """
        numpy_us = self.array_ops * (TRACED_ARRAY_OP_US + TRACED_ELEMENT_NS * 1e-3 * n)
        return numpy_us < PINOCCHIO_RNEA_US * n * self.nv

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

    def columns(self, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
        """:meth:`__call__` on column layouts: torques ``(nv, N)`` for configurations
        ``q`` ``(nq, N)``, velocities and accelerations ``(nv, N)`` (the layout of
        the lock-step batch; the same numbers as :meth:`__call__`, state by state).
        """
        n = q.shape[1]
        tau = np.empty((self.nv, n))
        for start in range(0, n, self.chunk):
            cols = slice(start, min(start + self.chunk, n))
            self._pass(q[:, cols], v[:, cols], a[:, cols], tau[:, cols])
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
        tape = Tape()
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
            R, p = matmul(R, R_k), vadd(p, rot(R, p_k))
        return vadd(p, rot(R, offset))

    def inertial_numbers(self) -> list[float]:
        """Every joint's mass, lever and rotational inertia (entries ``(i, j)``, ``i <= j``),
        in the order :meth:`with_inertias` maps them."""
        numbers = []
        for joint in self._joints:
            numbers.append(joint.mass)
            numbers.extend(joint.lever)
            numbers.extend(joint.inertia[i][j] for i in range(3) for j in range(i, 3))
        return numbers

    def structure(self) -> tuple:
        """Everything of the model but its nonzero inertial numbers (which are replaced by
        whether they are zero): two models with the same structure give the same pass
        with inputs for those numbers (:meth:`with_inertias`)."""
        joints = tuple(
            (j.kind, j.axis, j.parent, j.idx_q, j.idx_v, j.rotation, j.translation, j.armature)
            for j in self._joints
        )
        zeros = tuple(x == 0.0 for x in self.inertial_numbers())
        return joints, zeros, self._base_acceleration, self._frames

    def with_inertias(self, inertial) -> BatchInverseDynamics:
        """A copy whose bodies' mass, lever and rotational inertia are ``inertial(x)`` of each
        number ``x`` (every joint's, in order; an inertia's entry ``(i, j)``, ``i <= j``, once
        for both), e.g. a symbol of a tape, for a pass whose inertias are inputs."""
        import copy
        from dataclasses import replace

        other = copy.copy(self)
        joints = []
        for joint in self._joints:
            mass = inertial(joint.mass)
            lever = tuple(inertial(x) for x in joint.lever)
            upper = {(i, j): inertial(joint.inertia[i][j]) for i in range(3) for j in range(i, 3)}
            inertia = tuple(tuple(upper[min(i, j), max(i, j)] for j in range(3)) for i in range(3))
            joints.append(replace(joint, mass=mass, lever=lever, inertia=inertia))
        other._joints = tuple(joints)
        return other

    def traced_torques_and_position(self, q: list, v: list, a: list, frame_id: int) -> tuple:
        """:meth:`traced_torques` and the world position of frame ``frame_id`` (three scalars)."""
        tau, placements = self._recursion(q, v, a)
        return tau, self._world(placements, self._frames[frame_id])

    def traced_torques(self, q: list, v: list, a: list, gravity: bool = True) -> list:
        """The recursion on scalars (floats, or symbols of one :class:`~.tracing.Tape`):
        ``tau`` by degree of freedom, ``M(q) a + C(q, v) + G(q)``, or without
        ``gravity`` ``M(q) a + C(q, v)`` (the base does not accelerate)."""
        base = self._base_acceleration if gravity else ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        return self._recursion(q, v, a, base)[0]

    def _recursion(self, q: list, v: list, a: list, base=None) -> tuple[list, list]:
        """The RNEA of the module docstring on scalars (constants or symbols).

        Returns ``tau`` by degree of freedom and the joint placements ``(R, p)``
        in their parents, by joint index (0: the world, ``None``).
        """
        count = len(self._joints)
        vel: list = [None] * (count + 1)
        acc: list = [None] * (count + 1)
        force: list = [None] * (count + 1)
        vel[0] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        acc[0] = self._base_acceleration if base is None else base
        placements: list = [None] * (count + 1)
        for k, joint in enumerate(self._joints, start=1):
            R, p = _joint_placement(joint, q)
            placements[k] = (R, p)
            # Motion subspace times the joint rates: S qd = (u qd, 0) or (0, u qd).
            s_qd = scale(joint.axis, v[joint.idx_v])
            s_qdd = scale(joint.axis, a[joint.idx_v])
            lin, ang = _act_inv(R, p, vel[joint.parent])
            alin, aang = _act_inv(R, p, acc[joint.parent])
            if joint.kind == PRISMATIC:
                lin = vadd(lin, s_qd)
                alin = vadd(alin, s_qdd)
                # v x (S qd) for S qd = (u qd, 0): (w x u qd, 0).
                alin = vadd(alin, cross(ang, s_qd))
            else:
                ang = vadd(ang, s_qd)
                aang = vadd(aang, s_qdd)
                # v x (S qd) for S qd = (0, u qd): (nu x u qd, w x u qd).
                alin = vadd(alin, cross(lin, s_qd))
                aang = vadd(aang, cross(ang, s_qd))
            vel[k], acc[k] = (lin, ang), (alin, aang)
            # f = I a + v x* (I v).
            flin, fang = _inertia_times(joint, alin, aang)
            hlin, hang = _inertia_times(joint, lin, ang)
            flin = vadd(flin, cross(ang, hlin))
            fang = vadd(fang, vadd(cross(ang, hang), cross(lin, hlin)))
            force[k] = (flin, fang)
        tau: list = [0.0] * self.nv
        for k in range(count, 0, -1):
            joint = self._joints[k - 1]
            flin, fang = force[k]
            t = dot(joint.axis, flin if joint.kind == PRISMATIC else fang)
            tau[joint.idx_v] = add(t, mul(joint.armature, a[joint.idx_v]))
            if joint.parent > 0:
                R, p = placements[k]
                plin, pang = force[joint.parent]
                # Force of the child in the parent: (R f, R n + p x R f).
                rf = rot(R, flin)
                rn = vadd(rot(R, fang), cross(p, rf))
                force[joint.parent] = (vadd(plin, rf), vadd(pang, rn))
        return tau, placements


# ------------------------------------------------------------ spatial algebra
def _act_inv(R, p: Vec3, motion):
    """``M^-1 m`` for the placement ``M = (R, p)``: ``(R^T (nu - p x w), R^T w)``."""
    lin, ang = motion
    return rot_t(R, vsub(lin, cross(p, ang))), rot_t(R, ang)


def _inertia_times(joint: _Joint, lin: Vec3, ang: Vec3):
    """``I (nu, w) = (m (nu - c x w), I_c w + c x m (nu - c x w))``."""
    c = joint.lever
    m = joint.mass
    f = tuple(mul(m, x) for x in vsub(lin, cross(c, ang)))
    return f, vadd(rot(joint.inertia, ang), cross(c, f))


def _joint_placement(joint: _Joint, q: list):
    """``(R, p)`` of ``jointPlacement * M_J(q)`` (scalars)."""
    E, p0 = joint.rotation, joint.translation
    u = joint.axis
    x = q[joint.idx_q]
    if joint.kind == PRISMATIC:
        return E, vadd(p0, rot(E, scale(u, x)))
    if joint.kind == CONTINUOUS:
        c, s = x, q[joint.idx_q + 1]
    else:
        c, s = cos(x), sin(x)
    return matmul(E, _axis_rotation(u, c, s)), p0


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
            R[i][j], R[j][i] = neg(s), s
            return tuple(tuple(row) for row in R)
    ux, uy, uz = u
    one_c = sub(1.0, c)
    return (
        (add(c, mul(one_c, ux * ux)), sub(mul(one_c, ux * uy), mul(s, uz)),
         add(mul(one_c, ux * uz), mul(s, uy))),
        (add(mul(one_c, ux * uy), mul(s, uz)), add(c, mul(one_c, uy * uy)),
         sub(mul(one_c, uy * uz), mul(s, ux))),
        (sub(mul(one_c, ux * uz), mul(s, uy)), add(mul(one_c, uy * uz), mul(s, ux)),
         add(c, mul(one_c, uz * uz))),
    )  # fmt: skip


def _vec(x) -> Vec3:
    arr = np.asarray(x, dtype=float).reshape(3)
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _mat(x) -> tuple[Vec3, Vec3, Vec3]:
    arr = np.asarray(x, dtype=float).reshape(3, 3)
    return tuple(_vec(row) for row in arr)  # type: ignore[return-value]
