"""Fake adapters for the protocol tests: one honest oracle and one per misbehaviour.

All use the reference robot for fk / jacobian. The oracle's IK returns the
configuration that generated the target (it is handed the workload), so the
protocol's judgement can be checked exactly; the others raise, return NaN,
lie about success, leave the joint limits, or sleep past the time limit.
"""

from __future__ import annotations

import time

import numpy as np

from bench.adapters.base import Adapter, Capabilities, IKOutcome
from reference_impl import load_robot


class FakeAdapter(Adapter):
    """Reference FK/Jacobian; IK answers come from `answer` (overridden below)."""

    name = "fake"
    library = "fake-library"  # not a distribution: version "not installed"
    capabilities = Capabilities(batched=False)
    ik_methods = ("oracle",)

    def __init__(self, spec, workload=None):
        super().__init__(spec)
        self.robot = load_robot(spec.urdf)
        self.joint_names = list(self.robot.joint_names)
        self.answers = {}
        if workload is not None:
            self.answers = {t.tobytes(): q for t, q in zip(workload.targets, workload.q)}

    def fk(self, q, frames):
        self.robot.forward_kinematics(np.asarray(q, dtype=float))
        return np.stack([self.robot.transform(f) for f in frames])

    def jacobian(self, q, frame):
        self.robot.forward_kinematics(np.asarray(q, dtype=float))
        J = np.zeros((6, self.robot.dof))
        J[:, [self.robot.joint_index(j) for j in self.robot.route_joints(frame)]] = self.robot.jacobian(frame)
        return J

    def true_q(self, target, q0):
        """The generating configuration of a known reachable target, else q0."""
        q = self.answers.get(np.asarray(target).tobytes())
        if q is None or not np.all(np.isfinite(q)):
            return np.array(q0, dtype=float)
        return np.array(q, dtype=float)

    def knows(self, target) -> bool:
        q = self.answers.get(np.asarray(target).tobytes())
        return q is not None and bool(np.all(np.isfinite(q)))

    def ik(self, target, frame, q0, settings, method):
        return self.answer(target, frame, q0, settings)

    def answer(self, target, frame, q0, settings) -> IKOutcome:
        return IKOutcome(q=self.true_q(target, q0), library_success=self.knows(target), iterations=1)


class RaisingAdapter(FakeAdapter):
    name = "fake_raises"

    def answer(self, target, frame, q0, settings):
        raise RuntimeError("solver exploded")


class NaNAdapter(FakeAdapter):
    name = "fake_nan"

    def answer(self, target, frame, q0, settings):
        return IKOutcome(q=np.full(len(q0), np.nan), library_success=True, iterations=3)


class LiarAdapter(FakeAdapter):
    """Claims success and returns the start configuration."""

    name = "fake_liar"

    def answer(self, target, frame, q0, settings):
        return IKOutcome(q=np.array(q0, float), library_success=True, iterations=1)


class LimitBreakerAdapter(FakeAdapter):
    """The right pose, but the first joint turned a full 2π: outside its limits."""

    name = "fake_limits"

    def answer(self, target, frame, q0, settings):
        q = self.true_q(target, q0)
        q[0] += 2 * np.pi
        return IKOutcome(q=q, library_success=True, iterations=1)


class SleeperAdapter(FakeAdapter):
    """Sleeps `sleep_factor` × the time limit, then answers correctly."""

    name = "fake_sleeps"
    sleep_factor = 50.0

    def answer(self, target, frame, q0, settings):
        time.sleep(settings.time_limit * self.sleep_factor)
        return super().answer(target, frame, q0, settings)


class SlowAdapter(SleeperAdapter):
    """Returns, but a little after the time limit (within the hang grace)."""

    name = "fake_slow"
    sleep_factor = 1.5


class NoIKAdapter(FakeAdapter):
    name = "fake_no_ik"
    ik_methods = ()


class BatchOracleAdapter(FakeAdapter):
    """The oracle behind a native batch solver: the protocol must call ik_batch, once per frame."""

    name = "fake_batch"
    ik_batch_methods = ("oracle",)

    def __init__(self, spec, workload=None):
        super().__init__(spec, workload)
        self.batch_calls: list[tuple[str, int]] = []

    def ik(self, target, frame, q0, settings, method):
        raise AssertionError("a native batch method must not be solved one target at a time")

    def ik_batch(self, targets, frame, q0, settings, method):
        self.batch_calls.append((frame, len(targets)))
        return [self.answer(T, frame, q, settings) for T, q in zip(targets, q0)]


class BatchRaisingAdapter(BatchOracleAdapter):
    name = "fake_batch_raises"

    def ik_batch(self, targets, frame, q0, settings, method):
        raise RuntimeError("batch solver exploded")


class BatchShortAdapter(BatchOracleAdapter):
    """Returns one outcome too few."""

    name = "fake_batch_short"

    def ik_batch(self, targets, frame, q0, settings, method):
        return super().ik_batch(targets, frame, q0, settings, method)[:-1]


class BatchSleeperAdapter(BatchOracleAdapter):
    """Sleeps 50 time limits per target of the batch."""

    name = "fake_batch_sleeps"

    def ik_batch(self, targets, frame, q0, settings, method):
        time.sleep(50 * settings.time_limit * len(targets))
        return super().ik_batch(targets, frame, q0, settings, method)
