"""Closed-form leg IK (reference_impl.analytic, one target per call): exact round trips,
every branch, Kajita's formula, clean failures. The batched form: fast/test_analytic_batch.py."""

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from reference_impl import load_robot
from bench.robot_models import closed_form_leg
from closed_form import op3_single, textbook_single
from reference_impl.analytic import LegGeometry, leg_ik
from reference_impl.batch import rotation_angle_batch
from robots import get_robot_spec

SIDES = ("left", "right")
ROBOTS = ("op3", "textbook_biped")


def leg_targets(robot, name, side, n, seed):
    """(Q_leg (n, 6), sole poses (n, 4, 4)) for uniform random in-limit configurations."""
    spec = get_robot_spec(name)
    lower, upper = robot.joint_limits
    Q = np.random.default_rng(seed).uniform(lower, upper, (n, robot.dof))
    T = robot.forward_kinematics_batch(Q)[:, robot.link_index(spec.feet[side])]
    return Q[:, [robot.joint_index(j) for j in spec.leg_joints[side]]], T


def solve_each(geo, T):
    """leg_ik on each target, its results stacked: q (n, 6), success, branch, solutions (n, 8, 6), ..."""
    results = [leg_ik(geo, t) for t in T]
    return SimpleNamespace(
        q=np.array([list(r.q.values()) for r in results]), success=np.array([r.success for r in results]),
        converged=np.array([r.converged for r in results]),
        within_limits=np.array([r.within_limits for r in results]),
        branch=np.array([r.extra["branch"] for r in results]),
        position_error=np.array([r.position_error for r in results]),
        solutions=np.array([r.extra["solutions"] for r in results]),
        solutions_within_limits=np.array([r.extra["solutions_within_limits"] for r in results]))


def sole_errors(robot, name, side, q_leg, T):
    """Position and rotation errors of FK(q_leg) (our own robot copy) against T."""
    spec = get_robot_spec(name)
    Q = np.zeros((len(q_leg), robot.dof))
    Q[:, [robot.joint_index(j) for j in spec.leg_joints[side]]] = q_leg
    T_fk = robot.forward_kinematics_batch(Q)[:, robot.link_index(spec.feet[side])]
    return (np.linalg.norm(T_fk[:, :3, 3] - T[:, :3, 3], axis=-1),
            rotation_angle_batch(T_fk[:, :3, :3], T[:, :3, :3]))


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("side", SIDES)
def test_round_trip_random_configurations(lecture_robots, name, side):
    """For random in-limit targets the closed form succeeds, reaches each sole pose and recovers the angles."""
    q_true, T = leg_targets(lecture_robots[name], name, side, 100, seed=2024)
    out = solve_each(closed_form_leg(name, side), T)
    position, rotation = sole_errors(lecture_robots[name], name, side, out.q, T)
    print(f"\n{name} {side}: round trip max {position.max():.2e} m, {rotation.max():.2e} rad; "
          f"branches used {np.bincount(out.branch, minlength=8).tolist()}")
    assert out.success.all() and out.converged.all() and out.within_limits.all()
    assert position.max() <= 1e-10 and rotation.max() <= 1e-10
    np.testing.assert_allclose(out.position_error, position, atol=1e-15)
    # The configuration that made the target is one of the in-limit solutions. Angles are
    # less exact than poses near a straight knee (acos near 1), hence the looser bound.
    gap = np.abs(out.solutions - q_true[:, None]).max(-1)
    gap = np.where(out.solutions_within_limits, gap, np.inf).min(1)
    assert gap.max() <= 1e-9


def test_op3_branches_in_use():
    """In-limit OP3 targets need the knee's second branch too (the left knee may bend
    backwards to −0.1π): branch 1 where branch 0 leaves the limits."""
    robot = load_robot(get_robot_spec("op3").urdf)
    _, T = leg_targets(robot, "op3", "left", 200, seed=1)
    out = solve_each(closed_form_leg("op3", "left"), T)
    assert set(out.branch.tolist()) == {0, 1}
    assert (out.q[out.branch == 1, 3] < 0).all() and (out.q[out.branch == 0, 3] >= 0).all()


