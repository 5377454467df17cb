"""The joint-torque regressor of a robot with Pinocchio, for an adaptive law.

:class:`PinocchioRegressor` implements
:class:`twolink_pin.controllers.regressor.RegressorDynamics`: the reference form
of the equations of motion (Slotine and Li, 1987, Eq. 9),

.. math::

    M(q)\\,a_r + C(q, \\dot q)\\,v_r + G(q) = Y(q, \\dot q, v_r, a_r)\\,\\theta + \\tau_0 ,

for one of two estimated parameter sets (``estimate``):

- ``"payload"``: ``theta = (m,)``, the mass [kg] of a point carried by the
  end-effector frame at the frame's origin, added to the model as loaded (the
  same body as :func:`~twolink_pin.models.payload.add_payload` builds);
  ``tau_0`` is the torque of the model as loaded. Bounds ``0 <= m <= payload_max``.
- ``"inertia"``: the ten inertial parameters of every body (joint) in
  Pinocchio's order ``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz,
  I_zz)`` [kg, kg m, kg m^2], the rotational inertia about the joint frame's
  origin (``pin.Inertia.toDynamicParameters``); ``tau_0`` holds the rotor
  armature only.

Pinocchio's ``computeJointTorqueRegressor(q, v, a)`` gives ``Y`` with
``Y theta = M a + C(q, v) v + G``: the velocity enters twice. The two
velocities of the reference form come from the polarization of the
Christoffel form ``B(v, w) = C(q, v) w`` (symmetric in ``v, w``):
``B(v, w) = B(u+, u+) - B(u-, u-)`` with ``u+- = (v +- w) / 2``, so

``Y(q, v, v_r, a_r) = Y_pin(q, u+, a_r) - Y_pin^(g=0)(q, u-, 0)``,

the second term from a copy of the model without gravity. Its ``C`` is the
Christoffel matrix, for which ``dM/dt - 2 C`` is skew-symmetric (what the
Lyapunov argument of the adaptive law needs); it equals
``pin.computeCoriolisMatrix``.

Physical consistency of ``"inertia"`` (Wensing, Kim and Slotine, "Linear
matrix inequalities for physically consistent inertial parameter
identification", IEEE RA-L 3(1), 2018): the parameters of a body are those of
a real mass distribution iff its pseudo-inertia matrix

``J = [[Sigma, h], [h^T, m]]``, ``Sigma = tr(I)/2 * 1 - I``, ``h = m c``

is positive semidefinite. :meth:`PinocchioRegressor.project` clips the negative
eigenvalues of each body's ``J`` to zero: the Frobenius-nearest consistent
``J``, which is the nearest point in the metric ``theta^T P theta = sum ||J||_F^2``
that :meth:`PinocchioRegressor.parameter_metric` returns.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .. import fast_paths
from ..exceptions import ParameterError
from ..limits import MAX_PAYLOAD
from .robot_model import RobotModel

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: The estimated parameter sets.
ESTIMATES: tuple[str, ...] = ("payload", "inertia")

#: Names of Pinocchio's ten inertial parameters of a body, in order.
INERTIA_PARAMETERS: tuple[str, ...] = (
    "m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz",
)  # fmt: skip


def pseudo_inertia(phi: Vector) -> Matrix:
    """The 4x4 pseudo-inertia ``[[tr(I)/2 1 - I, m c], [m c^T, m]]`` of ten parameters."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = phi
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = (hx, hy, hz)
    J[3, 3] = m
    return J


def pseudo_inertias(phi: Matrix) -> Matrix:
    """:func:`pseudo_inertia` of every row of ``phi`` (shape ``(L, 10)``), shape ``(L, 4, 4)``.

    The same operations on each number (IEEE arithmetic in Python floats, so the same
    bits, with the trace summed in ``np.trace``'s order, ``(I_xx + I_yy) + I_zz``) and
    one array made at the end.
    """
    rows = []
    for m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz in np.asarray(phi, dtype=float).tolist():
        s = 0.5 * ((ixx + iyy) + izz)
        off = s * 0.0  # the products of 0.5 tr(I) with the identity's zeros
        rows.append((
            (s * 1.0 - ixx, off - ixy, off - ixz, hx),
            (off - ixy, s * 1.0 - iyy, off - iyz, hy),
            (off - ixz, off - iyz, s * 1.0 - izz, hz),
            (hx, hy, hz, m),
        ))  # fmt: skip
    return np.array(rows, dtype=float).reshape(len(rows), 4, 4)


def from_pseudo_inertia(J: Matrix) -> Vector:
    """The ten parameters of a pseudo-inertia (inverse of :func:`pseudo_inertia`)."""
    sigma = 0.5 * (J[:3, :3] + J[:3, :3].T)
    inertia = np.trace(sigma) * np.eye(3) - sigma
    h = 0.5 * (J[:3, 3] + J[3, :3])
    return np.array([
        J[3, 3], h[0], h[1], h[2],
        inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2], inertia[2, 2],
    ])  # fmt: skip


