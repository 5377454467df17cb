"""A robot loaded from a URDF into Pinocchio.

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
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError, UrdfError, UrdfNotFoundError
from ..limits import check_urdf_file
from .model_loading import (
    ExtraFrame,
    add_frame,
    body_name,
    captured_stderr,
    check_inertias,
    check_joint_types,
    choose_ee_frame,
    first_line,
    frame_names,
    has_massive_descendant,
    lock_joints,
)

if TYPE_CHECKING:  # pragma: no cover
    from .batch_dynamics import BatchInverseDynamics

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Threads of the batched RNEA: half the cores. OpenMP threads that wait for a
#: busy core spin; on a loaded 2-core machine two threads took 4.1 ms for 5001
#: states where one took 2.3 ms.
BATCH_THREADS: int = max(1, (os.cpu_count() or 1) // 2)
#: Fewest states for which the vectorized RNEA is considered (below, a numpy
#: operation costs more than Pinocchio's whole batch).
MIN_VECTORIZED_STATES: int = 64
#: Largest gravity accepted [m/s^2] (the Sun's surface has 274).
MAX_GRAVITY: float = 1000.0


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


class RobotModel:
    """A fixed-base robot: Pinocchio model, data, end-effector frame and gravity.

    Use :meth:`from_urdf` to build one. The model's gravity vector is
    ``(0, 0, -gravity)`` [m/s^2] in the world frame.

    The public methods check their arguments' sizes and accept lists: a wrong
    size raises :class:`ParameterError` naming the argument and the expected
    length. Checking costs nothing on the way through: Pinocchio is called
    first and the arguments are examined only when it refuses them (the
    simulator's inner loop calls these methods).

    Attributes:
        model: the Pinocchio model (after locking joints, if any).
        data: a Pinocchio data buffer for ``model``.
        urdf_path: the URDF file the model came from.
        package_dirs: folders searched for ``package://`` meshes.
        ee_frame: name of the end-effector frame.
        gravity: gravity magnitude [m/s^2].
        locked_joints: names of the joints locked at their reference value.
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
        _check_gravity(gravity)
        self.model = model
        self.model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        self.data = model.createData()
        self.urdf_path = urdf_path
        self.package_dirs = tuple(Path(p) for p in package_dirs)
        self.gravity = float(gravity)
        self.locked_joints = tuple(locked_joints)
        self._full_model = full_model if full_model is not None else model
        self._lock_configuration = lock_configuration
        self.ee_frame = choose_ee_frame(model, ee_frame, urdf_path)
        self.ee_frame_id = model.getFrameId(self.ee_frame)
        # Continuous joints have nq = 2, nv = 1: the configuration is not a vector space.
        self.is_euclidean = model.nq == model.nv
        self._pool: pin.ModelPool | None = None

    def with_model(self, model: pin.Model) -> RobotModel:
        """The same robot (file, frames, gravity, locks, visual geometry) on ``model``.

        ``model`` is a copy of :attr:`model` with other inertias (a payload, scaled
        masses): the structure must be the same; this robot is not modified.
        """
        return RobotModel(
            model,
            urdf_path=self.urdf_path,
            package_dirs=self.package_dirs,
            ee_frame=self.ee_frame,
            gravity=self.gravity,
            locked_joints=self.locked_joints,
            full_model=self._full_model,
            lock_configuration=self._lock_configuration,
        )

    # ------------------------------------------------------------------ loading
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
        """Load a URDF file.

        The file's size and number of links are bounded before anything parses
        it (:func:`twolink_pin.limits.check_urdf_file`). It is then checked by
        :func:`twolink_pin.models.urdf_builder.validate_urdf` (lxml and yourdfpy), so
        that a broken file is reported in one line naming the link or joint at
        fault; then Pinocchio builds the model (its parser's own messages on the
        C stderr are captured into the error).

        Args:
            path: the URDF file.
            gravity: gravity magnitude [m/s^2], along -z of the world frame.
            ee_frame: end-effector frame name; default: the first of
                :data:`DEFAULT_EE_FRAMES` present, else the last frame of the chain.
            package_dirs: folders in which ``package://`` mesh paths are resolved.
            locked_joints: joints to remove from the model (``pin.buildReducedModel``).
            lock_values: the value [rad or m] at which each locked joint is held
                (an angle for a continuous joint); default: its neutral value (0).
            extra_frames: frames to add before locking (e.g. a tool tip).
            validate: check the file with :func:`~twolink_pin.models.urdf_builder.validate_urdf`
                first (``False`` for files known to be good, which saves loading yourdfpy).

        Raises:
            UrdfNotFoundError: the file does not exist.
            UrdfError: the file is too large, does not parse, describes no
                usable robot (no movable joint, a floating or planar joint, a
                mass beyond ``MAX_LINK_MASS``, a singular mass matrix), or names
                an unknown joint to lock or an unknown parent frame.
            ParameterError: ``gravity`` is not in ``[0, MAX_GRAVITY]``.
        """
        path = Path(path)
        if path.is_dir():
            raise UrdfError(path, "it is a folder, expected a .urdf file")
        if not path.is_file():
            raise UrdfNotFoundError(path)
        _check_gravity(gravity)
        check_urdf_file(path)
        locked = list(dict.fromkeys(locked_joints))
        if validate:
            from .urdf_check import validate_urdf

            validate_urdf(path, locked_joints=locked)
        with captured_stderr() as captured:
            try:
                full = pin.buildModelFromUrdf(str(path))
                error = None
            except (RuntimeError, ValueError) as caught:
                error = caught
        if error is not None:
            detail = first_line(captured()) or first_line(str(error)) or "parse error"
            raise UrdfError(path, f"Pinocchio cannot parse it ({detail})") from error
        if full.nv == 0:
            raise UrdfError(path, "it has no movable joint")
        check_joint_types(full, path)
        check_inertias(full, path)
        for frame in extra_frames:
            add_frame(full, frame, path)
        model, q_lock = lock_joints(full, locked, path, lock_values or {})
        robot = cls(
            model,
            urdf_path=path,
            package_dirs=tuple(Path(p) for p in package_dirs),
            ee_frame=ee_frame,
            gravity=gravity,
            locked_joints=locked,
            full_model=full,
            lock_configuration=q_lock,
        )
        robot._check_mass_matrix()
        return robot

    def _check_mass_matrix(self) -> None:
        """Raise :class:`UrdfError` naming the link whose missing inertia makes M singular.

        M is checked at one generic configuration: the neutral one moved by
        ``0.3 sin(sqrt(2) k)`` rad on joint ``k`` (no special angle; numpy.random,
        10 ms of every command's start-up, is not needed for it).
        """
        dq = 0.3 * np.sin(math.sqrt(2.0) * np.arange(1, self.nv + 1))
        q = pin.integrate(self.model, self.neutral(), dq)
        M = self.mass_matrix(q)
        eig = np.linalg.eigvalsh(M)
        if eig.min() > 1e-12 * max(1.0, eig.max()):
            return
        for j in range(1, self.model.njoints):
            if self.model.inertias[j].mass <= 0.0 and not has_massive_descendant(self.model, j):
                link = body_name(self.model, j)
                raise UrdfError(
                    self.urdf_path,
                    f"the mass matrix is singular: link '{link}' (moved by joint "
                    f"'{self.model.names[j]}') and the links after it have no mass/inertia",
                )
        raise UrdfError(
            self.urdf_path,
            f"the mass matrix is singular to machine precision (eigenvalues from "
            f"{eig.min():.3g} to {eig.max():.3g})",
        )

    # --------------------------------------------------------------- properties
    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Size of the velocity vector (number of degrees of freedom)."""
        return self.model.nv

    @cached_property
    def joints(self) -> tuple[JointInfo, ...]:
        """The movable joints, in configuration order."""
        out = []
        for j in range(1, self.model.njoints):
            jm = self.model.joints[j]
            if jm.nv == 0:
                continue
            out.append(JointInfo(self.model.names[j], jm.nq, jm.nv, jm.idx_q, jm.idx_v))
        return tuple(out)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the movable joints."""
        return tuple(j.name for j in self.joints)

    @property
    def name(self) -> str:
        """The robot's name in its URDF."""
        return self.model.name

    @property
    def torque_limits(self) -> Vector | None:
        """Effort limits [N m] from the URDF, ``inf`` where a limit is zero or missing.

        ``None`` when no joint has a positive limit (example-robot-data's double
        pendulum writes all limits as zero: that means "no limit", not "no torque").
        """
        lim = np.asarray(self.model.effortLimit, dtype=float).copy()
        lim[~(lim > 0.0)] = np.inf
        lim[~np.isfinite(lim)] = np.inf
        return None if np.all(np.isinf(lim)) else lim

    def neutral(self) -> Vector:
        """The neutral configuration (zero angles; ``(1, 0)`` for continuous joints)."""
        return pin.neutral(self.model)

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
        try:
            arr = np.asarray(values, dtype=float).reshape(-1)
        except (TypeError, ValueError) as error:
            raise ParameterError(name, values, self._expected_values()) from error
        if arr.size not in (self.nv, self.nq):
            raise ParameterError(name, arr.tolist(), self._expected_values())
        if not np.all(np.isfinite(arr)):
            raise ParameterError(name, arr.tolist(), "finite numbers (no NaN or inf)")
        if arr.size == self.nv:
            return pin.integrate(self.model, self.neutral(), arr)
        if not pin.isNormalized(self.model, arr, 1e-9):
            raise ParameterError(
                name,
                arr.tolist(),
                "(cos, sin) pairs of unit norm for the continuous joints "
                f"({self._expected_values()})",
            )
        return arr

    def joint_values(self, q: ArrayLike) -> Vector:
        """One value per joint [rad or m]; the inverse of :meth:`configuration`.

        ``pin.difference(neutral, q)``: for a continuous joint its angle in (-pi, pi].
        """
        return self.difference(self.neutral(), self._arg("q", q, self.nq))

    def _expected_values(self) -> str:
        names = ", ".join(self.joint_names)
        text = f"{self.nv} values, one per joint (joints: {names})"
        if self.nq != self.nv:
            text += f", or {self.nq} configuration values (cos, sin for continuous joints)"
        return text

    # ------------------------------------------------------ dynamics interface
    def mass_matrix(self, q: ArrayLike) -> Matrix:
        """Joint-space inertia matrix ``M(q)`` [kg m^2] (CRBA, full symmetric matrix)."""
        try:
            return pin.crba(self.model, self.data, q).copy()
        except (TypeError, ValueError, RuntimeError):
            return pin.crba(self.model, self.data, self._arg("q", q, self.nq)).copy()

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> Vector:
        """``C(q, v) + G(q)`` [N m] (RNEA with zero acceleration)."""
        try:
            return pin.nonLinearEffects(self.model, self.data, q, v).copy()
        except (TypeError, ValueError, RuntimeError):
            q, v = self._arg("q", q, self.nq), self._arg("v", v, self.nv)
            return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def gravity_torque(self, q: ArrayLike) -> Vector:
        """``G(q)`` [N m]: the torque that holds the robot still against gravity."""
        try:
            return pin.computeGeneralizedGravity(self.model, self.data, q).copy()
        except (TypeError, ValueError, RuntimeError):
            q = self._arg("q", q, self.nq)
            return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def coriolis(self, q: ArrayLike, v: ArrayLike) -> Vector:
        """``C(q, v)`` [N m]: Coriolis and centrifugal torques.

        The correct vector, the one derived from the kinetic energy (Eq. 2); the
        vector printed in Eq. (6) differs from it unless ``qd2 = -qd1`` (see
        :mod:`twolink_pin.models.closed_form`).
        """
        return self.nonlinear_effects(q, v) - self.gravity_torque(q)

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Vector:
        """``M(q) a + C(q, v) + G(q)`` [N m] (RNEA)."""
        try:
            return pin.rnea(self.model, self.data, q, v, a)
        except (TypeError, ValueError, RuntimeError):
            q, v, a = (
                self._arg("q", q, self.nq),
                self._arg("v", v, self.nv),
                self._arg("a", a, self.nv),
            )
            return pin.rnea(self.model, self.data, q, v, a)

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> Vector:
        """``M(q)^-1 (tau - C(q, v) - G(q))`` [rad/s^2] (ABA)."""
        try:
            return pin.aba(self.model, self.data, q, v, tau)
        except (TypeError, ValueError, RuntimeError):
            q, v = self._arg("q", q, self.nq), self._arg("v", v, self.nv)
            return pin.aba(self.model, self.data, q, v, self._arg("tau", tau, self.nv))

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> Vector:
        """Tangent vector from ``q0`` to ``q1`` (``q1 - q0`` for ordinary joints)."""
        if self.is_euclidean:
            if getattr(q0, "shape", None) == getattr(q1, "shape", None) == self._q_shape:
                return q1 - q0
            return self._arg("q1", q1, self.nq) - self._arg("q0", q0, self.nq)
        try:
            return pin.difference(self.model, q0, q1)
        except (TypeError, ValueError, RuntimeError):
            q0, q1 = self._arg("q0", q0, self.nq), self._arg("q1", q1, self.nq)
            return pin.difference(self.model, q0, q1)

    def integrate(self, q: ArrayLike, dq: ArrayLike) -> Vector:
        """Configuration reached from ``q`` along the tangent vector ``dq``."""
        if self.is_euclidean:
            if getattr(q, "shape", None) == getattr(dq, "shape", None) == self._q_shape:
                return q + dq
            return self._arg("q", q, self.nq) + self._arg("dq", dq, self.nv)
        try:
            return pin.integrate(self.model, q, dq)
        except (TypeError, ValueError, RuntimeError):
            q, dq = self._arg("q", q, self.nq), self._arg("dq", dq, self.nv)
            return pin.integrate(self.model, q, dq)

    @cached_property
    def _q_shape(self) -> tuple[int]:
        return (self.nq,)

    def _arg(self, name: str, value: ArrayLike, size: int) -> Vector:
        """``value`` as a float vector of ``size`` entries, or :class:`ParameterError`."""
        names = ", ".join(self.joint_names)
        if size == self.nq and name.startswith("q") and self.nq != self.nv:
            expected = f"{size} configuration numbers ((cos, sin) for continuous joints; {names})"
        else:
            expected = f"{size} numbers, one per joint ({names})"
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as error:
            raise ParameterError(name, value, expected) from error
        if arr.shape != (size,):
            shown = arr.tolist() if arr.size <= 12 else f"an array of shape {arr.shape}"
            raise ParameterError(name, shown, expected + f", got shape {arr.shape}")
        return arr

    def _rows(self, name: str, value: ArrayLike, size: int, n: int | None = None) -> Matrix:
        """``value`` as an ``(N, size)`` float array (``N = n`` when given)."""
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as error:
            raise ParameterError(name, value, f"an (N, {size}) array of numbers") from error
        if arr.ndim != 2 or arr.shape[1] != size or (n is not None and arr.shape[0] != n):
            rows = "N" if n is None else str(n)
            raise ParameterError(
                name, f"an array of shape {arr.shape}", f"shape ({rows}, {size}): one row per state"
            )
        return arr

    # ------------------------------------------------------------ batch forms
    def _model_pool(self) -> pin.ModelPool:
        if self._pool is None:
            self._pool = pin.ModelPool(self.model, BATCH_THREADS)
        return self._pool

    def inverse_dynamics_batch(self, q: Matrix, v: Matrix, a: Matrix) -> Matrix:
        """Row-wise :meth:`inverse_dynamics` for ``N`` states (shape ``(N, nv)``).

        The same RNEA vectorized over the states
        (:class:`~twolink_pin.models.batch_dynamics.BatchInverseDynamics`, for
        chains of 1-DOF joints when it is expected to be faster: 5001 states of
        the paper's arm in about 0.25 ms instead of 1.4 ms), else one C++ call
        (``pin.rneaInParallel``) instead of ``N`` Python calls.
        """
        q = self._rows("q", q, self.nq)
        v, a = self._rows("v", v, self.nv, len(q)), self._rows("a", a, self.nv, len(q))
        vectorized = self._vectorized_rnea(len(q))
        if vectorized is not None:
            return vectorized(q, v, a)
        q, v, a = (np.ascontiguousarray(x.T) for x in (q, v, a))
        if q.shape[1] == 0:
            return np.zeros((0, self.nv))
        tau = np.asarray(pin.rneaInParallel(BATCH_THREADS, self._model_pool(), q, v, a))
        # A one-joint model comes back as a vector: shape it (nv, N) before transposing.
        return tau.reshape(self.nv, q.shape[1]).T.copy()

    def _vectorized_rnea(self, n: int) -> BatchInverseDynamics | None:
        """The vectorized RNEA of this model when it pays off for ``n`` states, else ``None``.

        Built on first use for the current ``self.model`` (like the model pool,
        it reads the model's numbers then).
        """
        if n < MIN_VECTORIZED_STATES:
            return None
        from .batch_dynamics import BatchInverseDynamics  # for the first batch only

        cached = self.__dict__.get("_vectorized_rnea_cache")
        if cached is None or cached[0] is not self.model:
            model = self.model
            impl = BatchInverseDynamics(model) if BatchInverseDynamics.supports(model) else None
            cached = self.__dict__["_vectorized_rnea_cache"] = (model, impl)
        impl = cached[1]
        return impl if impl is not None and impl.pays_off(n) else None

    def _torques_and_ee(self, q: Matrix, v: Matrix, a: Matrix) -> tuple[Matrix, Matrix] | None:
        """:meth:`inverse_dynamics_batch` and :meth:`ee_positions` of ``N`` states in one
        vectorized pass (they share the joint placements), or ``None`` where the
        vectorized RNEA does not apply or pay off. A fast path of the simulator:
        the arguments are its own ``(N, nq)``, ``(N, nv)`` float arrays, unchecked."""
        vectorized = self._vectorized_rnea(len(q))
        if vectorized is None:
            return None
        return vectorized.torques_and_position(q, v, a, self.ee_frame_id)

    @cached_property
    def _unbounded_joints(self) -> tuple[np.ndarray, ...] | None:
        """Layout of a model of 1-DOF joints: ``(angle_q, angle_v, plain_q, plain_v)``.

        Continuous (unbounded revolute) joints store ``(cos, sin)`` at
        ``q[angle_q]``, ``q[angle_q + 1]`` and move ``v[angle_v]``; the other
        joints (revolute, prismatic) are plain coordinates ``q[i] <-> v[i]``.
        ``None`` when some joint has more than one degree of freedom (then the
        batch forms fall back to one Pinocchio call per row).
        """
        angle_q, angle_v, plain_q, plain_v = [], [], [], []
        for j in self.joints:
            if j.nv != 1 or j.nq not in (1, 2):
                return None
            if j.nq == 2:
                angle_q.append(j.idx_q)
                angle_v.append(j.idx_v)
            else:
                plain_q.append(j.idx_q)
                plain_v.append(j.idx_v)
        return tuple(np.array(ix, dtype=int) for ix in (angle_q, angle_v, plain_q, plain_v))

    def difference_batch(self, q0: Matrix, q1: Matrix) -> Matrix:
        """Row-wise :meth:`difference` (vectorized for joints of one degree of freedom)."""
        q0 = self._rows("q0", q0, self.nq)
        q1 = self._rows("q1", q1, self.nq, len(q0))
        if self.is_euclidean:
            return q1 - q0
        layout = self._unbounded_joints
        if layout is None:
            return np.array([pin.difference(self.model, a, b) for a, b in zip(q0, q1)])
        angle_q, angle_v, plain_q, plain_v = layout
        out = np.empty((len(q0), self.nv))
        c0, s0, c1, s1 = q0[:, angle_q], q0[:, angle_q + 1], q1[:, angle_q], q1[:, angle_q + 1]
        out[:, angle_v] = np.arctan2(c0 * s1 - s0 * c1, c0 * c1 + s0 * s1)
        out[:, plain_v] = q1[:, plain_q] - q0[:, plain_q]
        return out

    def integrate_batch(self, q: Matrix, dq: Matrix) -> Matrix:
        """Row-wise :meth:`integrate` (vectorized for joints of one degree of freedom)."""
        q = self._rows("q", q, self.nq)
        dq = self._rows("dq", dq, self.nv, len(q))
        if self.is_euclidean:
            return q + dq
        layout = self._unbounded_joints
        if layout is None:
            return np.array([pin.integrate(self.model, a, b) for a, b in zip(q, dq)])
        angle_q, angle_v, plain_q, plain_v = layout
        out = np.empty_like(q)
        c, s = q[:, angle_q], q[:, angle_q + 1]
        cd, sd = np.cos(dq[:, angle_v]), np.sin(dq[:, angle_v])
        out[:, angle_q], out[:, angle_q + 1] = c * cd - s * sd, s * cd + c * sd
        out[:, plain_q] = q[:, plain_q] + dq[:, plain_v]
        return out

    # ------------------------------------------------------------- kinematics
    def frame_position(self, q: Vector, frame: str | None = None) -> Vector:
        """World position [m] of a frame (default: the end effector)."""
        fid = self.ee_frame_id if frame is None else self.frame_id(frame)
        try:
            pin.forwardKinematics(self.model, self.data, q)
        except (TypeError, ValueError, RuntimeError):
            pin.forwardKinematics(self.model, self.data, self._arg("q", q, self.nq))
        return pin.updateFramePlacement(self.model, self.data, fid).translation.copy()

    def ee_position(self, q: Vector) -> Vector:
        """World position [m] of the end-effector frame."""
        return self.frame_position(q)

    def ee_positions(self, q: Matrix) -> Matrix:
        """End-effector positions for a batch of configurations (shape ``(N, 3)``).

        Vectorized forward kinematics over all rows (:mod:`.kinematics`) when
        the chain has only revolute, prismatic and continuous joints; one
        Pinocchio call per row otherwise.
        """
        from .kinematics import FrameKinematics

        q = np.asarray(q, dtype=float)
        model, data, fid = self.model, self.data, self.ee_frame_id
        cached = self.__dict__.get("_ee_kinematics")
        if cached is None or cached[0] is not model or cached[1] != fid:
            kin = FrameKinematics(model, fid) if FrameKinematics.supports(model, fid) else None
            cached = self.__dict__["_ee_kinematics"] = (model, fid, kin)
        if cached[2] is not None and q.ndim == 2 and q.shape[1] == self.nq:
            return cached[2].positions(q)
        out = np.empty((len(q), 3))
        for i, qi in enumerate(q):
            pin.forwardKinematics(model, data, qi)
            out[i] = pin.updateFramePlacement(model, data, fid).translation
        return out

    def frame_id(self, name: str) -> int:
        """Index of a frame, or :class:`ParameterError` listing the frames."""
        if not self.model.existFrame(name):
            raise ParameterError("frame", name, f"one of {frame_names(self.model)}")
        return self.model.getFrameId(name)

    # ----------------------------------------------------------------- visuals
    def visual_model(self) -> pin.GeometryModel:
        """VISUAL geometry of the URDF, reduced consistently with the locked joints."""
        if self.urdf_path is None:
            raise UrdfError("<in memory>", "no URDF file to read visual geometry from")
        dirs = [str(p) for p in self.package_dirs] or [str(self.urdf_path.parent)]
        try:
            geom = pin.buildGeomFromUrdf(
                self._full_model, str(self.urdf_path), pin.GeometryType.VISUAL, package_dirs=dirs
            )
        except (RuntimeError, ValueError) as error:
            raise UrdfError(self.urdf_path, f"cannot load its visual geometry ({error})") from error
        if self.locked_joints:
            ids = [self._full_model.getJointId(n) for n in self.locked_joints]
            _, geom = pin.buildReducedModel(self._full_model, geom, ids, self._lock_configuration)
        return geom

    def __repr__(self) -> str:
        return (
            f"RobotModel(name={self.name!r}, nq={self.nq}, nv={self.nv}, "
            f"ee_frame={self.ee_frame!r}, gravity={self.gravity})"
        )


def _check_gravity(gravity: float) -> None:
    ok = isinstance(gravity, (int, float)) and not isinstance(gravity, bool)
    if not (ok and math.isfinite(gravity) and 0.0 <= gravity <= MAX_GRAVITY):
        raise ParameterError("gravity", gravity, f"a number in [0, {MAX_GRAVITY:g}] [m/s^2]")
