"""Pinocchio (`pin`) behind the suite's interface.

Library conventions handled here:
  * Model: pin.buildModelFromUrdf(urdf), a fixed base: world = the root link's
    frame, q has one entry per revolute joint at model.joints[j].idx_q (and
    idx_v for Jacobian columns); joints are matched by name, never by position.
  * Frames: any frame name of the model (links, and Pinocchio's joint frames);
    getFrameId of an unknown name silently returns nframes, so every name is
    checked with existFrame first (unknown -> ValueError).
  * FK: framesForwardKinematics, then data.oMf[id].homogeneous (4×4).
  * Jacobian: computeFrameJacobian(..., LOCAL_WORLD_ALIGNED): rows [v; ω] about
    the frame origin in world axes — the suite's convention as is.
  * Mass and COM: the fixed-base model attaches the root link's inertia to the
    universe joint, which computeTotalMass / centerOfMass ignore (for OP3 the
    1.349 kg body is missing). We therefore build a second model with a
    free-flyer root (JointModelFreeFlyer) and evaluate mass and COM there, with
    the floating base at the identity pose (q[:7] = 0 0 0, quaternion 0 0 0 1),
    so the root link counts and world is still the root link's frame.
  * IK: Pinocchio has no IK solver; this is the CLIK loop of its documentation
    (examples/inverse-kinematics.py) for a frame: err = log6(oMf⁻¹ · oMdes),
    frame Jacobian in LOCAL corrected by Jlog6, damped pseudo-inverse
    v = −Jᵀ(JJᵀ + damp·I)⁻¹ err, q = pin.integrate(q, v·dt). It ignores joint
    limits (capabilities.ik_joint_limits=False). Stops when |err_linear| <=
    position_tol and |err_angular| <= rotation_tol (the two halves of the log6
    error), at max_iter steps, or when time_limit has elapsed. damp 1e-12 as in
    the documentation; step dt 1.0 (a full Gauss-Newton step: the documented
    example's dt=0.1 with IT_MAX=1000 cannot reach 1e-10 in 100 steps) —
    both are constructor options and recorded in IKOutcome.settings_used.
    Position-only settings (orientation False, legs of < 6 joints): the
    documentation's 3-D variant (examples/inverse-kinematics-3d.py) for a frame:
    err = p(q) − p_des in world axes, J = the linear rows of the
    LOCAL_WORLD_ALIGNED frame Jacobian, v = −Jᵀ(JJᵀ + damp·I₃)⁻¹ err.
    A loop that does not converge says why (IKTrace: stalled or still decreasing).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .common import (IKClock, IKTrace, JointMap, as_configuration, as_pose, check_method, frame_list,
                      import_reason, reference_joint_limits, reference_joint_names, require,
                      tolerance_text, unknown_frame)
from .base import Adapter, Capabilities, IKOutcome, IKSettings


def model_joint_map(model, index: str, joint_names, library: str) -> JointMap:
    """JointMap of a pin.Model's one-dof joints: index "idx_q" (q slots) or "idx_v" (v slots)."""
    slot_of = {model.names[j]: getattr(model.joints[j], index) for j in range(1, model.njoints)
               if model.joints[j].nq == 1}
    return JointMap(joint_names, slot_of, library)


