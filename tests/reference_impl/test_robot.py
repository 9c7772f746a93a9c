"""The lecture's link tree and recursions on small robots computed by hand."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reference_impl import load_robot
from reference_impl.rotation import rodrigues, rotation_log, rpy_to_matrix
from robots import get_robot_spec

# base ─┬─ j1 (revolute z) ─ link1 ─ j2 (prismatic x) ─ link2
#       └─ j3 (fixed, rpy)  ─ link3 ─ j4 (continuous, axis (0, 2, 0)) ─ link4
BRANCHED = """
<robot name="branched">
  <link name="base"><inertial><origin xyz="0 0 0.1"/><mass value="2"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/></inertial></link>
  <link name="link2"><inertial><mass value="0.5"/></inertial></link>
  <link name="link3"/>
  <link name="link4"><inertial><origin xyz="0 0 -0.2"/><mass value="1.5"/></inertial></link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="1 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.5"/>
  </joint>
  <joint name="j3" type="fixed">
    <parent link="base"/><child link="link3"/>
    <origin xyz="0 0.5 0" rpy="0.3 -0.2 0.7"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 2 0"/>
  </joint>
</robot>
"""


@pytest.fixture
def robot(tmp_path):
    path = tmp_path / "branched.urdf"
    path.write_text(BRANCHED)
    return load_robot(path)


def test_connecting_rule(robot):
    """Links get parent, first-child and sibling indices in document order, and each names its joint."""
    index = {name: i for i, name in enumerate(robot.link_names)}
    base, l1, l2, l3, l4 = (robot.link(n) for n in ("base", "link1", "link2", "link3", "link4"))
    assert robot.root_link == "base" and base.parent == -1 and base.sibling == -1
    assert base.child == index["link1"]  # first child in document order
    assert l1.sibling == index["link3"] and l3.sibling == -1
    assert l1.child == index["link2"] and l2.child == -1 and l4.child == -1
    assert l2.parent == index["link1"] and l4.parent == index["link3"]
    assert (l1.joint_name, l3.joint_name, base.joint_name) == ("j1", "j3", None)


def test_movable_joints_and_limits(robot):
    """Only non-fixed joints are movable; continuous ones get infinite limits, and axes are normalised."""
    assert robot.joint_names == ["j1", "j2", "j4"]  # fixed j3 is not movable
    lower, upper = robot.joint_limits
    np.testing.assert_array_equal(lower, [-1, 0, -np.inf])
    np.testing.assert_array_equal(upper, [1, 0.5, np.inf])
    np.testing.assert_allclose(robot.link("link4").a, [0, 1, 0])  # normalised axis


def test_forward_kinematics_by_hand(robot):
    """FK equals hand-computed poses through revolute, prismatic, fixed and continuous joints."""
    q1, q2, q4 = 0.4, 0.3, -0.9
    robot.forward_kinematics([q1, q2, q4])
    Rz = rodrigues(np.array([0.0, 0, 1]), q1)
    np.testing.assert_allclose(robot.transform("link1")[:3, 3], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(robot.transform("link2")[:3, 3], [0, 0, 1] + Rz @ [1 + q2, 0, 0])
    np.testing.assert_allclose(robot.transform("link2")[:3, :3], Rz)
    R3 = rpy_to_matrix([0.3, -0.2, 0.7])
    T4 = robot.transform("link4")
    np.testing.assert_allclose(T4[:3, 3], [0, 0.5, 0] + R3 @ [0, 0, -0.4])
    np.testing.assert_allclose(T4[:3, :3], R3 @ rodrigues(np.array([0.0, 1, 0]), q4))


def test_mass_and_centre_of_mass(robot):
    """Total mass and centre of mass equal the hand-computed mass-weighted sum over the links."""
    assert robot.total_mass() == pytest.approx(5.0)
    robot.forward_kinematics([0.0, 0.0, 0.0])
    expected = (
        2 * np.array([0, 0, 0.1])
        + 1 * np.array([0.5, 0, 1])
        + 0.5 * np.array([1, 0, 1])
        + 1.5 * robot.transform("link4")[:3, :3] @ [0, 0, -0.2]
        + 1.5 * robot.transform("link4")[:3, 3]
    ) / 5.0
    np.testing.assert_allclose(robot.center_of_mass(), expected)


def test_route_and_jacobian(robot):
    """A link's route lists its movable joints, and its Jacobian columns are the hand-computed joint twists."""
    assert robot.route_joints("link2") == ["j1", "j2"]
    assert robot.route_joints("link4") == ["j4"]
    assert robot.route_joints("link3") == [] and robot.route_joints("base") == []
    robot.forward_kinematics([0.4, 0.3, -0.9])
    J = robot.jacobian("link2")
    assert J.shape == (6, 2)
    p2 = robot.transform("link2")[:3, 3]
    np.testing.assert_allclose(J[:, 0], np.r_[np.cross([0, 0, 1], p2 - [0, 0, 1]), [0, 0, 1]])
    Rz = robot.transform("link1")[:3, :3]
    np.testing.assert_allclose(J[:, 1], np.r_[Rz @ [1, 0, 0], [0, 0, 0]])
    assert robot.jacobian("base").shape == (6, 0)


def test_state_is_refreshed_after_setting_angles(robot):
    """Setting some joint angles refreshes the link poses without an explicit FK call."""
    robot.forward_kinematics([0.0, 0.0, 0.0])
    before = robot.transform("link2")
    robot.set_joint_angles({"j2": 0.25})  # partial update, no explicit FK call
    after = robot.transform("link2")
    np.testing.assert_allclose(after[:3, 3] - before[:3, 3], [0.25, 0, 0])
    np.testing.assert_allclose(robot.joint_angles(), [0, 0.25, 0])


