"""Measures of the IK targets: the closed form, the LM against the peers, the multi-start LM, one
solve per call, and the tracking step's p99 latency."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from ...adapters.base import IKSettings
from ...measure.paired import alternating_calls, interleaved
from .case import FastPath, Measured, RobotCase, Unavailable
from .targets import LM_MAX_ITER, LM_TOL, Target


def _closed_form(case: RobotCase, target: Target):
    if case.closed_form:
        raise Unavailable(case.closed_form)
    return case.fast(target.path)


def analytic_rate(case: RobotCase, target: Target) -> Measured:
    """Exact closed-form solves per second, batched over the reachable targets of both feet."""
    path = _closed_form(case, target)
    T, feet = case.reachable.targets, case.by_foot(case.reachable)
    solve = lambda: [path.leg_ik(foot, T[idx]) for foot, _, idx in feet]  # noqa: E731
    t = interleaved({"solve": solve}, max(1, case.sizes.repeats // 3))["solve"]
    return Measured(len(T) / t, note="the same branch order and pick as reference_impl.analytic; no FK check inside",
                    setting=str(len(T)), workload="reachable")


def analytic_round_trip(case: RobotCase, target: Target) -> Measured:
    """max position (m) / rotation (rad) error of FK(closed-form answer) against the target."""
    from reference_impl.batch import rotation_angle_batch

    path = _closed_form(case, target)
    T, errors, success = case.reachable.targets, [], []
    for side, (foot, _, idx) in zip(case.spec.feet, case.by_foot(case.reachable)):
        out = path.leg_ik(foot, T[idx])
        Q = np.tile(case.q0, (len(idx), 1))
        Q[:, [case.robot.joint_index(j) for j in case.spec.leg_joints[side]]] = out.q
        Tk = case.robot.forward_kinematics_batch(Q)[:, case.robot.link_index(foot)]
        ok = out.success
        errors += [np.linalg.norm(Tk[ok, :3, 3] - T[idx][ok, :3, 3], axis=1),
                   rotation_angle_batch(Tk[ok, :3, :3], T[idx][ok, :3, :3])]
        success.append(ok)
    rate = 100 * np.concatenate(success).mean()
    case.rows.info(target.path, case.name, "analytic_round_trip", "success_rate", rate, "%", setting=str(len(T)),
                   workload="reachable", note="closed form: reachable AND within the joint limits")
    return Measured(float(max((e.max() for e in errors if len(e)), default=np.nan)),
                    note="reference_impl.batch FK of the answers that succeeded", setting=str(len(T)),
                    workload="reachable")


def analytic_unreachable(case: RobotCase, target: Target) -> Measured:
    """Unreachable targets the closed form calls successes or reachable (must be none)."""
    path = _closed_form(case, target)
    flags = [path.leg_ik(foot, case.unreachable.targets[idx]) for foot, _, idx in case.by_foot(case.unreachable)]
    wrong = sum(int(f.success.sum() + f.reachable.sum()) for f in flags)
    return Measured(float(wrong), note=f"{len(case.unreachable)} targets", setting=str(len(case.unreachable)),
                    workload="unreachable")


# -- Levenberg-Marquardt and the peers' IK ---------------------------------------------------------------
def _lm_path(case: RobotCase, target: Target) -> FastPath:
    if not case.full_pose:
        raise Unavailable("not supported: position-only leg (the fast LM's stopping rule is the 6-D ‖e‖ < tol)")
    return case.fast(target.path)


def _lm_results(case: RobotCase, target: Target):
    """The LM of a target's path and options on every reachable target (stored per robot)."""
    path = _lm_path(case, target)
    limits, restarts = target.options.get("limits", "check"), int(target.options.get("restarts", 0))
    key = ("lm", target.path, limits, restarts)

    def solve():
        T, success = case.reachable.targets, np.zeros(case.sizes.configs, dtype=bool)
        for foot, _, idx in case.by_foot(case.reachable):
            success[idx] = path.lm_solve(foot, T[idx], case.q0, limits, restarts, seed=case.seed).success
        return success
    return case.once(key, solve)


