"""The joint-limit policies of reference_impl.ik_limits, solve_ik(..., method="lm",
limits=InteriorLimits() | FallbackLimits()), and their fast paths.

The batched numpy (lm_batch.lm_batch) and numba (kernels_numba.lm_batch_solve) variants
against the reference on random batches (≤ 1e-12 on q, the same success, convergence
and iterations); every result within the limits (successes strictly inside), also
from starts outside them; a success-rate check from the nominal posture that the variant passes and the
lecture's default does not; convergence near singular postures thanks to the bias fade;
the default path is the lecture's loop; bad policies are errors.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from bench.workloads import WorkloadSpec, generate, start_configurations
from reference_impl import fast, ik, ik_limits, load_robot, solve_ik
from reference_impl.fast import compile_layout, lm_batch
from reference_impl.ik_limits import FallbackLimits, InteriorLimits
from robots import get_robot_spec

OP3 = get_robot_spec("op3")
ROBOT = load_robot(OP3.urdf)
LAYOUT = compile_layout(ROBOT)
FEET = tuple(OP3.feet.values())
TOL = 1e-12
INTERIOR, FALLBACK = InteriorLimits(), FallbackLimits()
POLICIES = {"interior": INTERIOR, "fallback": FALLBACK}


@pytest.fixture(scope="module")
def nb():
    pytest.importorskip("numba")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield fast.numba_kernels()


@pytest.fixture(scope="module")
def nominal():
    return start_configurations("op3", "nominal", 1, 0)[0]


@pytest.fixture(scope="module")
def sample():
    """40 reachable targets per foot, and 40 starts: random, a few outside the limits."""
    wl = generate(WorkloadSpec("reachable", "op3", 80, 11))
    frames = np.array(wl.frames)
    rng = np.random.default_rng(5)
    lower, upper = LAYOUT.lower, LAYOUT.upper
    starts = rng.uniform(lower - 0.2 * (upper - lower), upper + 0.2 * (upper - lower), (40, LAYOUT.dof))
    return {foot: wl.targets[frames == foot][:40] for foot in FEET}, starts


def _reference(foot, targets, starts, limits=INTERIOR):
    return [solve_ik(ROBOT, foot, t, method="lm", q0=q, limits=limits) for t, q in zip(targets, starts)]


def _route_q(results, foot):
    return np.array([[r.q[j] for j in ROBOT.route_joints(foot)] for r in results])


@pytest.fixture(scope="module")
def reference(sample, nominal):
    targets, starts = sample
    return {(foot, start): _reference(foot, targets[foot], starts if start == "random" else [nominal] * 40)
            for foot in FEET for start in ("random", "nominal")}


@pytest.fixture(scope="module")
def reference_fallback(sample, nominal):
    targets, starts = sample
    return {(foot, start): _reference(foot, targets[foot], starts if start == "random" else [nominal] * 40,
                                      FALLBACK)
            for foot in FEET for start in ("random", "nominal")}


@pytest.mark.parametrize("limits", ["interior", "fallback"])
@pytest.mark.parametrize("path", ["numpy", "numba"])
@pytest.mark.parametrize("start", ["nominal", "random"])
@pytest.mark.parametrize("foot", FEET)
def test_batched_interior_lm_equals_the_reference(limits, path, start, foot, sample, nominal, request):
    """The numpy and numba batched paths give the reference's answers (q to 1e-12, flags, iterations)."""
    solve = request.getfixturevalue("nb").lm_batch_solve if path == "numba" else lm_batch.lm_batch
    targets, starts = sample
    ref = request.getfixturevalue("reference" if limits == "interior" else "reference_fallback")[(foot, start)]
    out = solve(LAYOUT, foot, targets[foot], starts if start == "random" else nominal, limits=POLICIES[limits])
    np.testing.assert_array_equal(out.success, [r.success for r in ref])
    np.testing.assert_array_equal(out.converged, [r.converged for r in ref])
    np.testing.assert_array_equal(out.within_limits, [r.within_limits for r in ref])
    np.testing.assert_array_equal(out.iterations, [r.iterations for r in ref])
    np.testing.assert_allclose(out.q[:, LAYOUT.route_columns(foot)], _route_q(ref, foot), rtol=0, atol=TOL)
    assert out.success.mean() > (0.95 if start == "nominal" else 0.75)