def _parameters_of_pseudo_inertia(J: Matrix) -> Vector:
    """:func:`from_pseudo_inertia` with the same operations on each number, in Python floats
    (the same bits; the trace in ``np.trace``'s order)."""
    (j00, j01, j02, j03), (j10, j11, j12, j13), (j20, j21, j22, j23), (j30, j31, j32, j33) = (
        J.tolist()
    )
    s00, s11, s22 = 0.5 * (j00 + j00), 0.5 * (j11 + j11), 0.5 * (j22 + j22)
    s01, s02, s12 = 0.5 * (j01 + j10), 0.5 * (j02 + j20), 0.5 * (j12 + j21)
    tr = (s00 + s11) + s22
    off = tr * 0.0
    return np.array([
        j33, 0.5 * (j03 + j30), 0.5 * (j13 + j31), 0.5 * (j23 + j32),
        tr * 1.0 - s00, off - s01, tr * 1.0 - s11, off - s02, off - s12, tr * 1.0 - s22,
    ])  # fmt: skip


def _body_metric() -> Matrix:
    """``P`` with ``phi^T P phi = ||pseudo_inertia(phi)||_F^2`` (the map is linear)."""
    basis = [pseudo_inertia(e) for e in np.eye(10)]
    return np.array([[np.sum(a * b) for b in basis] for a in basis])


