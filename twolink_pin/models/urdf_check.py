"""Check any URDF file before Pinocchio reads it.

:func:`validate_urdf` checks a user's URDF *before* Pinocchio reads it (whose
parser prints to the C stderr and answers only "does not contain a valid URDF
model"), so that a broken file is reported in one line that names the element
at fault and its line: malformed XML, a missing ``name``/``type``/``parent``/
``child``, a joint whose parent or child link is not defined, duplicate
names, a link with two parents, a loop, no root link, unreadable numbers, and
movable joints that move no mass (their mass matrix would be singular).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import UrdfError, UrdfNotFoundError
from ..input_paths import NO_SUCH_FILE, file_problem

if TYPE_CHECKING:  # pragma: no cover
    import yourdfpy

#: Joint types of the URDF specification.
JOINT_TYPES: tuple[str, ...] = (
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
)
_MOVABLE = ("revolute", "continuous", "prismatic", "floating", "planar")
_SHAPES = ("box", "cylinder", "sphere", "mesh")
#: yourdfpy messages about what the URDF specification leaves optional (limits default to 0).
_OPTIONAL = ("missing attribute 'upper'", "missing attribute 'lower'")

_INSTALL_HINT = "yourdfpy is needed to build and check URDF files: pip install 'yourdfpy>=0.0.56'"


def _yourdfpy():
    """The ``yourdfpy`` module, imported where a URDF is first checked or built.

    Its import runs trimesh's, which catches ``BaseException`` around an import of
    its own: a Ctrl-C there would be lost. The import therefore runs inside
    :func:`~twolink_pin.interrupts.deferred`, and a stop signal that came meanwhile
    is raised right after it (:func:`~twolink_pin.interrupts.check`).
    """
    from .. import interrupts

    try:
        with interrupts.deferred():
            import yourdfpy
    except ImportError as error:  # pragma: no cover - dependency of the project
        raise UrdfError("<yourdfpy>", _INSTALL_HINT) from error
    interrupts.check()
    return yourdfpy


def validate_urdf(path: str | Path, locked_joints: Iterable[str] = ()) -> yourdfpy.URDF:
    """Check a URDF file with lxml and yourdfpy before Pinocchio loads it.

    Args:
        path: the URDF file.
        locked_joints: joints that will be locked (they need not move any mass).

    Returns:
        The file as a ``yourdfpy.URDF`` (no scene graph, meshes not loaded).

    Raises:
        UrdfNotFoundError: no such file.
        UrdfError: the first problem found, naming the link or joint at fault and
            its line in the file.
    """
    path = Path(path)
    problem = file_problem(path)
    if problem == NO_SUCH_FILE:
        raise UrdfNotFoundError(path)
    if problem is not None:
        raise UrdfError(path, f"{problem} (expected a .urdf file)")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise UrdfError(path, f"cannot read it ({error.strerror or error})") from error
    return _check(data, path, frozenset(locked_joints))


def check_urdf_text(
    text: str | bytes, label: str = "<string>", locked_joints: Iterable[str] = ()
) -> yourdfpy.URDF:
    """:func:`validate_urdf` for URDF text in memory (``label`` names it in errors)."""
    data = text.encode("utf-8") if isinstance(text, str) else text
    return _check(data, label, frozenset(locked_joints))


def _check(data: bytes, where, locked: frozenset[str]) -> yourdfpy.URDF:
    from lxml import etree

    if not data.strip():
        raise UrdfError(where, "the file is empty")
    try:
        root = etree.fromstring(data, parser=etree.XMLParser(remove_comments=True))
    except etree.XMLSyntaxError as error:
        line = f" at line {error.lineno}" if error.lineno else ""
        raise UrdfError(where, f"malformed XML{line}: {error.msg}") from None
    if root.tag != "robot":
        raise UrdfError(
            where, f"the root element is <{root.tag}> (line {root.sourceline}), not <robot>"
        )
    if not root.get("name"):
        raise UrdfError(where, f"<robot> (line {root.sourceline}) has no 'name' attribute")
    links = _check_links(root, where)
    joints = _check_joints(root, links, where)
    _check_tree(links, joints, where)
    _check_masses(links, joints, locked, where)

    yd = _yourdfpy()
    try:
        urdf = yd.URDF(
            robot=yd.URDF._parse_robot(xml_element=root), build_scene_graph=False, load_meshes=False
        )
    except (KeyError, ValueError, TypeError, AttributeError, IndexError) as error:
        raise UrdfError(
            where, f"yourdfpy cannot read it ({type(error).__name__}: {error})"
        ) from None
    urdf.validate()
    problems = [e.msg for e in urdf.errors if not any(o in e.msg for o in _OPTIONAL)]
    if problems:
        raise UrdfError(where, f"yourdfpy finds it invalid: {'; '.join(dict.fromkeys(problems))}")
    return urdf


@dataclass(frozen=True)
class _Link:
    name: str
    line: int
    mass: float  # 0 when the link has no <inertial>


@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    line: int


def _check_links(root, where) -> dict[str, _Link]:
    links: dict[str, _Link] = {}
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise UrdfError(where, f"a <link> at line {el.sourceline} has no 'name' attribute")
        if name in links:
            raise UrdfError(
                where,
                f"link '{name}' is defined twice (lines {links[name].line} and {el.sourceline})",
            )
        links[name] = _Link(name, el.sourceline, _inertial_mass(el, name, where))
        _check_geometry(el, name, where)
    if not links:
        raise UrdfError(where, "it defines no <link>")
    return links


def _inertial_mass(link_el, name: str, where) -> float:
    inertial = link_el.find("inertial")
    if inertial is None:
        return 0.0
    what = f"link '{name}' (line {inertial.sourceline})"
    mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
    if mass_el is None:
        raise UrdfError(where, f"{what}: <inertial> has no <mass>")
    if inertia_el is None:
        raise UrdfError(where, f"{what}: <inertial> has no <inertia>")
    mass = _float(mass_el, "value", f"{what}: <mass>", where)
    if mass < 0:
        raise UrdfError(where, f"{what}: mass {mass} kg is negative")
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        _float(inertia_el, key, f"{what}: <inertia>", where)
    origin = inertial.find("origin")
    if origin is not None:
        _vector(origin, "xyz", 3, f"{what}: <origin>", where)
        _vector(origin, "rpy", 3, f"{what}: <origin>", where)
    return mass


def _check_geometry(link_el, name: str, where) -> None:
    for tag in ("visual", "collision"):
        for el in link_el.findall(tag):
            what = f"link '{name}': <{tag}> at line {el.sourceline}"
            geometry = el.find("geometry")
            if geometry is None:
                raise UrdfError(where, f"{what} has no <geometry>")
            shapes = [child.tag for child in geometry if isinstance(child.tag, str)]
            if len(shapes) != 1 or shapes[0] not in _SHAPES:
                raise UrdfError(
                    where,
                    f"{what}: <geometry> holds {shapes or 'nothing'}: expected exactly one of "
                    f"{', '.join('<' + s + '>' for s in _SHAPES)}",
                )
            shape = next(child for child in geometry if isinstance(child.tag, str))
            if shape.tag == "mesh" and not shape.get("filename"):
                raise UrdfError(where, f"{what}: <mesh> has no 'filename' attribute")


def _check_joints(root, links: dict[str, _Link], where) -> dict[str, _Joint]:
    joints: dict[str, _Joint] = {}
    for el in root.findall("joint"):
        line = el.sourceline
        name = el.get("name")
        if not name:
            raise UrdfError(where, f"a <joint> at line {line} has no 'name' attribute")
        what = f"joint '{name}' (line {line})"
        if name in joints:
            raise UrdfError(
                where, f"joint '{name}' is defined twice (lines {joints[name].line} and {line})"
            )
        jtype = el.get("type")
        if jtype not in JOINT_TYPES:
            raise UrdfError(
                where, f"{what} has type {jtype!r}: expected one of {', '.join(JOINT_TYPES)}"
            )
        ends = {}
        for tag in ("parent", "child"):
            sub = el.find(tag)
            if sub is None or not sub.get("link"):
                raise UrdfError(where, f'{what} has no <{tag} link="..."/>')
            ends[tag] = sub.get("link")
            if ends[tag] not in links:
                raise UrdfError(
                    where,
                    f"{what} names {tag} link '{ends[tag]}', which is not defined "
                    f"(links: {', '.join(links)})",
                )
        if ends["parent"] == ends["child"]:
            raise UrdfError(where, f"{what} has link '{ends['child']}' as both parent and child")
        origin = el.find("origin")
        if origin is not None:
            _vector(origin, "xyz", 3, f"{what}: <origin>", where)
            _vector(origin, "rpy", 3, f"{what}: <origin>", where)
        if jtype in ("revolute", "continuous", "prismatic"):
            axis_el = el.find("axis")
            if axis_el is not None:
                axis = _vector(axis_el, "xyz", 3, f"{what}: <axis>", where)
                if axis is not None and not np.linalg.norm(axis) > 0:
                    raise UrdfError(where, f'{what}: <axis xyz="0 0 0"/> has no direction')
        limit = el.find("limit")
        if jtype in ("revolute", "prismatic") and limit is None:
            raise UrdfError(where, f"{what} is {jtype} and has no <limit>")
        if limit is not None:  # effort and velocity are required, lower and upper default to 0
            for key in ("effort", "velocity", "lower", "upper"):
                if key in ("effort", "velocity") or limit.get(key) is not None:
                    _float(limit, key, f"{what}: <limit>", where)
        joints[name] = _Joint(name, jtype, ends["parent"], ends["child"], line)
    return joints


def _check_tree(links: dict[str, _Link], joints: dict[str, _Joint], where) -> None:
    parent_joint: dict[str, _Joint] = {}
    for joint in joints.values():
        other = parent_joint.get(joint.child)
        if other is not None:
            raise UrdfError(
                where,
                f"link '{joint.child}' has two parents: joints '{other.name}' (line {other.line}) "
                f"and '{joint.name}' (line {joint.line})",
            )
        parent_joint[joint.child] = joint
    roots = [name for name in links if name not in parent_joint]
    for name in links:  # walk up from every link: a loop never reaches a root
        seen = {name}
        current = name
        while current in parent_joint:
            current = parent_joint[current].parent
            if current in seen:
                joint = parent_joint[current]
                raise UrdfError(
                    where,
                    f"the joints form a loop through link '{current}' (joint '{joint.name}', "
                    f"line {joint.line}): a URDF must be a tree",
                )
            seen.add(current)
    if len(roots) > 1:
        raise UrdfError(
            where,
            f"it has {len(roots)} root links ({', '.join(roots)}): every link but one must be "
            "the child of a joint",
        )


def _check_masses(
    links: dict[str, _Link], joints: dict[str, _Joint], locked: frozenset[str], where
) -> None:
    children: dict[str, list[str]] = {}
    for joint in joints.values():
        children.setdefault(joint.parent, []).append(joint.child)

    def subtree_mass(link: str) -> float:
        return links[link].mass + sum(subtree_mass(c) for c in children.get(link, ()))

    for joint in joints.values():
        movable = joint.type in _MOVABLE and joint.name not in locked
        if movable and not subtree_mass(joint.child) > 0.0:
            raise UrdfError(
                where,
                f"link '{joint.child}' (line {links[joint.child].line}), moved by {joint.type} "
                f"joint '{joint.name}' (line {joint.line}), has no <inertial> mass and neither "
                "have the links after it: the mass matrix would be singular",
            )


def _float(el, key: str, what: str, where) -> float:
    text = el.get(key)
    if text is None:
        raise UrdfError(where, f"{what} (line {el.sourceline}) has no '{key}' attribute")
    try:
        value = float(text)
    except ValueError:
        raise UrdfError(
            where, f"{what} (line {el.sourceline}): {key}={text!r} is not a number"
        ) from None
    if not math.isfinite(value):
        raise UrdfError(where, f"{what} (line {el.sourceline}): {key}={text!r} is not finite")
    return value


def _vector(el, key: str, size: int, what: str, where) -> np.ndarray | None:
    text = el.get(key)
    if text is None:
        return None
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        values = np.array([])
    if values.size != size or not np.all(np.isfinite(values)):
        raise UrdfError(
            where, f"{what} (line {el.sourceline}): {key}={text!r} is not {size} finite numbers"
        )
    return values