def test_interior_results_stay_strictly_inside_the_limits(sample, reference):
    """Every InteriorLimits answer lies within the limits, a success strictly inside, also from outside starts."""
    targets, starts = sample
    assert ((starts < LAYOUT.lower) | (starts > LAYOUT.upper)).any()  # some starts are outside
    for foot in FEET:
        columns = LAYOUT.route_columns(foot)
        lower, upper = LAYOUT.lower[columns], LAYOUT.upper[columns]
        for start in ("random", "nominal"):
            ref = reference[(foot, start)]
            q, success = _route_q(ref, foot), np.array([r.success for r in ref])
            assert ((q >= lower) & (q <= upper)).all()  # a failure may rest on a limit (in rounding)
            assert ((q[success] > lower) & (q[success] < upper)).all()
            assert all(r.within_limits for r in ref)
        # the iterates cut short by max_iter (barrier still on): strictly inside
        out = lm_batch.lm_batch(LAYOUT, foot, targets[foot], starts, limits=INTERIOR, max_iter=3)
        assert ((out.q[:, columns] > lower) & (out.q[:, columns] < upper)).all()


def test_fallback_runs_interior_from_the_same_start_where_check_fails(sample, nominal, reference_fallback):
    """FallbackLimits = the lecture's LM, then InteriorLimits from the same start for its failures only."""
    targets, starts = sample
    for foot in FEET:
        for start, q0 in (("random", starts), ("nominal", nominal)):
            check = lm_batch.lm_batch(LAYOUT, foot, targets[foot], q0)
            interior = lm_batch.lm_batch(LAYOUT, foot, targets[foot], q0, limits=INTERIOR)
            ref = reference_fallback[(foot, start)]
            assert (~check.success).any()  # the sample exercises the second run
            for i, r in enumerate(ref):
                if check.success[i]:
                    assert r.iterations == check.iterations[i] and r.success
                else:
                    assert r.iterations == check.iterations[i] + interior.iterations[i]
                    assert r.success == interior.success[i] and "InteriorLimits after the lecture's" in r.message
            np.testing.assert_array_equal([r.success for r in ref], check.success | interior.success)


def test_interior_beats_the_default_from_the_nominal_posture(nominal):
    """On 300 reachable targets (both feet) from the nominal posture, InteriorLimits reaches
    ≥ 99 % where the lecture's LM stays ≤ 97 %, and FallbackLimits at least as many."""
    wl = generate(WorkloadSpec("reachable", "op3", 300, 3))
    frames = np.array(wl.frames)
    rate = {}
    for name, limits in {"check": None, **POLICIES}.items():
        success = [lm_batch.lm_batch(LAYOUT, foot, wl.targets[frames == foot], nominal, limits=limits).success
                   for foot in FEET]
        rate[name] = np.concatenate(success).mean()
    assert rate["interior"] >= 0.99
    assert rate["check"] <= 0.97
    assert rate["fallback"] >= rate["interior"]
    # the reference agrees on the first targets of the sample
    for i in range(20):
        r = solve_ik(ROBOT, wl.frames[i], wl.targets[i], method="lm", q0=nominal, limits=INTERIOR)
        assert r.success and r.within_limits and r.position_error < 1e-10


def _converged_near_singularities(nominal, limits) -> int:
    """Targets (of 120: 40 per near-singular family, within 3° of the singular posture) on
    which the reference's interior LM converges from the nominal posture."""
    converged = 0
    for family in ("near_singular_knee", "near_singular_yaw_roll", "near_singular_roll_roll"):
        wl = generate(WorkloadSpec(family, "op3", 40, 3))
        converged += sum(solve_ik(ROBOT, frame, t, method="lm", q0=nominal, limits=limits).converged
                         for frame, t in zip(wl.frames, wl.targets))
    return converged


def test_the_bias_fade_converges_near_singular_postures(nominal):
    """w̄_k = w̄·min(1, √E_k / ε): all 120 near-singular targets converge; with ε = 0 (w̄
    kept, as Sugihara's damping) several creep along the singular direction instead."""
    assert INTERIOR.scaled(ROBOT, FEET[0]).bias_fade > 0.0
    assert _converged_near_singularities(nominal, INTERIOR) == 120
    no_fade = InteriorLimits(bias_fade=0.0)
    assert no_fade.scaled(ROBOT, FEET[0]).bias_fade == 0.0
    assert _converged_near_singularities(nominal, no_fade) < 115


def test_faded_bias():
    """ε = 0 keeps w̄; otherwise w̄·min(1, √E / ε), elementwise."""
    assert ik_limits.faded_bias(2.0, 1e-6, 0.0) == 2.0  # ε = 0: w̄ kept
    np.testing.assert_allclose(ik_limits.faded_bias(2.0, np.array([1e-6, 4.0]), 0.01), [0.2, 2.0])


