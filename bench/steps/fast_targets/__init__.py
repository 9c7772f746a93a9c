"""The fast-path targets, measured side by side per robot: results/fast_targets.csv (+ .md).

    from bench.steps.fast_targets import FastSizes, evaluate_fast_targets
    frame = evaluate_fast_targets("results", ["op3"], ["reference_fast_numba", "pinocchio"], FastSizes())

What is compared with what, the needed value and its direction are data: one [[target]]
of bench/steps/fast_targets/fast_targets.toml per row of the table. Each target is measured on every robot of
the run whose libraries (the fast path and its peer) are selected; a target whose library
is not selected is left out (the step prints which). A target that cannot run on a robot
keeps its row with the reason as status: "not installed: numba", "not applicable: <why>"
(the closed form on a leg without Kajita's structure), "not supported: position-only leg"
(the fast LM's stopping rule is the 6-D ‖e‖ < tol).

fast_targets.csv is in the long schema of bench/results.py. A target `<id>` writes, keyed
by robot, the rows `<id>:value` (library: the fast path), `<id>:peer_value` (library: the
peer), `<id>:ratio` (value / peer value), `<id>:needed` (the threshold; its note is the
direction) and `<id>:reached` (1 or 0). A target of scope "legs_only" on a robot with more
than its legs (a whole humanoid) has no needed/reached rows: it is informational there.
Other rows (plain metrics) are informational: compile times, the write bandwidth, bytes per
configuration, success rates of the peers, the Toolbox's variants.

Measurement (bench/measure/paired.py, the garbage collector off):
  * N = FastSizes.configs random configurations and as many reachable sole targets
    (alternating feet), at the run's seed; the peers' single solves on a sample of
    FastSizes.peer_targets of those targets.
  * A fast path and its peer alternate, round after round, nothing else between them
    (`interleaved`); the median round is reported. Single-target latencies alternate
    per target (`alternating_calls`).
  * One thread everywhere: no numba parallelism, torch.set_num_threads(1) (bench/measure/threads.py).
  * Batched outputs go into preallocated arrays (like Pinocchio's Data). Writing every
    link's pose costs L × 12 doubles per configuration; beside those rows the step
    measures this machine's write bandwidth (numpy filling a buffer of the same size),
    the bound it sets on that output.
  * Peers as their users call them: a Python loop of pin.framesForwardKinematics (every
    frame) or pin.forwardKinematics + pin.updateFramePlacement (the soles) and
    pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED); chain.forward_kinematics(th) of
    pytorch-kinematics on one float64 batch tensor (frame_indices for the soles); PlaCo's
    and the Robotics Toolbox's IK through their adapters' ik(), one target per call,
    judged by the suite's independent check (bench.steps.ik.protocol.judge) at the LM's tolerance.
  * numba's first-call compile times are measured in a fresh process (compiled once per
    process, never inside a timing).
  * The multi-start LM (lm_fallback_restarts) is called as the IK protocol calls it: ik(), one
    target per call, the protocol's seeds; its time is compared with the fastest peer that
    reaches options.peer_success % on the same targets (peer "fastest_peer": the rows name it).
  * The single-target latency is one SingleSolve.solve call from Python, each call timed
    alone, the answers checked afterwards; its breakdown rows (single_solve_breakdown_*) say
    where the time goes (docs/fast_paths.md).
  * The tracking target reads tracking_summary.csv of the same results folder (the tracking
    step's); without it, its row says "not measured: the tracking step did not run".
"""

from __future__ import annotations

import sys
import time
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from ...adapters.base import IKSettings
from ...results import STATUS_OK, summary_frame, summary_row
from ...measure.threads import single_thread
from ...measure.paired import alternating_calls, interleaved

TARGETS_FILE = Path(__file__).with_name("fast_targets.toml")
NUMBA = "reference_fast_numba"
PARTS = ("value", "peer_value", "ratio", "needed", "reached")
# a target's peer that the measure picks among the selected libraries (its rows name the one picked)
CHOSEN_PEERS = ("fastest_peer",)
DIRECTIONS = ("<=", ">=")
# The LM targets' stopping rule: the suite's default IKSettings (its tolerance in m and rad, its max_iter)
LM_TOL = min(IKSettings().position_tol, IKSettings().rotation_tol)
LM_MAX_ITER = IKSettings().max_iter


# -- the targets table ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Target:
    """One [[target]] of fast_targets.toml (see its header for the fields)."""

    id: str
    measure: str
    path: str
    peer: str
    compare: str
    direction: str
    needed: float
    unit: str
    what: str
    scope: str = "all"
    options: dict = field(default_factory=dict)
    robots: list = field(default_factory=list)  # measured only on these robots (empty: every robot)

    @property
    def libraries(self) -> tuple[str, ...]:
        return (self.path, self.peer) if self.peer else (self.path,)


