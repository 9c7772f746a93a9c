"""Numerical IK (Newton, LM, DLS): reach rates on 1 000 OP3 targets, agreement with the
closed form and with Pinocchio, PlaCo and pytorch-kinematics, and bad input."""

import numpy as np
import pytest

from reference_impl import IKResult, load_robot, solve_ik
from closed_form import op3_batch
from reference_impl.ik import KAJITA_LINK, LM_KAPPA, dls_damping, lm_weights
from robots import get_robot_spec

OP3 = get_robot_spec("op3")
SEED = 20240607
N_CONFIGS = 500  # × 2 legs = 1 000 sole targets
NEWTON_STEP = 0.5  # η; see test_newton_and_lm_reach_99_percent


@pytest.fixture(scope="module")
def targets(op3_robot):
    """1 000 (side, sole pose) pairs: FK of seeded uniform random in-limit configurations."""
    lower, upper = op3_robot.joint_limits
    Q = np.random.default_rng(SEED).uniform(lower, upper, (N_CONFIGS, op3_robot.dof))
    T = op3_robot.forward_kinematics_batch(Q)
    return [(side, T[n, op3_robot.link_index(OP3.feet[side])]) for side in ("left", "right")
            for n in range(N_CONFIGS)]


@pytest.fixture(scope="module")
def nominal(op3_robot):
    return op3_robot.joint_vector(dict(OP3.nominal_posture))


@pytest.fixture(scope="module")
def solved(op3_robot, targets, nominal):
    """Newton (η = 0.5) and LM (default W_E, w̄) from the nominal posture on every target."""
    runs = {"newton": {"step": NEWTON_STEP}, "lm": {}}
    return {method: [solve_ik(op3_robot, OP3.feet[side], T, method=method, q0=nominal, **options)
                     for side, T in targets]
            for method, options in runs.items()}


def test_newton_and_lm_reach_99_percent(solved, targets):
    """Newton (η = 0.5) and LM reach ≥ 99 % of the targets (‖err‖ < 1e-10 in 100 iterations).

    "Reached" is converged. Success also needs the joint limits, and a solver started
    at the nominal pose may converge to another of the leg's 8 IK branches, outside the
    limits, though an in-limit one exists (the target was made by one): Newton's long
    first steps scatter it over all 8, hence the lower bound on its success (≥ 60 %)
    than on LM's (≥ 90 %). The lecture's η = 1 is not tested here: its full steps from
    far away overshoot into wild angles (examples/03_newton_vs_lm.py shows undamped steps). The
    rates and iteration counts are printed (pytest -s).
    """
    stats = {}
    for method, results in solved.items():
        iterations = [r.iterations for r in results if r.converged]
        stats[method] = (np.mean([r.converged for r in results]),
                         np.mean([r.success for r in results]))
        print(f"\n{method}: reached {stats[method][0]:.1%}, success (within limits) "
              f"{stats[method][1]:.1%}, iterations median {np.median(iterations):.0f} "
              f"max {max(iterations)}")
        for r in results:
            assert isinstance(r, IKResult) and r.method == method
            assert r.success == (r.converged and r.within_limits)
            if r.converged:  # errors recomputed by FK from res.q
                assert r.position_error < 1e-10 and r.rotation_error < 1e-10
    assert stats["newton"][0] >= 0.99 and stats["lm"][0] >= 0.99
    assert stats["newton"][1] >= 0.6 and stats["lm"][1] >= 0.9


def test_numerical_answers_are_closed_form_branches(solved, targets):
    """Where both succeed: the same sole pose (both ≤ 1e-10 from the target), and the
    numerical q is one of the closed form's in-limit solutions, to 1e-5 rad: at
    ‖err‖ < 1e-10 the angles are known to ‖err‖/σ_min, which near a straight knee is far
    above rounding (and the two knee branches there lie close together). It is the
    closed form's preferred branch in most cases, not all: where two branches are
    within the limits, the iteration's start decides."""
    by_side = {side: [n for n, (s, _) in enumerate(targets) if s == side] for side in ("left", "right")}
    for method, results in solved.items():
        same_branch = both = 0
        for side, index in by_side.items():
            closed = op3_batch(side, np.array([targets[n][1] for n in index]))
            assert closed.success.all() and closed.position_error.max() <= 1e-10
            for k, n in enumerate(index):
                if not results[n].success:
                    continue
                both += 1
                q = np.array(list(results[n].q.values()))
                gap = np.abs(closed.solutions[k] - q).max(1)
                gap = np.where(closed.solutions_within_limits[k], gap, np.inf)
                assert gap.min() <= 1e-5, (method, n, gap)
                same_branch += int(np.argmin(gap) == closed.branch[k])
        print(f"\n{method}: {both} both succeed; same branch as the closed form's choice "
              f"{same_branch / both:.1%}")
        assert same_branch / both >= 0.9