def peer_solves(case: RobotCase, peer: str, method: str | None):
    """(success (n,), seconds (n,), note) of the peer's ik() with method (None: its first
    ik_methods) on case.sample from the nominal posture, one call per target, judged by
    bench.steps.ik.protocol.judge at LM_TOL (stored per robot)."""
    from ..ik.protocol import ToleranceProfile, judge as independent_check

    def solve():
        adapter = case.adapter(peer)
        chosen = method or adapter.ik_methods[0]
        T, frames, settings = case.reachable.targets, case.reachable.frames, IKSettings()
        profile = ToleranceProfile("fast_targets", LM_TOL, LM_TOL)
        answers = {}

        def call(i):
            try:
                answers[i] = adapter.ik(T[i], frames[i], case.q0, settings, chosen)
            except Exception as exc:  # noqa: BLE001 - a library that raises fails that target
                answers[i] = exc
        times = alternating_calls({"peer": call}, case.sample)["peer"]
        success = np.array([not isinstance(answers[i], Exception) and "failure_kind" not in
                            independent_check(case.robot, answers[i].q, frames[i], T[i], profile, 1e-6)
                            for i in case.sample])
        raised = sum(isinstance(a, Exception) for a in answers.values())
        note = (f"{len(case.sample)} targets, one ik() call each from the nominal posture, method {chosen}"
                + (f"; {raised} raised" if raised else ""))
        label = chosen
        case.rows.info(peer, case.name, "ik", "success_rate", 100 * success.mean(), "%", method=label,
                       setting=str(len(case.sample)), workload="reachable", start_policy="nominal",
                       note=note + f"; independent check at {LM_TOL:g} m / rad and the joint limits")
        case.rows.info(peer, case.name, "ik", "time_median", float(np.median(times)), "s", method=label,
                       setting=str(len(case.sample)), workload="reachable", start_policy="nominal", note=note)
        return success, times, note
    return case.once(("peer", peer, method), solve)


def _peer_method(case: RobotCase, target: Target) -> str | None:
    """The peer's IK method of a target: options.peer_method, "best" = the Toolbox variant
    (of case.rtb_methods the adapter offers) of highest success, then lowest median time."""
    method = target.options.get("peer_method")
    if method != "best":
        return method
    offered = [m for m in case.rtb_methods if m in case.adapter(target.peer).ik_methods]
    if not offered:
        raise Unavailable(f"not supported: {target.peer} offers none of {list(case.rtb_methods)}")
    scores = {m: peer_solves(case, target.peer, m) for m in offered}
    return max(offered, key=lambda m: (scores[m][0].mean(), -np.median(scores[m][1])))


def lm_success(case: RobotCase, target: Target) -> Measured:
    """Success rate (%) of the path's LM from the nominal posture; with a peer, on the peer's
    sample of targets, against the peer's success on the same targets."""
    success = _lm_results(case, target)
    limits = target.options.get("limits", "check")
    if not target.peer:
        other = _other_samples(case, target)
        return Measured(100 * success.mean(), note=f"{len(success)} reachable targets; success = converged AND within "
                        "the joint limits" + other, setting=str(len(success)), workload="reachable",
                        start_policy="nominal")
    method = _peer_method(case, target)
    peer_success, _, peer_note = peer_solves(case, target.peer, method)
    return Measured(100 * success[case.sample].mean(), 100 * peer_success.mean(),
                    f"the same {len(case.sample)} targets as the peer, limits={limits}", peer_note,
                    setting=str(len(case.sample)), workload="reachable", start_policy="nominal")


def _other_samples(case: RobotCase, target: Target) -> str:
    """options.other_samples: the success rate on that many other workload seeds (a note)."""
    from ...workloads import WorkloadSpec, generate

    count = int(target.options.get("other_samples", 0))
    if not count:
        return ""
    path, limits, rates = case.fast(target.path), target.options.get("limits", "check"), []
    seeds = [case.seed + k for k in range(1, count + 1)]
    for seed in seeds:
        workload = generate(WorkloadSpec("reachable", case.name, case.sizes.configs, seed))
        ok = [path.lm_solve(foot, workload.targets[idx], case.q0, limits).success
              for foot, _, idx in case.by_foot(workload)]
        rates.append(100 * np.concatenate(ok).mean())
    return "; other samples (seed: %): " + ", ".join(f"{s}: {r:.2f}" for s, r in zip(seeds, rates))


