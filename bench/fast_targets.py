"""The fast-path targets, measured side by side in one process: results/fast_targets.csv.

    from bench.fast_targets import evaluate_fast_targets
    frame = evaluate_fast_targets("results", quick=False)

Every target of the issue "Fast paths: the reference implementation ahead of every
peer on the OP3 legs" is a row: the fast path's value, the peer's value measured in
the same run, their ratio, the threshold and whether it is reached. Informational
rows (compile times, the lecture code's own speed, deviations from the recursive
reference) have an empty `reached`. Nothing is dropped: a path or peer that cannot
run here gives its row with NaN and the reason in `note`.

Measurement (the same for every row):
  * N = 10 000 configurations (workload random_configs) and 10 000 reachable sole
    targets (workload reachable, alternating feet), at the suite's seed; quick only
    shortens repeat counts and PlaCo's sample, never N.
  * Each timed callable runs once to warm up, then `repeats` rounds in which the
    fast path and its peer alternate (so drifts in machine load hit both), nothing
    else running between their rounds (`paired`); the median round is reported.
    Compile times are measured before, on their own rows.
  * The batched FK writes 14 MB per call, far more than the cache holds: after
    anything else has run (the peer's round), its output is cold and its time
    depends on the memory traffic of the moment (the kernels prefetch the output
    rows for writing, see kernels_numba). One more row measures it alternating with
    every FK of the table (numpy, pytorch-kinematics, Pinocchio).
  * One thread everywhere: no numba parallelism, torch.set_num_threads(1) during the
    run (its previous value is in the metadata), and the numpy fast paths call no
    multithreaded BLAS (einsum and LAPACK on 6×6 only).
  * Batched FK is reported twice: every link's pose written out (the 14 MB above)
    and the same computation with only the two sole poses written out.
  * Outputs of batched calls go into preallocated arrays (like Pinocchio's Data);
    single calls write into a buffer, which Pinocchio's computeFrameJacobian does not
    (it returns a new array): both are in the notes.
  * Peers are called as their users would: a Python loop of
    pin.framesForwardKinematics / pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED);
    chain.forward_kinematics(th) of pytorch-kinematics on one float64 batch tensor;
    PlaCo's KinematicsSolver frame task iterated with solve(True) + update_kinematics
    until the pose is within 1e-10 or 100 steps (bench/adapters/placo_adapter.py).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from reference_impl.ik_limits import FallbackLimits, InteriorLimits

from .threads import single_thread

COLUMNS = ("target", "path", "metric", "reference_value", "peer", "peer_value", "ratio",
           "comparison", "threshold", "reached", "unit", "note", "machine")
ROBOT = "op3"
N = 10_000
FRAME = "l_leg_end"  # the sole frame of the Jacobian targets


@dataclass(frozen=True)
class Budget:
    """Repeat counts of one profile (N never changes)."""

    repeats: int  # rounds of every batched timing
    single_calls: int  # calls per round of a single-call timing
    lm_repeats: int  # rounds of the batched LM
    placo_targets: int  # targets PlaCo solves (its median full-solve time)
    latency_targets: int  # single-target LM solves for the latency rows
    check_configs: int  # configurations compared with the recursive reference


FULL = Budget(repeats=15, single_calls=N, lm_repeats=5, placo_targets=N, latency_targets=500, check_configs=500)
QUICK = Budget(repeats=5, single_calls=N, lm_repeats=2, placo_targets=500, latency_targets=100, check_configs=100)


# -- timing ---------------------------------------------------------------------------------
def interleaved(callables: dict, repeats: int) -> dict[str, float]:
    """Median seconds per call of each callable: one warm-up each, then `repeats`
    rounds in which they alternate."""
    for f in callables.values():
        f()
    times = {name: [] for name in callables}
    for _ in range(repeats):
        for name, f in callables.items():
            t0 = time.perf_counter()
            f()
            times[name].append(time.perf_counter() - t0)
    return {name: float(np.median(t)) for name, t in times.items()}


def paired(fast: dict, peers: dict, repeats: int) -> dict[tuple[str, str], tuple[float, float]]:
    """{(fast path, peer): (its median seconds, the peer's)}, each pair measured by
    `interleaved` on its own: the two alternate and nothing else runs between them."""
    return {(f, p): tuple(interleaved({f: fast[f], p: peers[p]}, repeats).values()) for f in fast for p in peers}


# -- rows -----------------------------------------------------------------------------------
class Rows(list):
    """The table being built; `target(...)` for a target row, `info(...)` for the others."""

    def __init__(self, machine: str):
        super().__init__()
        self.machine = machine

    def target(self, target, path, metric, value, peer, peer_value, comparison, threshold, unit, note=""):
        """A target row: against a peer (ratio = value / peer_value vs threshold), or, with
        peer_value None, an absolute target (value vs threshold; ratio = value / threshold)."""
        if peer_value is None:
            measured, ratio = value, (value / threshold if threshold else np.nan)
            peer_value = np.nan
        else:
            measured = ratio = value / peer_value if peer_value and np.isfinite(peer_value) else np.nan
        reached = bool(np.isfinite(measured)) and bool(measured <= threshold if comparison == "<=" else measured >= threshold)
        self._add(target, path, metric, value, peer, peer_value, ratio, comparison, threshold, reached, unit, note)

    def info(self, target, path, metric, value, unit, note="", peer="", peer_value=np.nan):
        ratio = value / peer_value if np.isfinite(peer_value) and peer_value else np.nan
        self._add(target, path, metric, value, peer, peer_value, ratio, "", np.nan, pd.NA, unit, note)

    def missing(self, target, path, metric, peer, comparison, threshold, unit, reason):
        self._add(target, path, metric, np.nan, peer, np.nan, np.nan, comparison, threshold, False, unit, reason)

    def _add(self, *values):
        self.append(dict(zip(COLUMNS, (*values, self.machine))))

    def frame(self) -> pd.DataFrame:
        frame = pd.DataFrame(list(self), columns=list(COLUMNS))
        frame["reached"] = frame["reached"].astype("boolean")
        return frame


# -- the set-up shared by all targets ---------------------------------------------------------
class Setup:
    """Robot, layout, workloads and the peers' models, built once (not timed)."""

    def __init__(self, seed: int, budget: Budget):
        from bench.workloads import WorkloadSpec, generate, start_configurations
        from reference_impl import fast, load_robot
        from robots import get_robot_spec

        self.spec = get_robot_spec(ROBOT)
        self.robot = load_robot(self.spec.urdf)
        self.layout = fast.compile_layout(self.robot)
        self.budget, self.seed = budget, seed
        self.Q = generate(WorkloadSpec("random_configs", ROBOT, N, seed)).q
        self.reachable = generate(WorkloadSpec("reachable", ROBOT, N, seed))
        self.unreachable = generate(WorkloadSpec("unreachable", ROBOT, 1000, seed))
        self.q0 = start_configurations(ROBOT, "nominal", 1, seed)[0]
        self.numba_reason = fast.numba_status()
        self.nb = None if self.numba_reason else fast.numba_kernels()
        self.fast = fast

    def by_foot(self, workload):
        """[(frame, side, row indices)] of a target workload (targets alternate feet)."""
        frames = np.array(workload.frames)
        return [(foot, side, np.flatnonzero(frames == foot)) for side, foot in self.spec.feet.items()]


def _peer(name: str, spec):
    """A peer adapter, or the reason it cannot run."""
    from bench.adapters.base import AdapterUnavailable

    try:
        if name == "pinocchio":
            from bench.adapters.pinocchio_adapter import PinocchioAdapter as cls
        elif name == "pytorch_kinematics_cpu":
            from bench.adapters.pytorch_kinematics_adapter import PytorchKinematicsAdapter as cls
        else:
            from bench.adapters.placo_adapter import PlacoAdapter as cls
        return cls(spec), ""
    except AdapterUnavailable as exc:
        return None, str(exc)


# -- compile times --------------------------------------------------------------------------------
def first_call_times(s: Setup) -> dict:
    """Seconds of each kernel's first call in this process (its compilation), plus "single":
    the SingleCall built on the way. Only a fresh process measures compilation: see compile_rows."""
    times = s.nb.compile_all(s.layout, FRAME)
    foot_targets = s.reachable.targets[:2]
    constants = leg_constants(s, FRAME)
    t0 = time.perf_counter()
    s.nb.leg_ik_batch(constants, foot_targets)
    times["leg_ik_batch"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    s.nb.lm_batch_solve(s.layout, FRAME, foot_targets, s.q0)  # one kernel for both limits options
    times["lm_batch"] = time.perf_counter() - t0
    return times


def compile_times_in_fresh_process(seed: int) -> dict[str, float]:
    """first_call_times in a new Python process: the benchmark's earlier steps (or a test) may
    already have compiled the kernels in this one, and a cached kernel costs microseconds."""
    import json
    import subprocess

    script = ("import json; from bench import fast_targets as f; "
              f"t = f.first_call_times(f.Setup({int(seed)}, f.QUICK)); t.pop('single'); print(json.dumps(t))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def compile_rows(rows: Rows, s: Setup) -> None:
    if s.nb is None:
        rows.info("compile", "numba", "first-call compile time", np.nan, "s", s.numba_reason)
        return
    times = compile_times_in_fresh_process(s.seed)
    s.single = first_call_times(s).pop("single")  # this process's kernels, compiled before any timing
    for kernel, seconds in times.items():
        rows.info("compile", "numba", f"first-call compile time: {kernel}", seconds, "s",
                  "numba.njit, cache=False, measured in a fresh process: compiled once per process, "
                  "excluded from every timing")
    rows.info("compile", "numba", "first-call compile time: total", sum(times.values()), "s",
              "all kernels above")


def leg_constants(s: Setup, foot: str):
    from reference_impl.analytic import LegGeometry

    side = next(side for side, f in s.spec.feet.items() if f == foot)
    return s.fast.analytic_batch.LegConstants.from_geometry(
        LegGeometry.from_robot(s.robot, foot, s.spec.leg_joints[side]))


# -- FK and Jacobian ---------------------------------------------------------------------------------
def _recursive_fk(robot, q):
    robot.forward_kinematics(q)
    return (np.array([link.p for link in robot.links]), np.array([link.R for link in robot.links]))


def deviation_rows(rows: Rows, s: Setup) -> None:
    """max |fast − recursive reference| for FK (every link) and the sole Jacobian."""
    Q = s.Q[: s.budget.check_configs]
    ref = [_recursive_fk(s.robot, q) for q in Q]
    cols = s.layout.route_columns(FRAME)
    J_ref = []
    for q in Q:
        s.robot.forward_kinematics(q)
        J_ref.append(s.robot.jacobian(FRAME))
    J_ref = np.stack(J_ref)
    paths = {"numpy": (s.fast.fk_numpy.fk_batch, s.fast.fk_numpy.jacobian_batch)}
    if s.nb is not None:
        paths["numba"] = (s.nb.fk_batch, s.nb.jacobian_batch)
    for path, (fk, jac) in paths.items():
        p, R = fk(s.layout, Q)
        d_fk = max(max(np.abs(p[n] - pr).max(), np.abs(R[n] - Rr).max()) for n, (pr, Rr) in enumerate(ref))
        d_j = np.abs(jac(s.layout, Q, FRAME)[:, :, cols] - J_ref).max()
        note = f"{len(Q)} configurations; the issue's rule: ≤ 1e-12"
        rows.target("equality", path, "max |Δ| FK (every link) vs the recursive reference", d_fk, "", None,
                    "<=", 1e-12, "", note)
        rows.target("equality", path, f"max |Δ| Jacobian ({FRAME}) vs the recursive reference", d_j, "", None,
                    "<=", 1e-12, "", note)


def batched_rows(rows: Rows, s: Setup) -> None:
    pin, pin_reason = _peer("pinocchio", s.spec)
    pk, pk_reason = _peer("pytorch_kinematics_cpu", s.spec)
    fast, layout, Q = s.fast, s.layout, s.Q
    out_np = fast.fk_numpy.fk_batch(layout, Q)
    J_np, work = fast.fk_numpy.jacobian_batch(layout, Q, FRAME), fast.fk_numpy.soa_buffers(layout, N)
    fk = {"numpy": lambda: fast.fk_numpy.fk_batch(layout, Q, out=out_np)}
    jac = {"numpy": lambda: fast.fk_numpy.jacobian_batch(layout, Q, FRAME, out=J_np, work=work)}
    if s.nb is not None:
        out_nb, J_nb = s.nb.fk_batch(layout, Q), s.nb.jacobian_batch(layout, Q, FRAME)
        fk["numba"] = lambda: s.nb.fk_batch(layout, Q, out=out_nb)
        soles = list(s.spec.feet.values())
        out_soles = s.nb.fk_batch(layout, Q, links=soles)
        fk["numba, soles"] = lambda: s.nb.fk_batch(layout, Q, out=out_soles, links=soles)
        jac["numba"] = lambda: s.nb.jacobian_batch(layout, Q, FRAME, out=J_nb)
    peers_fk, peers_jac = {}, {}
    if pin is not None:
        model, data, pinocchio = pin.model, pin.data, pin.pin
        Qp = np.ascontiguousarray(pin.q_map.scatter(Q, model.nq))
        fid, lwa = pin.frame_id(FRAME), pinocchio.LOCAL_WORLD_ALIGNED

        def pin_fk():
            for q in Qp:
                pinocchio.framesForwardKinematics(model, data, q)

        def pin_jac():
            for q in Qp:
                pinocchio.computeFrameJacobian(model, data, q, fid, lwa)

        peers_fk["pinocchio"], peers_jac["pinocchio"] = pin_fk, pin_jac
    if pk is not None:
        torch = pk.torch
        th = pk._tensor(pk.q_map.scatter(Q, len(pk.joint_names)))

        def pk_fk():
            with torch.no_grad():
                pk.chain.forward_kinematics(th)

        peers_fk["pytorch_kinematics_cpu"] = pk_fk
    t_fk, t_jac = paired(fk, peers_fk, s.budget.repeats), paired(jac, peers_jac, s.budget.repeats)
    notes = {
        "numba": "compiled kernel, one thread, outputs into preallocated arrays (prefetched for writing)",
        "numpy": "structure-of-arrays numpy, outputs into preallocated arrays",
        "pinocchio": "Python loop of pin.framesForwardKinematics (all frames)",
        "pytorch_kinematics_cpu": "chain.forward_kinematics(th), float64 batch tensor, torch 1 thread",
    }
    for key, path, metric, extra in (
            ("numba", "numba", "time per configuration, FK of every link, every pose returned, N = 10 000", ""),
            ("numba, soles", "numba", "time per configuration, FK of every link, the 2 sole poses returned, N = 10 000",
             "; fk_batch(..., links=soles): the same computation, 2 of 15 poses written out"),
            ("numpy", "numpy", "time per configuration, FK of every link, every pose returned, N = 10 000", "")):
        for peer, threshold, reason in (("pinocchio", 1 / 3, pin_reason), ("pytorch_kinematics_cpu", 1 / 20, pk_reason)):
            if key not in fk:
                rows.missing("fk_batch", path, metric, peer, "<=", threshold, "s", s.numba_reason)
            elif peer not in peers_fk:
                rows.missing("fk_batch", path, metric, peer, "<=", threshold, "s", reason)
            else:
                mine, theirs = t_fk[(key, peer)]
                rows.target("fk_batch", path, metric, mine / N, peer, theirs / N, "<=", threshold, "s",
                            f"{notes[path]}{extra}; peer: {notes[peer]}; the two alternating")
    if "numba" in fk and "pinocchio" in peers_fk:
        together = interleaved({**fk, **peers_fk}, s.budget.repeats)
        rows.info("fk_batch", "numba", "time per configuration, FK of every link, every pose returned, N = 10 000, "
                  "rounds alternating with every FK of this table", together["numba"] / N, "s",
                  f"{notes['numba']}; between its rounds run {', '.join(k for k in together if k != 'numba')}, "
                  "whose memory traffic evicts its 14 MB output between rounds; "
                  f"peer: {notes['pinocchio']}", "pinocchio", together["pinocchio"] / N)
    for path in ("numba", "numpy"):
        metric = f"time per configuration, Jacobian of {FRAME}, N = 10 000"
        if path not in jac:
            rows.missing("jacobian_batch", path, metric, "pinocchio", "<=", 1 / 3, "s", s.numba_reason)
        elif "pinocchio" not in peers_jac:
            rows.missing("jacobian_batch", path, metric, "pinocchio", "<=", 1 / 3, "s", pin_reason)
        else:
            mine, theirs = t_jac[(path, "pinocchio")]
            rows.target("jacobian_batch", path, metric, mine / N, "pinocchio", theirs / N,
                        "<=", 1 / 3, "s", f"{notes[path]}, 6 × 12 with zero columns off the route; "
                        "peer: Python loop of pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED); the two alternating")
    # the lecture code itself, for scale (the plain vectorised batch.py and the recursion)
    t0 = time.perf_counter()
    s.robot.forward_kinematics_batch(Q)
    rows.info("fk_batch", "reference_impl.batch", "time per configuration, FK of every link, N = 10 000",
              (time.perf_counter() - t0) / N, "s", "the plain vectorised batch path (one run)")
    sample = Q[:1000]
    t0 = time.perf_counter()
    for q in sample:
        s.robot.forward_kinematics(q)
    rows.info("fk_batch", "recursive", "time per configuration, FK of every link", (time.perf_counter() - t0) / len(sample),
              "s", "the lecture's recursion, Robot.forward_kinematics, 1000 configurations (one run)")


def single_call_rows(rows: Rows, s: Setup) -> None:
    pin, pin_reason = _peer("pinocchio", s.spec)
    Q = s.Q[: s.budget.single_calls]
    metrics = {"fk": "time per call, FK of every link, one configuration from Python",
               "jacobian": f"time per call, Jacobian of {FRAME}, one configuration from Python"}
    if s.nb is None or pin is None:
        for op, metric in metrics.items():
            rows.missing(f"single_{op}", "numba", metric, "pinocchio", "<=", 1.0, "s", s.numba_reason or pin_reason)
        return
    one = s.single
    model, data, pinocchio = pin.model, pin.data, pin.pin
    Qp = np.ascontiguousarray(pin.q_map.scatter(Q, model.nq))
    fid, lwa = pin.frame_id(FRAME), pinocchio.LOCAL_WORLD_ALIGNED

    def loop(f, rows_):
        def run():
            for q in rows_:
                f(q)
        return run

    ffk, cfj = pinocchio.framesForwardKinematics, pinocchio.computeFrameJacobian
    t = {**paired({"fk_into": loop(one.fk_into, Q), "fk": loop(one.fk, Q)},
                  {"pin_fk": loop(lambda q: ffk(model, data, q), Qp)}, s.budget.repeats),
         **paired({"jacobian_into": loop(one.jacobian_into, Q), "jacobian": loop(one.jacobian, Q)},
                  {"pin_jac": loop(lambda q: cfj(model, data, q, fid, lwa), Qp)}, s.budget.repeats)}
    # the loop and lambda overhead is the same on both sides: report per call as measured
    n = len(Q)
    for op, calls, peer in (("fk", ("fk_into", "fk"), "pin_fk"), ("jacobian", ("jacobian_into", "jacobian"), "pin_jac")):
        for call in calls:
            form = (f"SingleCall.{call}(q): functools.partial around the kernel, result in its buffer"
                    if call.endswith("_into") else f"SingleCall.{call}(q): a Python method returning the buffer")
            peer_note = ("pin.framesForwardKinematics(model, data, q)" if op == "fk"
                         else "pin.computeFrameJacobian(model, data, q, id, LOCAL_WORLD_ALIGNED), returns a new 6 × 12 array")
            mine, theirs = t[(call, peer)]
            rows.target(f"single_{op}", "numba", metrics[op] + f" [{call}]", mine / n, "pinocchio", theirs / n,
                        "<=", 1.0, "s", f"{form}; peer: {peer_note}; both in a Python for-loop over {n} rows, "
                        "the two alternating")
    q = Q[:1]
    t0 = time.perf_counter()
    for _ in range(200):
        s.fast.fk_numpy.fk_batch(s.layout, q)
    rows.info("single_fk", "numpy", metrics["fk"], (time.perf_counter() - t0) / 200, "s",
              "fk_numpy.fk_batch on a batch of one (numpy's per-call overhead; 200 calls)")


# -- closed-form IK ------------------------------------------------------------------------------------
def analytic_rows(rows: Rows, s: Setup) -> None:
    from reference_impl import analytic

    from .robot_models import closed_form_leg
    from reference_impl.batch import rotation_angle_batch

    paths = {"numpy": s.fast.analytic_batch.leg_ik_batch}
    if s.nb is not None:
        paths["numba"] = s.nb.leg_ik_batch
    feet = s.by_foot(s.reachable)
    constants = {foot: leg_constants(s, foot) for foot, _, _ in feet}
    T = s.reachable.targets
    solves = {}
    for path, solve in paths.items():
        solves[path] = lambda solve=solve: [solve(constants[foot], T[idx]) for foot, _, idx in feet]
    geo = {foot: closed_form_leg(ROBOT, side) for foot, side, _ in feet}
    solves["reference_impl.analytic"] = lambda: [analytic.leg_ik_batch(geo[foot], T[idx], verify=False)
                                                 for foot, _, idx in feet]
    t = interleaved(solves, max(3, s.budget.repeats // 3))
    reference = {foot: out for (foot, _, _), out in zip(feet, solves["reference_impl.analytic"]())}
    for path in ("numba", "numpy"):
        metric = "exact solves per second, N = 10 000 sole targets (both feet)"
        if path not in paths:
            rows.missing("analytic_batch", path, metric, "", ">=", 1e6, "1/s", s.numba_reason)
            continue
        rows.target("analytic_batch", path, metric, N / t[path], "", None, ">=", 1e6, "1/s",
                    "closed form of reference_impl.analytic, the same branch order and pick; no FK check inside")
        outs = {foot: out for (foot, _, _), out in zip(feet, solves[path]())}
        pos, rot, dq, success = [], [], [], []
        for foot, _, idx in feet:
            out = outs[foot]
            Qf = np.tile(s.q0, (len(idx), 1))
            Qf[:, [s.robot.joint_index(j) for j in geo[foot].joints]] = out.q
            Tk = s.robot.forward_kinematics_batch(Qf)[:, s.robot.link_index(foot)]
            pos.append(np.linalg.norm(Tk[:, :3, 3] - T[idx][:, :3, 3], axis=1))
            rot.append(rotation_angle_batch(Tk[:, :3, :3], T[idx][:, :3, :3]))
            dq.append(np.abs(out.q - reference[foot].q).max())
            success.append(out.success)
        round_trip = max(np.concatenate(pos).max(), np.concatenate(rot).max())
        rows.target("analytic_batch", path, "FK round trip, max of position (m) and rotation (rad) error",
                    round_trip, "", None, "<=", 1e-10, "", "reference_impl.batch forward kinematics of the returned q")
        rows.info("analytic_batch", path, "success rate on reachable targets", 100 * np.concatenate(success).mean(), "%",
                  "reachable AND within the joint limits")
        rows.info("analytic_batch", path, "max |Δq| vs reference_impl.analytic.leg_ik_batch", max(dq), "rad",
                  "the same branch for every target; differences are rounding, largest near a straight knee")
        flags = [paths[path](constants[foot], s.unreachable.targets[idx]) for foot, _, idx in s.by_foot(s.unreachable)]
        wrong = sum(int(f.success.sum() + f.reachable.sum()) for f in flags)
        rows.target("analytic_batch", path, "unreachable targets flagged as successes or reachable",
                    wrong, "", None, "<=", 0.0, "count",
                    f"{len(s.unreachable)} targets at 1.05-1.5 × the reach bound (workload unreachable)")
    rows.info("analytic_batch", "reference_impl.analytic", "exact solves per second, N = 10 000 sole targets (both feet)",
              N / t["reference_impl.analytic"], "1/s", "the plain vectorised closed form (all 8 branches), verify=False")


# -- Levenberg-Marquardt ----------------------------------------------------------------------------------
RESTARTS = 30


def lm_rows(rows: Rows, s: Setup) -> None:
    from bench.adapters.base import IKSettings

    settings = IKSettings()  # 1e-10 m, 1e-10 rad, 100 iterations: the suite's default stopping rule
    tol = min(settings.position_tol, settings.rotation_tol)
    placo, placo_reason = _peer("placo", s.spec)
    feet = s.by_foot(s.reachable)
    T = s.reachable.targets
    paths = {"numpy": s.fast.lm_batch.lm_batch}
    if s.nb is not None:
        paths["numba"] = s.nb.lm_batch_solve
    # PlaCo: median full solve time on a sample, success by the reference FK
    placo_median, placo_note = np.nan, placo_reason
    if placo is not None:
        sample = np.linspace(0, N - 1, s.budget.placo_targets).astype(int)
        times, ok = [], []
        for i in sample:
            frame = s.reachable.frames[i]
            t0 = time.perf_counter()
            outcome = placo.ik(T[i], frame, s.q0, settings)
            times.append(time.perf_counter() - t0)
            ok.append(_judge(s, outcome.q, frame, T[i], tol))
        placo_median = float(np.median(times))
        placo_note = (f"median over {len(sample)} targets from the nominal posture; its success by the reference "
                      f"FK and joint limits: {100 * np.mean(ok):.2f} %")
        rows.info("lm", "placo", "success rate (reference FK, 1e-10, joint limits)", 100 * np.mean(ok), "%",
                  f"{len(sample)} targets; KinematicsSolver frame task, solve(True) + update_kinematics, ≤ 100 steps")
    for path in ("numba", "numpy"):
        if path not in paths:
            for metric in ("success rate from the nominal posture", "time per target, batched"):
                rows.missing("lm", path, metric, "placo" if "time" in metric else "", "<=" if "time" in metric else ">=",
                             1.0 if "time" in metric else 99.9, "s" if "time" in metric else "%", s.numba_reason)
            continue
        for limits in LM_VARIANTS:
            _lm_variant_rows(rows, s, path, paths[path], limits, settings, feet, placo_median, placo_note,
                             placo_reason)
    path = "numba" if "numba" in paths else "numpy"
    for limits in LM_VARIANTS:
        _other_seed_rows(rows, s, path, paths[path], limits, settings)


LM_VARIANTS = {  # limits policy (reference_impl.ik_limits) -> (label in the metric, what it is)
    None: ("", "ik.py's LM (same W_E, w̄, ‖e‖ < 1e-10, 100 iterations), limits checked afterwards as in "
               "the lecture"),
    InteriorLimits(): (", limits=\"interior\"", "ik_limits.InteriorLimits: the joint-limit-aware LM (log barrier + "
                       "rotation-weight ramp + bias fade; not the lecture's), ‖e‖ < 1e-10, 100 iterations"),
    FallbackLimits(): (", limits=\"fallback\"", "ik_limits.FallbackLimits: ik.py's LM, then InteriorLimits for the "
                       "targets whose answer failed, from the same nominal posture (no other start; not the "
                       "lecture's), ‖e‖ < 1e-10, ≤ 100 iterations each"),
}
def _lm_options(settings, limits) -> dict:
    """The batched LM's keyword options for the suite's stopping rule and a limits policy."""
    return dict(tol=min(settings.position_tol, settings.rotation_tol), max_iter=settings.max_iter, limits=limits)


OTHER_SEEDS = 5  # workload seeds seed + 1 ... seed + 5: how much a success rate moves with the sample


def _other_seed_rows(rows: Rows, s: Setup, path, solve, limits, settings) -> None:
    """The one-start success rate of an LM variant on OTHER_SEEDS other samples of 10 000
    reachable targets (informational: the target is judged on the suite's sample)."""
    from bench.workloads import WorkloadSpec, generate

    label, _ = LM_VARIANTS[limits]
    options = _lm_options(settings, limits)
    seeds = [s.seed + k for k in range(1, OTHER_SEEDS + 1)]
    rates = []
    for seed in seeds:
        workload = generate(WorkloadSpec("reachable", ROBOT, N, seed))
        success = [solve(s.layout, foot, workload.targets[idx], s.q0, **options).success
                   for foot, _, idx in s.by_foot(workload)]
        rates.append(100 * np.concatenate(success).mean())
    rows.info("lm", path, f"success rate from the nominal posture (one start){label}, lowest of {OTHER_SEEDS} "
              "other samples", min(rates), "%", "samples of 10 000 reachable targets at seeds "
              + ", ".join(f"{seed}: {rate:.2f} %" for seed, rate in zip(seeds, rates)))


def _lm_variant_rows(rows: Rows, s: Setup, path, solve, limits, settings, feet, placo_median, placo_note,
                     placo_reason) -> None:
    """Success, batched time, latency and the restart variant of one LM variant on one path."""
    label, what = LM_VARIANTS[limits]
    T, options = s.reachable.targets, _lm_options(settings, limits)

    def batch():
        return [solve(s.layout, foot, T[idx], s.q0, **options) for foot, _, idx in feet]

    t = interleaved({"lm": batch}, s.budget.lm_repeats)["lm"]
    results = batch()
    success = np.concatenate([r.success for r in results])
    iterations = np.concatenate([r.iterations for r in results])
    rows.target("lm", path, f"success rate from the nominal posture (one start){label}", 100 * success.mean(), "",
                None, ">=", 99.9, "%", f"{what}; success = converged AND within the joint limits; "
                + _failures(results))
    metric = f"time per target, batched over 10 000 targets{label}"
    if np.isfinite(placo_median):
        rows.target("lm", path, metric, t / N, "placo", placo_median, "<=", 1.0, "s",
                    f"median iterations {np.median(iterations):g}; peer: {placo_note}")
    else:
        rows.missing("lm", path, metric, "placo", "<=", 1.0, "s", placo_reason)
    # single-target latency
    sample = np.linspace(0, N - 1, s.budget.latency_targets if path == "numba" else s.budget.latency_targets // 5)
    latency = []
    for i in sample.astype(int):
        frame = s.reachable.frames[i]
        t0 = time.perf_counter()
        solve(s.layout, frame, T[i:i + 1], s.q0, **options)
        latency.append(time.perf_counter() - t0)
    rows.info("lm", path, f"single-target latency (median){label}", float(np.median(latency)), "s",
              f"{len(sample)} targets solved one call each", peer="placo", peer_value=placo_median)
    # restarts
    t0 = time.perf_counter()
    restarted = [s.fast.lm_batch.with_restarts(solve, s.layout, foot, T[idx], s.q0, RESTARTS, seed=s.seed, **options)
                 for foot, _, idx in feet]
    t_restart = time.perf_counter() - t0
    success_r = np.concatenate([r.success for r, _ in restarted])
    starts = np.concatenate([n for _, n in restarted])
    rows.target("lm", path, f"success rate, nominal start + ≤ {RESTARTS} random restarts{label}",
                100 * success_r.mean(), "", None, ">=", 99.9, "%",
                f"a variant of the target (restarts are not one start): failed targets restart from seeded random "
                f"configurations inside the limits; mean starts {starts.mean():.3f}, max {starts.max()}; "
                + _failures([r for r, _ in restarted]))
    if np.isfinite(placo_median):
        rows.target("lm", path, f"time per target, nominal start + ≤ {RESTARTS} random restarts{label}",
                    t_restart / N, "placo", placo_median, "<=", 1.0, "s", "one run")


def _failures(results) -> str:
    converged = np.concatenate([r.converged for r in results])
    within = np.concatenate([r.within_limits for r in results])
    return (f"failures: {100 * (converged & ~within).mean():.2f} % converged outside the joint limits, "
            f"{100 * (~converged).mean():.2f} % not converged")


def _judge(s: Setup, q, frame: str, target, tol: float) -> bool:
    """Independent check: reference FK within tol (m and rad) and joints within limits (1e-6 rad)."""
    from reference_impl.rotation import rotation_angle

    s.robot.forward_kinematics(q)
    T = s.robot.transform(frame)
    lower, upper = s.robot.joint_limits
    inside = bool(np.all(q >= lower - 1e-6) and np.all(q <= upper + 1e-6))
    return (inside and np.linalg.norm(T[:3, 3] - target[:3, 3]) <= tol
            and rotation_angle(T[:3, :3], target[:3, :3]) <= tol)


# -- the step -------------------------------------------------------------------------------------------
def evaluate_fast_targets(out_dir, quick: bool = False, seed: int | None = None,
                          metadata: dict | None = None) -> pd.DataFrame:
    """Measure every fast-path target side by side in this process; write
    out_dir/fast_targets.csv (+ .meta.json) and out_dir/fast_targets.md; return the table."""
    from bench.results import cpu_model, run_metadata, write_table

    if seed is None:
        from bench.cli import DEFAULT_SEED

        seed = DEFAULT_SEED
    budget = QUICK if quick else FULL
    out = Path(out_dir)
    started = time.perf_counter()
    numba_imported_before = "numba" in sys.modules
    t0 = time.perf_counter()
    setup = Setup(seed, budget)
    import_s = time.perf_counter() - t0
    rows = Rows(cpu_model())
    with single_thread() as torch_threads:
        if setup.nb is not None and not numba_imported_before:
            rows.info("compile", "numba", "set-up incl. importing numba and generating the workloads", import_s, "s",
                      "not in any timing")
        compile_rows(rows, setup)
        deviation_rows(rows, setup)
        batched_rows(rows, setup)
        single_call_rows(rows, setup)
        analytic_rows(rows, setup)
        lm_rows(rows, setup)
    frame = rows.frame()
    meta = dict(metadata or run_metadata(seed=seed, profile="quick" if quick else "full", step="fast_targets"))
    meta.update({
        "budget": budget.__dict__, "N": N, "frame": FRAME, "robot": ROBOT,
        "threads": {"numba": "no parallel kernels (1 thread)", "torch_before": torch_threads, "torch_during": 1,
                    "numpy_fast_paths": "no multithreaded BLAS calls"},
        "numba": setup.numba_reason or "available", "elapsed_s": time.perf_counter() - started,
    })
    write_table(frame, out / "fast_targets.csv", meta)
    (out / "fast_targets.md").write_text(markdown(frame, meta), encoding="utf-8")
    return frame


TABLE_COLUMNS = {"target": "target", "path": "path", "metric": "metric", "value": "value", "peer": "peer",
                 "peer_value": "peer value", "ratio": "ratio", "needed": "target ratio", "reached": "reached",
                 "note": "note"}


def markdown(frame: pd.DataFrame, meta: dict, heading: str = "#") -> str:
    """The target rows as a markdown table (pandas to_markdown), with the machine and the settings."""
    judged = frame[frame["reached"].notna()]
    fmt = lambda v: "" if pd.isna(v) else f"{v:.4g}"  # noqa: E731
    table = pd.DataFrame({
        "target": judged["target"], "path": judged["path"], "metric": judged["metric"],
        "value": [f"{fmt(v)} {u}".strip() for v, u in zip(judged["reference_value"], judged["unit"].astype(object).fillna(""))],
        "peer": judged["peer"].astype(object).fillna(""), "peer_value": judged["peer_value"].map(fmt),
        "ratio": judged["ratio"].map(fmt),
        "needed": [f"{c} {fmt(t)}" for c, t in zip(judged["comparison"], judged["threshold"])],
        "reached": ["yes" if bool(r) else "NOT reached" for r in judged["reached"]],
        "note": judged["note"].astype(object).fillna(""),
    }).rename(columns=TABLE_COLUMNS)
    table = table.map(lambda v: v.replace("|", "\\|") if isinstance(v, str) else v)  # keep the table intact
    machine = meta.get("cpu", frame["machine"].iloc[0] if len(frame) else "")
    lines = [
        f"{heading} Fast-path targets (OP3 legs, float64)",
        "",
        f"Machine: {machine}, {meta.get('cpu_count', '')} cores; one thread everywhere "
        f"(torch.set_num_threads(1)); {meta.get('utc_date', '')}; profile {meta.get('profile', '')}. "
        "Regenerate: `python -m bench run` (step `fast_targets`).",
        "",
        table.to_markdown(index=False),
        "",
        "Compile times and other informational rows: fast_targets.csv (rows with an empty `reached`).",
        "",
    ]
    return "\n".join(lines)


def report_section(out_dir) -> str:
    """REPORT.md's section, rebuilt from fast_targets.csv and its metadata."""
    from bench.results import read_metadata, read_table

    path = Path(out_dir) / "fast_targets.csv"
    if not path.is_file():
        return "## Fast-path targets\n\nNot run: `python -m bench fast_targets` writes fast_targets.csv.\n"
    frame = read_table(path)
    return markdown(frame, read_metadata(path), heading="##")


def run_step(ctx) -> list[Path]:
    """The benchmark CLI's step: evaluate_fast_targets into ctx.out with the run's profile and seed."""
    # The full repeat counts in both profiles: about a minute, and medians of 15 rounds are
    # steadier on a shared machine than of 5.
    evaluate_fast_targets(ctx.out, quick=False, seed=ctx.seed, metadata=ctx.metadata("fast_targets"))
    out = Path(ctx.out)
    return [out / "fast_targets.csv", out / "fast_targets.md"]