# -- the solver's behaviour on single cases -----------------------------------------------------
def sole_target(robot, side, q):
    """Sole pose of side at joint vector q (the robot state is left alone)."""
    return robot.forward_kinematics_batch(np.asarray(q)[None])[0, robot.link_index(OP3.feet[side])]


@pytest.mark.parametrize("method, max_iterations", [("newton", 6), ("lm", 10), ("dls", 10)])
def test_local_convergence(op3_robot, nominal, method, max_iterations):
    """From 0.05 rad away each method converges fast (Newton: quadratically)."""
    q_goal = nominal + np.random.default_rng(3).uniform(-0.05, 0.05, op3_robot.dof)
    res = solve_ik(op3_robot, "r_leg_end", sole_target(op3_robot, "right", q_goal), method=method, q0=nominal)
    assert res.success and res.iterations <= max_iterations, res
    columns = [op3_robot.joint_index(j) for j in res.q]
    np.testing.assert_allclose(list(res.q.values()), q_goal[columns], atol=1e-9)


def test_robot_is_left_at_the_solution(op3_robot, nominal):
    """The solver leaves the robot at the returned q with FK current; the other leg untouched."""
    q_goal = nominal + 0.1
    target = sole_target(op3_robot, "left", q_goal)
    res = solve_ik(op3_robot, "l_leg_end", target, q0=nominal)
    assert res.success
    np.testing.assert_array_equal([op3_robot.joint_angles()[op3_robot.joint_index(j)] for j in res.q],
                                  list(res.q.values()))
    np.testing.assert_allclose(op3_robot.transform("l_leg_end"), target, atol=1e-10)
    np.testing.assert_array_equal(op3_robot.joint_angles()[6:], nominal[6:])  # right leg untouched


def test_q0_forms_agree(op3_robot, nominal):
    """q0 as a full array, a dict, a route-order array or None (current state) gives the same answer."""
    target = sole_target(op3_robot, "left", nominal + 0.1)
    route = op3_robot.route_joints("l_leg_end")
    forms = [nominal, {j: nominal[op3_robot.joint_index(j)] for j in route},
             nominal[[op3_robot.joint_index(j) for j in route]]]
    answers = [solve_ik(op3_robot, "l_leg_end", target, q0=q0).q for q0 in forms]
    op3_robot.set_joint_angles(nominal)
    answers.append(solve_ik(op3_robot, "l_leg_end", target).q)  # q0=None: the current state
    for q in answers[1:]:
        assert q == answers[0]


def test_full_turns_are_wrapped(op3_robot, nominal):
    """q0 two turns away from a solution: converged at once, angle reported in range."""
    q_goal = nominal.copy()
    target = sole_target(op3_robot, "left", q_goal)
    q0 = q_goal.copy()
    q0[op3_robot.joint_index("l_hip_yaw")] += 4 * np.pi
    res = solve_ik(op3_robot, "l_leg_end", target, q0=q0)
    assert res.iterations == 0 and res.success
    assert res.q["l_hip_yaw"] == pytest.approx(q_goal[op3_robot.joint_index("l_hip_yaw")], abs=1e-12)


def test_out_of_limits_solution_is_no_success(op3_robot):
    """The lecture's limit check: a pose reached only with the knee beyond 0.7π."""
    q = np.zeros(op3_robot.dof)
    q[op3_robot.joint_index("l_knee")] = 2.5  # limit 2.199
    res = solve_ik(op3_robot, "l_leg_end", sole_target(op3_robot, "left", q), q0=q)
    assert res.converged and not res.within_limits and not res.success
    assert "l_knee" in res.message