def lm_time(case: RobotCase, target: Target) -> Measured:
    """Seconds per target of the batched LM on the peer's sample of targets (both feet, one
    call per foot), against the peer's median single solve on the same targets."""
    path = _lm_path(case, target)
    limits, restarts = target.options.get("limits", "check"), int(target.options.get("restarts", 0))
    T, frames, sample = case.reachable.targets, np.array(case.reachable.frames), case.sample
    feet = [(foot, sample[frames[sample] == foot]) for foot in case.soles]
    batch = lambda: [path.lm_solve(foot, T[idx], case.q0, limits, restarts, case.seed) for foot, idx in feet]  # noqa: E731
    t = interleaved({"lm": batch}, case.sizes.lm_repeats)["lm"]
    method = _peer_method(case, target)
    _, times, peer_note = peer_solves(case, target.peer, method)
    return Measured(t / len(sample), float(np.median(times)), f"batched over the peer's {len(sample)} targets, "
                    f"limits={limits}, median of {case.sizes.lm_repeats} runs", "median solve; " + peer_note,
                    setting=str(len(sample)), workload="reachable", start_policy="nominal")


def lm_latency(case: RobotCase, target: Target) -> Measured:
    """Median seconds of one single-target solve, the path and the peer alternating per target."""

    path = _lm_path(case, target)
    limits = target.options.get("limits", "check")
    peer = case.adapter(target.peer)
    method = _peer_method(case, target) or peer.ik_methods[0]
    T, frames, settings = case.reachable.targets, case.reachable.frames, IKSettings()

    def peer_call(i):
        try:
            peer.ik(T[i], frames[i], case.q0, settings, method)
        except Exception:  # noqa: BLE001 - its failure is counted by peer_solves; here only the time
            pass
    times = alternating_calls({"fast": lambda i: path.lm_solve(frames[i], T[i:i + 1], case.q0, limits),
                               "peer": peer_call}, case.sample)
    return Measured(float(np.median(times["fast"])), float(np.median(times["peer"])),
                    f"{len(case.sample)} targets, one call each, limits={limits}",
                    f"ik() one call per target, method {method}", setting="1", workload="reachable",
                    start_policy="nominal")


# -- the multi-start LM as the IK protocol calls it, and one target per call -----------------------------
RESTART_METHOD = "lm_fallback_restarts"


def _restart_adapter(case: RobotCase, target: Target):
    _lm_path(case, target)
    adapter = case.adapter(target.path)
    if RESTART_METHOD not in adapter.ik_methods:
        raise Unavailable(f"not supported: {target.path} offers no {RESTART_METHOD} on this robot")
    return adapter


def _restart_solves(case: RobotCase, target: Target, index: np.ndarray):
    """(success, seconds) of the path's multi-start ik() on the reachable targets `index`, one
    call per target from the nominal posture (the protocol's seeds: case.seed, the target index),
    judged by bench.steps.ik.protocol.judge at LM_TOL (stored per robot and sample)."""
    from ..ik.protocol import ToleranceProfile, judge as independent_check

    def solve():
        adapter = _restart_adapter(case, target)
        T, frames = case.reachable.targets, case.reachable.frames
        profile = ToleranceProfile("fast_targets", LM_TOL, LM_TOL)
        answers = {}

        def call(i):
            settings = IKSettings(LM_TOL, LM_TOL, LM_MAX_ITER, IKSettings().time_limit, seed=case.seed,
                                  target_index=int(i))
            answers[i] = adapter.ik(T[i], frames[i], case.q0, settings, RESTART_METHOD)
        times = alternating_calls({"path": call}, index)["path"]
        success = np.array([case.robot is not None and "failure_kind" not in
                            independent_check(case.robot, answers[i].q, frames[i], T[i], profile, 1e-6)
                            for i in index])
        return success, np.asarray(times, dtype=float)
    return case.once(("restarts", target.path, len(index)), solve)


def restart_success(case: RobotCase, target: Target) -> Measured:
    """Success (%) of the multi-start LM (ik(), method lm_fallback_restarts) on every reachable
    target, judged independently; the protocol's time limit per target."""
    index = np.arange(case.sizes.configs)
    success, times = _restart_solves(case, target, index)
    return Measured(100 * success.mean(), note=f"{len(index)} reachable targets, one ik() call each, multi-start "
                    f"(seeded restarts, time limit {IKSettings().time_limit:g} s); independent check at {LM_TOL:g}",
                    setting=str(len(index)), workload="reachable", start_policy="nominal")