def load_targets(path: Path = TARGETS_FILE) -> tuple[list[Target], dict]:
    """The targets of a thresholds file and its other tables ({"rtb": {...}}); ValueError naming
    the file, target and field of a malformed entry."""
    with Path(path).open("rb") as handle:
        data = tomllib.load(handle)
    targets, seen = [], set()
    for n, entry in enumerate(data.pop("target", [])):
        where = f"{path}: target {entry.get('id', n)!r}"
        unknown = set(entry) - set(Target.__dataclass_fields__)
        if unknown:
            raise ValueError(f"{where}: unknown field(s) {sorted(unknown)}")
        try:
            target = Target(**entry)
        except TypeError as exc:
            raise ValueError(f"{where}: {exc}") from None
        problems = [f"measure {target.measure!r} is not one of {sorted(MEASURES)}"] * (target.measure not in MEASURES)
        problems += [f"direction {target.direction!r} is not one of {DIRECTIONS}"] * (target.direction not in DIRECTIONS)
        problems += [f"compare {target.compare!r} is not 'ratio' or 'value'"] * (target.compare not in ("ratio", "value"))
        problems += ["compare 'ratio' needs a peer"] * (target.compare == "ratio" and not target.peer)
        problems += [f"scope {target.scope!r} is not 'all' or 'legs_only'"] * (target.scope not in ("all", "legs_only"))
        problems += [f"id {target.id!r} is repeated"] * (target.id in seen)
        problems += ["needed must be a number"] * (not isinstance(target.needed, (int, float)))
        if problems:
            raise ValueError(f"{where}: " + "; ".join(problems))
        seen.add(target.id)
        targets.append(target)
    return targets, data


def judge(target: Target, value: float, peer_value: float) -> tuple[float, bool]:
    """(the compared number, reached): value / peer_value for a ratio target, else value,
    against target.needed in target.direction. A NaN is never reached."""
    if target.compare == "ratio":
        compared = value / peer_value if peer_value else (np.inf if value else np.nan)
    else:
        compared = value
    if not np.isfinite(compared) and not (np.isinf(compared) and target.direction == ">="):
        return float(compared), False
    return float(compared), bool(compared <= target.needed if target.direction == "<=" else compared >= target.needed)