def test_render_tree_shows_the_slide_picture(robot):
    """render_tree draws the tree from the root, one line per link, with joint names and types."""
    text = robot.render_tree()
    lines = text.splitlines()
    assert lines[0].startswith("[0] base") and "root" in lines[0]
    assert len(lines) == 5
    assert any("└── [" in line and "link4" in line and "j4 (continuous" in line for line in lines)
    assert "link3" in text and "(fixed)" in text


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"nope": 1.0}, "unknown joint 'nope'"),
        ({"j3": 1.0}, "joint 'j3' is fixed"),
        ({"j1": float("nan")}, "joint 'j1': angle nan is not finite"),
        ({"j1": "x"}, "joint 'j1': angle 'x' is not a number"),
        ([0.0, 1.0], "expected 3 joint angles"),
        ([0.0, np.inf, 0.0], "joint 'j2': angle inf is not finite"),
        (np.zeros((3, 1)), "expected 3 joint angles"),
        (["a", "b", "c"], "joint angles must be numbers"),
    ],
)
def test_bad_joint_angles_name_the_problem(robot, bad, message):
    """Unknown, fixed, non-finite, non-numeric or miscounted joint angles raise ValueError naming it."""
    with pytest.raises(ValueError, match=message):
        robot.set_joint_angles(bad)


@pytest.mark.parametrize("call", ["transform", "jacobian", "route_joints"])
def test_unknown_link_is_named(robot, call):
    """transform, jacobian and route_joints name an unknown link in their ValueError."""
    with pytest.raises(ValueError, match="unknown link 'ghost'"):
        getattr(robot, call)("ghost")


def test_massless_robot_has_no_centre_of_mass(tmp_path):
    """A robot without mass has total mass zero and refuses a centre of mass."""
    path = tmp_path / "light.urdf"
    path.write_text('<robot name="light"><link name="a"/></robot>')
    robot = load_robot(path)
    assert robot.total_mass() == 0.0
    with pytest.raises(ValueError, match="has no mass"):
        robot.center_of_mass()


def test_xacro_macro_gives_the_same_robot_as_its_expansion(tmp_path):
    """A xacro file with a macro loads directly, with the expanded robot's joints, mass, limits and poses."""
    xacro_text = """<robot xmlns:xacro="http://ros.org/wiki/xacro" name="twin">
      <xacro:macro name="leg" params="side y">
        <link name="${side}_thigh"><inertial><mass value="0.5"/></inertial></link>
        <joint name="${side}_hip" type="revolute">
          <parent link="body"/><child link="${side}_thigh"/>
          <origin xyz="0 ${y} 0" rpy="0 0 ${y}"/><axis xyz="0 1 0"/>
          <limit lower="${-pi/2}" upper="${pi/2}"/>
        </joint>
      </xacro:macro>
      <link name="body"/>
      <xacro:leg side="l" y="0.1"/>
      <xacro:leg side="r" y="-0.1"/>
    </robot>"""
    (tmp_path / "twin.urdf.xacro").write_text(xacro_text)
    robot = load_robot(tmp_path / "twin.urdf.xacro")
    assert robot.joint_names == ["l_hip", "r_hip"]
    assert robot.total_mass() == pytest.approx(1.0)
    np.testing.assert_allclose(robot.joint_limits[1], [np.pi / 2] * 2)
    robot.forward_kinematics([0.2, -0.2])
    np.testing.assert_allclose(robot.transform("r_thigh")[:3, 3], [0, -0.1, 0])


# -- properties on the OP3 legs (hypothesis) ----------------------------------------------
OP3 = get_robot_spec("op3")
ROBOT = load_robot(OP3.urdf)
LOWER, UPPER = ROBOT.joint_limits


def _configurations():
    return st.lists(
        st.floats(0.0, 1.0), min_size=ROBOT.dof, max_size=ROBOT.dof
    ).map(lambda u: LOWER + np.asarray(u) * (UPPER - LOWER))


@settings(max_examples=60, deadline=None)
@given(q=_configurations())
def test_every_link_rotation_is_proper(q):
    """At any in-limit configuration every link's rotation is orthonormal with determinant 1."""
    ROBOT.forward_kinematics(q)
    for link in ROBOT.link_names:
        R = ROBOT.transform(link)[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-13)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-13)


def _pose_difference(T_a, T_b):
    """Finite-difference twist [Δp; Δθ] taking T_a to T_b, in world axes."""
    return np.r_[T_b[:3, 3] - T_a[:3, 3], rotation_log(T_b[:3, :3] @ T_a[:3, :3].T)]


@settings(max_examples=40, deadline=None)
@given(q=_configurations(), side=st.sampled_from(["left", "right"]))
def test_jacobian_columns_are_finite_differences_of_fk(q, side):
    """Each sole Jacobian column equals the central finite difference of FK along its joint."""
    frame = OP3.feet[side]
    ROBOT.forward_kinematics(q)
    J = ROBOT.jacobian(frame)
    route = ROBOT.route_joints(frame)
    h = 1e-6
    for column, joint in enumerate(route):
        i = ROBOT.joint_index(joint)
        plus, minus = q.copy(), q.copy()
        plus[i] += h
        minus[i] -= h
        ROBOT.forward_kinematics(plus)
        T_plus = ROBOT.transform(frame)
        ROBOT.forward_kinematics(minus)
        T_minus = ROBOT.transform(frame)
        numeric = _pose_difference(T_minus, T_plus) / (2 * h)
        np.testing.assert_allclose(J[:, column], numeric, atol=1e-8)