def restart_time(case: RobotCase, target: Target) -> Measured:
    """Median seconds per reachable target of the multi-start LM in the IK protocol, against the
    fastest peer reaching options.peer_success % there: both read from ik_summary.csv of the same
    results folder (the ik step's: the same targets, tolerances, starts and time limit for both,
    nominal start, the first tolerance profile of the run); read, not measured here."""
    from ...results import read_table

    path = None if case.out_dir is None else Path(case.out_dir) / "ik_summary.csv"
    if path is None or not path.is_file():
        raise Unavailable("not measured: the ik step did not run")
    frame = read_table(path)
    rows = frame[(frame["robot"] == case.name) & (frame["workload"] == "reachable")
                 & (frame["start_policy"] == "nominal") & (frame["status"] == "ok")]
    if rows.empty:
        raise Unavailable(f"not measured: ik_summary.csv has no reachable rows for {case.name}")
    profile = rows["setting"].iloc[0]
    rows = rows[rows["setting"] == profile]
    wide = rows.pivot_table(index=["library", "method"], columns="metric", values="value", aggfunc="first")
    if (target.path, RESTART_METHOD) not in wide.index:
        raise Unavailable(f"not measured: {target.path} {RESTART_METHOD} has no rows in ik_summary.csv")
    own = wide.loc[(target.path, RESTART_METHOD)]
    needed = float(target.options.get("peer_success", 99.0))
    peers = wide[[not name.startswith("reference") for name, _ in wide.index]].dropna(
        subset=["success_rate", "time_median"])
    if peers.empty:
        raise Unavailable("not measured: no peer IK rows in ik_summary.csv")
    reaching = peers[peers["success_rate"] >= needed]
    if len(reaching):
        key = reaching["time_median"].idxmin()
        note = f"fastest of the peers reaching {needed:g} %"
    else:
        key = peers.sort_values(["success_rate", "time_median"], ascending=[False, True]).index[0]
        note = f"no peer reaches {needed:g} %; the one of highest success"
    peer = peers.loc[key]
    n = int(own.get("n_solves", 0))
    return Measured(float(own["time_median"]), float(peer["time_median"]),
                    f"ik_summary.csv ({profile} tolerances, nominal start): {n} reachable targets, "
                    f"{own['success_rate']:.1f} % solved (multi-start)",
                    f"{key[0]} {key[1]}: {note} ({peer['success_rate']:.1f} %), of {len(peers)} peer methods",
                    setting=str(n), workload="reachable", start_policy="nominal", peer_name=str(key[0]))


def single_solve(case: RobotCase, target: Target) -> Measured:
    """Median over the peers' sample of one SingleSolve.solve(T, q0, FALLBACK) call from Python
    (each call timed alone, the fastest of 5 rounds per target), every answer then checked by
    bench.steps.ik.protocol.judge;
    and the breakdown rows of where a call's time goes (single_solve_breakdown)."""
    from ..ik.protocol import ToleranceProfile, judge as independent_check

    path = _lm_path(case, target)
    if not path.numba:
        raise Unavailable(f"not supported: {target.path} has no single-call solve")
    T, frames = case.reachable.targets, case.reachable.frames
    # one sole's targets: its kernel is built once per process and frame (compiled on a robot's first run)
    sole = frames[case.sample[0]]
    sample = [i for i in case.sample if frames[i] == sole]
    calls = [(np.ascontiguousarray(T[i]), path.adapter.single_solver(sole)) for i in sample]
    q0 = np.ascontiguousarray(case.q0)
    fallback = path.adapter.kernels.FALLBACK
    for Ti, one in calls:
        one.set_stopping(LM_TOL, LM_MAX_ITER)
    clock, rounds = time.perf_counter, 5
    times = np.full((rounds, len(calls)), np.inf)
    for r in range(rounds):  # every target's call `rounds` times, round after round; its fastest is kept
        answers, iterations = [], []
        for n, (Ti, one) in enumerate(calls):
            began = clock()
            one.solve(Ti, q0, fallback)
            times[r, n] = clock() - began
            answers.append(one.q.copy())
            iterations.append(one.iterations)
    times = times.min(axis=0)  # a call the scheduler interrupted is slower, never faster
    profile = ToleranceProfile("fast_targets", LM_TOL, LM_TOL)
    checked = ["failure_kind" not in independent_check(case.robot, q, frames[i], T[i], profile, 1e-6)
               for q, i in zip(answers, sample)]
    rate = 100 * float(np.mean(checked))
    breakdown_rows(case, target, path, float(np.median(times)), float(np.median(iterations)))
    return Measured(float(np.median(times)), note=f"{len(sample)} targets of {sole}, each call timed alone (fastest "
                    f"of {rounds} rounds); {rate:.2f} % pass the independent check; median {np.median(iterations):g} iterations "
                    f"(both runs of the fallback counted)",
                    setting="1", workload="reachable", start_policy="nominal")