# -- sizes ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FastSizes:
    """Sizes of one run of the step (from the run's Profile: fast_configs, fast_repeats,
    fast_peer_targets)."""

    configs: int = 10_000  # N: configurations and reachable targets
    repeats: int = 15  # rounds of every batched timing (the LM: a third of them, at least 1)
    peer_targets: int = 500  # targets each slow peer (PlaCo, the Toolbox) solves one by one
    check_configs: int = 500  # configurations compared with the recursive reference
    unreachable: int = 1000  # unreachable targets the closed form must flag

    @classmethod
    def from_profile(cls, profile) -> FastSizes:
        return cls(configs=profile.fast_configs, repeats=profile.fast_repeats, peer_targets=profile.fast_peer_targets,
                   check_configs=min(500, profile.fast_configs), unreachable=min(1000, profile.fast_configs))

    @property
    def lm_repeats(self) -> int:
        return max(1, self.repeats // 3)


# -- rows of one robot ------------------------------------------------------------------------------
class Unavailable(Exception):
    """A target cannot be measured on this robot; str() is the row's status."""


class Rows(list):
    """The long-schema rows of the step: target rows (`target_rows`) and informational rows (`info`)."""

    def info(self, library, robot, operation, metric, value, unit, *, status=STATUS_OK, **keys):
        from ...results import adapter_library_version, distribution_versions

        version = distribution_versions(("numpy",))["numpy"] if library == "numpy" else adapter_library_version(library)
        self.append(summary_row(library=library, library_version=version, robot=robot, operation=operation,
                                metric=metric, value=value, unit=unit, status=status, **keys))

    def target_rows(self, target: Target, robot: str, measured: Measured | None, status: str = STATUS_OK,
                    judged: bool = True) -> None:
        """The rows of one target on one robot (only `<id>:value`, NaN, when status is not ok)."""
        keys = dict(operation=target.measure, method=_method(target), setting=measured.setting if measured else "")
        if measured is not None:
            keys.update(workload=measured.workload, start_policy=measured.start_policy)
        if status != STATUS_OK:
            self.info(target.path, robot, metric=f"{target.id}:value", value=np.nan, unit=target.unit,
                      status=status, note=target.what, **keys)
            return
        note = target.what + (f"; {measured.note}" if measured.note else "")
        if not judged:
            note += "; informational on this robot (more than its legs: the output is bound by memory writes)"
        self.info(target.path, robot, metric=f"{target.id}:value", value=measured.value, unit=target.unit, note=note,
                  **keys)
        if target.peer:
            self.info(measured.peer_name or target.peer, robot, metric=f"{target.id}:peer_value", value=measured.peer_value,
                      unit=target.unit, note=measured.peer_note, **keys)
        compared, reached = judge(target, measured.value, measured.peer_value)
        if target.compare == "ratio":
            self.info(target.path, robot, metric=f"{target.id}:ratio", value=compared, unit="ratio",
                      note=f"{target.path} / {measured.peer_name or target.peer}", **keys)
        if judged:
            unit = "ratio" if target.compare == "ratio" else target.unit
            self.info(target.path, robot, metric=f"{target.id}:needed", value=target.needed, unit=unit,
                      note=target.direction, **keys)
            self.info(target.path, robot, metric=f"{target.id}:reached", value=float(reached), unit="",
                      note="1: reached, 0: not reached", **keys)


def _method(target: Target) -> str:
    """The method column: the target's options, e.g. "frames=soles" or "limits=fallback, restarts=30"."""
    return ", ".join(f"{k}={v}" for k, v in sorted(target.options.items()))


@dataclass
class Measured:
    """What a measure returns: the path's value, the peer's (NaN for an absolute target), notes."""

    value: float
    peer_value: float = np.nan
    note: str = ""
    peer_note: str = ""
    setting: str = ""
    workload: str = ""
    start_policy: str = ""
    peer_name: str = ""  # the peer measured, when the target's peer is a choice ("fastest_peer")


# -- one robot ----------------------------------------------------------------------------------------
class RobotCase:
    """A robot of the run: its spec, reference robot, workloads and adapters, built on first use."""

    def __init__(self, robot: str, sizes: FastSizes, seed: int, rows: Rows, rtb_methods=(), frames=(),
                 libraries=(), out_dir=None):
        from robots import SIDES, get_robot_spec

        from ...robot_models import closed_form_unavailable, reference_robot

        self.name, self.sizes, self.seed, self.rows = robot, sizes, seed, rows
        self.libraries, self.out_dir = tuple(libraries), out_dir
        self.spec = get_robot_spec(robot)
        self.robot = reference_robot(robot)
        self.legs_only = set(self.robot.joint_names) == set(self.spec.joint_names)
        self.full_pose = all(self.spec.full_pose(side) for side in SIDES)
        self.closed_form = closed_form_unavailable(robot)
        self.rtb_methods = tuple(rtb_methods)
        self.left = self.spec.feet["left"]
        # the soles, and the frames the user asked for (--frames) that this robot has
        self.soles = list(dict.fromkeys([*self.spec.feet.values(),
                                         *(f for f in frames if f in self.robot.link_names)]))
        self._adapters: dict[str, object] = {}
        self._cache: dict = {}

    # -- adapters ------------------------------------------------------------------------
    def adapter(self, name: str):
        """The adapter `name` for this robot (bench.adapters.open_adapter, built once), or
        Unavailable with the reason: why it cannot open, or "not available" for a name the
        registry does not hold."""
        from ...adapters import ADAPTERS, open_adapter

        if name not in self._adapters:
            if name not in ADAPTERS:
                self._adapters[name] = Unavailable(f"not available: no adapter {name!r} in this installation")
            else:
                adapter, why = open_adapter(name, self.spec)
                self._adapters[name] = adapter if adapter is not None else Unavailable(why)
        adapter = self._adapters[name]
        if isinstance(adapter, Unavailable):
            raise adapter
        return adapter

    def fast(self, name: str) -> FastPath:
        return FastPath(self.adapter(name))

    # -- workloads -----------------------------------------------------------------------
    @cached_property
    def Q(self) -> np.ndarray:
        from ...workloads import WorkloadSpec, generate

        return generate(WorkloadSpec("random_configs", self.name, self.sizes.configs, self.seed)).q

    @cached_property
    def reachable(self):
        from ...workloads import WorkloadSpec, generate

        return generate(WorkloadSpec("reachable", self.name, self.sizes.configs, self.seed))

    @cached_property
    def unreachable(self):
        from ...workloads import WorkloadSpec, generate

        return generate(WorkloadSpec("unreachable", self.name, self.sizes.unreachable, self.seed))

    @cached_property
    def q0(self) -> np.ndarray:
        from ...workloads import start_configurations

        return start_configurations(self.name, "nominal", 1, self.seed)[0]

    @cached_property
    def sample(self) -> np.ndarray:
        """Indices of the reachable targets each slow peer solves (spread over the workload)."""
        n = min(self.sizes.peer_targets, self.sizes.configs)
        return np.unique(np.linspace(0, self.sizes.configs - 1, n).astype(int))

    def by_foot(self, workload):
        """[(frame, side, row indices)] of a target workload (targets alternate feet)."""
        frames = np.array(workload.frames)
        return [(foot, side, np.flatnonzero(frames == foot)) for side, foot in self.spec.feet.items()]

    def once(self, key, compute):
        """compute() the first time key is asked for on this robot, the stored result after."""
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]


