"""Leg geometry (reference_impl.geometry): link length, reach bound, straight knee, collinear axes."""

import numpy as np
import pytest

from reference_impl import geometry
from robots import get_robot_spec

ROBOTS = ("op3", "textbook_biped")


def foot_positions(robot, Q, foot):
    return robot.forward_kinematics_batch(Q)[:, robot.link_index(foot), :3, 3]


def test_typical_link_length_is_the_longest_offset(lecture_robots):
    """The OP3 thigh and Kajita's 0.3 m links; 1 m for a route of zero offsets."""
    assert geometry.typical_link_length(lecture_robots["op3"], "l_leg_end") == pytest.approx(0.11015, abs=1e-15)
    assert geometry.typical_link_length(lecture_robots["textbook_biped"], "l_foot") == pytest.approx(0.3, abs=1e-15)
    root = lecture_robots["op3"].root_link
    assert geometry.typical_link_length(lecture_robots["op3"], root) == 1.0


@pytest.mark.parametrize("name", ROBOTS)
def test_reach_bound_bounds_every_reachable_foot(lecture_robots, name):
    """The bound is a true bound (triangle inequality), and not absurdly loose; the robot's state is untouched."""
    robot, spec = lecture_robots[name], get_robot_spec(name)
    lower, upper = geometry.finite_limits(robot)
    Q = np.random.default_rng(1).uniform(lower, upper, (300, robot.dof))
    before = robot.joint_angles()
    for side in ("left", "right"):
        foot = spec.feet[side]
        hip, bound = geometry.reach_bound(robot, spec.leg_joints[side][0], foot)
        reach = np.linalg.norm(foot_positions(robot, Q, foot) - hip, axis=1)
        straight = np.linalg.norm(foot_positions(robot, np.zeros((1, robot.dof)), foot)[0] - hip)
        assert reach.max() <= bound + 1e-12 and straight <= bound + 1e-12 < 1.5 * straight
    np.testing.assert_array_equal(robot.joint_angles(), before)


@pytest.mark.parametrize("name", ROBOTS)
def test_straight_knee_is_where_the_leg_is_longest(lecture_robots, name):
    """Both registered legs are straight at knee = 0; a knee whose limits exclude it has none."""
    robot, spec = lecture_robots[name], get_robot_spec(name)
    joints, knee, foot = spec.leg_joints["left"], spec.knee_joints["left"], spec.feet["left"]
    assert geometry.straight_knee_angle(robot, joints, knee, foot) == pytest.approx(0.0, abs=1e-6)
    link = robot.link(robot.joint_link(knee))
    saved = link.q_min, link.q_max
    link.q_min, link.q_max = 0.5, 1.5
    try:
        assert geometry.straight_knee_angle(robot, joints, knee, foot) is None
    finally:
        link.q_min, link.q_max = saved


def test_line_residual_derivative_matches_finite_differences(lecture_robots):
    """∂r/∂q of line_residual against central differences over the joints between the two axes."""
    robot, spec = lecture_robots["op3"], get_robot_spec("op3")
    joints, roles = spec.leg_joints["left"], (1, 5)  # hip roll, ankle roll
    q = np.random.default_rng(3).uniform(-0.5, 0.5, robot.dof)
    r, dr = geometry.line_residual(robot, joints, q[None], roles)
    assert r.shape == (1, 6) and dr.shape == (1, 6, 3)
    h = 1e-6
    for n, k in enumerate(range(roles[0] + 1, roles[1])):
        step = np.zeros(robot.dof)
        step[robot.joint_index(joints[k])] = h
        plus, _ = geometry.line_residual(robot, joints, (q + step)[None], roles)
        minus, _ = geometry.line_residual(robot, joints, (q - step)[None], roles)
        np.testing.assert_allclose(dr[0, :, n], (plus - minus)[0] / (2 * h), atol=1e-8)


def test_collinear_axes_respects_the_limits_and_reports_failures(lecture_robots):
    """collinear_axes keeps every iterate in limits, reports which starts converged, moves only its joints."""
    robot, spec = lecture_robots["op3"], get_robot_spec("op3")
    joints, roles = spec.leg_joints["left"], (1, 5)  # hip roll, ankle roll
    lower, upper = geometry.finite_limits(robot)
    starts = np.random.default_rng(2).uniform(lower, upper, (200, robot.dof))
    Q, ok = geometry.collinear_axes(robot, joints, starts, roles)
    assert np.all((Q >= lower) & (Q <= upper))  # every iterate, converged or not
    assert 0 < ok.sum() < len(ok)  # some starts fail inside the limits: hence the retries
    residual = np.linalg.norm(geometry.line_residual(robot, joints, Q, roles)[0], axis=1)
    assert residual[ok].max() <= 1e-12 < residual[~ok].min()
    untouched = [robot.joint_index(j) for j in joints[:2] + joints[5:]] + [
        robot.joint_index(j) for j in spec.leg_joints["right"]]
    np.testing.assert_array_equal(Q[:, untouched], starts[:, untouched])


def test_min_norm_steps_is_lstsq(lecture_robots):
    """The stacked SVD solve equals numpy.linalg.lstsq row by row, rank-deficient stacks included."""
    rng = np.random.default_rng(4)
    A = rng.normal(size=(5, 6, 3))
    A[2, :, 2] = A[2, :, 1]  # rank 2
    b = rng.normal(size=(5, 6))
    x = geometry.min_norm_steps(A, b)
    for m in range(5):
        np.testing.assert_allclose(x[m], np.linalg.lstsq(A[m], b[m], rcond=None)[0], atol=1e-12)
