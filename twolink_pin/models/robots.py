"""Robots by name: the bundled two-link arm and arms of example-robot-data.

Each entry of :data:`ROBOTS` is a :class:`RobotSpec`: where its URDF lies, the
default end-effector frame, the joints locked by default, and the default step
of ``twolink-pin simulate --robot NAME`` (initial configuration ``q0`` and
reference ``q_ref = q0 (+) step``). :func:`load_robot` turns a name into a
:class:`~twolink_pin.models.robot_model.RobotModel`.

The files of example-robot-data are found on disk through its loaders package
(``example-robot-data-loaders``, ``import example_robot_data``) with
``example_robot_data.getModelPath``: nothing is downloaded and no loader
object is built. Meshes are referenced as
``package://example-robot-data/robots/...``, so the package folder is the
``share`` folder above ``share/example-robot-data/robots``.

========================== === ==================== =============================================
name                       DOF end effector         default step (q0 -> q_ref) [rad]
========================== === ==================== =============================================
two_link                   2   ``ee``               the paper's (-pi/2, pi/2) -> (pi/2, -pi/2)
ur3, ur5, ur10             6   ``tool0``            neutral (all 0) -> +0.5 on every joint
panda                      7   ``panda_hand_tcp``   SRDF "default" posture -> +0.3 on every joint
z1                         6   ``link06``           neutral -> (0.5, 0.5, -0.5, 0.5, 0.5, 0.5)
double_pendulum            2   ``tip``              neutral (upright) -> (pi/2, -pi/2)
double_pendulum_continuous 2   ``tip``              the same, angles on the circle (nq = 4)
========================== === ==================== =============================================

Panda's neutral configuration violates its joint-4 limits (-3.07, -0.07) rad,
so its default ``q0`` is the SRDF's "default" posture
``(0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4)``; its finger joints are locked (7-DOF
arm), and so is the Z1's gripper. The double pendulums have no tip frame in
their URDF: ``tip`` is added 0.22 m along link 2 (the far end of its mesh).
Their limits are all zero in the URDF, which means "no limit" (effort too).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ParameterError, UrdfNotFoundError
from .assets import TWO_LINK_URDF
from .robot_model import ExtraFrame, RobotModel

Vector = NDArray[np.float64]

#: ``source`` of the robots shipped with twolink-pin.
BUNDLED = "twolink-pin"
#: ``source`` of the robots of example-robot-data.
EXAMPLE_ROBOT_DATA = "example-robot-data"

_HINT = "pip install example-robot-data example-robot-data-loaders"


@dataclass(frozen=True)
class RobotSpec:
    """How to load one robot and its default step.

    Attributes:
        name: the registry name (``--robot NAME``).
        description: one line for listings.
        source: :data:`EXAMPLE_ROBOT_DATA` or :data:`BUNDLED`.
        urdf: the URDF file, relative to example-robot-data's ``robots`` folder
            (or the bundled file's path).
        joints: the controlled joints with the default locks, in model order.
        ee_frame: default end-effector frame.
        locked_joints: joints locked by default (held at their neutral value).
        q0: default initial joint values [rad], one per entry of ``joints``;
            ``None`` means the neutral configuration.
        step: default reference step [rad], one per entry of ``joints``: the
            reference is ``q0 (+) step`` (``pin.integrate``).
        extra_frames: frames added at load time (e.g. a tip the URDF lacks).
    """

    name: str
    description: str
    source: str
    urdf: str
    joints: tuple[str, ...]
    ee_frame: str
    step: tuple[float, ...]
    locked_joints: tuple[str, ...] = ()
    q0: tuple[float, ...] | None = None
    extra_frames: tuple[ExtraFrame, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.joints)
        for field_name in ("step", "q0"):
            value = getattr(self, field_name)
            if value is not None and (len(value) != n or not all(math.isfinite(x) for x in value)):
                raise ParameterError(field_name, value, f"{n} finite values (joints {self.joints})")


def _uniform(n: int, value: float) -> tuple[float, ...]:
    return (value,) * n


_UR_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
_PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
_Z1_JOINTS = tuple(f"joint{i}" for i in range(1, 7))
_PENDULUM_TIP = (ExtraFrame("tip", "link2", (0.0, 0.0, 0.22)),)
_PENDULUM_STEP = (math.pi / 2, -math.pi / 2)


def _ur(name: str, file: str) -> RobotSpec:
    return RobotSpec(
        name=name,
        description=f"Universal Robots {name.upper()}, 6 DOF",
        source=EXAMPLE_ROBOT_DATA,
        urdf=f"ur_description/urdf/{file}",
        joints=_UR_JOINTS,
        ee_frame="tool0",
        step=_uniform(6, 0.5),
    )


_SPECS = (
    RobotSpec(
        name="two_link",
        description="the paper's planar arm (Guechi et al.), 2 DOF, bundled",
        source=BUNDLED,
        urdf=str(TWO_LINK_URDF),
        joints=("joint1", "joint2"),
        ee_frame="ee",
        q0=(-math.pi / 2, math.pi / 2),
        step=(math.pi, -math.pi),
    ),
    _ur("ur3", "ur3_robot.urdf"),
    _ur("ur5", "ur5_robot.urdf"),
    _ur("ur10", "ur10_robot.urdf"),
    RobotSpec(
        name="panda",
        description="Franka Emika Panda, 7 DOF (fingers locked)",
        source=EXAMPLE_ROBOT_DATA,
        urdf="panda_description/urdf/panda.urdf",
        joints=_PANDA_JOINTS,
        ee_frame="panda_hand_tcp",
        locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
        # The SRDF's "default" posture: the neutral one violates joint 4's limits.
        q0=(0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4),
        step=_uniform(7, 0.3),
    ),
    RobotSpec(
        name="z1",
        description="Unitree Z1, 6 DOF (gripper locked)",
        source=EXAMPLE_ROBOT_DATA,
        urdf="z1_description/urdf/z1.urdf",
        joints=_Z1_JOINTS,
        ee_frame="link06",
        locked_joints=("jointGripper",),
        step=(0.5, 0.5, -0.5, 0.5, 0.5, 0.5),
    ),
    RobotSpec(
        name="double_pendulum",
        description="example-robot-data's double pendulum, 2 revolute joints",
        source=EXAMPLE_ROBOT_DATA,
        urdf="double_pendulum_description/urdf/double_pendulum.urdf",
        joints=("joint1", "joint2"),
        ee_frame="tip",
        step=_PENDULUM_STEP,
        extra_frames=_PENDULUM_TIP,
    ),
    RobotSpec(
        name="double_pendulum_continuous",
        description="the double pendulum with continuous joints (nq = 4, nv = 2)",
        source=EXAMPLE_ROBOT_DATA,
        urdf="double_pendulum_description/urdf/double_pendulum_continuous.urdf",
        joints=("joint1", "joint2"),
        ee_frame="tip",
        step=_PENDULUM_STEP,
        extra_frames=_PENDULUM_TIP,
    ),
)

#: The known robots, by name.
ROBOTS: Mapping[str, RobotSpec] = MappingProxyType({spec.name: spec for spec in _SPECS})


@dataclass(frozen=True)
class RobotFiles:
    """Where a robot's files are.

    Attributes:
        urdf: the URDF file (absolute).
        package_dirs: folders in which ``package://`` mesh paths resolve.
    """

    urdf: Path
    package_dirs: tuple[Path, ...]


def robot_names() -> tuple[str, ...]:
    """Names of the known robots, in the order of :data:`ROBOTS`."""
    return tuple(ROBOTS)


def robot_spec(name: str) -> RobotSpec:
    """The :class:`RobotSpec` of a known robot.

    Raises:
        ParameterError: unknown name (the message lists the known ones).
    """
    spec = ROBOTS.get(name)
    if spec is None:
        raise ParameterError("robot", name, f"one of {', '.join(ROBOTS)}")
    return spec


def robot_files(name: str) -> RobotFiles:
    """The URDF file and package folders of a known robot (nothing is downloaded).

    Raises:
        ParameterError: unknown name.
        UrdfNotFoundError: example-robot-data (or its loaders) is not installed,
            or its files lack this robot (the message says what to install).
    """
    spec = robot_spec(name)
    if spec.source == BUNDLED:
        path = Path(spec.urdf)
        return RobotFiles(path, (path.parent,))
    try:
        import example_robot_data
    except ImportError as error:
        raise UrdfNotFoundError(f"{spec.urdf} (example-robot-data loaders: {_HINT})") from error
    try:
        robots_dir = Path(example_robot_data.getModelPath(spec.urdf)).resolve()
    except OSError as error:
        raise UrdfNotFoundError(f"{spec.urdf} (not in example-robot-data: {_HINT})") from error
    urdf = robots_dir / spec.urdf
    if not urdf.is_file():  # pragma: no cover - getModelPath checked it
        raise UrdfNotFoundError(urdf)
    # package://example-robot-data/robots/... resolves from share/.
    return RobotFiles(urdf, (robots_dir.parent.parent,))


def load_robot(
    name: str,
    gravity: float = 9.81,
    ee_frame: str | None = None,
    locked_joints: Iterable[str] | None = None,
    validate: bool = False,
) -> RobotModel:
    """A known robot as a :class:`RobotModel`.

    Args:
        name: a key of :data:`ROBOTS` (``"ur5"``, ``"panda"``...).
        gravity: gravity magnitude [m/s^2] along -z.
        ee_frame: end-effector frame; default ``spec.ee_frame``.
        locked_joints: joints to lock; ``None``: the robot's defaults
            (``spec.locked_joints``), ``()``: none. Locked joints are held at the
            value they have in the default ``q0`` (else 0).
        validate: also run :func:`~twolink_pin.models.urdf_builder.validate_urdf` on
            the file (the registry's files are known to pass; the check loads yourdfpy).

    Raises:
        ParameterError: unknown robot name, or unknown ``ee_frame`` (listing the frames).
        UrdfError: an unknown joint to lock (listing the joints).
        UrdfNotFoundError: example-robot-data is not installed.
    """
    spec = robot_spec(name)
    files = robot_files(name)
    locked = tuple(spec.locked_joints if locked_joints is None else locked_joints)
    q0 = dict(zip(spec.joints, spec.q0)) if spec.q0 is not None else {}
    return RobotModel.from_urdf(
        files.urdf,
        gravity=gravity,
        ee_frame=spec.ee_frame if ee_frame is None else ee_frame,
        package_dirs=files.package_dirs,
        locked_joints=locked,
        lock_values={j: q0[j] for j in locked if j in q0},
        extra_frames=spec.extra_frames,
        validate=validate,
    )


#: Step [rad or m] on every joint of a URDF outside the registry (from its neutral configuration).
UNREGISTERED_STEP: float = 0.5


def default_q0(spec: RobotSpec | None, robot: RobotModel) -> Vector:
    """The spec's default initial configuration for ``robot`` (which may lock more joints).

    Joints of ``robot`` that ``spec.joints`` does not list start at 0; a robot
    outside the registry (``spec`` is ``None``) starts at its neutral configuration.
    """
    if spec is None:
        return robot.neutral()
    values = dict(zip(spec.joints, spec.q0)) if spec.q0 is not None else {}
    return robot.configuration([values.get(j, 0.0) for j in robot.joint_names])


def default_qref(spec: RobotSpec | None, robot: RobotModel, q0: Vector) -> Vector:
    """``q0 (+) step``: the spec's default reference (no step on unlisted joints).

    A robot outside the registry (``spec`` is ``None``) steps by
    :data:`UNREGISTERED_STEP` on every joint.
    """
    if spec is None:
        step = np.full(robot.nv, UNREGISTERED_STEP)
    else:
        steps = dict(zip(spec.joints, spec.step))
        step = np.array([steps.get(j, 0.0) for j in robot.joint_names])
    return robot.integrate(np.asarray(q0, dtype=float), step)


def describe_robots() -> str:
    """One line per known robot: name and description."""
    width = max(len(n) for n in ROBOTS)
    return "\n".join(f"{s.name:<{width}}  {s.description}" for s in ROBOTS.values())


__all__ = [
    "BUNDLED",
    "EXAMPLE_ROBOT_DATA",
    "ROBOTS",
    "RobotFiles",
    "RobotSpec",
    "UNREGISTERED_STEP",
    "default_q0",
    "default_qref",
    "describe_robots",
    "load_robot",
    "robot_files",
    "robot_names",
    "robot_spec",
]
