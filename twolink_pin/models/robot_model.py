"""A robot in Pinocchio: its model, a data buffer and its dynamics.

:class:`RobotModel` implements :class:`twolink_pin.controllers.RobotDynamics` with
Pinocchio's algorithms:

- ``M(q)``: composite rigid-body algorithm (``pin.crba``, full symmetric matrix);
- ``C(q, v)`` (vector) and ``G(q)``: recursive Newton-Euler
  (``pin.nonLinearEffects`` minus ``pin.computeGeneralizedGravity``);
- inverse dynamics ``M a + C + G``: ``pin.rnea``, which is the whole computed
  torque law of Guechi et al., Eq. (8), in one call;
- forward dynamics ``M^-1 (tau - C - G)``: articulated-body algorithm (``pin.aba``).

The same class serves as the *plant* of a simulation and as the *model* inside
a controller; building two instances with different parameters (gravity, a
URDF with other masses) gives a model mismatch.

What is not the model lives beside it: loading and checking a URDF in
:mod:`.model_loading` (:meth:`RobotModel.from_urdf` calls it), the argument
checks in :mod:`.arguments`, the forms over many states in :mod:`.batch_forms`
(``robot.batch``), the vectorized kinematics and Lie-group rows in
:mod:`.kinematics`, the visual geometry in
:mod:`twolink_pin.visualization.robot_visuals`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from .arguments import ArgumentCheck
from .batch_forms import BatchForms
from .kinematics import JointInfo
from .model_loading import (
    MAX_GRAVITY,
    ExtraFrame,
    UrdfOrigin,
    check_gravity,
    check_mass_matrix,
    choose_ee_frame,
    frame_names,
    load_urdf,
)

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: The names other modules import from here (defined where their concept lives).
__all__ = [
    "MAX_GRAVITY",
    "ExtraFrame",
    "JointInfo",
    "RobotModel",
    "UrdfOrigin",
]


class RobotModel:
    """A fixed-base robot: Pinocchio model, data, end-effector frame and gravity.

    Use :meth:`from_urdf` to build one from a file. The constructor takes a
    model its caller built and keeps a copy of it (the caller's model is never
    changed), whose gravity vector is set to ``(0, 0, -gravity)`` [m/s^2] in
    the world frame. The model is fixed for the life of the robot
    (:meth:`with_model` gives a robot on another one); after editing the
    numbers of :attr:`model` in place, call ``robot.batch.invalidate()``.

    The public methods check their arguments where they enter
    (:class:`~twolink_pin.models.arguments.ArgumentCheck`) and accept lists: a
    wrong size raises :class:`ParameterError` naming the argument and the
    expected length.

    Attributes:
        data: a Pinocchio data buffer for :attr:`model`.
        origin: what the model was built from (:class:`UrdfOrigin`).
        ee_frame: name of the end-effector frame; ``ee_frame_id`` its index.
        gravity: gravity magnitude [m/s^2].
        is_euclidean: ``nq == nv`` (no continuous joint).
        joints: the movable joints, in configuration order.
        batch: the forms over ``N`` states (:class:`~twolink_pin.models.batch_forms.BatchForms`).
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        urdf_path: Path | None = None,
        package_dirs: Sequence[Path] = (),
        ee_frame: str | None = None,
        gravity: float = 9.81,
        locked_joints: Sequence[str] = (),
        full_model: pin.Model | None = None,
        lock_configuration: Vector | None = None,
    ) -> None:
        self.gravity = check_gravity(gravity)
        own = model.copy()  # never the caller's model: its gravity is set below
        own.gravity.linear = np.array([0.0, 0.0, -self.gravity])
        self._model = own
        self.data = own.createData()
        self.origin = UrdfOrigin(
            path=urdf_path,
            package_dirs=tuple(Path(p) for p in package_dirs),
            locked_joints=tuple(locked_joints),
            full_model=full_model if full_model is not None else own,
            lock_configuration=lock_configuration,
        )
        self.ee_frame = choose_ee_frame(own, ee_frame, urdf_path)
        self.ee_frame_id = own.getFrameId(self.ee_frame)
        # Continuous joints have nq = 2, nv = 1: the configuration is not a vector space.
        self.is_euclidean = own.nq == own.nv
        self.joints = tuple(
            JointInfo(own.names[j], own.joints[j].nq, own.joints[j].nv,
                      own.joints[j].idx_q, own.joints[j].idx_v)
            for j in range(1, own.njoints)
            if own.joints[j].nv > 0
        )  # fmt: skip
        self._check = ArgumentCheck(own.nq, own.nv, self.joint_names)
        self.batch = BatchForms(own, self.ee_frame_id)

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        gravity: float = 9.81,
        ee_frame: str | None = None,
        package_dirs: Iterable[str | Path] = (),
        locked_joints: Iterable[str] = (),
        lock_values: Mapping[str, float] | None = None,
        extra_frames: Iterable[ExtraFrame] = (),
        validate: bool = True,
    ) -> RobotModel:
        """Load a URDF file: :func:`~twolink_pin.models.model_loading.load_urdf` bounds its
        size, checks it (lxml and yourdfpy, one line naming the link or joint at
        fault) and parses it with Pinocchio (its messages captured into the error).

        Args:
            path: the URDF file.
            gravity: gravity magnitude [m/s^2], along -z of the world frame.
            ee_frame: end-effector frame name; default: the first of
                ``DEFAULT_EE_FRAMES`` present, else the last frame of the chain.
            package_dirs: folders in which ``package://`` mesh paths are resolved.
            locked_joints: joints to remove from the model (``pin.buildReducedModel``).
            lock_values: the value [rad or m] at which each locked joint is held
                (an angle for a continuous joint); default: its neutral value (0).
            extra_frames: frames to add before locking (e.g. a tool tip).
            validate: check the file with :func:`~twolink_pin.models.urdf_check.validate_urdf`
                first (``False`` for files known to be good, which saves loading yourdfpy).

        Raises:
            UrdfNotFoundError: the file does not exist.
            UrdfError: the file is too large, does not parse, describes no
                usable robot (no movable joint, a floating or planar joint, a
                mass beyond ``MAX_LINK_MASS``, a singular mass matrix), or names
                an unknown joint to lock or an unknown parent frame.
            ParameterError: ``gravity`` is not in ``[0, MAX_GRAVITY]``.
        """
        check_gravity(gravity)  # before the file is parsed
        loaded = load_urdf(
            path,
            package_dirs=package_dirs,
            locked_joints=locked_joints,
            lock_values=lock_values,
            extra_frames=extra_frames,
            validate=validate,
        )
        robot = cls._on(loaded.model, loaded.origin, ee_frame, gravity)
        check_mass_matrix(robot.model, robot.urdf_path)
        return robot

    def with_model(self, model: pin.Model) -> RobotModel:
        """The same robot (file, frames, gravity, locks, visual geometry) on ``model``.

        ``model`` is a copy of :attr:`model` with other inertias (a payload, scaled
        masses): the structure must be the same; this robot is not modified.
        """
        return RobotModel._on(model, self.origin, self.ee_frame, self.gravity)

    @classmethod
    def _on(cls, model: pin.Model, origin: UrdfOrigin, ee: str | None, g: float) -> RobotModel:
        o = origin
        return cls(model, urdf_path=o.path, package_dirs=o.package_dirs, ee_frame=ee, gravity=g,
                   locked_joints=o.locked_joints, full_model=o.full_model,
                   lock_configuration=o.lock_configuration)  # fmt: skip

    # --------------------------------------------------------------- properties
    @property
    def model(self) -> pin.Model:
        """The Pinocchio model (after locking joints, if any); this robot's own copy."""
        return self._model

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return self._model.nq

    @property
    def nv(self) -> int:
        """Size of the velocity vector (number of degrees of freedom)."""
        return self._model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the movable joints."""
        return tuple(j.name for j in self.joints)

    @property
    def name(self) -> str:
        """The robot's name in its URDF."""
        return self._model.name

    @property
    def urdf_path(self) -> Path | None:
        """The URDF file the model came from (``None`` for a model built in memory)."""
        return self.origin.path

    @property
    def package_dirs(self) -> tuple[Path, ...]:
        """Folders searched for ``package://`` meshes."""
        return self.origin.package_dirs

    @property
    def locked_joints(self) -> tuple[str, ...]:
        """Names of the joints locked at their reference value."""
        return self.origin.locked_joints

    @property
    def torque_limits(self) -> Vector | None:
        """Effort limits [N m] from the URDF, ``inf`` where a limit is zero or missing.

        ``None`` when no joint has a positive limit (example-robot-data's double
        pendulum writes all limits as zero: that means "no limit", not "no torque").
        """
        lim = np.asarray(self._model.effortLimit, dtype=float).copy()
        lim[~(lim > 0.0)] = np.inf
        lim[~np.isfinite(lim)] = np.inf
        return None if np.all(np.isinf(lim)) else lim

    # ----------------------------------------------------------- configurations
    def neutral(self) -> Vector:
        """The neutral configuration (zero angles; ``(1, 0)`` for continuous joints)."""
        return pin.neutral(self._model)

    def configuration(self, values: ArrayLike, name: str = "q") -> Vector:
        """A configuration from one value per joint, or from a whole configuration vector.

        ``nv`` values are joint coordinates [rad or m] -- for a continuous
        joint its angle, turned into ``(cos, sin)`` by
        ``pin.integrate(model, neutral, values)``; ``nq`` values (when
        ``nq != nv``) are taken as a configuration vector as it is.

        Raises:
            ParameterError: another number of values (the message gives the
                expected length and the joint names), non-finite values, or
                ``(cos, sin)`` pairs that are not of unit norm.
        """
        expected = self._check.expected_values()
        try:
            arr = np.asarray(values, dtype=float).reshape(-1)
        except (TypeError, ValueError) as error:
            raise ParameterError(name, values, expected) from error
        if arr.size not in (self.nv, self.nq):
            raise ParameterError(name, arr.tolist(), expected)
        if not np.all(np.isfinite(arr)):
            raise ParameterError(name, arr.tolist(), "finite numbers (no NaN or inf)")
        if arr.size == self.nv:
            return pin.integrate(self._model, self.neutral(), arr)
        if not pin.isNormalized(self._model, arr, 1e-9):
            raise ParameterError(
                name,
                arr.tolist(),
                f"(cos, sin) pairs of unit norm for the continuous joints ({expected})",
            )
        return arr

    def joint_values(self, q: ArrayLike) -> Vector:
        """One value per joint [rad or m]; the inverse of :meth:`configuration`.

        ``pin.difference(neutral, q)``: for a continuous joint its angle in (-pi, pi].
        """
        return self.difference(self.neutral(), q)

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> Vector:
        """Tangent vector from ``q0`` to ``q1`` (``q1 - q0`` for ordinary joints)."""
        q0, q1 = self._check.q(q0, "q0"), self._check.q(q1, "q1")
        return q1 - q0 if self.is_euclidean else pin.difference(self._model, q0, q1)

    def integrate(self, q: ArrayLike, dq: ArrayLike) -> Vector:
        """Configuration reached from ``q`` along the tangent vector ``dq``."""
        q, dq = self._check.q(q), self._check.v(dq, "dq")
        return q + dq if self.is_euclidean else pin.integrate(self._model, q, dq)

    # ------------------------------------------------------ dynamics interface
    def mass_matrix(self, q: ArrayLike) -> Matrix:
        """Joint-space inertia matrix ``M(q)`` [kg m^2] (CRBA, full symmetric matrix)."""
        q = self._check.q(q)
        return pin.crba(self._model, self.data, q).copy()

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> Vector:
        """``C(q, v) + G(q)`` [N m] (RNEA with zero acceleration)."""
        q, v = self._check.q(q), self._check.v(v)
        return pin.nonLinearEffects(self._model, self.data, q, v).copy()

    def gravity_torque(self, q: ArrayLike) -> Vector:
        """``G(q)`` [N m]: the torque that holds the robot still against gravity."""
        q = self._check.q(q)
        return pin.computeGeneralizedGravity(self._model, self.data, q).copy()

    def coriolis(self, q: ArrayLike, v: ArrayLike) -> Vector:
        """``C(q, v)`` [N m]: Coriolis and centrifugal torques.

        The correct vector, the one derived from the kinetic energy (Eq. 2); the
        vector printed in Eq. (6) differs from it unless ``qd2 = -qd1`` (see
        :mod:`twolink_pin.models.closed_form`).
        """
        return self.nonlinear_effects(q, v) - self.gravity_torque(q)

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Vector:
        """``M(q) a + C(q, v) + G(q)`` [N m] (RNEA)."""
        check = self._check
        q, v, a = check.q(q), check.v(v), check.v(a, "a")
        return pin.rnea(self._model, self.data, q, v, a)

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> Vector:
        """``M(q)^-1 (tau - C(q, v) - G(q))`` [rad/s^2] (ABA)."""
        check = self._check
        q, v, tau = check.q(q), check.v(v), check.v(tau, "tau")
        return pin.aba(self._model, self.data, q, v, tau)

    # ---------------------------------------------------------------- kinematics
    def frame_position(self, q: ArrayLike, frame: str | None = None) -> Vector:
        """World position [m] of a frame (default: the end effector)."""
        fid = self.ee_frame_id if frame is None else self.frame_id(frame)
        pin.forwardKinematics(self._model, self.data, self._check.q(q))
        return pin.updateFramePlacement(self._model, self.data, fid).translation.copy()

    def ee_position(self, q: ArrayLike) -> Vector:
        """World position [m] of the end-effector frame."""
        return self.frame_position(q)

    def frame_id(self, name: str) -> int:
        """Index of a frame, or :class:`ParameterError` listing the frames."""
        if not self._model.existFrame(name):
            raise ParameterError("frame", name, f"one of {frame_names(self._model)}")
        return self._model.getFrameId(name)

    # -------------------------------------------------------------- batch forms
    def inverse_dynamics_batch(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Matrix:
        """Row-wise :meth:`inverse_dynamics` for ``N`` states (shape ``(N, nv)``).

        ``self.batch.inverse_dynamics`` (:mod:`.batch_forms`): the traced RNEA
        (:mod:`.batch_dynamics`) where the fast paths are on and the cost model
        expects it to be faster (5001 states of the paper's arm in about 0.25 ms
        instead of 1.4 ms), else one C++ call (``pin.rneaInParallel``) instead
        of ``N`` Python calls.
        """
        q = self._check.rows("q", q, self.nq)
        v = self._check.rows("v", v, self.nv, len(q))
        a = self._check.rows("a", a, self.nv, len(q))
        return self.batch.inverse_dynamics(q, v, a)

    def ee_positions(self, q: ArrayLike) -> Matrix:
        """End-effector positions for a batch of configurations (shape ``(N, 3)``)."""
        return self.batch.ee_positions(self._check.rows("q", q, self.nq))

    def difference_batch(self, q0: ArrayLike, q1: ArrayLike) -> Matrix:
        """Row-wise :meth:`difference` (vectorized for joints of one degree of freedom)."""
        q0 = self._check.rows("q0", q0, self.nq)
        return self.batch.difference(q0, self._check.rows("q1", q1, self.nq, len(q0)))

    def integrate_batch(self, q: ArrayLike, dq: ArrayLike) -> Matrix:
        """Row-wise :meth:`integrate` (vectorized for joints of one degree of freedom)."""
        q = self._check.rows("q", q, self.nq)
        return self.batch.integrate(q, self._check.rows("dq", dq, self.nv, len(q)))

    def __repr__(self) -> str:
        return (
            f"RobotModel(name={self.name!r}, nq={self.nq}, nv={self.nv}, "
            f"ee_frame={self.ee_frame!r}, gravity={self.gravity})"
        )
