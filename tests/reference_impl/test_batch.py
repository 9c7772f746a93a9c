"""Batched forward kinematics and Jacobians equal the lecture's recursive path."""

import numpy as np
import pytest

from reference_impl import load_robot
from reference_impl.batch import rotation_angle_batch
from reference_impl.rotation import rodrigues, rotation_angle, rpy_to_matrix
from robots import get_robot_spec

# Every joint type, origin rotations on movable joints, a non-unit axis, two branches.
MIXED = """
<robot name="mixed">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="e"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="a"/>
    <origin xyz="0.1 0 0.5" rpy="0.2 -0.1 0.3"/><axis xyz="0 0 1"/><limit lower="-2" upper="2"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="a"/><child link="b"/>
    <origin xyz="0.3 0.1 0" rpy="0 0.4 0"/><axis xyz="1 1 0"/><limit lower="-0.2" upper="0.4"/>
  </joint>
  <joint name="j3" type="fixed">
    <parent link="b"/><child link="c"/><origin xyz="0 0 -0.2" rpy="0.5 0 -0.3"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="c"/><child link="d"/><origin xyz="0.05 0 -0.1" rpy="-0.2 0.1 0"/><axis xyz="0 2 1"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="base"/><child link="e"/>
    <origin xyz="0 -0.3 0" rpy="0 0 1.0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    path = tmp_path_factory.mktemp("mixed") / "mixed.urdf"
    path.write_text(MIXED)
    loaded = {"mixed": load_robot(path)}
    for name in ("op3", "textbook_biped"):
        loaded[name] = load_robot(get_robot_spec(name).urdf)
    return loaded


def random_states(robot, n, seed):
    lower, upper = robot.joint_limits
    lower, upper = np.where(np.isfinite(lower), lower, -np.pi), np.where(np.isfinite(upper), upper, np.pi)
    return np.random.default_rng(seed).uniform(lower, upper, (n, robot.dof))


def recursive(robot, Q, links):
    """Poses of every link and Jacobians of links by the recursive path, one state at a time."""
    T = np.empty((len(Q), len(robot.link_names), 4, 4))
    J = {link: [] for link in links}
    for n, q in enumerate(Q):
        robot.forward_kinematics(q)
        T[n] = [robot.transform(name) for name in robot.link_names]
        for link in links:
            J[link].append(robot.jacobian(link))
    return T, {link: np.array(v) for link, v in J.items()}


@pytest.mark.parametrize("name", ["mixed", "op3", "textbook_biped"])
@pytest.mark.parametrize("n", [1, 1000])
def test_batch_equals_recursive(robots, name, n):
    """Batched FK of every link and batched Jacobians equal the recursive path, for one state or many."""
    robot = robots[name]
    Q = random_states(robot, n, seed=n)
    links = [name for name in robot.link_names[1:] if robot.route_joints(name)]
    T_ref, J_ref = recursive(robot, Q, links)
    T = robot.forward_kinematics_batch(Q)
    assert T.shape == (n, len(robot.link_names), 4, 4)
    np.testing.assert_allclose(T, T_ref, rtol=0, atol=1e-12)
    for link in links:
        J = robot.jacobian_batch(Q, link)
        assert J.shape == (n, 6, len(robot.route_joints(link)))
        np.testing.assert_allclose(J, J_ref[link], rtol=0, atol=1e-12, err_msg=link)


def test_mixed_robot_by_hand(robots):
    """One state of the mixed robot by hand: the fixture really exercises R̄ and prismatic."""
    robot = robots["mixed"]
    q = np.array([0.7, 0.25, -1.1, 0.3])  # j1, j2, j4, j5 (joint_names order)
    assert robot.joint_names == ["j1", "j2", "j4", "j5"]
    T = robot.forward_kinematics_batch(q[None])[0]
    R_a = rpy_to_matrix((0.2, -0.1, 0.3)) @ rodrigues(np.array([0, 0, 1.0]), 0.7)
    p_a = np.array([0.1, 0, 0.5])
    R_b = R_a @ rpy_to_matrix((0, 0.4, 0))
    p_b = p_a + R_a @ np.array([0.3, 0.1, 0]) + R_b @ (np.array([1, 1, 0]) / np.sqrt(2) * 0.25)
    R_c = R_b @ rpy_to_matrix((0.5, 0, -0.3))
    p_c = p_b + R_b @ np.array([0, 0, -0.2])
    R_d = R_c @ rpy_to_matrix((-0.2, 0.1, 0)) @ rodrigues(np.array([0, 2, 1]) / np.sqrt(5), -1.1)
    p_d = p_c + R_c @ np.array([0.05, 0, -0.1])
    k = robot.link_index("d")
    np.testing.assert_allclose(T[k, :3, :3], R_d, atol=1e-15)
    np.testing.assert_allclose(T[k, :3, 3], p_d, atol=1e-15)
    J = robot.jacobian_batch(q[None], "d")[0]  # j1, j2, j4
    np.testing.assert_allclose(J[:3, 1], R_b @ (np.array([1, 1, 0]) / np.sqrt(2)), atol=1e-15)
    np.testing.assert_allclose(J[3:, 1], 0.0, atol=0)


def test_batch_leaves_robot_state_alone(robots):
    """Batched FK and Jacobians leave the robot's joint angles and link poses untouched."""
    robot = robots["op3"]
    robot.forward_kinematics(np.full(robot.dof, 0.1))
    before = robot.transform("l_leg_end")
    robot.forward_kinematics_batch(random_states(robot, 5, seed=3))
    robot.jacobian_batch(random_states(robot, 5, seed=4), "l_leg_end")
    np.testing.assert_array_equal(robot.joint_angles(), np.full(robot.dof, 0.1))
    np.testing.assert_array_equal(robot.transform("l_leg_end"), before)


@pytest.mark.parametrize("Q, match", [
    (np.zeros(12), r"shape \(N, 12\)"),
    (np.zeros((3, 11)), r"shape \(N, 12\)"),
    (np.array([[0.0] * 11 + [np.nan]]), "Q\\[0\\] joint 'r_ank_roll' is not finite"),
    ("angles", "shape"),
])
def test_bad_joint_arrays(robots, Q, match):
    """Misshapen, non-numeric or non-finite joint arrays are refused by batched FK and Jacobian alike."""
    with pytest.raises(ValueError, match=match):
        robots["op3"].forward_kinematics_batch(Q)
    with pytest.raises(ValueError, match=match):
        robots["op3"].jacobian_batch(Q, "l_leg_end")


def test_jacobian_batch_unknown_link(robots):
    """The batched Jacobian names an unknown link in its ValueError."""
    with pytest.raises(ValueError, match="unknown link 'l_toe'"):
        robots["op3"].jacobian_batch(np.zeros((1, 12)), "l_toe")


def test_rotation_angle_batch_matches_scalar():
    """rotation_angle_batch equals the scalar rotation_angle and recovers known angles, near 0 and π too."""
    rng = np.random.default_rng(5)
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 196), [0.0, 1e-9, np.pi - 1e-9, np.pi]])
    R_a = np.array([rodrigues(a, t) for a, t in zip(axes, rng.uniform(-3, 3, 200))])
    R_b = np.array([Ra @ rodrigues(a, t) for Ra, a, t in zip(R_a, axes[::-1], angles)])
    batched = rotation_angle_batch(R_a, R_b)
    np.testing.assert_allclose(batched, [rotation_angle(a, b) for a, b in zip(R_a, R_b)], atol=0)
    np.testing.assert_allclose(batched, angles, atol=1e-7)
