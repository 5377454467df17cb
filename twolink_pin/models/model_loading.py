"""Loading a URDF into a Pinocchio model: :func:`load_urdf`, behind ``RobotModel.from_urdf``.

- the file is bounded before anything parses it (size and links,
  :func:`twolink_pin.limits.check_urdf_file`), then checked by
  :func:`~twolink_pin.models.urdf_check.validate_urdf` (lxml and yourdfpy) so
  that a broken file is reported in one line naming the link or joint at fault;
- the parser's diagnostics, printed by urdfdom on the C-level stderr, are
  captured so that a failure becomes one line (:func:`captured_stderr`);
- frames the URDF lacks (a tool tip) are added (:class:`ExtraFrame`);
- joints the user does not control are locked at given values with
  ``pin.buildReducedModel`` (:func:`lock_joints`);
- the end-effector frame is chosen (:func:`choose_ee_frame`);
- what the controllers cannot drive is refused with the joint or link named:
  joints of more than one degree of freedom (a floating or planar root joint,
  :func:`check_joint_types`) and masses or inertias beyond
  :data:`MAX_LINK_MASS`/:data:`MAX_LINK_INERTIA` (:func:`check_inertias`), and a
  mass matrix that is singular (:func:`check_mass_matrix`);
- what the model came from (file, mesh folders, locks, the model before
  locking) is kept as a :class:`UrdfOrigin`, from which the visual geometry is
  built (:mod:`twolink_pin.visualization.robot_visuals`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError, UrdfError, UrdfNotFoundError
from ..input_paths import NO_SUCH_FILE, file_problem
from ..limits import check_urdf_file

Vector = NDArray[np.float64]

#: Frame names tried, in order, when no end-effector frame is given.
DEFAULT_EE_FRAMES: tuple[str, ...] = ("ee", "tool0", "ee_link", "end_effector", "tcp")
#: Largest mass of one body [kg] (a thousand tonnes; beyond it M(q) is only rounding).
MAX_LINK_MASS: float = 1e6
#: Largest principal moment of inertia of one body about its centre of mass [kg m^2].
MAX_LINK_INERTIA: float = 1e6
#: Largest gravity accepted [m/s^2] (the Sun's surface has 274).
MAX_GRAVITY: float = 1000.0
#: How Pinocchio's joint models read in URDF words.
_JOINT_KINDS: dict[str, str] = {
    "JointModelFreeFlyer": "floating",
    "JointModelPlanar": "planar",
    "JointModelSpherical": "spherical",
    "JointModelSphericalZYX": "spherical",
    "JointModelTranslation": "translation",
}


@dataclass(frozen=True)
class ExtraFrame:
    """A frame to add to a model when it is loaded (e.g. a tool tip the URDF lacks).

    Attributes:
        name: the new frame's name (must not exist yet).
        parent: the frame it is attached to (a link or joint frame of the URDF).
        translation: its position in the parent frame [m], 3 values.
    """

    name: str
    parent: str
    translation: tuple[float, float, float]

    def __post_init__(self) -> None:
        t = np.asarray(self.translation, dtype=float).reshape(-1)
        if t.size != 3 or not np.all(np.isfinite(t)):
            raise ParameterError("translation", self.translation, "3 finite numbers [m]")
        object.__setattr__(self, "translation", tuple(float(x) for x in t))


@dataclass(frozen=True, eq=False)
class UrdfOrigin:
    """What a robot model was built from: enough to build its visual geometry again.

    Attributes:
        path: the URDF file (``None`` for a model built in memory).
        package_dirs: folders searched for ``package://`` meshes.
        locked_joints: names of the joints locked at their reference value.
        full_model: the model before locking (the robot's own model when nothing is locked).
        lock_configuration: the configuration of ``full_model`` at which the joints are locked.
    """

    path: Path | None
    package_dirs: tuple[Path, ...]
    locked_joints: tuple[str, ...]
    full_model: pin.Model
    lock_configuration: Vector | None


@dataclass(frozen=True, eq=False)
class LoadedUrdf:
    """The result of :func:`load_urdf`: the model to drive and where it came from."""

    model: pin.Model
    origin: UrdfOrigin


def load_urdf(
    path: str | Path,
    *,
    package_dirs: Iterable[str | Path] = (),
    locked_joints: Iterable[str] = (),
    lock_values: Mapping[str, float] | None = None,
    extra_frames: Iterable[ExtraFrame] = (),
    validate: bool = True,
) -> LoadedUrdf:
    """Check and parse a URDF file, add frames, lock joints (the module docstring's steps).

    The arguments are :meth:`RobotModel.from_urdf
    <twolink_pin.models.robot_model.RobotModel.from_urdf>`'s, which documents them.

    Raises:
        UrdfNotFoundError: the file does not exist.
        UrdfError: the file is too large, does not parse, describes no usable
            robot (no movable joint, a floating or planar joint, a mass beyond
            ``MAX_LINK_MASS``), or names an unknown joint to lock or an unknown
            parent frame.
    """
    path = Path(path)
    problem = file_problem(path)
    if problem == NO_SUCH_FILE:
        raise UrdfNotFoundError(path)
    if problem is not None:
        raise UrdfError(path, f"{problem} (expected a .urdf file)")
    check_urdf_file(path)
    locked = list(dict.fromkeys(locked_joints))
    if validate:
        from .urdf_check import validate_urdf  # loads yourdfpy: only when a file is checked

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
    origin = UrdfOrigin(
        path=path,
        package_dirs=tuple(Path(p) for p in package_dirs),
        locked_joints=tuple(locked),
        full_model=full,
        lock_configuration=q_lock,
    )
    return LoadedUrdf(model, origin)


def check_gravity(gravity: float) -> float:
    """``gravity`` [m/s^2] as a float in ``[0, MAX_GRAVITY]``, or :class:`ParameterError`."""
    ok = isinstance(gravity, (int, float)) and not isinstance(gravity, bool)
    if not (ok and math.isfinite(gravity) and 0.0 <= gravity <= MAX_GRAVITY):
        raise ParameterError("gravity", gravity, f"a number in [0, {MAX_GRAVITY:g}] [m/s^2]")
    return float(gravity)


def check_mass_matrix(model: pin.Model, path: Path | None) -> None:
    """Raise :class:`UrdfError` naming the link whose missing inertia makes M singular.

    M (``pin.crba``) is checked at one generic configuration: the neutral one
    moved by ``0.3 sin(sqrt(2) k)`` rad on joint ``k`` (no special angle;
    numpy.random, 10 ms of every command's start-up, is not needed for it).
    """
    dq = 0.3 * np.sin(math.sqrt(2.0) * np.arange(1, model.nv + 1))
    q = pin.integrate(model, pin.neutral(model), dq)
    eig = np.linalg.eigvalsh(pin.crba(model, model.createData(), q))
    if eig.min() > 1e-12 * max(1.0, eig.max()):
        return
    for j in range(1, model.njoints):
        if model.inertias[j].mass <= 0.0 and not has_massive_descendant(model, j):
            raise UrdfError(
                path,
                f"the mass matrix is singular: link '{body_name(model, j)}' (moved by joint "
                f"'{model.names[j]}') and the links after it have no mass/inertia",
            )
    raise UrdfError(
        path,
        f"the mass matrix is singular to machine precision (eigenvalues from "
        f"{eig.min():.3g} to {eig.max():.3g})",
    )


def link_frame_names(model: pin.Model) -> list[str]:
    """Names of the frames an end effector can be: links (BODY) and added tool frames."""
    kinds = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    return [f.name for f in model.frames if f.type in kinds and f.name != "universe"]


def frame_names(model: pin.Model) -> list[str]:
    """Names of the frames of a model, universe excluded."""
    return [f.name for f in model.frames][1:]


def lock_joints(
    full: pin.Model, names: list[str], path: Path, values: Mapping[str, float]
) -> tuple[pin.Model, Vector | None]:
    movable = [full.names[j] for j in range(1, full.njoints) if full.joints[j].nv > 0]
    for name in values:
        if name not in names:
            raise ParameterError("lock_values", name, f"one of the locked joints {names}")
    if not names:
        return full, None
    ids = []
    dq = np.zeros(full.nv)
    for name in names:
        if not full.existJointName(name):
            raise UrdfError(path, f"no joint named '{name}' to lock; joints: {movable}")
        jid = full.getJointId(name)
        ids.append(jid)
        if name in values:
            if full.joints[jid].nv != 1:
                raise ParameterError("lock_values", name, "a joint with one degree of freedom")
            dq[full.joints[jid].idx_v] = float(values[name])
    q_lock = pin.integrate(full, pin.neutral(full), dq)
    if len(ids) == len(movable):
        raise UrdfError(path, f"locking {names} leaves no movable joint")
    return pin.buildReducedModel(full, ids, q_lock), q_lock


def add_frame(model: pin.Model, frame: ExtraFrame, path: Path) -> None:
    """Append an operational frame (the caller then creates a new data buffer)."""
    if model.existFrame(frame.name):
        raise UrdfError(path, f"cannot add frame '{frame.name}': a frame of that name exists")
    if not model.existFrame(frame.parent):
        raise ParameterError(
            "parent", frame.parent, f"a frame of {path}: one of {frame_names(model)}"
        )
    parent_id = model.getFrameId(frame.parent)
    parent = model.frames[parent_id]
    placement = parent.placement * pin.SE3(np.eye(3), np.array(frame.translation))
    model.addFrame(
        pin.Frame(frame.name, parent.parentJoint, parent_id, placement, pin.FrameType.OP_FRAME)
    )


@contextmanager
def captured_stderr() -> Iterator[Callable[[], str]]:
    """Redirect the process's stderr (file descriptor 2) into a buffer for the block.

    Pinocchio's URDF parser (urdfdom) prints its diagnostics on the C stderr;
    they are captured here so that the CLI can report one line.
    """
    text: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # pragma: no cover - no stderr at all
        yield lambda: ""
        return
    with _unnamed_file() as buffer:
        os.dup2(buffer.fileno(), 2)
        try:
            yield lambda: "".join(text)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            buffer.seek(0)
            text.append(buffer.read().decode("utf-8", "replace"))


def _unnamed_file():
    """A read-write binary file without a name, gone when closed: an anonymous
    memory file (``os.memfd_create``, Linux) where there is one, else
    ``tempfile.TemporaryFile`` (imported only then: tempfile loads random and
    shutil, which a command does not otherwise need)."""
    if hasattr(os, "memfd_create"):
        try:
            return open(os.memfd_create("twolink-pin-stderr"), "w+b")
        except OSError:  # pragma: no cover - e.g. a kernel without memfd
            pass
    import tempfile

    return tempfile.TemporaryFile()


def first_line(text: str) -> str:
    """The first non-empty line, without urdfdom's ``Error:`` prefix."""
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            line = line[len("Error:") :].strip()
        if line and not line.startswith("at line"):
            return line
    return ""


def choose_ee_frame(model: pin.Model, requested: str | None, path: Path | None) -> str:
    names = link_frame_names(model)
    if requested is not None:
        if not model.existFrame(requested):
            raise ParameterError(
                "ee_frame", requested, f"a link or tool frame of {path}: one of {names}"
            )
        return requested
    for candidate in DEFAULT_EE_FRAMES:
        if model.existFrame(candidate):
            return candidate
    # The last frame attached to the deepest movable joint: the tip of the chain.
    last_joint = max(range(1, model.njoints), key=lambda j: (len(model.supports[j]), j))
    on_last = [f.name for f in model.frames if f.parentJoint == last_joint]
    return on_last[-1] if on_last else names[-1]


def has_massive_descendant(model: pin.Model, joint: int) -> bool:
    return any(model.inertias[k].mass > 0.0 for k in model.subtrees[joint] if k != joint)


def body_name(model: pin.Model, joint: int) -> str:
    bodies = [f.name for f in model.frames if f.parentJoint == joint and f.type == pin.BODY]
    return bodies[0] if bodies else model.names[joint]


def check_joint_types(model: pin.Model, path: Path) -> None:
    """Refuse joints of more than one degree of freedom (a fixed-base arm is needed).

    A URDF ``floating`` or ``planar`` joint (Pinocchio's free-flyer and planar
    joints: 6 and 3 degrees of freedom) has no joint angle for the controllers
    to drive, nor a fixed base for computed torque.

    Raises:
        UrdfError: naming the joint and its type.
    """
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv <= 1 and joint.nq <= 2:
            continue
        short = joint.shortname()
        kind = _JOINT_KINDS.get(short, short)
        raise UrdfError(
            path,
            f"joint '{model.names[j]}' is a {kind} joint ({joint.nv} degrees of freedom), "
            "which is not supported: only revolute, continuous and prismatic joints on a "
            "fixed base (remove it, or make it fixed)",
        )


def check_inertias(model: pin.Model, path: Path) -> None:
    """Refuse bodies whose mass or inertia is not finite or beyond the documented bounds.

    A body of ``1e300`` kg beside one of 1 kg makes ``M(q)`` singular to
    machine precision; the cause is the number in the file, so it is named.

    Raises:
        UrdfError: naming the link, its mass [kg] or inertia [kg m^2] and the bound.
    """
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        mass = float(inertia.mass)
        moments = np.asarray(inertia.inertia, dtype=float)
        link = body_name(model, j)
        if not (np.isfinite(mass) and 0.0 <= mass <= MAX_LINK_MASS):
            raise UrdfError(
                path,
                f"link '{link}' (moved by joint '{model.names[j]}') has mass {mass:g} kg: "
                f"expected a finite mass in [0, {MAX_LINK_MASS:g}] kg",
            )
        if not (np.all(np.isfinite(moments)) and np.abs(moments).max() <= MAX_LINK_INERTIA):
            raise UrdfError(
                path,
                f"link '{link}' (moved by joint '{model.names[j]}') has inertia "
                f"{np.abs(moments).max():g} kg m^2: expected finite moments of at most "
                f"{MAX_LINK_INERTIA:g} kg m^2",
            )
