"""twolink_pin.models.urdf_builder: generated two-link URDFs and the URDF checker."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from twolink_pin import (
    OutputPathError,
    ParameterError,
    RobotModel,
    UrdfError,
    UrdfNotFoundError,
)
from twolink_pin.models.assets import TWO_LINK_URDF
from twolink_pin.models.robots import load_robot, robot_files
from twolink_pin.models.urdf_builder import (
    TwoLinkParameters,
    build_two_link,
    check_urdf_text,
    two_link_xml,
    validate_urdf,
    write_two_link,
)
from twolink_pin.visualization.robot_visuals import visual_model

#: M, C, G of the generated arm against the closed form (the tip inertia is 1e-9 kg m^2).
DYNAMICS_TOL = 1e-8
#: Pinocchio's forward kinematics against yourdfpy's.
FK_TOL = 1e-9
#: The generated default arm against the bundled file.
SAME_MODEL_TOL = 1e-12

PARAMS = TwoLinkParameters(m1=2.0, m2=0.5, l1=0.8, l2=1.2)
G = 9.81


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> RobotModel:
    path = write_two_link(tmp_path_factory.mktemp("urdf") / "arm.urdf", PARAMS)
    return RobotModel.from_urdf(path, gravity=G)


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(7)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)) for _ in range(20)]


def closed_form(q, qd, m1=PARAMS.m1, m2=PARAMS.m2, l1=PARAMS.l1, l2=PARAMS.l2, g=G):
    """M, C, G of Guechi et al. (Eqs. 3-6), angles from the upward vertical.

    C is the vector derived from the kinetic energy (the printed Eq. 6 is
    right only when qd2 = -qd1).
    """
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    d1 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2
    d2 = m2 * l2**2 + m2 * l1 * l2 * c2
    d4 = m2 * l2**2
    M = np.array([[d1, d2], [d2, d4]])
    C = m2 * l1 * l2 * s2 * np.array([-(2 * qd[0] * qd[1] + qd[1] ** 2), qd[0] ** 2])
    s1, s12 = math.sin(q[0]), math.sin(q[0] + q[1])
    Gv = np.array([-(m1 + m2) * g * l1 * s1 - m2 * g * l2 * s12, -m2 * g * l2 * s12])
    return M, C, Gv


def test_generated_arm_has_the_papers_mass_matrix(generated, states):
    for q, _ in states:
        np.testing.assert_allclose(
            generated.mass_matrix(q), closed_form(q, q)[0], atol=DYNAMICS_TOL
        )


def test_generated_arm_has_the_papers_gravity_and_coriolis(generated, states):
    for q, qd in states:
        _, C, Gv = closed_form(q, qd)
        np.testing.assert_allclose(generated.gravity_torque(q), Gv, atol=DYNAMICS_TOL)
        np.testing.assert_allclose(generated.coriolis(q, qd), C, atol=DYNAMICS_TOL)


def test_generated_arm_keeps_names_limits_and_tip(generated):
    assert generated.joint_names == ("joint1", "joint2")
    assert generated.ee_frame == "ee"
    np.testing.assert_allclose(generated.torque_limits, [100.0, 100.0])
    # Eq. (1): the tip at q = 0 is straight up, at l1 + l2.
    np.testing.assert_allclose(generated.ee_position([0.0, 0.0]), [0, 0, 2.0], atol=FK_TOL)


def test_default_parameters_rebuild_the_bundled_urdf(tmp_path):
    bundled = yourdfpy.URDF.load(str(TWO_LINK_URDF), build_scene_graph=False, load_meshes=False)
    assert build_two_link().robot == bundled.robot
    path = write_two_link(tmp_path / "default.urdf")
    ours, theirs = RobotModel.from_urdf(path), RobotModel.from_urdf(TWO_LINK_URDF)
    q, v = np.array([0.3, -1.1]), np.array([0.7, 0.2])
    np.testing.assert_allclose(ours.mass_matrix(q), theirs.mass_matrix(q), atol=SAME_MODEL_TOL)
    np.testing.assert_allclose(
        ours.nonlinear_effects(q, v), theirs.nonlinear_effects(q, v), atol=SAME_MODEL_TOL
    )
    assert visual_model(ours).ngeoms == visual_model(theirs).ngeoms


def test_round_trip_through_yourdfpy_gives_the_same_robot(tmp_path):
    path = write_two_link(tmp_path / "arm.urdf", PARAMS)
    assert validate_urdf(path).robot == build_two_link(PARAMS).robot
    text = path.read_text()
    assert "m1 = 2.0 kg" in text and "l2 = 1.2 m" in text  # the header comment
    assert check_urdf_text(two_link_xml(PARAMS)).robot == build_two_link(PARAMS).robot


def _yourdfpy_tip(urdf: yourdfpy.URDF, names, q, link: str) -> np.ndarray:
    urdf.update_cfg(dict(zip(names, q)))
    return urdf.get_transform(frame_to=link, frame_from=urdf.base_link)[:3, 3]


@pytest.mark.parametrize("which", ["generated", "bundled", "ur5"])
def test_end_effector_matches_yourdfpy_forward_kinematics(generated, which):
    if which == "generated":
        robot, link = generated, "ee"
    elif which == "bundled":
        robot, link = RobotModel.from_urdf(TWO_LINK_URDF), "ee"
    else:
        robot, link = load_robot("ur5"), "tool0"
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), build_scene_graph=True, load_meshes=False)
    assert robot.ee_frame == link
    rng = np.random.default_rng(3)
    for _ in range(25):
        q = rng.uniform(-np.pi, np.pi, robot.nv)
        np.testing.assert_allclose(
            robot.ee_position(q), _yourdfpy_tip(urdf, robot.joint_names, q, link), atol=FK_TOL
        )


@pytest.mark.parametrize("field", ["m1", "m2", "l1", "l2", "effort", "tip_inertia"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_or_non_finite_parameters_are_rejected(field, value):
    with pytest.raises(ParameterError) as info:
        TwoLinkParameters(**{field: value})
    assert info.value.name == field
    assert field in str(info.value) and "> 0" in str(info.value)


def test_bad_parameters_write_no_file(tmp_path):
    with pytest.raises(ParameterError):
        write_two_link(tmp_path / "arm.urdf", TwoLinkParameters(m2=-0.5))
    assert list(tmp_path.iterdir()) == []


def test_write_into_a_missing_folder_fails_cleanly(tmp_path):
    with pytest.raises(OutputPathError, match="does not exist"):
        write_two_link(tmp_path / "nowhere" / "arm.urdf")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------ validate_urdf
INERTIAL = (
    '<inertial><mass value="1"/>'
    '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'
)
LIMIT = '<limit effort="1" velocity="1" lower="-1" upper="1"/>'


def robot_xml(*, links=None, joints=None, name='name="r"') -> str:
    links = links if links is not None else [
        '<link name="base"/>', f'<link name="l1">{INERTIAL}</link>',
        f'<link name="l2">{INERTIAL}</link>',
    ]  # fmt: skip
    joints = joints if joints is not None else [
        joint("j1", "base", "l1"), joint("j2", "l1", "l2"),
    ]  # fmt: skip
    body = "\n  ".join([*links, *joints])
    return f'<?xml version="1.0"?>\n<robot {name}>\n  {body}\n</robot>\n'


def joint(name, parent, child, jtype="revolute", extra=LIMIT) -> str:
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="0 1 0"/>{extra}</joint>'
    )


BASE, L1 = '<link name="base"/>', f'<link name="l1">{INERTIAL}</link>'
BROKEN = {
    "malformed": ("<robot name='r'>\n<link name='a'>\n</robot>", ["malformed XML", "line 3"]),
    "empty": ("  \n", ["empty"]),
    "not a robot": ("<model name='r'/>", ["<model>", "not <robot>"]),
    "no robot name": (robot_xml(name=""), ["<robot>", "no 'name'"]),
    "unknown parent": (
        robot_xml(joints=[joint("j1", "base", "l1"), joint("j2", "l9", "l2")]),
        ["joint 'j2'", "parent link 'l9'", "not defined", "base, l1, l2"],
    ),
    "missing child": (
        robot_xml(joints=[joint("j1", "base", "l1"), joint("j2", "l1", "tip")]),
        ["joint 'j2'", "child link 'tip'", "not defined"],
    ),
    "no inertia": (
        robot_xml(links=[BASE, L1, '<link name="l2"/>']),
        ["link 'l2'", "joint 'j2'", "no <inertial> mass", "singular"],
    ),
    "zero mass": (
        robot_xml(
            links=[
                BASE,
                L1,
                '<link name="l2"><inertial><mass value="0"/>'
                '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
                "</inertial></link>",
            ]
        ),
        ["link 'l2'", "singular"],
    ),  # fmt: skip
    "negative mass": (
        robot_xml(links=[BASE, L1, f'<link name="l2">{INERTIAL.replace("1", "-1", 1)}</link>']),
        ["link 'l2'", "negative"],
    ),
    "inertia without mass": (
        robot_xml(links=[BASE, L1, '<link name="l2"><inertial/></link>']),
        ["link 'l2'", "no <mass>"],
    ),
    "duplicate link": (
        robot_xml(links=[BASE, L1, L1, f'<link name="l2">{INERTIAL}</link>']),
        ["link 'l1'", "twice"],
    ),
    "duplicate joint": (
        robot_xml(joints=[joint("j1", "base", "l1"), joint("j1", "l1", "l2")]),
        ["joint 'j1'", "twice"],
    ),
    "two parents": (
        robot_xml(
            joints=[joint("j1", "base", "l1"), joint("j2", "l1", "l2"), joint("j3", "base", "l2")]
        ),
        ["link 'l2'", "two parents", "'j2'", "'j3'"],
    ),  # fmt: skip
    "loop": (
        robot_xml(joints=[joint("j1", "l2", "l1"), joint("j2", "l1", "l2")]),
        ["loop"],
    ),
    "bad type": (
        robot_xml(joints=[joint("j1", "base", "l1", jtype="hinge"), joint("j2", "l1", "l2")]),
        ["joint 'j1'", "'hinge'", "revolute"],
    ),
    "no limit": (
        robot_xml(joints=[joint("j1", "base", "l1", extra=""), joint("j2", "l1", "l2")]),
        ["joint 'j1'", "no <limit>"],
    ),
    "no effort": (
        robot_xml(
            joints=[
                joint("j1", "base", "l1", extra='<limit velocity="1"/>'),
                joint("j2", "l1", "l2"),
            ]
        ),
        ["joint 'j1'", "'effort'"],
    ),  # fmt: skip
    "bad number": (
        robot_xml(
            joints=[
                joint("j1", "base", "l1", extra=LIMIT.replace('"-1"', '"-one"')),
                joint("j2", "l1", "l2"),
            ]
        ),
        ["joint 'j1'", "'-one'", "not a number"],
    ),  # fmt: skip
    "zero axis": (
        robot_xml(
            joints=[joint("j1", "base", "l1").replace("0 1 0", "0 0 0"), joint("j2", "l1", "l2")]
        ),
        ["joint 'j1'", "<axis", "no direction"],
    ),  # fmt: skip
    "two roots": (
        robot_xml(links=[BASE, L1, f'<link name="l2">{INERTIAL}</link>', '<link name="extra"/>']),
        ["2 root links", "base", "extra"],
    ),
    "empty geometry": (
        robot_xml(
            links=[BASE, L1, f'<link name="l2">{INERTIAL}<visual><geometry/></visual></link>']
        ),
        ["link 'l2'", "<visual>", "<geometry>"],
    ),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_broken_urdf_names_the_element_at_fault(tmp_path, case):
    text, fragments = BROKEN[case]
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(UrdfError) as info:
        validate_urdf(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    with pytest.raises(UrdfError) as again:  # from_urdf checks first, with the same message
        RobotModel.from_urdf(path)
    assert str(again.value) == message


def test_lines_are_given_for_the_element_at_fault(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(robot_xml(joints=[joint("j1", "base", "l1"), joint("j2", "l9", "l2")]))
    # line 1: <?xml?>, 2: <robot>, 3-5: the links, 6: j1, 7: j2
    with pytest.raises(UrdfError, match=r"joint 'j2' \(line 7\)"):
        validate_urdf(path)


def test_a_locked_massless_joint_is_accepted(tmp_path):
    path = tmp_path / "gripper.urdf"
    path.write_text(robot_xml(links=[BASE, L1, '<link name="l2"/>']))
    validate_urdf(path, locked_joints=["j2"])
    robot = RobotModel.from_urdf(path, locked_joints=["j2"])
    assert robot.joint_names == ("j1",)


def test_valid_files_pass(tmp_path):
    path = tmp_path / "ok.urdf"
    path.write_text(robot_xml())
    urdf = validate_urdf(path)
    assert urdf.actuated_joint_names == ["j1", "j2"]
    # The URDF specification lets lower and upper default to 0 (yourdfpy wants them).
    no_bounds = '<limit effort="1" velocity="1"/>'
    joints = [
        joint("j1", "base", "l1", extra=no_bounds),
        joint("j2", "l1", "l2", jtype="continuous", extra=""),
    ]
    path.write_text(robot_xml(joints=joints))
    assert RobotModel.from_urdf(path).nq == 3  # continuous joint: (cos, sin)


def test_missing_file(tmp_path):
    with pytest.raises(UrdfNotFoundError, match="no such file"):
        validate_urdf(tmp_path / "none.urdf")


def test_pinocchio_parser_output_is_captured(tmp_path, capfd):
    path = tmp_path / "bad.urdf"
    path.write_text(robot_xml(joints=[joint("j1", "base", "l1"), joint("j2", "l9", "l2")]))
    with pytest.raises(UrdfError, match="Pinocchio cannot parse it.*l9"):
        RobotModel.from_urdf(path, validate=False)
    out, err = capfd.readouterr()
    assert err == "" and out == ""


def test_example_robot_data_files_validate():
    for name, locked in (("ur5", ()), ("panda", ("panda_finger_joint1", "panda_finger_joint2"))):
        urdf = validate_urdf(robot_files(name).urdf, locked_joints=locked)
        assert Path(robot_files(name).urdf).is_file() and urdf.robot.name == name