def test_the_default_is_the_lecture_loop(sample, nominal):
    """limits=None is the lecture's loop: q += lm_step(J, calcVWerr) until ‖err‖ < tol, the limits
    checked afterwards (the same q and iterations as that loop written out here)."""
    targets, _ = sample
    foot = FEET[0]
    W_E, w_bar = ik.lm_weights(ROBOT, foot)
    columns = [ROBOT.joint_index(j) for j in ROBOT.route_joints(foot)]
    for t in targets[foot][:10]:
        q = nominal.copy()
        for iterations in range(101):
            ROBOT.forward_kinematics(q)
            err = ik.calc_vw_err(t, ROBOT.transform(foot))
            if np.linalg.norm(err) < 1e-10 or iterations == 100:
                break
            q[columns] += ik.lm_step(ROBOT.jacobian(foot), err, W_E=W_E, w_bar=w_bar)
        res = solve_ik(ROBOT, foot, t, method="lm", q0=nominal, wrap_angles=False)
        assert res.iterations == iterations
        np.testing.assert_array_equal(list(res.q.values()), q[columns])


def test_bad_limits_policy(nb):
    """A string, a policy of another method, or an object the batched paths do not implement: ValueError."""
    T = np.eye(4)
    with pytest.raises(ValueError, match="limits must be None .* or a limits policy object"):
        solve_ik(ROBOT, "l_leg_end", T, method="lm", limits="interior")
    with pytest.raises(ValueError, match="InteriorLimits is a limits policy of method 'lm', not of 'dls'"):
        solve_ik(ROBOT, "l_leg_end", T, method="dls", limits=INTERIOR)
    for solve in (lm_batch.lm_batch, nb.lm_batch_solve):
        with pytest.raises(ValueError, match="limits must be None"):
            solve(LAYOUT, "l_leg_end", T[None], np.zeros(LAYOUT.dof), limits="interior")


def test_interior_step_reduces_to_sugihara_lm():
    """μ = 0, ρ = 1, c = 1, τ = ∞: lm_interior_step is lm_step; the barrier and the weights."""
    rng = np.random.default_rng(2)
    J, err, q = rng.normal(size=(6, 6)), rng.normal(size=6) * 0.1, rng.uniform(-0.5, 0.5, 6)
    W_E, w_bar = ik.lm_weights(ROBOT, "l_leg_end")
    step = ik_limits.lm_interior_step(J, err, q, -np.ones(6), np.ones(6), W_k=ik_limits.interior_weights(W_E, 1.0),
                               w_bar=w_bar, mu=0.0, energy=1.0, boundary=np.inf)
    np.testing.assert_allclose(step, ik.lm_step(J, err, W_E=W_E, w_bar=w_bar), rtol=1e-12, atol=1e-15)
    # a barrier pushes away from the nearer limit; τ bounds every joint's move
    step = ik_limits.lm_interior_step(np.zeros((6, 6)), np.zeros(6), np.full(6, 0.9), -np.ones(6), np.ones(6),
                               W_k=W_E, w_bar=w_bar, mu=1.0)
    assert (step < 0).all() and (np.abs(step) <= 0.95 * 1.9).all()
    # the weights: rotation block × ρ, mixed blocks × √ρ
    W = ik_limits.interior_weights(np.ones((6, 6)), 0.25)
    np.testing.assert_allclose(W[:3, :3], 1.0)
    np.testing.assert_allclose(W[3:, 3:], 0.25)
    np.testing.assert_allclose(W[:3, 3:], 0.5)


def test_interior_start_moves_only_starts_outside_the_band():
    """interior_start clips into the 10⁻³ band inside finite limits and leaves other angles alone."""
    lower, upper = np.array([-1.0, -np.inf, 0.0]), np.array([1.0, np.inf, np.inf])
    q = ik_limits.interior_start(np.array([0.3, 5.0, -2.0]), lower, upper)
    np.testing.assert_array_equal(q, [0.3, 5.0, 1e-3])
    q = ik_limits.interior_start(np.array([2.0, -7.0, 0.5]), lower, upper)
    np.testing.assert_array_equal(q, [1.0 - 2e-3, -7.0, 0.5])


# -- multi-start (ik_limits.Restarts) ---------------------------------------------------------------
def test_restart_starts_are_seeded_by_seed_and_index_and_inside_the_limits():
    lower, upper = np.array([-1.0, 0.0, -np.inf]), np.array([1.0, 0.5, np.inf])
    restarts = ik_limits.Restarts(max_starts=40, chunk=16)
    first = np.array(list(restarts.starts(lower, upper, seed=3, index=5)))
    assert first.shape == (39, 3)  # max_starts counts the caller's first start
    assert np.array_equal(first, np.array(list(restarts.starts(lower, upper, seed=3, index=5))))
    assert not np.array_equal(first, np.array(list(restarts.starts(lower, upper, seed=3, index=6))))
    bounded_lo, bounded_hi = np.array([-1.0, 0.0, -np.pi]), np.array([1.0, 0.5, np.pi])
    assert ((first >= bounded_lo) & (first <= bounded_hi)).all()