class PinocchioAdapter(Adapter):
    name = "pinocchio"
    library = "pin"
    capabilities = Capabilities(batched=False, mass=True, ik_joint_limits=False)
    ik_methods = ("clik",)

    @classmethod
    def unavailable_reason(cls) -> str:
        return import_reason("pinocchio", "pin")

    def __init__(self, spec, clik_dt: float = 1.0, clik_damping: float = 1e-12):
        super().__init__(spec)
        pin = self.pin = require("pinocchio", "pin")
        self.clik_dt, self.clik_damping = float(clik_dt), float(clik_damping)
        self.joint_names = reference_joint_names(spec)
        self.joint_limits = reference_joint_limits(spec)
        self.model = pin.buildModelFromUrdf(str(spec.urdf))
        self.data = self.model.createData()
        self.q_map = self._joint_map(self.model, "idx_q")
        self.v_map = self._joint_map(self.model, "idx_v")
        # mass / COM model: same URDF under a free-flyer root at the identity pose
        self.mass_model = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelFreeFlyer())
        self.mass_data = self.mass_model.createData()
        self.mass_q_map = self._joint_map(self.mass_model, "idx_q")
        self._mass_q0 = pin.neutral(self.mass_model)  # base at identity, joints 0

    def _joint_map(self, model, index: str) -> JointMap:
        return model_joint_map(model, index, self.joint_names, self.name)

    def _q(self, q) -> np.ndarray:
        return self.q_map.scatter(as_configuration(q, len(self.joint_names)), self.model.nq)

    def native_inputs(self, Q) -> tuple:
        """(pinocchio, model, data, Q (N, dof) in Pinocchio's q order): what a user's own loop of
        pin calls takes (the benchmark's paired timings call pin directly with these)."""
        return self.pin, self.model, self.data, np.ascontiguousarray(self.q_map.scatter(Q, self.model.nq))

    def frame_id(self, frame: str) -> int:
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise unknown_frame(self.name, frame, self.spec.name)
        return self.model.getFrameId(frame)

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        ids = [self.frame_id(f) for f in frame_list(frames)]
        self.pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return np.stack([self.data.oMf[i].homogeneous for i in ids])

    def jacobian(self, q, frame: str) -> np.ndarray:
        fid = self.frame_id(frame)
        J = self.pin.computeFrameJacobian(
            self.model, self.data, self._q(q), fid, self.pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return self.v_map.columns(J)

    def total_mass(self) -> float:
        return float(self.pin.computeTotalMass(self.mass_model))

    def center_of_mass(self, q) -> np.ndarray:
        qf = self.mass_q_map.scatter(as_configuration(q, len(self.joint_names)), self.mass_model.nq,
                                     fill=self._mass_q0)
        return np.array(self.pin.centerOfMass(self.mass_model, self.mass_data, qf))

    # -- IK: the documented CLIK loop ----------------------------------------------------
    def _clik_error(self, fid: int, oMdes, orientation: bool):
        """(error, iMd) at the placed frames: log6(oMf⁻¹·oMdes), or p − p_des when position-only."""
        oMf = self.data.oMf[fid]
        if not orientation:
            return oMf.translation - oMdes.translation, None
        iMd = oMf.actInv(oMdes)
        return self.pin.log6(iMd).vector, iMd

    def _clik_velocity(self, q, fid: int, err, iMd) -> np.ndarray:
        """v = −Jᵀ(JJᵀ + damp·I)⁻¹ err with the task Jacobian of the error above."""
        pin, model, data = self.pin, self.model, self.data
        if iMd is None:  # the documentation's 3-D variant, in world axes
            J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        else:
            J = -pin.Jlog6(iMd.inverse()) @ pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
        return -J.T @ np.linalg.solve(J @ J.T + self.clik_damping * np.eye(len(err)), err)

    def ik(self, target, frame: str, q0, settings: IKSettings, method: str = "clik") -> IKOutcome:
        check_method(self, method)
        pin, model, data = self.pin, self.model, self.data
        fid = self.frame_id(frame)
        oMdes = pin.SE3(as_pose(target))
        q = self._q(q0)
        clock = IKClock(settings)
        trace = IKTrace(self.joint_names, *self.joint_limits)
        steps, success, message = 0, False, ""
        while True:
            pin.framesForwardKinematics(model, data, q)
            err, iMd = self._clik_error(fid, oMdes, settings.orientation)
            trace.record(np.linalg.norm(err))
            rotation_ok = not settings.orientation or np.linalg.norm(err[3:]) <= settings.rotation_tol
            if np.linalg.norm(err[:3]) <= settings.position_tol and rotation_ok:
                success, message = True, f"converged in {steps} steps"
                outside = trace.joints_outside_limits(self.q_map.gather(q))
                if outside:  # the documented loop ignores limits: say so where it matters
                    message += f"; joint(s) {', '.join(outside)} outside their limits (CLIK ignores them)"
                break
            message = clock.stop_reason(steps)
            if message:
                message = trace.failure_message(message, self.q_map.gather(q))
                break
            q = pin.integrate(model, q, self._clik_velocity(q, fid, err, iMd) * self.clik_dt)
            steps += 1
        error_kind = "log6" if settings.orientation else "position (3-D CLIK)"
        return IKOutcome(
            q=self.q_map.gather(q).copy(),
            library_success=success,
            iterations=steps,
            message=message,
            settings_used=(
                f"{error_kind} {tolerance_text(settings)}, "
                f"max_iter {settings.max_iter}, time limit {settings.time_limit:g} s, "
                f"dt {self.clik_dt:g}, damp {self.clik_damping:g}, joint limits ignored"
            ),
        )