def test_lm_weights_from_geometry():
    """Kajita's constants on Kajita's robot; scaled by the link length on the OP3."""
    biped = load_robot(get_robot_spec("textbook_biped").urdf)
    W_E, w_bar = lm_weights(biped, "l_foot")
    np.testing.assert_allclose(np.diag(W_E), [1 / 0.3] * 3 + [1 / (2 * np.pi)] * 3)
    assert w_bar == pytest.approx(LM_KAPPA / 0.3 * 0.3**2)
    op3_robot = load_robot(OP3.urdf)
    W_E, w_bar = lm_weights(op3_robot, "l_leg_end")
    s = 0.11015 / KAJITA_LINK  # the thigh
    np.testing.assert_allclose(np.diag(W_E), [1 / 0.3] * 3 + [s**2 / (2 * np.pi)] * 3)
    assert w_bar == pytest.approx(LM_KAPPA / 0.3 * 0.11015**2)
    assert dls_damping(op3_robot, "l_leg_end") == pytest.approx(1e-3 * 0.11015)


def test_options_override_defaults(op3_robot, nominal):
    """W_E, w_bar and damping options replace the defaults (and change the iterations)."""
    target = sole_target(op3_robot, "left", nominal + 0.2)
    kajita = solve_ik(op3_robot, "l_leg_end", target, method="lm", q0=nominal,
                      W_E=[1 / 0.3] * 3 + [1 / (2 * np.pi)] * 3, w_bar=0.002)
    default = solve_ik(op3_robot, "l_leg_end", target, method="lm", q0=nominal)
    assert default.success and kajita.iterations > default.iterations
    slow = solve_ik(op3_robot, "l_leg_end", target, method="dls", q0=nominal, damping=0.5)
    assert not slow.converged and "not converged" in slow.message


# -- bad input and numerical failures ------------------------------------------------------------
@pytest.mark.parametrize("target, match", [
    (np.full((4, 4), np.nan), "target has a non-finite entry"),
    (np.where(np.eye(4) > 0, 1.0, 0.0) + np.diag([0.1, 0, 0, 0]), "not orthonormal"),
    (np.diag([-1.0, 1.0, 1.0, 1.0]), "det"),
    (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]), "bottom row"),
    (np.eye(3), "4×4"),
    ("pose", "4×4"),
])
def test_bad_target(op3_robot, target, match):
    """A non-finite, non-orthonormal, reflecting, badly shaped target is a ValueError naming the problem."""
    with pytest.raises(ValueError, match=match):
        solve_ik(op3_robot, "l_leg_end", target)


def test_bad_link_method_options_and_q0(op3_robot):
    """An unknown link, method or option, a bad q0, W_E or max_iter is a ValueError naming it."""
    T = np.eye(4)
    with pytest.raises(ValueError, match="unknown link 'l_toe'"):
        solve_ik(op3_robot, "l_toe", T)
    with pytest.raises(ValueError, match="no movable joint"):
        solve_ik(op3_robot, "body_link", T)
    with pytest.raises(ValueError, match="unknown IK method 'gauss'"):
        solve_ik(op3_robot, "l_leg_end", T, method="gauss")
    with pytest.raises(ValueError, match="unknown option.*damping.*accepted: W_E, w_bar"):
        solve_ik(op3_robot, "l_leg_end", T, method="lm", damping=0.1)
    with pytest.raises(ValueError, match="expected 12 angles .* or 6 .*route_joints"):
        solve_ik(op3_robot, "l_leg_end", T, q0=np.zeros(5))
    with pytest.raises(ValueError, match="expected 12"):
        solve_ik(op3_robot, "l_leg_end", T, q0=np.zeros((2, 6)))
    with pytest.raises(ValueError, match="not finite"):
        solve_ik(op3_robot, "l_leg_end", T, q0=[0.0] * 5 + [np.nan])
    with pytest.raises(ValueError, match="unknown joint 'l_ankle'"):
        solve_ik(op3_robot, "l_leg_end", T, q0={"l_ankle": 0.0})
    with pytest.raises(ValueError, match="W_E must be"):
        solve_ik(op3_robot, "l_leg_end", T, method="lm", W_E=np.eye(3))
    with pytest.raises(ValueError, match="max_iter"):
        solve_ik(op3_robot, "l_leg_end", T, max_iter=-1)


