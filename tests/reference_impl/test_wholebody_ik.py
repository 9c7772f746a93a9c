"""The whole-body LM: reachable stance targets reached, soles kept where they stand."""

import numpy as np
import pytest

from reference_impl.com import center_of_mass
from reference_impl.ik_limits import InteriorLimits
from reference_impl.rotation import rotation_angle, rpy_to_matrix
from reference_impl.wholebody_ik import WholeBodyTarget, solve_wholebody
from wholebody_fixtures import op3_body


def standing(spec, body):
    """Nominal posture, base above the ground so that the lower sole is at z = 0."""
    q0 = body.robot.joint_vector(dict(spec.nominal_posture))
    body.forward_kinematics(q0, np.zeros(3), np.eye(3))
    height = -min(body.transform(f)[2, 3] for f in spec.feet.values())
    body.forward_kinematics(q0, np.array([0.0, 0.0, height]), np.eye(3))
    return q0, body.p.copy()


def legs(spec):
    return spec.leg_joints["left"] + spec.leg_joints["right"]


@pytest.mark.parametrize("limits", [None, InteriorLimits()], ids=["lm", "lm_interior"])
def test_com_shift_keeps_the_soles_fixed(limits):
    spec, body = op3_body()
    standing(spec, body)
    soles = {f: body.transform(f) for f in spec.feet.values()}
    target = WholeBodyTarget(soles=soles, com=center_of_mass(body) + [0.01, 0.015, -0.01],
                             body_rotation=rpy_to_matrix([0.03, -0.04, 0.05]))
    result = solve_wholebody(body, target, legs(spec), position_tol=1e-9, rotation_tol=1e-9, limits=limits)
    assert result.success, result.message
    for link, T in soles.items():
        np.testing.assert_allclose(body.transform(link), T, atol=1e-8)
    np.testing.assert_allclose(center_of_mass(body), target.com, atol=1e-9)
    assert rotation_angle(body.R, target.body_rotation) < 1e-9


def test_reaches_a_target_made_from_a_random_stance():
    """Target = FK of another configuration (reachable by construction); start at nominal."""
    spec, body = op3_body()
    q0, p0 = standing(spec, body)
    rng = np.random.default_rng(11)
    q = q0.copy()
    joints = [body.robot.joint_index(j) for j in legs(spec)]
    q[joints] += rng.uniform(-0.15, 0.15, len(joints))
    R = rpy_to_matrix(rng.uniform(-0.1, 0.1, 3))
    body.forward_kinematics(q, p0 + rng.uniform(-0.02, 0.02, 3), R)
    target = WholeBodyTarget(soles={f: body.transform(f) for f in spec.feet.values()},
                             com=center_of_mass(body), body_rotation=R)
    body.forward_kinematics(q0, p0, np.eye(3))
    result = solve_wholebody(body, target, legs(spec), position_tol=1e-9, rotation_tol=1e-9)
    assert result.converged, result.message
    assert all(max(v if isinstance(v, tuple) else (v,)) < 1e-9 for v in result.residuals.values())


def test_unmoved_joints_stay_and_unreachable_target_fails():
    spec, body = op3_body()
    q0, _ = standing(spec, body)
    soles = {f: body.transform(f) for f in spec.feet.values()}
    far = center_of_mass(body) + [0.0, 0.0, 1.0]  # the COM one metre up: legs cannot stretch that far
    result = solve_wholebody(body, WholeBodyTarget(soles=soles, com=far), spec.leg_joints["left"], max_iter=30)
    assert not result.converged and "not converged" in result.message
    moved = np.flatnonzero(result.q != q0)
    allowed = {body.robot.joint_index(j) for j in spec.leg_joints["left"]}
    assert set(moved) <= allowed


def test_bad_targets_are_named():
    spec, body = op3_body()
    with pytest.raises(ValueError, match="com_axes"):
        WholeBodyTarget(soles={}, com=np.zeros(3), com_axes="z")
    with pytest.raises(ValueError, match="COM target"):
        WholeBodyTarget(soles={}, com=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="unknown link"):
        solve_wholebody(body, WholeBodyTarget(soles={"nope": np.eye(4)}, com=np.zeros(3)), legs(spec))
