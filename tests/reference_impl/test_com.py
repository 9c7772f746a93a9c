"""The COM and its Jacobian on the floating base: finite differences and Pinocchio."""

import numpy as np
import pytest

from reference_impl.com import center_of_mass, com_jacobian
from reference_impl.floating_base import BASE_DOF, base_columns_from_local, integrate
from wholebody_fixtures import op3_body, pinocchio_free_flyer, random_state


def test_com_equals_the_robots_com_moved_by_the_base():
    spec, body = op3_body()
    robot = body.robot
    q, p, R = random_state(robot, 4)
    robot.forward_kinematics(q)
    fixed = robot.center_of_mass()
    body.forward_kinematics(q, p, R)
    np.testing.assert_allclose(center_of_mass(body), p + R @ fixed, atol=1e-14)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_com_jacobian_matches_central_differences(seed):
    _, body = op3_body()
    q, p, R = random_state(body.robot, seed)
    body.forward_kinematics(q, p, R)
    J = com_jacobian(body)
    h = 1e-6
    for k in range(BASE_DOF + body.robot.dof):
        dx = np.zeros(BASE_DOF + body.robot.dof)
        dx[k] = h
        p1, R1, q1 = integrate(p, R, q, dx)
        body.forward_kinematics(q1, p1, R1)
        plus = center_of_mass(body)
        p2, R2, q2 = integrate(p, R, q, -dx)
        body.forward_kinematics(q2, p2, R2)
        minus = center_of_mass(body)
        np.testing.assert_allclose((plus - minus) / (2 * h), J[:, k], atol=1e-7, err_msg=f"column {k}")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_com_and_com_jacobian_match_pinocchio(seed):
    spec, body = op3_body()
    robot = body.robot
    pin, model, data, to_q, v_idx = pinocchio_free_flyer(spec, robot)
    q, p, R = random_state(robot, seed)
    body.forward_kinematics(q, p, R)
    qp = to_q(q, p, R)
    np.testing.assert_allclose(center_of_mass(body), pin.centerOfMass(model, data, qp), atol=1e-12)
    J_pin = pin.jacobianCenterOfMass(model, data, qp)
    ours = np.hstack([base_columns_from_local(J_pin[:, :6], R), J_pin[:, v_idx]])
    np.testing.assert_allclose(com_jacobian(body), ours, atol=1e-12)