def test_singular_jjt_is_a_failure_not_an_exception(op3_robot):
    """The hip-yaw link's origin is on its own axis: J = [0; a], JJᵀ exactly singular."""
    op3_robot.set_joint_angles(np.zeros(op3_robot.dof))
    target = np.eye(4)
    target[:3, 3] = [0.0, 0.035, 0.0]
    target[:3, :3] = [[0.6, -0.8, 0], [0.8, 0.6, 0], [0, 0, 1]]  # yaw 0.927 rad
    res = solve_ik(op3_robot, "l_hip_yaw_link", target)
    assert not res.success and not res.converged and "singular" in res.message
    assert np.isfinite(op3_robot.joint_angles()).all()
    # LM and DLS are damped: they solve the same problem.
    for method in ("lm", "dls"):
        res = solve_ik(op3_robot, "l_hip_yaw_link", target, method=method, q0=np.zeros(op3_robot.dof))
        assert res.success and res.q["l_hip_yaw"] == pytest.approx(-np.arctan2(0.8, 0.6))


def test_non_finite_step_is_a_failure_not_an_exception(op3_robot, nominal):
    """A non-finite step ends the solve as a failure at the last finite iterate."""
    target = sole_target(op3_robot, "left", nominal + 0.2)
    res = solve_ik(op3_robot, "l_leg_end", target, method="newton", q0=nominal, step=np.inf)
    assert not res.success and not res.converged and "non-finite" in res.message
    np.testing.assert_array_equal(op3_robot.joint_angles(), nominal)  # the last finite iterate


# -- peers: each solves 20 of the targets with a minimal local IK loop ------------------------
PEER_SAMPLE = 20
FOOT = OP3.feet["left"]


@pytest.fixture(scope="module")
def sample(targets):
    """The first PEER_SAMPLE left-sole targets."""
    return np.array([T for side, T in targets if side == "left"][:PEER_SAMPLE])


def reference_pose(robot, q: dict):
    """Our FK of the sole at a peer's joint angles (matched by name)."""
    return robot.forward_kinematics_batch(robot.joint_vector(q)[None])[0, robot.link_index(FOOT)]


