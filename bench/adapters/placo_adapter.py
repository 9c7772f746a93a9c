"""PlaCo (`placo`, built on Pinocchio) behind the suite's interface.

Library conventions handled here:
  * placo.RobotWrapper(urdf) always adds a floating base (q = [x y z, quaternion
    x y z w, joints...], v = [6 base velocities, joints...]). We set it to the
    identity pose (set_T_world_fbase(I)), so PlaCo's world is the root link's
    frame, and never let it move.
  * It loads visual/collision geometry and fails on missing meshes: it needs a
    mesh-free URDF (the robots/ URDFs are).
  * Joints are matched by name: get_joint_offset(name) / get_joint_v_offset(name)
    give each joint's slot in q and v.
  * FK: write state.q, update_kinematics(), get_T_world_frame(frame) (4×4).
  * Jacobian: frame_jacobian(frame, "local_world_aligned") is 6 × (6 + n); the six
    floating-base columns are dropped and the others placed by joint name.
    ('LOCAL' is not a valid reference string: PlaCo wants lower case.)
  * Unknown frame: PlaCo raises RuntimeError; we check frame_names() first and
    raise ValueError.
  * Mass and COM: total_mass() and com_world() include the root link (the base
    body sits on the floating-base joint), at the identity base pose.
  * IK: its KinematicsSolver with one FrameTask ("soft", weights 1 and 1), the
    floating base masked (solver.mask_fbase(True)), joint limits on (PlaCo's
    default, capabilities.ik_joint_limits=True), its default small L2
    regularisation. One solve(True) is one QP step; the loop calls
    update_kinematics() before each, and stops when the frame's pose (read back
    with get_T_world_frame) is within position_tol and rotation_tol, at
    max_iter steps, or once time_limit has elapsed. One solver per frame is
    built on first use and reused (only its task target changes). Position-only
    settings (orientation False): a PositionTask (add_position_task, "soft",
    weight 1) instead of the frame task. This is PlaCo's documented setup
    ("Getting started"); velocity limits stay off (PlaCo's default), so one
    step is an unbounded QP step.
  * Where it stalls: far targets (e.g. the textbook biped's, rotations up to π)
    make the first unbounded steps throw joints onto their limits (±π there);
    on that limit face the soft task's QP has a constrained local minimum and
    the loop stops moving. The outcome's message says so (IKTrace: "stalled ...
    with joint(s) ... at their limit" or "error still decreasing"); see
    known_issues.toml for what a probe measured with limits off or velocity
    limits on.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .common import (JointMap, as_configuration, as_pose, check_method, frame_list, import_reason,
                      iterate_to_target, reference_joint_limits, reference_joint_names, require, tolerance_text,
                      unknown_frame)
from .base import Adapter, Capabilities, IKOutcome, IKSettings


class PlacoAdapter(Adapter):
    name = "placo"
    library = "placo"
    capabilities = Capabilities(batched=False, mass=True, ik_joint_limits=True)
    ik_methods = ("kinematics_solver",)
    step_methods = ("kinematics_solver",)

    @classmethod
    def unavailable_reason(cls) -> str:
        return import_reason("placo", "placo")

    def __init__(self, spec):
        super().__init__(spec)
        self.placo = require("placo", "placo")
        self.joint_names = reference_joint_names(spec)
        self.joint_limits = reference_joint_limits(spec)
        self.robot = self.placo.RobotWrapper(str(spec.urdf))
        self.robot.set_T_world_fbase(np.eye(4))
        self.robot.update_kinematics()
        names = list(self.robot.joint_names())
        self.q_map = JointMap(self.joint_names, {n: self.robot.get_joint_offset(n) for n in names}, self.name)
        self.v_map = JointMap(self.joint_names, {n: self.robot.get_joint_v_offset(n) for n in names}, self.name)
        self._q_base = np.array(self.robot.state.q, dtype=float)  # identity base, joints 0
        self._frames = set(self.robot.frame_names())
        self._solvers: dict[str, tuple] = {}

    def _check_frame(self, frame) -> str:
        if not isinstance(frame, str) or frame not in self._frames:
            raise unknown_frame(self.name, frame, self.spec.name)
        return frame

    def _set(self, q) -> None:
        q = as_configuration(q, len(self.joint_names))
        self.robot.state.q = self.q_map.scatter(q, len(self._q_base), fill=self._q_base)
        self.robot.update_kinematics()

    def _joints(self) -> np.ndarray:
        return self.q_map.gather(np.array(self.robot.state.q, dtype=float))

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        frames = [self._check_frame(f) for f in frame_list(frames)]
        self._set(q)
        return np.stack([np.array(self.robot.get_T_world_frame(f)) for f in frames])

    def jacobian(self, q, frame: str) -> np.ndarray:
        self._check_frame(frame)
        self._set(q)
        return self.v_map.columns(self.robot.frame_jacobian(frame, "local_world_aligned"))

    def total_mass(self) -> float:
        return float(self.robot.total_mass())

    def center_of_mass(self, q) -> np.ndarray:
        self._set(q)
        return np.array(self.robot.com_world(), dtype=float)

    # -- IK: KinematicsSolver + FrameTask (or PositionTask), iterated ----------------------
    def _solver(self, frame: str, orientation: bool):
        key = (frame, orientation)
        if key not in self._solvers:
            solver = self.placo.KinematicsSolver(self.robot)
            solver.mask_fbase(True)
            if orientation:
                task = solver.add_frame_task(frame, np.eye(4))
                task.configure(frame, "soft", 1.0, 1.0)
            else:
                task = solver.add_position_task(frame, np.zeros(3))
                task.configure(frame, "soft", 1.0)
            self._solvers[key] = (solver, task)
        return self._solvers[key]

    def ik(self, target, frame: str, q0, settings: IKSettings, method: str = "kinematics_solver") -> IKOutcome:
        check_method(self, method)
        self._check_frame(frame)
        target = as_pose(target)
        solver, task = self._solver(frame, settings.orientation)
        if settings.orientation:
            task.T_world_frame = target
        else:
            task.target_world = target[:3, 3]
        self._set(q0)

        def step():  # update_kinematics() was called by _set or after the last step
            solver.solve(True)
            self.robot.update_kinematics()

        task_text = "soft frame task (1, 1)" if settings.orientation else "soft position task (1)"
        return iterate_to_target(
            target, settings, lambda: np.array(self.robot.get_T_world_frame(frame)), step, self._joints,
            self.joint_names, self.joint_limits, RuntimeError,
            settings_used=(
                f"{tolerance_text(settings)}, "
                f"max_iter {settings.max_iter}, time limit {settings.time_limit:g} s, "
                f"{task_text}, joint limits on, velocity limits off (PlaCo defaults), floating base masked"))

    def ik_step(self, target, frame: str, q, dt: float, method: str = "kinematics_solver",
                orientation: bool = True) -> IKOutcome:
        """One solve(True) with solver.dt = dt and enable_velocity_limits(True) (the URDF's velocity
        limits), joint limits on: PlaCo's control loop. Its own solver per frame (velocity limits on)."""
        check_method(self, method)
        self._check_frame(frame)
        key = ("step", frame, orientation)
        if key not in self._solvers:
            solver = self.placo.KinematicsSolver(self.robot)
            solver.mask_fbase(True)
            solver.enable_velocity_limits(True)
            task = solver.add_frame_task(frame, np.eye(4)) if orientation else solver.add_position_task(frame, np.zeros(3))
            task.configure(frame, "soft", *((1.0, 1.0) if orientation else (1.0,)))
            self._solvers[key] = (solver, task)
        solver, task = self._solvers[key]
        solver.dt = dt
        if orientation:
            task.T_world_frame = as_pose(target)
        else:
            task.target_world = as_pose(target)[:3, 3]
        self._set(q)
        solver.solve(True)
        self.robot.update_kinematics()
        return IKOutcome(q=self._joints(), library_success=True, iterations=1,
                         settings_used=f"one solve(True), dt {dt:g} s, soft {'frame' if orientation else 'position'} "
                                       "task, joint limits on, velocity limits on (URDF), floating base masked")

