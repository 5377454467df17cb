"""Two-link URDFs with other masses and lengths, built with yourdfpy.

:func:`build_two_link` makes the planar arm of Guechi et al. (Section 2) with
other masses and lengths, in the conventions of the bundled
``urdf/two_link.urdf``: point masses ``m1``, ``m2`` [kg] at the link tips,
lengths ``l1``, ``l2`` [m], angle zero = link pointing up (+z), both joints
about +y, so that the tip is at

.. math::

    x = l_1 \\sin q_1 + l_2 \\sin(q_1 + q_2), \\qquad
    z = l_1 \\cos q_1 + l_2 \\cos(q_1 + q_2),

and gravity acts along -z. Each point mass is an inertial frame at the tip with
a tiny rotational inertia (``tip_inertia``, 1e-9 kg m^2 by default), so that M(q)
equals the closed form of the paper's Eq. (6) to about 1e-9. The URDF is
assembled with yourdfpy's object model (``yourdfpy.Robot``, ``Link``,
``Joint``...), validated, and written atomically by :func:`write_two_link`.

The checker of any URDF file is :func:`twolink_pin.models.urdf_check.validate_urdf`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import ParameterError, UrdfError
from ..messages import printable_utf8
from ..outputs import write_outputs
from .urdf_check import _yourdfpy, check_urdf_text, validate_urdf

if TYPE_CHECKING:  # pragma: no cover
    import yourdfpy


@dataclass(frozen=True)
class TwoLinkParameters:
    """Masses and lengths of the two-link arm (defaults: the paper's, Section 5).

    Attributes:
        m1: point mass at the tip of link 1 [kg] (> 0).
        m2: point mass at the tip of link 2 [kg] (> 0).
        l1: length of link 1 [m] (> 0).
        l2: length of link 2 [m] (> 0).
        effort: torque limit of each joint [N m] (> 0; the paper's budget: 100).
        velocity: velocity limit of each joint [rad/s] (> 0).
        tip_inertia: rotational inertia of each point mass [kg m^2] (> 0, tiny).
        name: the robot's name in the URDF.

    Raises:
        ParameterError: a value is not a finite number > 0 (naming the field).
    """

    m1: float = 1.0
    m2: float = 1.0
    l1: float = 1.0
    l2: float = 1.0
    effort: float = 100.0
    velocity: float = 20.0
    tip_inertia: float = 1e-9
    name: str = "two_link"

    def __post_init__(self) -> None:
        units = {"m1": "kg", "m2": "kg", "l1": "m", "l2": "m", "effort": "N m"}
        units |= {"velocity": "rad/s", "tip_inertia": "kg m^2"}
        for field_name, unit in units.items():
            value = getattr(self, field_name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not (ok and math.isfinite(value) and value > 0):
                raise ParameterError(field_name, value, f"a finite number > 0 [{unit}]")
            object.__setattr__(self, field_name, float(value))
        if not (isinstance(self.name, str) and self.name.strip()):
            raise ParameterError("name", self.name, "a non-empty robot name")
        if not printable_utf8(self.name):  # an XML attribute holds no control character
            raise ParameterError("name", self.name, "a robot name of printable UTF-8 text")


# ---------------------------------------------------------------- building
def build_two_link(params: TwoLinkParameters | None = None) -> yourdfpy.URDF:
    """The two-link arm as a validated ``yourdfpy.URDF`` (no scene graph, no meshes).

    Raises:
        UrdfError: yourdfpy finds the assembled model invalid (a bug, not a user error).
    """
    yd = _yourdfpy()
    p = params or TwoLinkParameters()
    grey, blue, orange, black = (
        yd.Material(name=n, color=yd.Color(rgba=np.array(c)))
        for n, c in (
            ("base_grey", [0.35, 0.35, 0.38, 1.0]),
            ("link_blue", [0.20, 0.45, 0.80, 1.0]),
            ("link_orange", [0.90, 0.50, 0.15, 1.0]),
            ("mass_black", [0.10, 0.10, 0.10, 1.0]),
        )
    )

    def link(name: str, mass: float, length: float, colour) -> yd.Link:
        return yd.Link(
            name=name,
            inertial=yd.Inertial(
                origin=_translation(0.0, 0.0, length),
                mass=mass,
                inertia=np.eye(3) * p.tip_inertia,
            ),
            visuals=[
                yd.Visual(
                    origin=_translation(0.0, 0.0, length / 2.0),
                    geometry=yd.Geometry(cylinder=yd.Cylinder(radius=0.025, length=length)),
                    material=yd.Material(name=colour.name),
                ),
                yd.Visual(
                    origin=_translation(0.0, 0.0, length),
                    geometry=yd.Geometry(sphere=yd.Sphere(radius=0.07)),
                    material=yd.Material(name=black.name),
                ),
            ],
        )

    def revolute(name: str, parent: str, child: str, z: float) -> yd.Joint:
        return yd.Joint(
            name=name,
            type="revolute",
            parent=parent,
            child=child,
            origin=_translation(0.0, 0.0, z),
            axis=np.array([0.0, 1.0, 0.0]),
            limit=yd.Limit(
                effort=p.effort, velocity=p.velocity, lower=-2.0 * math.pi, upper=2.0 * math.pi
            ),
        )

    base_origin = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
    base = yd.Link(
        name="base_link",
        visuals=[
            yd.Visual(
                origin=base_origin,  # cylinder axis along y, the joints' axis
                geometry=yd.Geometry(cylinder=yd.Cylinder(radius=0.06, length=0.12)),
                material=yd.Material(name=grey.name),
            )
        ],
    )
    robot = yd.Robot(
        name=p.name,
        links=[base, link("link1", p.m1, p.l1, blue), link("link2", p.m2, p.l2, orange),
               yd.Link(name="ee")],
        joints=[
            revolute("joint1", "base_link", "link1", 0.0),
            revolute("joint2", "link1", "link2", p.l1),
            yd.Joint(name="ee_joint", type="fixed", parent="link2", child="ee",
                     origin=_translation(0.0, 0.0, p.l2),
                     axis=np.array([1.0, 0.0, 0.0])),  # the URDF default, as yourdfpy parses it
        ],
        materials=[grey, blue, orange, black],
    )  # fmt: skip
    urdf = yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    if not urdf.validate():
        raise UrdfError("<two-link builder>", "; ".join(str(e) for e in urdf.errors))
    return urdf


def two_link_xml(params: TwoLinkParameters | None = None) -> str:
    """The URDF text of :func:`build_two_link`, with a comment stating the parameters."""
    from lxml import etree

    p = params or TwoLinkParameters()
    tree = build_two_link(p).write_xml()
    comment = etree.Comment(
        f" Two-link arm (Guechi et al., Section 2) written by twolink-pin: point masses "
        f"m1 = {p.m1!r} kg, m2 = {p.m2!r} kg at the tips, l1 = {p.l1!r} m, l2 = {p.l2!r} m; "
        "angle zero = link up (+z), joints about +y; effort limits "
        f"{p.effort!r} N m (applied only when saturation is asked for). "
    )
    tree.getroot().addprevious(comment)
    text = etree.tostring(tree, xml_declaration=True, encoding="utf-8", pretty_print=True)
    return text.decode("utf-8")


def write_two_link(path: str | Path, params: TwoLinkParameters | None = None) -> Path:
    """Write :func:`two_link_xml` to ``path`` atomically (whole file or none).

    The text is checked with :func:`validate_urdf`'s rules before anything is written.

    Raises:
        OutputPathError: the folder does not exist or the file cannot be written.
    """
    text = two_link_xml(params)
    check_urdf_text(text, "<generated two-link URDF>")
    return write_outputs({Path(path): text.encode("utf-8")})[0]


def _translation(x: float, y: float, z: float) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


__all__ = [
    "TwoLinkParameters",
    "build_two_link",
    "check_urdf_text",
    "two_link_xml",
    "validate_urdf",
    "write_two_link",
]
