"""Pinocchio on a free-flyer model, with OUR stacked CLIK (Pinocchio has no IK solver).

Model: buildModelFromUrdf(urdf, JointModelFreeFlyer()): q = [p_B, quaternion of R_B
(x, y, z, w), joints], v = [R_Bᵀ v_B, R_Bᵀ ω_B, q̇] (base velocity in LOCAL axes).

Solve (the CLIK loop of Pinocchio's documentation, stacked over tasks; this suite's code):
    sole s:  e_s = log6(oMs⁻¹ oMs*),  J_s = −Jlog6(iMd⁻¹) J_s^LOCAL
    body:    the angular rows of the same for the base frame (target: R_B*, its own position)
    COM:     e_c = c − c*  (rows of com_axes),  J_c = jacobianCenterOfMass
    e = [e_s...; e_c; e_b], J = [J_s...; J_c; J_b] on the columns of the base and the moving joints
    v = −Jᵀ (J Jᵀ + λ I)⁻¹ e,  q ← pin.integrate(q, v)        (λ = 1e-12, dt = 1)
Joint limits are not enforced (as in the documentation's loop). Conformance: frame and COM
Jacobians with the base's columns converted to world axes (floating_base.base_columns_from_local).
"""

from __future__ import annotations

import time

import numpy as np

from reference_impl.floating_base import base_columns_from_local
from reference_impl.rotation import rotation_angle

from ..common import reference_joint_names, require
from .base import WholeBodyAdapter, WholeBodyOutcome, WholeBodyState, loop_verdict

DAMPING = 1e-12
COM_ROWS = {"xy": [0, 1], "xyz": [0, 1, 2]}


class PinocchioWholeBody(WholeBodyAdapter):
    name = "pinocchio"
    library = "pin"
    methods = ("clik_stacked",)
    conformance = True

    def __init__(self, spec):
        super().__init__(spec)
        pin = self.pin = require("pinocchio", "pin")
        self.joint_names = reference_joint_names(spec)
        self.model = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        ids = [self.model.getJointId(n) for n in self.joint_names]
        missing = [n for n, i in zip(self.joint_names, ids) if i >= self.model.njoints]
        if missing:
            raise ValueError(f"pinocchio: the free-flyer model has no joint(s) {missing}")
        self.q_idx = np.array([self.model.joints[i].idx_q for i in ids])
        self.v_idx = np.array([self.model.joints[i].idx_v for i in ids])
        self.base_frame = self._frame(spec.base_link)

    def _frame(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise ValueError(f"pinocchio: no frame {name!r} in {self.spec.urdf}")
        return self.model.getFrameId(name)

    def to_q(self, state: WholeBodyState) -> np.ndarray:
        q = self.pin.neutral(self.model)
        q[:3] = state.base[:3, 3]
        q[3:7] = self.pin.Quaternion(state.base[:3, :3]).coeffs()
        q[self.q_idx] = state.q
        return q

    def to_state(self, q: np.ndarray) -> WholeBodyState:
        base = np.eye(4)
        base[:3, 3] = q[:3]
        base[:3, :3] = self.pin.Quaternion(q[3:7]).normalized().toRotationMatrix()
        return WholeBodyState(base, np.array(q[self.q_idx]))

    def _world_columns(self, J: np.ndarray, R_B: np.ndarray) -> np.ndarray:
        return np.hstack([base_columns_from_local(J[:, :6], R_B), J[:, self.v_idx]])

    # -- conformance ----------------------------------------------------------------------
    def fk(self, state, frames):
        self.pin.framesForwardKinematics(self.model, self.data, self.to_q(state))
        return np.stack([self.data.oMf[self._frame(f)].homogeneous for f in frames])

    def jacobian(self, state, frame):
        J = self.pin.computeFrameJacobian(self.model, self.data, self.to_q(state), self._frame(frame),
                                          self.pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return self._world_columns(J, state.base[:3, :3])

    def com(self, state):
        return np.array(self.pin.centerOfMass(self.model, self.data, self.to_q(state)))

    def com_jacobian(self, state):
        return self._world_columns(self.pin.jacobianCenterOfMass(self.model, self.data, self.to_q(state)),
                                   state.base[:3, :3])

    # -- the stacked CLIK -----------------------------------------------------------------
    def _tasks(self, q, problem, soles, body_target):
        pin, model, data = self.pin, self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        errors, rows, residuals = [], [], {}
        for link, fid in soles.items():
            oMf, oMdes = data.oMf[fid], pin.SE3(problem.soles[link])
            iMd = oMf.actInv(oMdes)
            errors.append(pin.log6(iMd).vector)
            rows.append(-pin.Jlog6(iMd.inverse()) @ pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL))
            residuals[f"sole {link}"] = (float(np.linalg.norm(oMf.translation - oMdes.translation)),
                                         rotation_angle(oMf.rotation, oMdes.rotation))
        axes = COM_ROWS[problem.com_axes]
        c = pin.centerOfMass(model, data, q)
        errors.append((c - problem.com)[axes])
        rows.append(pin.jacobianCenterOfMass(model, data, q)[axes])
        residuals["com"] = float(np.linalg.norm((c - problem.com)[axes]))
        oMb = data.oMf[self.base_frame]
        iMd = oMb.actInv(pin.SE3(body_target, oMb.translation))
        errors.append(pin.log6(iMd).vector[3:])
        rows.append((-pin.Jlog6(iMd.inverse()) @ pin.getFrameJacobian(model, data, self.base_frame,
                                                                      pin.ReferenceFrame.LOCAL))[3:])
        residuals["body"] = rotation_angle(oMb.rotation, body_target)
        return np.concatenate(errors), np.vstack(rows), residuals

    def solve(self, problem, start, settings, method):
        pin = self.pin
        soles = {link: self._frame(link) for link in problem.soles}
        moving = [self.joint_names.index(j) for j in problem.moving]
        columns = np.concatenate([np.arange(6), self.v_idx[moving]])
        q = self.to_q(start)
        deadline = time.perf_counter() + settings.time_limit
        steps, success, message = 0, False, ""
        while True:
            err, J, residuals = self._tasks(q, problem, soles, problem.body_rotation)
            verdict = loop_verdict(residuals, settings, steps, deadline)
            if verdict is not None:
                success, message = verdict
                break
            Jc = J[:, columns]
            v = np.zeros(self.model.nv)
            v[columns] = -Jc.T @ np.linalg.solve(Jc @ Jc.T + DAMPING * np.eye(len(err)), err)
            q = pin.integrate(self.model, q, v)
            steps += 1
        return WholeBodyOutcome(self.to_state(q), success, steps, message,
                                f"stacked CLIK (ours), damping {DAMPING:g}, dt 1, limits not enforced")