@pytest.mark.parametrize("name", ROBOTS)
def test_every_branch_reaches_the_target(lecture_robots, name):
    """All 8 solutions (in limits or not) are exact wherever they exist."""
    _, T = leg_targets(lecture_robots[name], name, "right", 60, seed=8)
    out = solve_each(closed_form_leg(name, "right"), T)
    found = 0
    for b in range(8):
        exists = np.isfinite(out.solutions[:, b]).all(1)
        found += exists.sum()
        position, rotation = sole_errors(lecture_robots[name], name, "right", out.solutions[exists, b], T[exists])
        assert position.max(initial=0) <= 1e-10 and rotation.max(initial=0) <= 1e-10, b
    assert found >= 4 * len(T)  # most targets have all 8; out-of-reach branches are NaN


def angle_gap(a, b):
    """Largest joint-angle difference modulo 2π over the last axis."""
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi).max(-1)


def kajita_ik_leg(T_foot, hip, A=0.3, B=0.3):
    """Kajita's IK_leg, literally (p₁ = hip point, BODY = identity), vectorised."""
    R7, p7 = T_foot[:, :3, :3], T_foot[:, :3, 3]
    r = np.einsum("nji,nj->ni", R7, hip - p7)
    C = np.linalg.norm(r, axis=1)
    q5 = np.arccos(np.clip((C**2 - A**2 - B**2) / (2 * A * B), -1, 1))
    q6a = np.arcsin(A / C * np.sin(np.pi - q5))
    q7 = np.arctan2(r[:, 1], r[:, 2])
    q7 = np.where(q7 > np.pi / 2, q7 - np.pi, np.where(q7 < -np.pi / 2, q7 + np.pi, q7))
    q6 = -np.arctan2(r[:, 0], np.sign(r[:, 2]) * np.hypot(r[:, 1], r[:, 2])) - q6a

    def rot(axis, angle):
        c, s = np.cos(angle), np.sin(angle)
        R = np.tile(np.eye(3), (len(angle), 1, 1))
        i, j = {"x": (1, 2), "y": (2, 0)}[axis]
        R[:, i, i], R[:, i, j], R[:, j, i], R[:, j, j] = c, -s, s, c
        return R

    R = R7 @ np.swapaxes(rot("x", q7), 1, 2) @ np.swapaxes(rot("y", q5 + q6), 1, 2)
    q2 = np.arctan2(-R[:, 0, 1], R[:, 1, 1])
    q3 = np.arctan2(R[:, 2, 1], -R[:, 0, 1] * np.sin(q2) + R[:, 1, 1] * np.cos(q2))
    q4 = np.arctan2(-R[:, 2, 0], R[:, 2, 2])
    return np.stack([q2, q3, q4, q5, q6, q7], 1)


@pytest.mark.parametrize("side", SIDES)
def test_textbook_equals_kajita_ik_leg(lecture_robots, side):
    """On Kajita's own biped, his IK_leg's answer is one of our 8 solutions, and it is
    the one we return whenever his hip yaw is within ±π/2 (our first yaw branch;
    his q₂ = atan2(−R₁₂, R₂₂) takes the yaw with cos q₃ > 0 instead)."""
    robot = lecture_robots["textbook_biped"]
    _, T = leg_targets(robot, "textbook_biped", side, 150, seed=4)
    hip = np.array([0.0, 0.1 if side == "left" else -0.1, 0.0])
    out = solve_each(closed_form_leg("textbook_biped", side), T)
    kajita = kajita_ik_leg(T, hip)
    position, rotation = sole_errors(robot, "textbook_biped", side, kajita, T)
    # His formula is exact too, up to the digits asin(A sin(π − q₅)/C) loses near a
    # straight knee; ours stays ≤ 1e-12.
    assert position.max() <= 1e-9 and rotation.max() <= 1e-10
    assert out.position_error.max() <= 1e-12
    # Near a straight knee the angles are less exact than the poses (Kajita's asin
    # again). Branches differ by ≫ 1e-5.
    assert np.nanmin(angle_gap(out.solutions, kajita[:, None]), axis=1).max() <= 1e-5
    same_branch = np.abs(kajita[:, 0]) < np.pi / 2
    assert same_branch.mean() > 0.4
    assert angle_gap(out.q, kajita)[same_branch].max() <= 1e-5


