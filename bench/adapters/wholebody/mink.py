"""mink with the robot on a MuJoCo free joint: FrameTask × 2 (soles) + ComTask, and the body's
orientation as a FrameTask with position_cost 0 (mink's humanoid examples' pelvis task).

    spec = mujoco.MjSpec.from_string(mink_adapter.mujoco_urdf_text(urdf)); spec.body(base).add_freejoint()
    conf = mink.Configuration(model, qpos)
    loop: v = solve_ik(conf, tasks, dt=1, "daqp", limits=[ConfigurationLimit(model)])
          conf.integrate_inplace(v, dt)          (one QP step each)

Joints that do not move (arms, torso, head) get the range [nominal, nominal], so that
ConfigurationLimit holds them (mink has no joint mask). Costs 1; ComTask cost [1, 1, 0] for "xy".
qpos of the free joint: [p_B, quaternion (w, x, y, z)]; its qvel: the body origin's velocity in
world axes, the angular velocity in the body's LOCAL axes. Conformance (mj_jacBody,
mj_jacSubtreeCom after mj_kinematics + mj_comPos): the angular base columns × R_Bᵀ give ours.
"""

from __future__ import annotations

import time

import numpy as np

from reference_impl.rotation import rotation_angle

from ..common import reference_joint_names, require
from ..mink_adapter import body_pose, mujoco_urdf_text
from .base import WholeBodyAdapter, WholeBodyOutcome, WholeBodyState, loop_verdict

DT, QP_SOLVER = 1.0, "daqp"


class MinkWholeBody(WholeBodyAdapter):
    name = "mink"
    library = "mink"
    methods = ("qp_daqp",)
    conformance = True

    def __init__(self, spec):
        super().__init__(spec)
        mujoco = self.mujoco = require("mujoco", "mujoco")
        self.mink = require("mink", "mink")
        require("daqp", "daqp")
        self.joint_names = reference_joint_names(spec)
        mj_spec = mujoco.MjSpec.from_string(mujoco_urdf_text(spec.urdf.read_text()))
        mj_spec.body(spec.base_link).add_freejoint()
        self.model = mj_spec.compile()
        self.data = mujoco.MjData(self.model)
        self.jid = {n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names}
        missing = [n for n, j in self.jid.items() if j < 0]
        if missing:
            raise ValueError(f"mink: the MuJoCo model has no joint(s) {missing}")
        self.q_adr = np.array([self.model.jnt_qposadr[self.jid[n]] for n in self.joint_names])
        self.v_adr = np.array([self.model.jnt_dofadr[self.jid[n]] for n in self.joint_names])
        self.base = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, spec.base_link)
        self.bodies = {}
        self._held = None

    def _hold(self, moving, start_q):
        key = tuple(moving)
        if self._held != key:
            for i, n in enumerate(self.joint_names):
                if n not in moving:
                    j = self.jid[n]
                    self.model.jnt_limited[j] = 1
                    self.model.jnt_range[j] = [start_q[i], start_q[i]]
            self.limits = [self.mink.ConfigurationLimit(self.model)]
            self._held = key

    def _body(self, link):
        if link not in self.bodies:
            b = self.mujoco.mj_name2id(self.model, self.mujoco.mjtObj.mjOBJ_BODY, link)
            if b < 0:
                raise ValueError(f"mink: no body {link!r} in the MuJoCo model of {self.spec.urdf}")
            self.bodies[link] = b
        return self.bodies[link]

    def _qpos(self, state) -> np.ndarray:
        qpos = np.array(self.model.qpos0)
        quat = np.zeros(4)
        self.mujoco.mju_mat2Quat(quat, np.ascontiguousarray(state.base[:3, :3]).ravel())
        qpos[:3], qpos[3:7] = state.base[:3, 3], quat
        qpos[self.q_adr] = state.q
        return qpos

    # -- conformance ------------------------------------------------------------------------
    def _place(self, state) -> None:
        self.data.qpos[:] = self._qpos(state)
        self.mujoco.mj_kinematics(self.model, self.data)
        self.mujoco.mj_comPos(self.model, self.data)

    def _ours(self, jacp, jacr, R_B):
        J = np.vstack([jacp, jacr]) if jacr is not None else jacp
        base = J[:, :6].copy()
        base[:, 3:6] = base[:, 3:6] @ R_B.T
        return np.hstack([base, J[:, self.v_adr]])

    def fk(self, state, frames):
        self._place(state)
        return np.stack([body_pose(self.data, self._body(f)) for f in frames])

    def jacobian(self, state, frame):
        self._place(state)
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        self.mujoco.mj_jacBody(self.model, self.data, jacp, jacr, self._body(frame))
        return self._ours(jacp, jacr, state.base[:3, :3])

    def com(self, state):
        self._place(state)
        return np.array(self.data.subtree_com[self.base])

    def com_jacobian(self, state):
        self._place(state)
        jacp = np.zeros((3, self.model.nv))
        self.mujoco.mj_jacSubtreeCom(self.model, self.data, jacp, self.base)
        return self._ours(jacp, None, state.base[:3, :3])

    def solve(self, problem, start, settings, method):
        mink = self.mink
        self._hold(problem.moving, start.q)
        qpos = self._qpos(start)
        conf = mink.Configuration(self.model, qpos)
        tasks = []
        for link, T in problem.soles.items():
            self._body(link)
            task = mink.FrameTask(link, "body", position_cost=1.0, orientation_cost=1.0)
            task.set_target(mink.SE3.from_matrix(T))
            tasks.append(task)
        com = mink.ComTask(cost=[1.0, 1.0, 1.0 if problem.com_axes == "xyz" else 0.0])
        com.set_target(np.asarray(problem.com, dtype=float))
        body = mink.FrameTask(self.spec.base_link, "body", position_cost=0.0, orientation_cost=1.0)
        T_body = np.eye(4)
        T_body[:3, :3] = problem.body_rotation
        body.set_target(mink.SE3.from_matrix(T_body))
        tasks += [com, body]
        axes = [0, 1] if problem.com_axes == "xy" else [0, 1, 2]
        deadline = time.perf_counter() + settings.time_limit
        steps, success, message = 0, False, ""
        while True:
            data = conf.data
            residuals = {}
            for link, T_star in problem.soles.items():
                T = body_pose(data, self._body(link))
                residuals[f"sole {link}"] = (float(np.linalg.norm(T[:3, 3] - T_star[:3, 3])),
                                             rotation_angle(T[:3, :3], T_star[:3, :3]))
            residuals["com"] = float(np.linalg.norm((data.subtree_com[self.base] - problem.com)[axes]))
            residuals["body"] = rotation_angle(body_pose(data, self.base)[:3, :3], problem.body_rotation)
            verdict = loop_verdict(residuals, settings, steps, deadline)
            if verdict is not None:
                success, message = verdict
                break
            try:
                v = mink.solve_ik(conf, tasks, DT, QP_SOLVER, limits=self.limits)
            except Exception as exc:  # noqa: BLE001 - mink raises its own errors (infeasible QP)
                message = " ".join(f"mink: {type(exc).__name__}: {exc}".split())[:300]
                break
            conf.integrate_inplace(v, DT)
            steps += 1
        qf = np.array(conf.q)
        base = body_pose(conf.data, self.base)
        return WholeBodyOutcome(WholeBodyState(base, qf[self.q_adr]), success, steps, message,
                                "FrameTask costs 1/1, ComTask cost 1, body orientation cost 1, ConfigurationLimit, "
                                f"dt {DT:g}, {QP_SOLVER}; held joints by a zero-width range")