class _Result:
    def __init__(self, q, success):
        self.q, self.success = q, success


def test_solve_with_restarts_stops_at_the_first_success_or_the_starts_limit():
    seen = []

    def succeeds_third(q):
        seen.append(q.copy())
        return _Result(q, len(seen) == 3)
    q0 = np.array([0.1, 0.2, 0.3])
    result, used = ik_limits.solve_with_restarts(succeeds_third, q0, [0, 2], np.array([-1.0, -1.0]),
                                                 np.array([1.0, 1.0]), seed=1, index=2, time_limit=10.0)
    assert used == 3 and result.success and np.array_equal(seen[0], q0)
    assert all(s[1] == 0.2 for s in seen)  # only the route columns are drawn
    result, used = ik_limits.solve_with_restarts(lambda q: _Result(q, False), q0, [0], np.array([-1.0]),
                                                 np.array([1.0]), seed=1, index=2, time_limit=10.0,
                                                 restarts=ik_limits.Restarts(max_starts=7))
    assert used == 7 and not result.success


def test_solve_with_restarts_stops_at_the_time_limit():
    import time

    def slow_failure(q):
        time.sleep(0.01)
        return _Result(q, False)
    began = time.perf_counter()
    _, used = ik_limits.solve_with_restarts(slow_failure, np.zeros(1), [0], np.array([-1.0]), np.array([1.0]),
                                            seed=0, index=0, time_limit=0.035)
    assert 3 <= used <= 5 and time.perf_counter() - began < 0.2


def test_numpy_restart_method_is_multi_start_reproducible_and_solves_what_one_start_misses():
    from bench.adapters import open_adapter
    from bench.adapters.base import IKSettings
    from bench.steps.ik.protocol import is_multi_start

    adapter, why = open_adapter("reference_fast_numpy", OP3)
    assert not why and "lm_fallback_restarts" in adapter.multi_start_methods
    assert "lm_fallback_restarts" in adapter.ik_methods and "lm_fallback_restarts" not in adapter.ik_batch_methods
    assert is_multi_start("reference_fast_numpy", "lm_fallback_restarts") and not is_multi_start(
        "reference_fast_numpy", "lm_fallback")
    foot = FEET[0]
    target = ROBOT.forward_kinematics_batch(np.full((1, LAYOUT.dof), 0.3))[0, ROBOT.link_index(foot)]
    far = np.full(LAYOUT.dof, 0.0)
    lower, upper = ROBOT.joint_limits
    far[LAYOUT.route_columns(foot)] = upper[LAYOUT.route_columns(foot)] - 1e-3  # pressed against the limits
    settings = IKSettings(1e-10, 1e-10, max_iter=3, time_limit=5.0, seed=11, target_index=4)  # 3 iterations a start
    one = adapter.ik(target, foot, far, settings, "lm_fallback")
    multi = adapter.ik(target, foot, far, settings, "lm_fallback_restarts")
    again = adapter.ik(target, foot, far, settings, "lm_fallback_restarts")
    assert not one.library_success
    assert np.array_equal(multi.q, again.q) and "start(s)" in multi.message
    assert "multi-start" in multi.settings_used


@pytest.mark.end_to_end
def test_single_solve_equals_the_batched_lm_one_target_per_call(nb, sample):
    """SingleSolve (one compiled call per target) gives lm_batch_solve's iterates and verdicts."""
    targets, starts = sample
    for foot in FEET[:1]:
        T, Q0 = targets[foot][:20], starts[:20]
        one = nb.SingleSolve(LAYOUT, foot, tol=1e-10, max_iter=100)
        for mode, limits in ((nb.PLAIN, None), (nb.INTERIOR, INTERIOR), (nb.FALLBACK, FALLBACK)):
            batch = nb.lm_batch_solve(LAYOUT, foot, T, Q0, tol=1e-10, max_iter=100, limits=limits)
            for t in range(len(T)):
                ok = one.solve(np.ascontiguousarray(T[t]), np.ascontiguousarray(Q0[t]), mode)
                assert ok == batch.success[t] and one.iterations == batch.iterations[t]
                assert np.abs(one.q - batch.q[t]).max() <= TOL
        assert not nb.valid_input(np.diag([1.0, 1.0, -1.0, 1.0]), Q0[0], 1e-9)  # a reflection
        assert nb.valid_input(np.ascontiguousarray(T[0]), np.ascontiguousarray(Q0[0]), 1e-9)
        with pytest.raises(ValueError, match="4×4"):
            one.solve(np.eye(3), Q0[0])