def breakdown_rows(case: RobotCase, target: Target, path: FastPath, median_call: float, iterations: float) -> None:
    """Where a SingleSolve call's time goes (rows `single_solve_breakdown_<part>`, once per robot):
    the call itself, per iteration the FK and pose error, the Jacobian, the normal equations and
    solve (each timed in a compiled loop), and the rest (the Python method, the verdict,
    the loop's branches) = the median call − the parts × their counts at the median iterations."""
    def rows():
        i = case.sample[0]
        parts = path.adapter.single_solve_breakdown(case.reachable.frames[i], case.reachable.targets[i], case.q0)
        counts = {"call": 1.0, "fk_error": iterations + 1.0, "jacobian": iterations,
                  "normal_equations_solve": iterations}  # the median call's: the median iterations
        keys = dict(method="limits=fallback", setting="1", workload="reachable", start_policy="nominal")
        for part, seconds in parts.items():
            case.rows.info(target.path, case.name, "single_solve", f"single_solve_breakdown_{part}", seconds, "s",
                           note=f"per occurrence; {counts[part]:g} per call (median iterations {iterations:g})",
                           **keys)
        rest = median_call - sum(parts[p] * counts[p] for p in parts)
        case.rows.info(target.path, case.name, "single_solve", "single_solve_breakdown_rest", rest, "s",
                       note="median call − the parts × their counts: the Python method, the start, the verdict, "
                            "the loop's branches", **keys)
        case.rows.info(target.path, case.name, "single_solve", "single_solve_breakdown_median_call", median_call, "s",
                       note="the median single-target call these parts add up to", **keys)
    case.once(("breakdown", target.path), rows)


def tracking_latency(case: RobotCase, target: Target) -> Measured:
    """p99 latency per tick of the path on trajectory options.trajectory in tracking_summary.csv
    (the tracking step's table), against the fastest peer's whose p99 position error is at least
    the path's (the path's must be equal or lower); read, not measured here."""
    from ...results import read_table

    path = None if case.out_dir is None else Path(case.out_dir) / "tracking_summary.csv"
    if path is None or not path.is_file():
        raise Unavailable("not measured: the tracking step did not run")
    frame = read_table(path)
    trajectory = target.options.get("trajectory", "walk")
    rows = frame[(frame["robot"] == case.name) & (frame["workload"] == trajectory) & (frame["status"] == "ok")]

    def best(part):
        lat = part[part["metric"] == "latency_p99"].set_index(["library", "method", "setting"])["value"]
        err = part[part["metric"] == "position_error_p99"].set_index(["library", "method", "setting"])["value"]
        both = pd.DataFrame({"latency": lat, "error": err}).dropna()
        return both
    mine = best(rows[rows["library"] == target.path])
    if mine.empty:
        raise Unavailable(f"not measured: {target.path} has no {trajectory} rows in tracking_summary.csv")
    key = mine["latency"].idxmin()
    own_latency, own_error = mine.loc[key, "latency"], mine.loc[key, "error"]
    peers = best(rows[~rows["library"].str.startswith("reference")])
    eligible = peers[peers["error"] >= own_error]
    if peers.empty:
        raise Unavailable("not measured: no peer rows in tracking_summary.csv")
    chosen = eligible if len(eligible) else peers
    peer_key = chosen["latency"].idxmin()
    note = ("" if len(eligible) else "NO peer has an error ≥ the path's: compared with the fastest peer anyway; ")
    return Measured(float(own_latency), float(chosen.loc[peer_key, "latency"]),
                    f"{'/'.join(map(str, key))} on {trajectory}: p99 position error {own_error:.3g} m", note +
                    f"{'/'.join(map(str, peer_key))}: p99 position error {chosen.loc[peer_key, 'error']:.3g} m",
                    setting=str(key[2]), workload=trajectory, peer_name=str(peer_key[0]))
