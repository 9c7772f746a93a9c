"""pink (`pin-pink`, differential IK on Pinocchio) behind the suite's interface.

Library conventions handled here:
  * Model: pin.buildModelFromUrdf(urdf), a fixed base (world = the root link's
    frame); joints matched by name (the Pinocchio adapter's model_joint_map).
  * FK and Jacobian through pink.Configuration(model, data, q):
    get_transform_frame_to_world(frame).homogeneous, and get_frame_jacobian(frame),
    which is the body Jacobian ᴮJ (rows [v; ω] in the frame's own axes). The
    suite's world-aligned Jacobian is J = diag(R, R) ᴮJ with R the frame's
    rotation in world.
  * Frames: any Pinocchio frame name; an unknown one is checked with existFrame
    (pink would raise its own FrameNotFound later).
  * Mass / COM: pink's Configuration offers neither (capabilities.mass=False).
  * IK: pink's documented loop. FrameTask(frame, position_cost=1, orientation_cost=1)
    (orientation_cost 0 for position-only settings), its target set to the
    pose; limits=[ConfigurationLimit(model)] (config_limit_gain 0.5, its
    default: each step may close half the gap to a limit); v = solve_ik(conf,
    tasks, dt, solver="daqp", limits=...), damping 1e-12 (its default);
    conf.integrate_inplace(v, dt). The QP is in Δq = v·dt and has no velocity
    limit, so dt = 1 only sets the units of v. The loop is ours: it stops when
    the frame is within the tolerances, at max_iter, or at the time limit
    (IKClock), and says why it stopped (IKTrace). solve_ik raises when the
    start is outside the joint limits or the QP has no solution: the outcome's
    message says so.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .common import (as_configuration, as_pose, check_method, frame_list, import_reason, iterate_to_target,
                      reference_joint_limits, reference_joint_names, require, tolerance_text, unknown_frame)
from .base import Adapter, Capabilities, IKOutcome, IKSettings
from .pinocchio_adapter import model_joint_map

QP_SOLVER = "daqp"
DT = 1.0
POSITION_COST, ORIENTATION_COST = 1.0, 1.0


def world_aligned(J_body: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Body Jacobian (rows [v; ω] in frame axes) -> the same rows in world axes."""
    return np.vstack([R @ J_body[:3], R @ J_body[3:]])


class PinkAdapter(Adapter):
    name = "pink"
    library = "pin-pink"
    capabilities = Capabilities(batched=False, mass=False, ik_joint_limits=True)
    ik_methods = ("qp_daqp",)
    step_methods = ("qp_daqp",)

    @classmethod
    def unavailable_reason(cls) -> str:
        return import_reason("pinocchio", "pin") or import_reason("pink", "pin-pink") or import_reason(
            "daqp", "daqp")

    def __init__(self, spec):
        super().__init__(spec)
        self.pin = require("pinocchio", "pin")
        self.pink = require("pink", "pin-pink")
        require("daqp", "daqp")
        self.joint_names = reference_joint_names(spec)
        self.joint_limits = reference_joint_limits(spec)
        self.model = self.pin.buildModelFromUrdf(str(spec.urdf))
        self.data = self.model.createData()
        self.q_map = model_joint_map(self.model, "idx_q", self.joint_names, self.name)
        self.v_map = model_joint_map(self.model, "idx_v", self.joint_names, self.name)
        self.limits = [self.pink.limits.ConfigurationLimit(self.model)]

    def _check_frame(self, frame) -> str:
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise unknown_frame(self.name, frame, self.spec.name)
        return frame

    def _configuration(self, q):
        q = self.q_map.scatter(as_configuration(q, len(self.joint_names)), self.model.nq)
        return self.pink.Configuration(self.model, self.data, q)

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        frames = [self._check_frame(f) for f in frame_list(frames)]
        conf = self._configuration(q)
        return np.stack([conf.get_transform_frame_to_world(f).homogeneous for f in frames])

    def jacobian(self, q, frame: str) -> np.ndarray:
        self._check_frame(frame)
        conf = self._configuration(q)
        R = conf.get_transform_frame_to_world(frame).rotation
        return self.v_map.columns(world_aligned(conf.get_frame_jacobian(frame), R))

    # -- IK: FrameTask + ConfigurationLimit, solve_ik / integrate -----------------------------
    def ik(self, target, frame: str, q0, settings: IKSettings, method: str = "qp_daqp") -> IKOutcome:
        check_method(self, method)
        self._check_frame(frame)
        target = as_pose(target)
        orientation_cost = ORIENTATION_COST if settings.orientation else 0.0
        task = self.pink.FrameTask(frame, position_cost=POSITION_COST, orientation_cost=orientation_cost)
        task.set_target(self.pin.SE3(target))
        conf = self._configuration(q0)

        def step():
            conf.integrate_inplace(self.pink.solve_ik(conf, [task], DT, solver=QP_SOLVER, limits=self.limits), DT)

        return iterate_to_target(
            target, settings, lambda: conf.get_transform_frame_to_world(frame).homogeneous, step,
            lambda: self.q_map.gather(np.array(conf.q)), self.joint_names, self.joint_limits, self.pink.PinkError,
            settings_used=(
                f"{tolerance_text(settings)}, max_iter {settings.max_iter}, "
                f"time limit {settings.time_limit:g} s, FrameTask(position_cost {POSITION_COST:g}, "
                f"orientation_cost {orientation_cost:g}), ConfigurationLimit (gain 0.5, default), "
                f"solver {QP_SOLVER}, dt {DT:g}, damping 1e-12 (default), no velocity limit"))

    def ik_step(self, target, frame: str, q, dt: float, method: str = "qp_daqp", orientation: bool = True) -> IKOutcome:
        """One solve_ik with the tick's dt, ConfigurationLimit and VelocityLimit(model) (the URDF's
        velocity limits, model.velocityLimit), then integrate_inplace(v, dt): pink's control loop."""
        check_method(self, method)
        self._check_frame(frame)
        orientation_cost = ORIENTATION_COST if orientation else 0.0
        task = self.pink.FrameTask(frame, position_cost=POSITION_COST, orientation_cost=orientation_cost)
        task.set_target(self.pin.SE3(as_pose(target)))
        conf = self._configuration(q)
        limits = self.limits + [self.pink.limits.VelocityLimit(self.model)]
        conf.integrate_inplace(self.pink.solve_ik(conf, [task], dt, solver=QP_SOLVER, limits=limits), dt)
        return IKOutcome(q=self.q_map.gather(np.array(conf.q)), library_success=True, iterations=1,
                         settings_used=f"one solve_ik, dt {dt:g} s, FrameTask(position_cost {POSITION_COST:g}, "
                                       f"orientation_cost {orientation_cost:g}), ConfigurationLimit (gain 0.5), "
                                       f"VelocityLimit (URDF), solver {QP_SOLVER}")

