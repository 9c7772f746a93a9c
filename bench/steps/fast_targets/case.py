"""One robot's measurement: its rows, the cases and the fast paths it measures."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...results import STATUS_OK, summary_row
from .targets import FastSizes, LM_MAX_ITER, LM_TOL, Target, judge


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
