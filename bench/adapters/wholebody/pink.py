"""pink on a free-flyer Pinocchio model: FrameTask × 2 (soles) + ComTask + an orientation
task on the body (FrameTask with position_cost 0), with ConfigurationLimit, as pink's
humanoid examples set it up.

    model = buildReducedModel(free-flyer model, joints not moving, nominal)  (arms, torso, head held)
    conf = pink.Configuration(model, data, q)
    loop: v = solve_ik(conf, tasks, dt=1, solver="daqp", limits=[ConfigurationLimit(model)])
          conf.integrate_inplace(v, dt)          (one QP step each)

Costs 1 (position and orientation), ComTask cost 1 on its axes ([1, 1, 0] for "xy"),
ConfigurationLimit at its default gain.
"""

from __future__ import annotations

import time

import numpy as np

from reference_impl.rotation import rotation_angle

from ..common import reference_joint_names, require
from .base import WholeBodyAdapter, WholeBodyOutcome, WholeBodyState, loop_verdict

DT, QP_SOLVER = 1.0, "daqp"


class PinkWholeBody(WholeBodyAdapter):
    name = "pink"
    library = "pin-pink"
    methods = ("qp_daqp",)

    def __init__(self, spec):
        super().__init__(spec)
        self.pin = require("pinocchio", "pin")
        self.pink = require("pink", "pin-pink")
        require("daqp", "daqp")
        self.joint_names = reference_joint_names(spec)
        self.full = self.pin.buildModelFromUrdf(str(spec.urdf), self.pin.JointModelFreeFlyer())
        self._models = {}

    def _model(self, moving, start_q):
        key = tuple(moving)
        if key not in self._models:
            pin = self.pin
            q_ref = pin.neutral(self.full)
            ids = {n: self.full.getJointId(n) for n in self.joint_names}
            for i, n in enumerate(self.joint_names):
                q_ref[self.full.joints[ids[n]].idx_q] = start_q[i]
            locked = [ids[n] for n in self.joint_names if n not in moving]
            model = pin.buildReducedModel(self.full, locked, q_ref) if locked else self.full
            q_idx = np.array([model.joints[model.getJointId(n)].idx_q for n in moving])
            self._models[key] = (model, model.createData(), q_idx, [self.pink.limits.ConfigurationLimit(model)])
        return self._models[key]

    def solve(self, problem, start, settings, method):
        pin, pink = self.pin, self.pink
        model, data, q_idx, limits = self._model(problem.moving, start.q)
        moving = [self.joint_names.index(j) for j in problem.moving]
        q = pin.neutral(model)
        q[:3], q[3:7] = start.base[:3, 3], pin.Quaternion(start.base[:3, :3]).coeffs()
        q[q_idx] = start.q[moving]
        conf = pink.Configuration(model, data, q)
        tasks = []
        for link, T in problem.soles.items():
            task = pink.FrameTask(link, position_cost=1.0, orientation_cost=1.0)
            task.set_target(pin.SE3(T))
            tasks.append(task)
        com = pink.tasks.ComTask(cost=[1.0, 1.0, 1.0 if problem.com_axes == "xyz" else 0.0])
        com.set_target(np.asarray(problem.com, dtype=float))
        body = pink.FrameTask(self.spec.base_link, position_cost=0.0, orientation_cost=1.0)
        body.set_target(pin.SE3(problem.body_rotation, start.base[:3, 3]))
        tasks += [com, body]
        deadline = time.perf_counter() + settings.time_limit
        steps, success, message = 0, False, ""
        axes = [0, 1] if problem.com_axes == "xy" else [0, 1, 2]
        while True:
            residuals = {}
            for link, T_star in problem.soles.items():
                T = conf.get_transform_frame_to_world(link).homogeneous
                residuals[f"sole {link}"] = (float(np.linalg.norm(T[:3, 3] - T_star[:3, 3])),
                                             rotation_angle(T[:3, :3], T_star[:3, :3]))
            c = pin.centerOfMass(model, data, conf.q)
            residuals["com"] = float(np.linalg.norm((c - problem.com)[axes]))
            residuals["body"] = rotation_angle(conf.get_transform_frame_to_world(self.spec.base_link).rotation,
                                               problem.body_rotation)
            verdict = loop_verdict(residuals, settings, steps, deadline)
            if verdict is not None:
                success, message = verdict
                break
            try:
                v = pink.solve_ik(conf, tasks, DT, solver=QP_SOLVER, limits=limits)
            except Exception as exc:  # noqa: BLE001 - pink raises its own errors (infeasible QP, limits)
                message = " ".join(f"pink: {type(exc).__name__}: {exc}".split())[:300]
                break
            conf.integrate_inplace(v, DT)
            steps += 1
        qf = np.array(conf.q)
        base = np.eye(4)
        base[:3, 3] = qf[:3]
        base[:3, :3] = pin.Quaternion(qf[3:7]).normalized().toRotationMatrix()
        joints = np.array(start.q, dtype=float)
        joints[moving] = qf[q_idx]
        return WholeBodyOutcome(WholeBodyState(base, joints), success, steps, message,
                                "FrameTask costs 1/1, ComTask cost 1, body orientation cost 1, ConfigurationLimit, "
                                f"dt {DT:g}, {QP_SOLVER}")