class FastPath:
    """The public calls of one fast adapter (reference_fast_numba or reference_fast_numpy) a target times."""

    def __init__(self, adapter):
        from ...adapters.reference_fast import ReferenceFastNumbaAdapter

        self.adapter = adapter
        self.numba = isinstance(adapter, ReferenceFastNumbaAdapter)
        self.fk_batch, self.jacobian_batch = adapter.poses_batch, adapter.jacobians_into
        self.leg_ik, self.route_columns = adapter.leg_ik_raw, adapter.route_columns

    def lm_solve(self, foot: str, targets, q0, limits: str, restarts: int = 0, seed: int = 0):
        """The batched LM of this path on targets of one foot (LMBatchResult); limits names the
        policy as the targets table does (reference_fast.LIMITS_POLICIES)."""
        return self.adapter.lm_batch_solve(foot, targets, q0, limits, restarts, seed, tol=LM_TOL, max_iter=LM_MAX_ITER)


# -- measures: one function per `measure` of the targets table ---------------------------------------------
def _recursive_fk(robot, q):
    robot.forward_kinematics(q)
    return np.array([link.p for link in robot.links]), np.array([link.R for link in robot.links])


def fk_deviation(case: RobotCase, target: Target) -> Measured:
    """max |p_fast − p_ref|, |R_fast − R_ref| over every link, against Robot.forward_kinematics."""
    path, Q = case.fast(target.path), case.Q[: case.sizes.check_configs]
    p, R = path.fk_batch(Q)
    deviation = 0.0
    for n, q in enumerate(Q):
        p_ref, R_ref = _recursive_fk(case.robot, q)
        deviation = max(deviation, np.abs(p[n] - p_ref).max(), np.abs(R[n] - R_ref).max())
    return Measured(float(deviation), note=f"{len(Q)} configurations", setting=str(len(Q)), workload="random_configs")


def jacobian_deviation(case: RobotCase, target: Target) -> Measured:
    """max |J_fast − J_ref| of both soles against Robot.jacobian (route columns)."""
    path, Q = case.fast(target.path), case.Q[: case.sizes.check_configs]
    deviation = 0.0
    for sole in case.soles:
        J = path.jacobian_batch(Q, sole)[:, :, path.route_columns(sole)]
        for n, q in enumerate(Q):
            case.robot.forward_kinematics(q)
            deviation = max(deviation, np.abs(J[n] - case.robot.jacobian(sole)).max())
    return Measured(float(deviation), note=f"{len(Q)} configurations", setting=str(len(Q)), workload="random_configs")


def _pinocchio(case: RobotCase):
    pin = case.adapter("pinocchio")
    return (pin, *pin.native_inputs(case.Q))


def _pinocchio_fk(case: RobotCase, frames: str):
    """(callable, note): the user's loop of Pinocchio FK over the configurations."""
    pin, pinocchio, model, data, Qp = _pinocchio(case)
    if frames == "every_link":
        def run():
            for q in Qp:
                pinocchio.framesForwardKinematics(model, data, q)
        return run, "Python loop of pin.framesForwardKinematics (every frame)"
    ids = [pin.frame_id(f) for f in case.soles]

    def run_soles():
        for q in Qp:
            pinocchio.forwardKinematics(model, data, q)
            for i in ids:
                pinocchio.updateFramePlacement(model, data, i)
    return run_soles, "Python loop of pin.forwardKinematics + pin.updateFramePlacement of the two soles"


def _pytorch_fk(case: RobotCase, frames: str):
    torch, chain, th = case.adapter("pytorch_kinematics_cpu").native_inputs(case.Q)
    indices = None if frames == "every_link" else chain.get_frame_indices(*case.soles)

    def run():
        with torch.no_grad():
            chain.forward_kinematics(th, frame_indices=indices)
    return run, ("chain.forward_kinematics(th" + (")" if indices is None else ", frame_indices=the soles)")
                 + ", float64 batch tensor, torch on 1 thread")


PEER_FK = {"pinocchio": _pinocchio_fk, "pytorch_kinematics_cpu": _pytorch_fk}


def _peer_of(table: dict, target: Target):
    if target.peer not in table:
        raise ValueError(f"{TARGETS_FILE}: target {target.id!r}: measure {target.measure!r} has no peer "
                         f"{target.peer!r}; it knows {sorted(table)}")
    return table[target.peer]


def fk_batch(case: RobotCase, target: Target) -> Measured:
    """Seconds per configuration of the batched FK (options.frames: every_link | soles)
    against the peer's, the two alternating."""
    frames = target.options.get("frames", "every_link")
    peer_fk = _peer_of(PEER_FK, target)
    path, Q, N = case.fast(target.path), case.Q, case.sizes.configs
    if frames == "soles":
        if not path.numba:
            raise Unavailable(f"not supported: {target.path} has no FK of selected links")
        out = path.fk_batch(Q, links=case.soles)
        fast = lambda: path.fk_batch(Q, out=out, links=case.soles)  # noqa: E731
    elif frames == "every_link":
        out = path.fk_batch(Q)
        fast = lambda: path.fk_batch(Q, out=out if path.numba else None)  # noqa: E731
    else:
        raise ValueError(f"{TARGETS_FILE}: target {target.id!r}: frames {frames!r} is not every_link or soles")
    peer, peer_note = peer_fk(case, frames)
    t = interleaved({"fast": fast, "peer": peer}, case.sizes.repeats)
    note = "outputs into preallocated arrays, one thread; the two alternating"
    if frames == "every_link":
        note += "; " + memory_note(case, target.path)
    else:
        note += "; frames " + ", ".join(case.soles)
    return Measured(t["fast"] / N, t["peer"] / N, note, peer_note, setting=str(N), workload="random_configs")