def pinocchio_solve(T_targets, nominal):
    """The CLIK loop of Pinocchio's documentation: log6 error, LOCAL frame Jacobian,
    damped pseudo-inverse, pin.integrate (no joint limits)."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(OP3.urdf))
    data = model.createData()
    assert model.existFrame(FOOT)
    frame = model.getFrameId(FOOT)
    index = {model.names[j]: model.joints[j].idx_q for j in range(1, model.njoints)}
    q0 = pin.neutral(model)
    for name, value in nominal.items():
        q0[index[name]] = value
    answers = []
    for T in T_targets:
        q, goal = q0.copy(), pin.SE3(T[:3, :3], T[:3, 3])
        for _ in range(200):
            pin.framesForwardKinematics(model, data, q)
            local = data.oMf[frame].actInv(goal)
            err = pin.log(local).vector
            if np.linalg.norm(err) < 1e-11:
                break
            J = -pin.Jlog6(local.inverse()) @ pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)
            q = pin.integrate(model, q, -0.5 * J.T @ np.linalg.solve(J @ J.T + 1e-12 * np.eye(6), err))
        answers.append((np.linalg.norm(err) < 1e-11, data.oMf[frame].homogeneous.copy(),
                        {name: q[i] for name, i in index.items()}))
    return answers


def placo_solve(T_targets, nominal):
    """PlaCo: a soft frame task, floating base masked; one solve(True) is one QP step,
    then update_kinematics(); joint limits are on."""
    placo = pytest.importorskip("placo")
    robot = placo.RobotWrapper(str(OP3.urdf))  # mesh-free URDF
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(True)
    task = solver.add_frame_task(FOOT, np.eye(4))
    task.configure(FOOT, "soft", 1.0, 1.0)
    answers = []
    for T in T_targets:
        for name, value in nominal.items():
            robot.set_joint(name, value)
        robot.update_kinematics()
        task.T_world_frame = T
        for _ in range(200):
            solver.solve(True)
            robot.update_kinematics()
            pose = robot.get_T_world_frame(FOOT)
            if np.abs(pose - T).max() < 1e-10:
                break
        answers.append((np.abs(pose - T).max() < 1e-10, pose.copy(),
                        {name: robot.get_joint(name) for name in nominal}))
    return answers


def pytorch_kinematics_solve(T_targets, nominal):
    """pytorch-kinematics: its FK and Jacobian (float64) in a batched damped Newton loop."""
    torch = pytest.importorskip("torch")
    pk = pytest.importorskip("pytorch_kinematics")
    chain = pk.build_serial_chain_from_urdf(OP3.urdf.read_text(), FOOT, OP3.base_link)
    chain = chain.to(dtype=torch.float64)
    names = chain.get_joint_parameter_names()
    goal = torch.tensor(T_targets, dtype=torch.float64)
    q = torch.tensor([[nominal[n] for n in names]] * len(T_targets), dtype=torch.float64)
    for _ in range(200):
        pose = chain.forward_kinematics(q).get_matrix()
        rotation = pk.matrix_to_axis_angle(goal[:, :3, :3] @ pose[:, :3, :3].transpose(1, 2))
        err = torch.cat([goal[:, :3, 3] - pose[:, :3, 3], rotation], 1)
        if err.norm(dim=1).max() < 1e-10:
            break
        J = chain.jacobian(q)
        step = torch.linalg.solve(J @ J.transpose(1, 2) + 1e-12 * torch.eye(6, dtype=q.dtype), err)
        q = q + 0.5 * (J.transpose(1, 2) @ step[..., None])[..., 0]
    done = err.norm(dim=1) < 1e-10
    return [(bool(done[n]), pose[n].numpy(), {name: float(v) for name, v in zip(names, q[n])})
            for n in range(len(T_targets))]


# (peer, FK agreement with ours at the peer's angles, converged cases at least)
PEERS = [
    (pinocchio_solve, 1e-12, PEER_SAMPLE),
    (placo_solve, 1e-12, PEER_SAMPLE - 2),
    (pytorch_kinematics_solve, 1e-8, PEER_SAMPLE - 2),  # float32 URDF offsets: ~2e-9 m
]


@pytest.mark.parametrize("solve, fk_tol, at_least", PEERS, ids=["pinocchio", "placo", "pytorch_kinematics"])
def test_peers_agree_with_the_reference(op3_robot, sample, solve, fk_tol, at_least):
    """Each peer solves the same targets from the nominal posture; where it converges its
    pose equals the reference solution's FK, and our FK at its angles equals its FK."""
    nominal = {j: OP3.nominal_posture[j] for j in OP3.leg_joints["left"]}
    reference = op3_batch("left", sample)
    assert reference.success.all()
    answers = solve(sample, nominal)
    converged = [n for n, (ok, _, _) in enumerate(answers) if ok]
    print(f"\n{solve.__name__}: {len(converged)}/{len(sample)} converged")
    assert len(converged) >= at_least
    Q = np.zeros((len(sample), op3_robot.dof))
    Q[:, [op3_robot.joint_index(j) for j in OP3.leg_joints["left"]]] = reference.q
    reference_poses = op3_robot.forward_kinematics_batch(Q)[:, op3_robot.link_index(FOOT)]
    worst_fk = worst_pose = 0.0
    for n in converged:
        _, pose, q = answers[n]
        worst_pose = max(worst_pose, np.abs(pose - reference_poses[n]).max())
        worst_fk = max(worst_fk, np.abs(reference_pose(op3_robot, q) - pose).max())
    print(f"  peer pose vs reference pose {worst_pose:.1e}, our FK at peer q vs peer FK {worst_fk:.1e}")
    assert worst_pose <= max(1e-9, fk_tol) and worst_fk <= fk_tol


@pytest.mark.parametrize("method", ["newton", "lm", "dls"])
def test_position_only_targets_on_a_three_joint_leg(tmp_path, method):
    """orientation=False: a 3-joint leg reaches the sole position of a random in-limit posture (Δp only)."""
    from urdf_builder import THREE, biped, write

    robot = load_robot(write(tmp_path, "pointfoot", biped(THREE)))
    q_goal = np.zeros(robot.dof)
    q_goal[[robot.joint_index(j) for j in ("l_joint0", "l_joint1", "l_joint2")]] = (0.2, -0.4, 0.9)
    robot.forward_kinematics(q_goal)
    target = robot.transform("l_sole")
    target[:3, :3] = np.eye(3)  # an orientation the leg cannot have: ignored for a position target
    start = {"l_joint1": -0.2, "l_joint2": 0.5}
    res = solve_ik(robot, "l_sole", target, method=method, q0=start, orientation=False)
    assert res.success and res.position_error < 1e-10 and res.rotation_error > 0.1
    full = solve_ik(robot, "l_sole", target, method=method, q0=start)
    assert not full.success  # the full pose is out of reach of three joints