def test_unreachable_targets_fail_cleanly():
    """Targets beyond the leg's reach fail with "out of reach" and a finite, straight-knee clipped answer."""
    robot = load_robot(get_robot_spec("op3").urdf)
    robot.forward_kinematics(dict(get_robot_spec("op3").nominal_posture))
    far = robot.transform("l_leg_end")
    far[2, 3] -= 0.1  # 0.1 m below the nominal sole: beyond thigh + shank
    res = op3_single("left", far)
    assert not res.success and not res.converged
    assert "out of reach" in res.message
    assert np.isfinite(list(res.q.values())).all()  # Kajita's clipped answer, straight knee
    assert res.q["l_knee"] == pytest.approx(0.0, abs=1e-12)
    assert 0.08 < res.position_error < 0.1
    biped = load_robot(get_robot_spec("textbook_biped").urdf)
    far = biped.transform("r_foot")
    far[0, 3] += 0.5
    res = textbook_single("right", far)
    assert not res.success and "out of reach" in res.message


def test_knee_limit_violation_fails_with_a_message():
    """A sole 0.17 m above the nominal one needs the knee folded beyond 0.7π."""
    robot = load_robot(get_robot_spec("op3").urdf)
    robot.forward_kinematics(dict(get_robot_spec("op3").nominal_posture))
    high = robot.transform("r_leg_end")
    high[2, 3] += 0.17
    res = op3_single("right", high)
    assert res.converged and not res.within_limits and not res.success
    assert res.position_error <= 1e-10  # reachable, just not within the limits
    assert "r_knee" in res.message and "limits" in res.message
    assert not res.extra["solutions_within_limits"].any()


def test_op3_geometry_is_read_from_the_model():
    """OP3's leg geometry (hip offset, thigh, shank, sole, axis signs, yaw origin) is read from its URDF."""
    left, right = closed_form_leg("op3", "left"), closed_form_leg("op3", "right")
    assert left.hip_offset == pytest.approx(0.0001, abs=1e-15)  # -0.024 + 0.0241
    np.testing.assert_allclose(left.thigh, [0.0, -0.11015], atol=0)
    np.testing.assert_allclose(left.shank, [0.0, -0.11], atol=0)
    assert left.ankle_offset == -0.0241
    np.testing.assert_allclose(left.T_sole[:3, 3], [0.024, 0.0, -0.0305], atol=0)
    np.testing.assert_array_equal(left.signs, [-1, -1, 1, 1, -1, 1])
    np.testing.assert_array_equal(right.signs, [-1, -1, -1, -1, 1, 1])
    np.testing.assert_allclose(left.yaw_origin, [0, 0.035, 0], atol=0)


def test_offset_hip_needs_the_exact_form():
    """With the hip offset d ignored (Kajita's formula) the OP3 sole misses by about d."""
    robot = load_robot(get_robot_spec("op3").urdf)
    _, T = leg_targets(robot, "op3", "left", 50, seed=12)
    ideal = copy.deepcopy(robot)
    ideal.link("l_hip_pitch_link").b = np.array([0.024, 0.019, 0.0])  # d = 0
    geo = LegGeometry.from_robot(ideal, "l_leg_end")
    q = solve_each(geo, T).q
    position, _ = sole_errors(robot, "op3", "left", q, T)
    assert 1e-5 < position.max() < 2e-4


@pytest.mark.parametrize("link, b, match", [
    ("l_hip_pitch_link", [0.0241, 0.019, 0.01], "hip roll and pitch axes must meet"),
    ("l_ank_roll_link", [-0.0241, -0.019, 0.01], "ankle pitch and roll axes must meet"),
    ("l_knee_link", [0.0, 0.01, -0.11015], "y offsets along the pitch axes"),
])
def test_geometry_without_a_closed_form_is_refused(link, b, match):
    """Legs whose hip or ankle axes do not meet, or with y offsets along the pitch axes, are refused."""
    robot = load_robot(get_robot_spec("op3").urdf)
    robot.link(link).b = np.array(b)
    with pytest.raises(ValueError, match=match):
        LegGeometry.from_robot(robot, "l_leg_end")


@pytest.mark.parametrize("target, match", [
    (np.full((4, 4), np.nan), "non-finite"),
    (np.diag([1.0, 1.0, 1.1, 1.0]), "not orthonormal"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "det"),
    (np.eye(3), "4×4"),
])
def test_bad_targets(target, match):
    """Non-finite, non-orthonormal, reflected or non-4×4 targets are refused with a ValueError saying which."""
    with pytest.raises(ValueError, match=match):
        op3_single("left", target)


def test_bad_side():
    """An unknown side is refused, and leg_ik fails quietly on an unreachable identity pose."""
    with pytest.raises(ValueError, match="side must be one of"):
        op3_single("middle", np.eye(4))
    assert leg_ik(closed_form_leg("op3", "left"), np.eye(4)).success is False