def jacobian_batch(case: RobotCase, target: Target) -> Measured:
    """Seconds per configuration of the batched left-sole Jacobian against Pinocchio's loop."""
    _peer_of({"pinocchio": None}, target)
    path, Q, N, frame = case.fast(target.path), case.Q, case.sizes.configs, case.left
    out = path.jacobian_batch(Q, frame)
    fast = lambda: path.jacobian_batch(Q, frame, out=out if path.numba else None)  # noqa: E731
    pin, pinocchio, model, data, Qp = _pinocchio(case)
    fid, lwa = pin.frame_id(frame), pinocchio.LOCAL_WORLD_ALIGNED

    def peer():
        for q in Qp:
            pinocchio.computeFrameJacobian(model, data, q, fid, lwa)

    t = interleaved({"fast": fast, "peer": peer}, case.sizes.repeats)
    bound = jacobian_write_note(case, target.path, frame)
    return Measured(t["fast"] / N, t["peer"] / N, f"frame {frame}; outputs into a preallocated array; alternating; "
                    + bound,
                    f"Python loop of pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED), frame {frame}",
                    setting=str(N), workload="random_configs")


def single_call(case: RobotCase, target: Target) -> Measured:
    """Seconds per call of kernels_numba.SingleCall (options.call) from a Python loop, against
    Pinocchio's call of the same kind in the same loop."""
    _peer_of({"pinocchio": None}, target)
    call = target.options["call"]
    path = case.fast(target.path)
    if not path.numba:
        raise Unavailable(f"not supported: {target.path} has no single-call kernels")
    one = path.adapter.single_call(case.left)
    pin, pinocchio, model, data, Qp = _pinocchio(case)
    Q, N = case.Q, case.sizes.configs
    if call.startswith("fk"):
        peer_call, peer_note = (lambda q: pinocchio.framesForwardKinematics(model, data, q),
                                "pin.framesForwardKinematics(model, data, q)")
    else:
        fid, lwa = pin.frame_id(case.left), pinocchio.LOCAL_WORLD_ALIGNED
        peer_call, peer_note = (lambda q: pinocchio.computeFrameJacobian(model, data, q, fid, lwa),
                                "pin.computeFrameJacobian(model, data, q, id, LOCAL_WORLD_ALIGNED), a new array")
    mine = getattr(one, call)

    def loop(f, rows):
        def run():
            for q in rows:
                f(q)
        return run

    t = interleaved({"fast": loop(mine, Q), "peer": loop(peer_call, Qp)}, case.sizes.repeats)
    return Measured(t["fast"] / N, t["peer"] / N, f"a Python for-loop over {N} configurations; alternating",
                    peer_note + ", the same loop", setting="1", workload="random_configs")


# -- memory ---------------------------------------------------------------------------------------------
def write_bandwidth(case: RobotCase) -> float:
    """Bytes per second numpy writes into a buffer the size of the every-link FK output (one
    row per robot; the buffer is touched once before timing)."""
    def measure():
        buffer = np.empty((case.sizes.configs, len(case.robot.links), 12))
        t = interleaved({"fill": lambda: buffer.fill(1.0)}, case.sizes.repeats)["fill"]
        bandwidth = buffer.nbytes / t
        case.rows.info("numpy", case.name, "memory_write", "write_bandwidth_bytes_per_s", bandwidth, "",
                       setting=str(case.sizes.configs),
                       note=f"ndarray.fill of {buffer.nbytes / 1e6:.3g} MB (N × links × 12 doubles), median of "
                            f"{case.sizes.repeats} rounds")
        return bandwidth
    return case.once("bandwidth", measure)


def memory_note(case: RobotCase, path: str) -> str:
    """Bytes the every-link FK of path writes per configuration and what the write bandwidth
    makes of them (rows written once per robot and path)."""
    links = len(case.robot.links)
    per_config = links * 12 * 8  # p (3) and R (9) doubles per link
    bandwidth = write_bandwidth(case)

    def rows():
        case.rows.info(path, case.name, "fk_batch", "bytes_written_per_config", per_config, "count",
                       method="frames=every_link", setting=str(case.sizes.configs),
                       note=f"{links} links × 12 doubles × 8 bytes")
        case.rows.info(path, case.name, "fk_batch", "write_time_per_config_at_bandwidth", per_config / bandwidth,
                       "s", method="frames=every_link", setting=str(case.sizes.configs),
                       note="bytes written per configuration / the measured write bandwidth: the time the "
                            "output alone costs")
    case.once(("memory rows", path), rows)
    return (f"writes {per_config} bytes per configuration ({links} links), "
            f"{per_config / bandwidth * 1e9:.3g} ns at the measured write bandwidth")


