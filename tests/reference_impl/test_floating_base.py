"""The floating base: FK from the body link's pose, Jacobians with the base's columns."""

import numpy as np
import pytest

from reference_impl.floating_base import BASE_DOF, base_columns_from_local, integrate, pose_matrix
from reference_impl.rotation import rpy_to_matrix
from wholebody_fixtures import op3_body, pinocchio_free_flyer, random_state


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_floating_fk_is_fixed_fk_composed_with_the_base_pose(seed):
    spec, body = op3_body()
    robot = body.robot
    q, p, R = random_state(robot, seed)
    robot.forward_kinematics(q)
    fixed = {name: robot.transform(name) for name in robot.link_names}
    body.forward_kinematics(q, p, R)
    T_B = pose_matrix(p, R)
    for name in robot.link_names:
        np.testing.assert_allclose(body.transform(name), T_B @ fixed[name], atol=1e-14, err_msg=name)


def test_jacobian_base_columns_match_finite_differences():
    spec, body = op3_body()
    q, p, R = random_state(body.robot, 3)
    link = spec.feet["left"]
    body.forward_kinematics(q, p, R)
    J, T0 = body.jacobian(link), body.transform(link)
    h = 1e-7
    for k in range(BASE_DOF + body.robot.dof):
        dx = np.zeros(BASE_DOF + body.robot.dof)
        dx[k] = h
        body.forward_kinematics(*_moved(q, p, R, dx))
        T = body.transform(link)
        v = (T[:3, 3] - T0[:3, 3]) / h
        W = (T[:3, :3] @ T0[:3, :3].T - np.eye(3)) / h
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(np.concatenate([v, w]), J[:, k], atol=1e-6, err_msg=f"column {k}")


def _moved(q, p, R, dx):
    p2, R2, q2 = integrate(p, R, q, dx)
    return q2, p2, R2


@pytest.mark.parametrize("seed", [0, 1])
def test_fk_and_frame_jacobian_match_pinocchio_free_flyer(seed):
    spec, body = op3_body()
    robot = body.robot
    pin, model, data, to_q, v_idx = pinocchio_free_flyer(spec, robot)
    q, p, R = random_state(robot, seed)
    body.forward_kinematics(q, p, R)
    qp = to_q(q, p, R)
    pin.framesForwardKinematics(model, data, qp)
    for link in spec.feet.values():
        fid = model.getFrameId(link)
        np.testing.assert_allclose(body.transform(link), data.oMf[fid].homogeneous, atol=1e-12)
        J_pin = pin.computeFrameJacobian(model, data, qp, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        ours = np.hstack([base_columns_from_local(J_pin[:, :6], R), J_pin[:, v_idx]])
        np.testing.assert_allclose(body.jacobian(link), ours, atol=1e-12)


def test_a_bad_base_pose_is_named():
    _, body = op3_body()
    with pytest.raises(ValueError, match="base pose"):
        body.forward_kinematics(None, np.zeros(2), np.eye(3))
    with pytest.raises(ValueError, match="base pose"):
        body.set_base(np.array([0.0, np.nan, 0.0]), rpy_to_matrix([0, 0, 0]))


@pytest.mark.parametrize("fk", ["numpy", pytest.param("numba", marks=pytest.mark.end_to_end)])
def test_fast_floating_base_equals_the_recursion(fk):
    from reference_impl import load_robot
    from reference_impl.fast import FastPathUnavailable, compile_layout
    from reference_impl.fast.floating_base import FastFloatingBase

    spec, body = op3_body()
    try:
        fast = FastFloatingBase(compile_layout(load_robot(spec.urdf)), fk=fk)
    except FastPathUnavailable as exc:
        pytest.skip(str(exc))  # numba not installed
    for seed in (0, 1):
        q, p, R = random_state(body.robot, seed)
        body.forward_kinematics(q, p, R)
        fast.forward_kinematics(q, p, R)
        for link in spec.feet.values():
            np.testing.assert_allclose(fast.transform(link), body.transform(link), atol=1e-14)
            np.testing.assert_allclose(fast.jacobian(link), body.jacobian(link), atol=1e-14)
        np.testing.assert_allclose(fast.center_of_mass(), body.center_of_mass(), atol=1e-14)
        np.testing.assert_allclose(fast.com_jacobian(), body.com_jacobian(), atol=1e-14)
