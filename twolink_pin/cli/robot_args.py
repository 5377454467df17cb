"""The robot flags of ``simulate``, ``min-time`` and ``replay`` as a ``[robot]`` section.

``--robot NAME`` (a registry robot) or ``--urdf FILE`` with ``--package-dir``,
``--lock`` (added to the robot's default locks), ``--ee-frame`` and
``--gravity`` describe the same :class:`~twolink_pin.studies.scenario.RobotSection`
a scenario file's ``[robot]`` table does; the robot is loaded by the runner's
loader (:func:`twolink_pin.studies.runner.load_model`), once per process.
"""

from __future__ import annotations

from ._args import UsageError

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot_model import RobotModel
    from ..studies.scenario import RobotSection


def check_robot_flags(args) -> None:
    """Flags that go together: ``--robot`` names its own URDF and meshes; folders exist."""
    if getattr(args, "robot", None) is not None and args.urdf is not None:
        raise UsageError("give either --robot or --urdf, not both")
    from ..input_paths import folder_problem

    for folder in getattr(args, "package_dir", None) or ():
        if (problem := folder_problem(folder)) is not None:
            raise UsageError(f"--package-dir {folder}: {problem}")
    if getattr(args, "package_dir", None) and args.urdf is None:
        raise UsageError("--package-dir goes with --urdf (a --robot knows its meshes)")


def robot_section(args, gravity: float | None = None) -> RobotSection:
    """The ``[robot]`` section of the flags (``gravity``: instead of ``--gravity``)."""
    from ..exceptions import ScenarioError
    from ..input_paths import resolved
    from ..studies.scenario import RobotSection
    from .scenario_args import flag_of

    check_robot_flags(args)
    try:
        return RobotSection(
            name=getattr(args, "robot", None),
            urdf=None if args.urdf is None else resolved(args.urdf),
            package_dirs=tuple(getattr(args, "package_dir", None) or ()),
            lock=tuple(getattr(args, "lock", None) or ()),
            ee_frame=getattr(args, "ee_frame", None),
            gravity=float(args.gravity if gravity is None else gravity),
        )
    except ScenarioError as error:  # named by the flag the user typed
        flag = flag_of(error.key, "") if error.key else None
        raise UsageError(f"{flag}: {error.reason}" if flag else error.reason) from None


def load_robot(args, gravity: float | None = None) -> RobotModel:
    """The robot of the flags, loaded by the runner's loader (errors name the flags)."""
    from ..exceptions import ParameterError
    from ..studies.runner import load_model, parameter_key
    from .scenario_args import KEY_FLAGS

    try:
        return load_model(robot_section(args, gravity))
    except ParameterError as error:
        key = parameter_key(error.name, "robot")
        raise ParameterError(KEY_FLAGS.get(key, key), error.value, error.expected) from None


__all__ = ["check_robot_flags", "load_robot", "robot_section"]