def jacobian_write_note(case: RobotCase, path: str, frame: str) -> str:
    """The batched Jacobian's output bound: it writes 6 × dof doubles per configuration (the
    off-route columns too, zeros the caller may keep), of which 6 × route are computed; rows
    `jacobian_bytes_written_per_config` and `jacobian_write_time_per_config_at_bandwidth`."""
    dof, route = len(case.robot.joint_names), len(case.robot.route_joints(frame))
    per_config = 6 * dof * 8
    bandwidth = write_bandwidth(case)

    def rows():
        keys = dict(method=f"frame={frame}", setting=str(case.sizes.configs))
        case.rows.info(path, case.name, "jacobian_batch", "jacobian_bytes_written_per_config", per_config, "count",
                       note=f"6 × {dof} doubles × 8 bytes ({route} of the {dof} columns computed)", **keys)
        case.rows.info(path, case.name, "jacobian_batch", "jacobian_write_time_per_config_at_bandwidth",
                       per_config / bandwidth, "s", note="bytes written per configuration / the measured write "
                       "bandwidth: the time the output alone costs", **keys)
    case.once(("jacobian memory rows", path, frame), rows)
    return (f"writes {per_config} bytes per configuration ({route} of {dof} columns non-zero), "
            f"{per_config / bandwidth * 1e9:.3g} ns at the measured write bandwidth")


# -- closed-form leg IK --------------------------------------------------------------------------------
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


def _fastest_peer(case: RobotCase, needed_success: float):
    """(library, method, success, seconds, note) of the peer (a selected library other than the
    suite's own) whose ik() reaches needed_success % on the sample with the lowest median time;
    when none reaches it, the one of highest success (then fastest), said in the note."""
    candidates = []
    for name in case.libraries:
        if name.startswith("reference"):
            continue
        try:
            methods = case.adapter(name).ik_methods
        except Unavailable:
            continue
        for method in methods:
            success, times, _ = peer_solves(case, name, method)
            candidates.append((name, method, 100 * success.mean(), float(np.median(times))))
    if not candidates:
        raise Unavailable("not measured: no peer with an IK among the selected libraries")
    reaching = [c for c in candidates if c[2] >= needed_success]
    if reaching:
        best = min(reaching, key=lambda c: c[3])
        note = f"fastest of the peers reaching {needed_success:g} %: {best[0]} {best[1]} ({best[2]:.1f} %)"
    else:
        best = max(candidates, key=lambda c: (c[2], -c[3]))
        note = f"no peer reaches {needed_success:g} %; the one of highest success: {best[0]} {best[1]} ({best[2]:.1f} %)"
    return best, note + f"; {len(candidates)} library/method pairs tried on {len(case.sample)} targets"


