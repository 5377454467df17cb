"""Forward kinematics of one frame for many configurations at once (numpy, no Python loop).

Pinocchio's ``forwardKinematics`` + ``updateFramePlacement`` work on one
configuration per call; recording the end effector of a 5-s run at 1 ms is
5001 calls. For the kinematic chains of fixed-base arms -- every joint on the
path from the world to the frame revolute, prismatic or continuous, about any
axis -- the same placements follow from a handful of array operations over all
samples:

.. math::

    {}^0M_i = {}^0M_{\\lambda(i)} \\; {}^{\\lambda(i)}X_i \\; M_J(q_i),
    \\qquad {}^0M_f = {}^0M_{j(f)} \\; {}^{j(f)}X_f ,

with ``X_i`` the joint's placement in its parent (``model.jointPlacements``),
``X_f`` the frame's placement in its joint, and the joint motion
``M_J = (R(u, theta), 0)`` for a revolute joint of axis ``u``
(Rodrigues: ``R = I + sin(theta) [u]x + (1 - cos(theta)) [u]x^2``), with
``(cos(theta), sin(theta))`` read directly from ``q`` for a continuous joint,
and ``M_J = (I, u q)`` for a prismatic one. These are Pinocchio's own
conventions, so the results agree with it to 1e-12 m (``FK_ATOL`` in
``tests/test_kinematics.py``).

The joints themselves: :class:`JointInfo` describes one movable joint, and
:class:`JointLayout` places the joints of a model of 1-DOF joints in ``q`` and
``v``, with which ``pin.difference`` and ``pin.integrate`` of ``N``
configurations are a few array operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError

Matrix = NDArray[np.float64]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: Joint kinds handled here.
REVOLUTE, CONTINUOUS, PRISMATIC = "revolute", "continuous", "prismatic"


@dataclass(frozen=True, eq=False)
class _Link:
    """One joint on the path: its kind, axis, configuration index and placement in its parent."""

    kind: str
    axis: NDArray[np.float64]
    idx_q: int
    rotation_t: Matrix  # (3, 3): transpose of the placement's rotation in the parent joint
    translation: NDArray[np.float64]  # (3,)
    cross_t: Matrix  # (3, 3): transpose of [axis]x
    rotation: Matrix  # (3, 3), contiguous
    cross: Matrix  # (3, 3) [axis]x, contiguous


def joint_kind(joint: pin.JointModel) -> tuple[str, NDArray[np.float64]] | None:
    """``(kind, unit axis)`` of a revolute, continuous or prismatic joint, else ``None``."""
    name = joint.shortname()
    short = name.removeprefix("JointModel")
    if short in ("RX", "RY", "RZ"):
        return REVOLUTE, np.array(_AXES[short[1]])
    if short in ("RUBX", "RUBY", "RUBZ"):
        return CONTINUOUS, np.array(_AXES[short[3]])
    if short in ("PX", "PY", "PZ"):
        return PRISMATIC, np.array(_AXES[short[1]])
    unaligned = {
        "RevoluteUnaligned": REVOLUTE,
        "RevoluteUnboundedUnaligned": CONTINUOUS,
        "PrismaticUnaligned": PRISMATIC,
    }
    if short in unaligned:
        axis = getattr(joint.extract(), "axis", None)
        if axis is None:
            return None
        axis = np.asarray(axis, dtype=float)
        return unaligned[short], axis / np.linalg.norm(axis)
    return None


class FrameKinematics:
    """World placement of one frame of a model, for ``N`` configurations in one pass.

    Args:
        model: the Pinocchio model.
        frame_id: index of the frame (``model.getFrameId(name)``).

    Raises:
        ParameterError: a joint on the path from the world to the frame is not
            revolute, continuous or prismatic (spherical, free-flyer, mimic...).
    """

    def __init__(self, model: pin.Model, frame_id: int) -> None:
        if not 0 <= frame_id < model.nframes:
            raise ParameterError("frame_id", frame_id, f"an index below {model.nframes}")
        self.model, self.frame_id = model, frame_id
        frame = model.frames[frame_id]
        path = []
        j = frame.parentJoint
        while j > 0:
            path.append(j)
            j = model.parents[j]
        links = []
        for j in reversed(path):
            kind = joint_kind(model.joints[j])
            if kind is None:
                raise ParameterError(
                    "joint",
                    f"{model.names[j]} ({model.joints[j].shortname()})",
                    "revolute, continuous or prismatic joints on the path to the frame",
                )
            placement = model.jointPlacements[j]
            links.append(
                _Link(
                    kind[0],
                    kind[1],
                    model.joints[j].idx_q,
                    np.ascontiguousarray(np.array(placement.rotation).T),
                    np.array(placement.translation),
                    np.ascontiguousarray(_cross(kind[1]).T),
                    np.array(placement.rotation),
                    _cross(kind[1]),
                )
            )
        self._links = tuple(links)
        self._frame_rotation = np.array(frame.placement.rotation)
        self._frame_rotation_t = np.ascontiguousarray(self._frame_rotation.T)
        self._frame_translation = np.array(frame.placement.translation)

    @staticmethod
    def supports(model: pin.Model, frame_id: int) -> bool:
        """True when every joint on the path to the frame is handled here."""
        j = model.frames[frame_id].parentJoint
        while j > 0:
            if joint_kind(model.joints[j]) is None:
                return False
            j = model.parents[j]
        return True

    def placements(self, q: Matrix) -> tuple[Matrix, Matrix]:
        """World rotations ``(N, 3, 3)`` and positions ``(N, 3)`` [m] of the frame."""
        q = self._check(q)
        R, p = self._joint_placement(q)
        if R is None:  # the frame hangs on the world
            n = len(q)
            rotation = np.broadcast_to(self._frame_rotation, (n, 3, 3)).copy()
            return rotation, np.tile(self._frame_translation, (n, 1))
        Rf = self._frame_rotation_t @ R  # (3, 3, N): row i of R times the frame's rotation
        return Rf.transpose(2, 0, 1).copy(), (p + _times(R, self._frame_translation)).T.copy()

    def positions(self, q: Matrix) -> Matrix:
        """World positions ``(N, 3)`` [m] of the frame for configurations ``q`` ``(N, nq)``.

        Only the frame's origin is carried, from the frame back to the world:
        ``w <- X_i (M_J(q_i) w)`` with ``w`` starting at the frame's offset, so
        each joint costs a few operations on ``(3, N)`` arrays (no rotation
        matrices are formed).
        """
        q = self._check(q)
        w = np.repeat(self._frame_translation[:, None], len(q), axis=1)
        for link in reversed(self._links):
            qi = q[:, link.idx_q]
            if link.kind == PRISMATIC:
                w += link.axis[:, None] * qi
            else:
                if link.kind == CONTINUOUS:
                    c, s = qi, q[:, link.idx_q + 1]
                else:
                    c, s = np.cos(qi), np.sin(qi)
                # Rodrigues on a vector: c w + s (u x w) + (1 - c) (u . w) u.
                along = (link.axis @ w) * (1.0 - c)
                w = c * w + s * (link.cross @ w) + link.axis[:, None] * along
            w = link.rotation @ w
            w += link.translation[:, None]
        return w.T.copy()

    def _check(self, q: Matrix) -> Matrix:
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.model.nq:
            raise ParameterError("q", f"shape {q.shape}", f"(N, {self.model.nq})")
        return q

    def _joint_placement(self, q: Matrix) -> tuple[Matrix | None, Matrix | None]:
        """World placement of the frame's joint, component-major: ``R (3, 3, N)``, ``p (3, N)``.

        In this layout ``M.T @ R`` is ``R M`` for a constant 3x3 ``M`` (small
        BLAS products over contiguous rows of ``N`` samples) and
        :func:`_times` is ``R x`` for a constant vector ``x``.
        """
        R = p = None
        n = len(q)
        for link in self._links:
            if R is None:  # parent is the world: its placement is the identity
                A = np.repeat(link.rotation_t.T[:, :, None], n, axis=2)
                p = np.repeat(link.translation[:, None], n, axis=1)
            else:
                A = link.rotation_t @ R
                p = p + _times(R, link.translation)
            if link.kind == PRISMATIC:
                p = p + _times(A, link.axis) * q[:, link.idx_q]
                R = A
                continue
            if link.kind == CONTINUOUS:
                c, s = q[:, link.idx_q], q[:, link.idx_q + 1]
            else:
                c, s = np.cos(q[:, link.idx_q]), np.sin(q[:, link.idx_q])
            R = _rotate(A, link.axis, link.cross_t, c, s)
        return R, p


def _times(R: Matrix, x: NDArray[np.float64]) -> Matrix:
    """``R x`` for rotations ``R`` of shape ``(3, 3, N)`` and a constant vector: ``(3, N)``."""
    return R[:, 0] * x[0] + R[:, 1] * x[1] + R[:, 2] * x[2]


def _cross(u: NDArray[np.float64]) -> Matrix:
    """``[u]x``, the matrix of ``x -> u x x``."""
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def _rotate(
    A: Matrix, axis: NDArray[np.float64], cross_t: Matrix, c: NDArray, s: NDArray
) -> Matrix:
    """``A R(axis, theta)``, ``A`` of shape ``(3, 3, N)``, angles given by cosines and sines.

    Rodrigues, ``R = c I + s [u]x + (1 - c) u u^T``, so
    ``A R = c A + s A [u]x + (1 - c) (A u) u^T`` (``cross_t`` is ``[u]x^T``,
    contiguous, so that ``cross_t @ A`` is a BLAS product).
    """
    Au = _times(A, axis)  # (3, N)
    out = A * c
    out += (cross_t @ A) * s
    out += (Au[:, None, :] * axis[None, :, None]) * (1.0 - c)
    return out


def frame_positions(model: pin.Model, frame_id: int, q: Matrix) -> Matrix:
    """World positions ``(N, 3)`` [m] of a frame for ``N`` configurations (rows of ``q``)."""
    return FrameKinematics(model, frame_id).positions(q)


# ------------------------------------------------------- configurations in rows
@dataclass(frozen=True)
class JointInfo:
    """One actuated joint of the (possibly reduced) model.

    Attributes:
        name: joint name in the URDF.
        nq: number of configuration entries (2 for a continuous joint: cos, sin).
        nv: number of velocity entries.
        idx_q: first index in the configuration vector.
        idx_v: first index in the velocity vector.
    """

    name: str
    nq: int
    nv: int
    idx_q: int
    idx_v: int


@dataclass(frozen=True, eq=False)
class JointLayout:
    """Where the joints of a model of 1-DOF joints sit in ``q`` and ``v``.

    Continuous (unbounded revolute) joints store ``(cos, sin)`` at
    ``q[angle_q]``, ``q[angle_q + 1]`` and move ``v[angle_v]``; the other
    joints (revolute, prismatic) are plain coordinates ``q[plain_q] <-> v[plain_v]``.
    With it, Pinocchio's Lie-group operations on ``N`` configurations are a few
    array operations (:meth:`difference`, :meth:`integrate`), with the same
    formulas as ``pin.difference`` and ``pin.integrate``.
    """

    angle_q: NDArray[np.intp]
    angle_v: NDArray[np.intp]
    plain_q: NDArray[np.intp]
    plain_v: NDArray[np.intp]

    @staticmethod
    def of(model: pin.Model) -> JointLayout | None:
        """The layout of ``model``, or ``None`` when a joint has more than one
        degree of freedom (a spherical or free-flyer joint)."""
        angle_q, angle_v, plain_q, plain_v = [], [], [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nv == 0:
                continue
            if joint.nv != 1 or joint.nq not in (1, 2):
                return None
            if joint.nq == 2:
                angle_q.append(joint.idx_q)
                angle_v.append(joint.idx_v)
            else:
                plain_q.append(joint.idx_q)
                plain_v.append(joint.idx_v)
        return JointLayout(
            *(np.array(ix, dtype=np.intp) for ix in (angle_q, angle_v, plain_q, plain_v))
        )

    def difference(self, q0: Matrix, q1: Matrix) -> Matrix:
        """Tangent vectors ``(N, nv)`` from the rows of ``q0`` to those of ``q1``:
        ``atan2(c0 s1 - s0 c1, c0 c1 + s0 s1)`` for a continuous joint, ``q1 - q0`` otherwise."""
        out = np.empty((len(q0), len(self.angle_v) + len(self.plain_v)))
        a = self.angle_q
        c0, s0, c1, s1 = q0[:, a], q0[:, a + 1], q1[:, a], q1[:, a + 1]
        out[:, self.angle_v] = np.arctan2(c0 * s1 - s0 * c1, c0 * c1 + s0 * s1)
        out[:, self.plain_v] = q1[:, self.plain_q] - q0[:, self.plain_q]
        return out

    def integrate(self, q: Matrix, dq: Matrix) -> Matrix:
        """Configurations ``(N, nq)`` reached from the rows of ``q`` along those of ``dq``:
        ``(cos, sin)`` turned by ``dq`` for a continuous joint, ``q + dq`` otherwise."""
        out = np.empty_like(q)
        a = self.angle_q
        c, s = q[:, a], q[:, a + 1]
        cd, sd = np.cos(dq[:, self.angle_v]), np.sin(dq[:, self.angle_v])
        out[:, a], out[:, a + 1] = c * cd - s * sd, s * cd + c * sd
        out[:, self.plain_q] = q[:, self.plain_q] + dq[:, self.plain_v]
        return out
