"""Property tests: FK invariants and Jacobian = finite differences of FK."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reference_impl import load_robot
from reference_impl.rotation import rodrigues, rotation_angle, rotation_log
from robots import get_robot_spec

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


@settings(max_examples=200, deadline=None)
@given(
    axis=st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
        lambda a: np.linalg.norm(a) > 1e-3
    ),
    angle=st.one_of(st.floats(-np.pi, np.pi), st.sampled_from([np.pi, -np.pi, 0.0, 1e-9])),
)
def test_log_map_inverts_rodrigues(axis, angle):
    """rotation_log inverts rodrigues within angle π, and rotation_angle gives the absolute angle, at ±π too."""
    a = np.asarray(axis) / np.linalg.norm(axis)
    R = rodrigues(a, angle)
    omega = rotation_log(R)
    assert np.linalg.norm(omega) <= np.pi + 1e-12
    np.testing.assert_allclose(rodrigues_vector(omega), R, atol=1e-9)
    assert rotation_angle(R, np.eye(3)) == pytest.approx(abs(angle), abs=1e-7)


def rodrigues_vector(omega):
    angle = np.linalg.norm(omega)
    return np.eye(3) if angle == 0 else rodrigues(omega / angle, angle)
