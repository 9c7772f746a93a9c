"""PlaCo's whole-body KinematicsSolver: frame tasks on both soles, a COM task and an
orientation task on the body, floating base unmasked (RobotWrapper always has one).

    robot = placo.RobotWrapper(urdf); robot.set_T_world_fbase(T_B)
    solver = placo.KinematicsSolver(robot); solver.mask_fbase(False)
    solver.add_frame_task(sole, T) × 2, solver.add_com_task(c), solver.add_orientation_task(base, R)
    every joint but the moving ones: solver.mask_dof(name)
    loop: solver.solve(True); robot.update_kinematics()   (one QP step each)

Tasks soft with weight 1 (PlaCo's default); joint limits on (its default). COM "xy":
the COM task's z row gets no weight (task.mask.set_axises("xy")).
Conformance: frame_jacobian(frame, "local_world_aligned") and com_jacobian() are over PlaCo's v,
whose base part is Pinocchio's free-flyer (local axes): converted with base_columns_from_local.
"""

from __future__ import annotations

import time

import numpy as np

from reference_impl.floating_base import base_columns_from_local
from reference_impl.rotation import rotation_angle

from ..common import JointMap, reference_joint_names, require
from .base import WholeBodyAdapter, WholeBodyOutcome, WholeBodyState, loop_verdict


class PlacoWholeBody(WholeBodyAdapter):
    name = "placo"
    library = "placo"
    methods = ("kinematics_solver",)
    conformance = True

    def __init__(self, spec):
        super().__init__(spec)
        self.placo = require("placo", "placo")
        self.joint_names = reference_joint_names(spec)
        self.robot = self.placo.RobotWrapper(str(spec.urdf))
        names = list(self.robot.joint_names())
        self.q_map = JointMap(self.joint_names, {n: self.robot.get_joint_offset(n) for n in names}, self.name)
        self.v_map = JointMap(self.joint_names, {n: self.robot.get_joint_v_offset(n) for n in names}, self.name)
        self._solvers = {}

    def _place(self, state) -> None:
        q = np.array(self.robot.state.q, dtype=float)
        q[self.q_map.slots] = state.q
        self.robot.state.q = q
        self.robot.set_T_world_fbase(state.base)
        self.robot.update_kinematics()

    def _world_columns(self, J, R_B):
        return np.hstack([base_columns_from_local(J[:, :6], R_B), J[:, self.v_map.slots]])

    def fk(self, state, frames):
        self._place(state)
        return np.stack([np.array(self.robot.get_T_world_frame(f)) for f in frames])

    def jacobian(self, state, frame):
        self._place(state)
        return self._world_columns(np.array(self.robot.frame_jacobian(frame, "local_world_aligned")),
                                   state.base[:3, :3])

    def com(self, state):
        self._place(state)
        return np.array(self.robot.com_world(), dtype=float)

    def com_jacobian(self, state):
        self._place(state)
        return self._world_columns(np.array(self.robot.com_jacobian()), state.base[:3, :3])

    def _solver(self, problem):
        key = (tuple(problem.soles), problem.com_axes, tuple(problem.moving))
        if key not in self._solvers:
            solver = self.placo.KinematicsSolver(self.robot)
            solver.mask_fbase(False)
            for name in self.joint_names:
                if name not in problem.moving:
                    solver.mask_dof(name)
            soles = {}
            for link in problem.soles:
                task = solver.add_frame_task(link, np.eye(4))
                task.configure(link, "soft", 1.0, 1.0)
                soles[link] = task
            com = solver.add_com_task(np.zeros(3))
            com.configure("com", "soft", 1.0)
            if problem.com_axes == "xy":
                com.mask.set_axises("xy")
            body = solver.add_orientation_task(self.spec.base_link, np.eye(3))
            body.configure("body", "soft", 1.0)
            self._solvers[key] = (solver, soles, com, body)
        return self._solvers[key]

    def _residuals(self, problem):
        out = {}
        for link, T_star in problem.soles.items():
            T = np.array(self.robot.get_T_world_frame(link))
            out[f"sole {link}"] = (float(np.linalg.norm(T[:3, 3] - T_star[:3, 3])), rotation_angle(T[:3, :3], T_star[:3, :3]))
        axes = [0, 1] if problem.com_axes == "xy" else [0, 1, 2]
        out["com"] = float(np.linalg.norm((np.array(self.robot.com_world()) - problem.com)[axes]))
        out["body"] = rotation_angle(np.array(self.robot.get_T_world_frame(self.spec.base_link))[:3, :3],
                                     problem.body_rotation)
        return out

    def solve(self, problem, start, settings, method):
        solver, soles, com, body = self._solver(problem)
        for link, task in soles.items():
            task.T_world_frame = problem.soles[link]
        com.target_world = np.asarray(problem.com, dtype=float)
        body.R_world_frame = problem.body_rotation
        self._place(start)
        deadline = time.perf_counter() + settings.time_limit
        steps, success, message = 0, False, ""
        while True:
            verdict = loop_verdict(self._residuals(problem), settings, steps, deadline)
            if verdict is not None:
                success, message = verdict
                break
            try:
                solver.solve(True)
            except RuntimeError as exc:
                message = f"placo: {exc}"
                break
            self.robot.update_kinematics()
            steps += 1
        state = WholeBodyState(np.array(self.robot.get_T_world_fbase()),
                               self.q_map.gather(np.array(self.robot.state.q, dtype=float)))
        return WholeBodyOutcome(state, success, steps, message,
                                "soft tasks weight 1, joint limits on (default), fbase unmasked")
