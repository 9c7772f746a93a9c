"""The batched closed form (reference_impl.fast.analytic_batch) equals the scalar one
(reference_impl.analytic.leg_ik) target by target, on every branch, and round-trips."""

import numpy as np
import pytest

from bench.robot_models import closed_form_leg
from reference_impl import load_robot
from reference_impl.analytic import N_BRANCHES, leg_ik
from reference_impl.batch import rotation_angle_batch
from reference_impl.fast.analytic_batch import leg_ik_batch_full
from robots import get_robot_spec

SIDES = ("left", "right")
ROBOTS = ("op3", "textbook_biped")
EQUAL = 1e-12  # rad: the two forms compute the same formulas in another order


def leg_targets(name, side, n, seed, lift=0.0):
    """(Q_leg (n, 6), sole poses (n, 4, 4)) of random in-limit configurations; every target
    moved up by lift leg lengths (thigh + shank): −3 puts it out of reach, 0.77 (0.17 m on
    the OP3) mostly where only a knee folded beyond its limit reaches."""
    spec = get_robot_spec(name)
    robot = load_robot(spec.urdf)
    lower, upper = robot.joint_limits
    Q = np.random.default_rng(seed).uniform(lower, upper, (n, robot.dof))
    T = robot.forward_kinematics_batch(Q)[:, robot.link_index(spec.feet[side])]
    geo = closed_form_leg(name, side)
    T[:, 2, 3] += lift * (np.linalg.norm(geo.thigh) + np.linalg.norm(geo.shank))
    return Q[:, [robot.joint_index(j) for j in spec.leg_joints[side]]], T


def angle_gap(a, b):
    """|a − b| modulo 2π (NaN where either is NaN)."""
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("lift", [0.0, -3.0, 0.77])
def test_batch_equals_scalar_on_every_branch(name, side, lift):
    """Same branch, flags, errors and all 8 solutions (to 1e-12 rad, NaN in the same places)
    as leg_ik, for reachable targets, out-of-reach ones and ones reachable mostly only
    outside the knee's limits (see leg_targets)."""
    geo = closed_form_leg(name, side)
    _, T = leg_targets(name, side, 30, seed=5, lift=lift)
    out = leg_ik_batch_full(geo, T)
    for n, target in enumerate(T):
        res = leg_ik(geo, target)
        assert out.branch[n] == res.extra["branch"], n
        assert (out.success[n], out.within_limits[n]) == (res.success, res.within_limits), n
        assert out.reachable[n] == ("out of reach" not in res.message), n
        np.testing.assert_array_equal(out.solutions_within_limits[n], res.extra["solutions_within_limits"])
        np.testing.assert_array_equal(np.isnan(out.solutions[n]), np.isnan(res.extra["solutions"]))
        exists = ~np.isnan(res.extra["solutions"])
        assert angle_gap(out.solutions[n][exists], res.extra["solutions"][exists]).max(initial=0) <= EQUAL, n
        assert angle_gap(out.q[n], np.array(list(res.q.values()))).max() <= EQUAL, n
        assert out.position_error[n] == pytest.approx(res.position_error, abs=1e-12)
    if lift == 0.0:
        assert out.success.all() and out.reachable.all()
        assert np.isfinite(out.solutions).all(-1).sum(1).min() >= 2  # both knee branches at least
    elif lift < 0:
        assert not out.reachable.any() and not out.success.any()
    else:
        assert not out.success.all()


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("side", SIDES)
def test_round_trip_2000_configurations(name, side):
    """For random in-limit targets the batch succeeds, reaches each sole pose and recovers the angles."""
    q_true, T = leg_targets(name, side, 2000, seed=2024)
    geo = closed_form_leg(name, side)
    out = leg_ik_batch_full(geo, T)
    assert out.success.all() and out.reachable.all() and out.within_limits.all()
    assert out.position_error.max() <= 1e-10 and out.rotation_error.max() <= 1e-10
    robot = load_robot(get_robot_spec(name).urdf)  # our own copy for the FK check
    Q = np.zeros((len(T), robot.dof))
    Q[:, [robot.joint_index(j) for j in geo.joints]] = out.q
    T_fk = robot.forward_kinematics_batch(Q)[:, robot.link_index(geo.foot)]
    np.testing.assert_allclose(np.linalg.norm(T_fk[:, :3, 3] - T[:, :3, 3], axis=1), out.position_error, atol=1e-15)
    assert rotation_angle_batch(T_fk[:, :3, :3], T[:, :3, :3]).max() <= 1e-10
    # the configuration that made the target is one of the in-limit solutions (angles are
    # less exact than poses near a straight knee, where acos loses digits)
    gap = np.where(out.solutions_within_limits, np.abs(out.solutions - q_true[:, None]).max(-1), np.inf).min(1)
    assert gap.max() <= 1e-9
    assert out.solutions.shape == (len(T), N_BRANCHES, 6)


def test_verify_false_leaves_the_errors_unset():
    """verify=False skips the FK check: errors NaN, success from reach and limits alone."""
    _, T = leg_targets("op3", "left", 5, seed=3)
    out = leg_ik_batch_full(closed_form_leg("op3", "left"), T, verify=False)
    assert np.isnan(out.position_error).all() and np.isnan(out.rotation_error).all() and out.success.all()


def test_bad_batches_are_named():
    """A batch names its non-finite target or its bad shape."""
    geo = closed_form_leg("op3", "left")
    targets = np.tile(np.eye(4), (3, 1, 1))
    targets[2, 0, 3] = np.inf
    with pytest.raises(ValueError, match=r"targets\[2\] has a non-finite entry"):
        leg_ik_batch_full(geo, targets)
    with pytest.raises(ValueError, match="shape"):
        leg_ik_batch_full(geo, np.eye(4))
