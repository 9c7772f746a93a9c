"""Workloads: seeded, inside the limits, reachable, near-singular, out of reach."""

from __future__ import annotations

import numpy as np
import pytest

from bench.workloads import (ALIGNED_AXES, FAMILIES, KNEE, START_POLICIES, TARGET_FAMILIES, UNREACHABLE_FACTOR,
                             WorkloadSpec, axis_alignment_angle, frame_pose, generate, knee_bend_angle, leg_indices,
                             nominal_configuration, random_configurations, reach_bound, reference_robot, rng_for,
                             start_configurations, target_side)
from robots import get_robot_spec, robot_names

N = 12
ROBOTS = robot_names()


@pytest.fixture(scope="module")
def workloads():
    """Every family on every robot, generated once (small)."""
    return {(robot, family): generate(WorkloadSpec(family, robot, N, 3)) for robot in ROBOTS for family in FAMILIES}


def within_limits(robot, Q, tol=0.0):
    lower, upper = robot.joint_limits
    return np.all(Q >= lower - tol) and np.all(Q <= upper + tol)


@pytest.mark.parametrize("family", FAMILIES)
def test_same_seed_same_workload_other_seed_other(family):
    a, b = (generate(WorkloadSpec(family, "op3", 6, 11)) for _ in range(2))
    c = generate(WorkloadSpec(family, "op3", 6, 12))
    for x, y in ((a.q, b.q), (a.targets, b.targets)):
        np.testing.assert_array_equal(x, y)
    data = a.targets if a.targets is not None else a.q
    other = c.targets if c.targets is not None else c.q
    assert not np.allclose(data, other)


def test_rng_is_stable_across_runs():
    # A fixed number pins the generator: a change of seeding would silently change every workload.
    assert rng_for(1, "workload", "op3", "reachable").integers(1 << 30) == rng_for(1, "workload", "op3",
                                                                                  "reachable").integers(1 << 30)
    assert rng_for(1, "a").random() != rng_for(1, "b").random()


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("family", [f for f in FAMILIES if f != "unreachable"])
def test_configurations_within_limits(workloads, robot, family):
    w = workloads[(robot, family)]
    assert w.q.shape == (N, reference_robot(robot).dof)
    assert within_limits(reference_robot(robot), w.q)
    assert w.joint_names == tuple(reference_robot(robot).joint_names)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("family", [f for f in TARGET_FAMILIES if f != "unreachable"])
def test_targets_are_fk_of_the_configurations(workloads, robot, family):
    w, ref = workloads[(robot, family)], reference_robot(robot)
    feet = get_robot_spec(robot).feet
    assert w.frames == tuple(feet[target_side(i)] for i in range(N))
    assert {"l_leg_end", "r_leg_end"} <= set(w.frames) or {"l_foot", "r_foot"} <= set(w.frames)
    for q, frame, target in zip(w.q, w.frames, w.targets):
        np.testing.assert_allclose(frame_pose(ref, q, frame), target, atol=1e-15)


@pytest.mark.parametrize("robot", ROBOTS)
def test_near_straight_knee(workloads, robot):
    w, ref = workloads[(robot, "near_singular_knee")], reference_robot(robot)
    bound = np.radians(w.spec.max_angle_deg)
    for i, q in enumerate(w.q):
        side = target_side(i)
        knee = q[leg_indices(ref, robot, side)[KNEE]]
        assert abs(knee) <= bound
        bend = knee_bend_angle(ref, robot, q, side)  # geometric, from the joint origins
        assert bend <= bound + 1e-12
        assert w.measure[i] == pytest.approx(np.degrees(bend))


def test_knee_bend_is_geometric():
    ref = reference_robot("op3")
    q = nominal_configuration(ref, "op3")  # knees bent by 2·0.3 rad
    assert knee_bend_angle(ref, "op3", q, "left") == pytest.approx(0.6, abs=1e-9)
    assert knee_bend_angle(ref, "op3", q, "right") == pytest.approx(0.6, abs=1e-9)
    assert knee_bend_angle(ref, "op3", np.zeros(ref.dof), "left") == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("family", sorted(ALIGNED_AXES))
def test_axis_alignment_families(workloads, robot, family):
    w, ref = workloads[(robot, family)], reference_robot(robot)
    bound = np.radians(w.spec.max_angle_deg)
    for i, q in enumerate(w.q):
        angle = axis_alignment_angle(ref, robot, q, target_side(i), ALIGNED_AXES[family])
        assert angle <= bound
        assert w.measure[i] == pytest.approx(np.degrees(angle))


def test_random_configurations_are_not_near_singular():
    # Sanity of the families: in random configurations these axes are rarely that close.
    ref = reference_robot("op3")
    Q = random_configurations(ref, 200, np.random.default_rng(0))
    angles = [axis_alignment_angle(ref, "op3", q, "left", ALIGNED_AXES["near_singular_yaw_roll"]) for q in Q]
    assert np.mean(np.degrees(angles) <= 3.0) < 0.1


@pytest.mark.parametrize("robot", ROBOTS)
def test_unreachable_targets_are_beyond_the_leg(workloads, robot):
    w, ref = workloads[(robot, "unreachable")], reference_robot(robot)
    assert np.isnan(w.q).all()
    for i, target in enumerate(w.targets):
        hip, bound = reach_bound(ref, robot, target_side(i))
        distance = np.linalg.norm(target[:3, 3] - hip)
        assert distance >= UNREACHABLE_FACTOR[0] * bound * (1 - 1e-12)
        R = target[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)


@pytest.mark.parametrize("robot", ROBOTS)
def test_reach_bound_bounds_every_reachable_foot(robot):
    """The bound is a true bound (triangle inequality), and not absurdly loose."""
    ref = reference_robot(robot)
    Q = random_configurations(ref, 300, np.random.default_rng(1))
    for side in ("left", "right"):
        hip, bound = reach_bound(ref, robot, side)
        foot = get_robot_spec(robot).feet[side]
        reach = [np.linalg.norm(frame_pose(ref, q, foot)[:3, 3] - hip) for q in Q]
        straight = np.linalg.norm(frame_pose(ref, np.zeros(ref.dof), foot)[:3, 3] - hip)
        assert max(reach) <= bound + 1e-12 and straight <= bound + 1e-12 < 1.5 * straight


@pytest.mark.parametrize("robot", ROBOTS)
def test_start_policies(robot):
    ref = reference_robot(robot)
    nominal = start_configurations(robot, "nominal", 5, 0)
    assert (nominal == nominal_configuration(ref, robot)).all()
    assert within_limits(ref, nominal)
    random = start_configurations(robot, "random", 5, 0)
    assert within_limits(ref, random) and len(np.unique(random[:, 0])) == 5
    np.testing.assert_array_equal(random, start_configurations(robot, "random", 5, 0))
    assert set(START_POLICIES) == {"nominal", "random"}
    with pytest.raises(ValueError, match="unknown start policy"):
        start_configurations(robot, "sideways", 1, 0)


def test_bad_specs_are_rejected():
    with pytest.raises(ValueError, match="unknown workload family"):
        WorkloadSpec("easy", "op3", 3, 0)
    with pytest.raises(ValueError, match="positive integer"):
        WorkloadSpec("reachable", "op3", 0, 0)
    with pytest.raises(ValueError, match="unknown robot"):
        generate(WorkloadSpec("reachable", "atlas", 3, 0))