def restart_time(case: RobotCase, target: Target) -> Measured:
    """Median seconds per target of the multi-start LM's ik() on the peers' sample, against the
    median ik() time of the fastest peer reaching options.peer_success % on the same targets."""
    success, times = _restart_solves(case, target, case.sample)
    (peer, method, peer_rate, peer_time), peer_note = _fastest_peer(case, float(target.options.get("peer_success",
                                                                                                 99.0)))
    return Measured(float(np.median(times)), peer_time,
                    f"{len(case.sample)} targets, one ik() call each (multi-start), {100 * success.mean():.2f} % "
                    "solved", f"{method}; " + peer_note, setting=str(len(case.sample)), workload="reachable",
                    start_policy="nominal", peer_name=peer)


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
    calls = [(np.ascontiguousarray(T[i]), path.adapter.single_solver(frames[i])) for i in case.sample]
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
               for q, i in zip(answers, case.sample)]
    rate = 100 * float(np.mean(checked))
    breakdown_rows(case, target, path, float(np.median(times)), float(np.median(iterations)))
    return Measured(float(np.median(times)), note=f"{len(case.sample)} targets, each call timed alone (fastest "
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


MEASURES = {f.__name__: f for f in (restart_success, restart_time, single_solve, tracking_latency, fk_deviation, jacobian_deviation, fk_batch, jacobian_batch, single_call,
                                      analytic_rate, analytic_round_trip, analytic_unreachable, lm_success, lm_time,
                                      lm_latency)}


# -- compile times ------------------------------------------------------------------------------------
def compile_seconds(spec) -> dict[str, float]:
    """Seconds of each numba kernel's first call, in a fresh Python process with an empty numba
    cache (this process and numba's on-disk cache may hold them already, which would time a
    load, not a compile): the reference_fast_numba adapter's compile_seconds for spec."""
    import json
    import os
    import subprocess
    import tempfile

    script = ("import json, sys; from robots import RobotSpec; from bench.adapters import make_adapter; "
              "spec = RobotSpec.from_dict(json.loads(sys.stdin.read())); "
              f"print(json.dumps(make_adapter({NUMBA!r}, spec).compile_seconds))")
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as empty_cache:
        done = subprocess.run([sys.executable, "-c", script], input=json.dumps(spec.to_dict()), capture_output=True,
                              text=True, check=False, cwd=Path(__file__).resolve().parents[1],
                              env={**os.environ, "NUMBA_CACHE_DIR": empty_cache})
    if done.returncode != 0:
        raise RuntimeError(f"measuring numba's compile times in a fresh process failed: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compile_rows(rows: Rows, case: RobotCase) -> None:
    try:
        case.adapter(NUMBA)
    except Unavailable as exc:
        rows.info(NUMBA, case.name, "compile", "compile_time", np.nan, "s", status=str(exc))
        return
    times = compile_seconds(case.spec)
    for kernel, seconds in times.items():
        rows.info(NUMBA, case.name, "compile", "compile_time", seconds, "s", method=kernel,
                  note="first call in a fresh process with an empty numba cache (a compile; later processes load the "
                       "cache): outside every timing")
    rows.info(NUMBA, case.name, "compile", "compile_time", sum(times.values()), "s", method="total",
              note="every kernel above")


# -- the step ------------------------------------------------------------------------------------------
def evaluate_robot(case: RobotCase, targets: list[Target], progress=None) -> None:
    """Every target on one robot, into case.rows."""
    for n, target in enumerate(targets):
        if progress is not None:
            progress(n, len(targets), target.id)
        if target.robots and case.name not in target.robots:
            continue
        judged = target.scope == "all" or case.legs_only
        try:
            measured = MEASURES[target.measure](case, target)
        except Unavailable as exc:
            case.rows.target_rows(target, case.name, None, status=str(exc))
            continue
        case.rows.target_rows(target, case.name, measured, judged=judged)
    if progress is not None:
        progress(len(targets), len(targets), "done")


def selected_targets(targets: list[Target], libraries) -> tuple[list[Target], list[Target]]:
    """(targets to measure, targets left out): a target runs when its path and peer are in
    libraries, or its peer is not a registered adapter while every registered one is selected
    (then its rows say "not available")."""
    from ...adapters import ADAPTERS

    everything = set(ADAPTERS) <= set(libraries)
    runs = lambda name: (name in libraries or name in CHOSEN_PEERS  # noqa: E731
                         or (name not in ADAPTERS and everything))
    chosen = [t for t in targets if all(runs(name) for name in t.libraries)]
    return chosen, [t for t in targets if t not in chosen]


def evaluate_fast_targets(out_dir, robots, libraries, sizes: FastSizes = FastSizes(), seed: int | None = None,
                          metadata: dict | None = None, stream=None, targets_file: Path = TARGETS_FILE,
                          compile_times: bool = True, frames: tuple[str, ...] = ()) -> pd.DataFrame:
    """Measure the targets of targets_file on every robot whose libraries are selected; write
    out_dir/fast_targets.csv (+ .meta.json) and out_dir/fast_targets.md; return the table.
    compile_times: measure numba's first-call compile times in a fresh process (seconds to minutes).
    frames: links judged with the soles in the selected-frames targets (each robot: those it has)."""
    from ...measure.progress import ProgressLine
    from ...runs.context import DEFAULT_SEED
    from ...results import run_metadata, write_summary

    seed = DEFAULT_SEED if seed is None else seed
    stream = stream or sys.stderr
    targets, tables = load_targets(targets_file)
    chosen, left_out = selected_targets(targets, libraries)
    if left_out:
        missing = sorted({name for t in left_out for name in t.libraries if name not in libraries})
        print(f"[fast_targets] {len(left_out)} of {len(targets)} targets not run: their libraries are not selected "
              f"({', '.join(missing)})", file=stream, flush=True)
    started, rows = time.perf_counter(), Rows()
    with single_thread() as torch_threads:
        for i, robot in enumerate(robots):
            case = RobotCase(robot, sizes, seed, rows, tables.get("rtb", {}).get("methods", ()), frames, libraries,
                             Path(out_dir))
            if i == 0 and compile_times and NUMBA in libraries:
                print(f"[fast_targets] numba compile times in a fresh process ({robot})", file=stream, flush=True)
                compile_rows(rows, case)
            progress = ProgressLine(f"fast_targets {robot}", stream)
            evaluate_robot(case, chosen, progress)
            progress.close()
            print(f"[fast_targets] {robot}: {len(chosen)} targets in {time.perf_counter() - started:.0f} s",
                  file=stream, flush=True)
    frame = summary_frame(rows)
    meta = dict(metadata or run_metadata(seed=seed, profile="", step="fast_targets"))
    meta.update({"fast_sizes": sizes.__dict__, "robots": list(robots), "libraries": list(libraries),
                 "targets_file": TARGETS_FILE.name, "targets_not_run": [t.id for t in left_out],
                 "threads": {"numba": "no parallel kernels (1 thread)", "torch_before": torch_threads,
                             "torch_during": 1, "numpy_fast_paths": "no multithreaded BLAS calls"},
                 "elapsed_s": time.perf_counter() - started})
    out = Path(out_dir)
    write_summary(frame, out / "fast_targets.csv", meta)
    from ...results import atomic_write_text

    atomic_write_text(out / "fast_targets.md", markdown(frame, meta))
    return frame


# -- markdown, from the CSV ---------------------------------------------------------------------------------
def _fmt(value, unit="") -> str:
    return "" if pd.isna(value) else f"{value:.4g}{' ' + unit if unit and unit != 'ratio' else ''}"


def target_table(frame: pd.DataFrame) -> pd.DataFrame:
    """One line per (robot, target) from the `<id>:<part>` rows of a fast_targets table."""
    parts = frame[frame["metric"].str.contains(":", regex=False)].copy()
    parts["target"] = parts["metric"].str.rsplit(":", n=1).str[0]
    parts["part"] = parts["metric"].str.rsplit(":", n=1).str[-1]
    lines = []
    for (robot, target), group in parts.groupby(["robot", "target"], sort=False):
        row = {p: group[group["part"] == p].iloc[0] for p in PARTS if (group["part"] == p).any()}
        value = row["value"]
        if value["status"] != STATUS_OK:
            shown, reached = value["status"], "not run"
        else:
            shown = _fmt(value["value"], value["unit"])
            reached = ("info" if "reached" not in row else "yes" if row["reached"]["value"] == 1 else "NOT reached")
        peer = row.get("peer_value")
        lines.append({
            "robot": robot, "target": target, "path": value["library"], "value": shown,
            "peer": "" if peer is None else peer["library"],
            "peer value": "" if peer is None else _fmt(peer["value"], peer["unit"]),
            "ratio": _fmt(row["ratio"]["value"]) if "ratio" in row else "",
            "needed": f"{row['needed']['note']} {_fmt(row['needed']['value'])}" if "needed" in row else "",
            "reached": reached, "note": value["note"],
        })
    return pd.DataFrame(lines, columns=["robot", "target", "path", "value", "peer", "peer value", "ratio", "needed",
                                        "reached", "note"])


def _escaped(table: pd.DataFrame) -> str:
    from ...report.markdown import markdown_table

    return markdown_table(table, index=False)


def markdown(frame: pd.DataFrame, meta: dict, heading: str = "#") -> str:
    """The targets per robot, then the informational rows, as markdown tables."""
    table = target_table(frame)
    info = frame[~frame["metric"].str.contains(":", regex=False)]
    lines = [f"{heading} Fast-path targets", "",
             f"Machine: {meta.get('cpu', '')}, {meta.get('cpu_count', '')} cores; one thread everywhere; "
             f"{meta.get('utc_date', '')}; profile {meta.get('profile', '')}; sizes {meta.get('fast_sizes', '')}. "
             "Thresholds: bench/steps/fast_targets/fast_targets.toml; regenerate: `python -m bench fast_targets`.", ""]
    if meta.get("targets_not_run"):
        lines += [f"Not run (library not selected): {', '.join(meta['targets_not_run'])}.", ""]
    if table.empty:
        lines += ["No target was measured: every target needs a fast path (reference_fast_numba or "
                  "reference_fast_numpy) among the selected libraries.", ""]
    for robot, rows in table.groupby("robot", sort=False):
        lines += [f"{heading}# {robot}", "", _escaped(rows.drop(columns="robot")), ""]
    if len(info):
        shown = pd.DataFrame({
            "robot": info["robot"], "library": info["library"], "operation": info["operation"],
            "method": info["method"], "metric": info["metric"],
            "value": [_fmt(v, u) if s == STATUS_OK else s for v, u, s in zip(info["value"], info["unit"], info["status"])],
            "note": info["note"]})
        lines += [f"{heading}# Informational rows", "", _escaped(shown), ""]
    return "\n".join(lines)


def report_section(out_dir) -> str:
    """REPORT.md's section, rebuilt from fast_targets.csv and its metadata."""
    from ...results import read_metadata, read_table, validate_summary

    path = Path(out_dir) / "fast_targets.csv"
    if not path.is_file():
        return "## Fast-path targets\n\nNot run: `python -m bench fast_targets` writes fast_targets.csv.\n"
    frame = read_table(path)
    try:
        validate_summary(frame)
    except ValueError:
        return (f"## Fast-path targets\n\n{path.name} is not in the long schema (written by an older version of "
                "the step): `python -m bench fast_targets` rewrites it.\n")
    return markdown(frame, read_metadata(path), heading="##")


def run_step(ctx) -> list[Path]:
    """The benchmark CLI's step: every robot of the run, its libraries, the profile's sizes."""
    evaluate_fast_targets(ctx.out, ctx.robots, ctx.libraries, FastSizes.from_profile(ctx.profile), seed=ctx.seed,
                          metadata=ctx.metadata("fast_targets"), stream=ctx.progress_stream,
                          compile_times=ctx.profile.fast_compile_times, frames=ctx.frames)
    out = Path(ctx.out)
    return [out / "fast_targets.csv", out / "fast_targets.md"]
