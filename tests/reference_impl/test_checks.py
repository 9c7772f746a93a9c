"""Input checks (reference_impl.checks): each names the input, the bad entry and the problem."""

import numpy as np
import pytest

from reference_impl import checks
from reference_impl.ik_limits import InteriorLimits


def test_good_poses_pass_unchanged():
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 0.3]
    np.testing.assert_array_equal(checks.as_pose(T), T)
    assert checks.as_poses(np.stack([T, np.eye(4)])).shape == (2, 4, 4)
    assert checks.as_poses(np.zeros((0, 4, 4))).shape == (0, 4, 4)


@pytest.mark.parametrize("change, match", [
    (lambda T: T.__setitem__((1, 2), np.nan), r"targets\[1\] has a non-finite entry"),
    (lambda T: T.__setitem__((1, 3, 0), 0.5), r"targets\[1\] bottom row"),
    (lambda T: T.__setitem__((1, 0, 0), 1.01), r"targets\[1\] rotation is not orthonormal"),
    (lambda T: T.__setitem__((1, 2, 2), -1.0), r"targets\[1\] rotation has det"),
])
def test_bad_pose_in_a_batch_is_named_by_index(change, match):
    T = np.tile(np.eye(4), (3, 1, 1))
    change(T)
    with pytest.raises(ValueError, match=match):
        checks.as_poses(T)


@pytest.mark.parametrize("target, match", [
    (np.eye(3), "4×4"), ("pose", "4×4"), (np.diag([1.0, 1.0, -1.0, 1.0]), r"^target rotation has det"),
])
def test_bad_single_pose(target, match):
    with pytest.raises(ValueError, match=match):
        checks.as_pose(target)


def test_start_vector_forms(op3_robot):
    """None, a dict, a full vector and a route vector give the same full start vector."""
    route = op3_robot.route_joints("l_leg_end")
    q_route = np.linspace(0.1, 0.6, len(route))
    full = op3_robot.joint_vector(dict(zip(route, q_route)))
    np.testing.assert_array_equal(checks.start_vector(op3_robot, "l_leg_end", q_route), full)
    np.testing.assert_array_equal(checks.start_vector(op3_robot, "l_leg_end", dict(zip(route, q_route))), full)
    np.testing.assert_array_equal(checks.start_vector(op3_robot, "l_leg_end", full), full)
    np.testing.assert_array_equal(checks.start_vector(op3_robot, "l_leg_end", None), op3_robot.joint_angles())
    with pytest.raises(ValueError, match=rf"q0 has shape \(4,\); expected {op3_robot.dof} angles .* or 6"):
        checks.start_vector(op3_robot, "l_leg_end", np.zeros(4))
    with pytest.raises(ValueError, match="q0 has not numeric"):
        checks.start_vector(op3_robot, "l_leg_end", ["a"] * 6)


def test_joint_batch(op3_robot):
    assert checks.as_joint_batch(op3_robot, np.zeros((2, op3_robot.dof))).shape == (2, op3_robot.dof)
    Q = np.zeros((2, op3_robot.dof))
    Q[1, 3] = np.inf
    with pytest.raises(ValueError, match=rf"Q\[1\] joint '{op3_robot.joint_names[3]}' is not finite"):
        checks.as_joint_batch(op3_robot, Q)
    with pytest.raises(ValueError, match=rf"shape \(N, {op3_robot.dof}\)"):
        checks.as_joint_batch(op3_robot, np.zeros(op3_robot.dof))


def test_loop_settings_weights_and_limits_policy():
    assert checks.loop_settings(5, 1e-9) == (5, 1e-9)
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="max_iter"):
            checks.loop_settings(bad, 1e-9)
    with pytest.raises(ValueError, match="tol must be positive"):
        checks.loop_settings(5, 0.0)
    np.testing.assert_array_equal(checks.weight_matrix(np.ones(6)), np.eye(6))
    with pytest.raises(ValueError, match="W_E must be a finite 6×6"):
        checks.weight_matrix(np.ones(5))
    assert checks.limits_policy(None, "lm") is None
    policy = InteriorLimits()
    assert checks.limits_policy(policy, policy.method) is policy
    with pytest.raises(ValueError, match="limits must be None"):
        checks.limits_policy("interior", "lm")
    with pytest.raises(ValueError, match="is a limits policy of method"):
        checks.limits_policy(policy, "newton")