class PinocchioRegressor:
    """A robot's equations of motion linear in a payload mass or in every link's inertia.

    Args:
        robot: the controller's model (not modified).
        estimate: ``"payload"`` or ``"inertia"`` (see the module docstring).
        payload: the initial payload estimate [kg] (``"payload"`` only; default 0).
        payload_max: upper bound of the payload estimate [kg].
        frame: the frame that carries the payload (default: ``robot.ee_frame``).

    Raises:
        ParameterError: an unknown ``estimate``, a payload outside
            ``[0, payload_max]``, a bound outside ``(0, MAX_PAYLOAD]``, or a frame fixed
            to the world.
    """

    def __init__(
        self,
        robot: RobotModel,
        estimate: str = "payload",
        *,
        payload: float = 0.0,
        payload_max: float = 100.0,
        frame: str | None = None,
    ) -> None:
        if estimate not in ESTIMATES:
            raise ParameterError("estimate", estimate, f"one of {', '.join(ESTIMATES)}")
        if not (_finite(payload_max) and 0.0 < payload_max <= MAX_PAYLOAD):
            raise ParameterError("payload_max", payload_max, f"in (0, {MAX_PAYLOAD:g}] [kg]")
        if not (_finite(payload) and 0.0 <= payload <= payload_max):
            raise ParameterError("payload", payload, f"in [0, payload_max = {payload_max:g}] [kg]")
        self.robot = robot
        self.estimate = estimate
        self.payload_max = float(payload_max)
        self._model = robot.model
        self._data = self._model.createData()
        self._model0 = robot.model.copy()
        self._model0.gravity.linear = np.zeros(3)
        self._data0 = self._model0.createData()
        self._nv = int(robot.nv)
        self._zero = np.zeros(self._nv)
        self._armature = np.asarray(self._model.armature, dtype=float).copy()
        self._has_armature = bool(np.any(self._armature != 0.0))
        self._links = self._model.njoints - 1
        self._theta_model = np.concatenate(
            [self._model.inertias[i].toDynamicParameters() for i in range(1, self._model.njoints)]
        )
        if estimate == "payload":
            frame_id = robot.frame_id(robot.ee_frame if frame is None else frame)
            placed = self._model.frames[frame_id]
            if placed.parentJoint == 0:
                raise ParameterError(
                    "payload frame", placed.name, "a frame moved by a joint (this one is fixed)"
                )
            point = pin.Inertia(1.0, placed.placement.translation.copy(), np.zeros((3, 3)))
            self.frame = placed.name
            self._columns = slice(10 * (placed.parentJoint - 1), 10 * placed.parentJoint)
            self._unit_point = point.toDynamicParameters()
            self._nominal = np.array([float(payload)])
            self._names: tuple[str, ...] = ("payload.mass",)
            self._metric = np.eye(1)
        else:
            self.frame = None
            self._nominal = self._theta_model.copy()
            joints = [self._model.names[i] for i in range(1, self._model.njoints)]
            self._names = tuple(f"{j}.{p}" for j in joints for p in INERTIA_PARAMETERS)
            self._metric = np.kron(np.eye(self._links), _body_metric())

    # ------------------------------------------------------------ the protocol
    @property
    def nq(self) -> int:
        return self.robot.nq

    @property
    def nv(self) -> int:
        return self.robot.nv

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self._names

    def nominal_parameters(self) -> Vector:
        return self._nominal.copy()

    def parameter_metric(self) -> Matrix:
        return self._metric.copy()

    def project(self, theta: Vector) -> Vector:
        theta = np.asarray(theta, dtype=float)
        if self.estimate == "payload":
            if theta.shape == (1,) and fast_paths.enabled():
                return np.array([_clip(float(theta[0]), self.payload_max)])
            return np.clip(theta, 0.0, self.payload_max)
        if not fast_paths.enabled():
            return self._project_each(theta)
        # Every body's eigendecomposition in one call of LAPACK's syevd, as np.linalg.eigh
        # calls it (the same bits per body; one wrapper instead of one per body).
        with np.errstate(all="ignore"):
            w, U = _eigh(pseudo_inertias(theta.reshape(self._links, 10)))
        if not np.isfinite(w).all():
            return self._project_each(theta)  # np.linalg.eigh's result or LinAlgError
        out = theta.copy()
        for i, smallest in enumerate(w[:, 0].tolist()):
            if smallest < 0.0:
                Ui = U[i]
                nearest = (Ui * np.maximum(w[i], 0.0)) @ Ui.T
                out[10 * i : 10 * i + 10] = _parameters_of_pseudo_inertia(nearest)
        return out

    def _project_each(self, theta: Vector) -> Vector:
        """The projection body by body with ``np.linalg.eigh`` (the plain form)."""
        out = theta.copy()
        for i in range(self._links):
            block = slice(10 * i, 10 * i + 10)
            J = pseudo_inertia(theta[block])
            w, U = np.linalg.eigh(J)
            if w[0] < 0.0:
                out[block] = from_pseudo_inertia((U * np.maximum(w, 0.0)) @ U.T)
        return out

    def regressor(
        self, q: Vector, v: Vector, v_ref: Vector, a_ref: Vector
    ) -> tuple[Matrix, Vector]:
        """``(Y, tau_0)`` with ``Y theta + tau_0 = M(q) a_ref + C(q, v) v_ref + G(q)``."""
        Y = self.full_regressor(q, v, v_ref, a_ref)
        tau0 = self._armature * a_ref if self._has_armature else np.zeros(self._nv)
        if self.estimate == "inertia":
            return Y, tau0
        return (Y[:, self._columns] @ self._unit_point)[:, None], Y @ self._theta_model + tau0

    def difference(self, q0: Vector, q1: Vector) -> Vector:
        return self.robot.difference(q0, q1)

    # ------------------------------------------------------------------ helpers
    def full_regressor(self, q: Vector, v: Vector, v_ref: Vector, a_ref: Vector) -> Matrix:
        """The regressor of every body's ten parameters (shape ``(nv, 10 (njoints - 1))``),
        without the armature: ``Y_pin(q, u+, a_r) - Y_pin^(g=0)(q, u-, 0)``."""
        up = 0.5 * (v + v_ref)
        um = 0.5 * (v - v_ref)
        # Each call returns its own data's buffer: their difference is a new array.
        return pin.computeJointTorqueRegressor(
            self._model, self._data, q, up, a_ref
        ) - pin.computeJointTorqueRegressor(self._model0, self._data0, q, um, self._zero)

    def parameters_of(self, robot: RobotModel) -> Vector:
        """``theta`` of another robot with the same joints (a plant), in this set.

        For ``"payload"``, the mass the plant carries beyond the model at the
        payload frame's joint (its body's mass difference).
        """
        theta = np.concatenate(
            [robot.model.inertias[i].toDynamicParameters() for i in range(1, robot.model.njoints)]
        )
        if self.estimate == "inertia":
            return theta
        first = self._columns.start
        return np.array([theta[first] - self._theta_model[first]])

    def __repr__(self) -> str:
        return f"PinocchioRegressor({self.robot.name!r}, estimate={self.estimate!r})"


def _clip(x: float, upper: float) -> float:
    """``np.clip(x, 0.0, upper)`` of one number, as numpy clips: NaN stays NaN, a bound
    replaces ``x`` only beyond it (``-0.0`` stays ``-0.0``)."""
    if x < 0.0:
        return 0.0
    return upper if x > upper else x


def _eigh_kernel():
    """``np.linalg.eigh``'s gufunc (lower triangle, stacks of matrices), or ``np.linalg.eigh``
    itself where this numpy does not have it."""
    try:
        from numpy.linalg import _umath_linalg

        return _umath_linalg.eigh_lo
    except (ImportError, AttributeError):
        return np.linalg.eigh


_eigh = _eigh_kernel()


def _finite(value: object) -> bool:
    return (
        not isinstance(value, bool)
        and isinstance(value, (int, float, np.floating))
        and math.isfinite(value)
    )
