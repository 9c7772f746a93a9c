"""The reference implementation's batched numpy path.

Same conventions as the recursive adapter ("reference"), but the work is done
on arrays of configurations: Robot.forward_kinematics_batch(Q) -> (N, n_links,
4, 4) and Robot.jacobian_batch(Q, link) -> (N, 6, k route joints), which read
only the description fields of the links (no per-link state). Single-config
calls are batches of one.

IK: only the closed form ("analytic", reference_impl.fast.analytic_batch.leg_ik_batch_full,
whose q columns are spec.leg_joints[side]) for the foot frames of robots that have
one; ik_batch solves all targets in one vectorised call (verify=True: its success
flag includes an FK check at tol = min(position_tol, rotation_tol)). Mass and
centre of mass are not on the batched path (see "reference").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .common import as_batch, as_pose, as_poses, as_starts, check_method, frame_list, scatter_columns
from .base import Capabilities, IKOutcome, IKSettings, NotSupported
from reference_impl.fast.analytic_batch import leg_ik_batch_full as leg_ik_batch

from ..robot_models import closed_form_leg, closed_form_unavailable
from .reference import ReferenceAdapter, side_of


class ReferenceBatchedAdapter(ReferenceAdapter):
    """reference_impl.Robot through its *_batch methods (numpy arrays of states)."""

    name = "reference_batched"
    capabilities = Capabilities(batched=True, mass=False, ik_joint_limits=False)
    ik_methods = ("analytic",)
    step_methods = ()  # its only IK is the closed form: no one-step iterative IK

    @property
    def ik_batch_methods(self) -> tuple[str, ...]:
        """Every IK method here is a vectorised batch solve."""
        return self.ik_methods

    def __init__(self, spec):
        super().__init__(spec)
        self.ik_unsupported = closed_form_unavailable(spec)  # its only IK is the closed form
        self.ik_methods = () if self.ik_unsupported else ("analytic",)
        self._link_index = {name: i for i, name in enumerate(self.robot.link_names)}

    # -- kinematics ---------------------------------------------------------------------
    def fk_batch(self, Q, frames: Sequence[str]) -> np.ndarray:
        frames = frame_list(frames)
        for frame in frames:
            self._check_frame(frame)
        T = self.robot.forward_kinematics_batch(as_batch(Q, len(self.joint_names)))
        return np.asarray(T)[:, [self._link_index[f] for f in frames]]

    def jacobian_batch(self, Q, frame: str) -> np.ndarray:
        self._check_frame(frame)
        J = self.robot.jacobian_batch(as_batch(Q, len(self.joint_names)), frame)
        return scatter_columns(J, self.robot.route_joints(frame), self.joint_names)

    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        return self.fk_batch(np.asarray(q, dtype=float)[None], frames)[0]

    def jacobian(self, q, frame: str) -> np.ndarray:
        return self.jacobian_batch(np.asarray(q, dtype=float)[None], frame)[0]

    def total_mass(self) -> float:
        raise NotSupported(f"{self.name}: total mass not on the batched path")

    def center_of_mass(self, q) -> np.ndarray:
        raise NotSupported(f"{self.name}: centre of mass not on the batched path")

    # -- IK -----------------------------------------------------------------------------
    def ik(self, target, frame: str, q0, settings: IKSettings, method: str) -> IKOutcome:
        return self.ik_batch(as_pose(target)[None], frame, q0, settings, method)[0]

    def ik_batch(self, targets, frame: str, q0, settings: IKSettings, method: str) -> list[IKOutcome]:
        check_method(self, method)
        self._check_frame(frame)
        targets = as_poses(targets)
        starts = as_starts(q0, len(targets), len(self.joint_names))
        side = side_of(self.spec, frame)
        tol = min(settings.position_tol, settings.rotation_tol)
        out = leg_ik_batch(closed_form_leg(self.spec, side), targets, verify=True, tol=tol)
        leg = [self.joint_names.index(j) for j in self.spec.leg_joints[side]]
        Q = np.array(starts)
        Q[:, leg] = out.q
        return [
            IKOutcome(
                q=q, library_success=bool(ok), iterations=0,
                message=f"closed form, branch {int(b)}" if b >= 0 else "target out of reach",
                settings_used=f"closed form, batched (no iteration), its FK check at tol {tol:g}",
            )
            for q, ok, b in zip(Q, out.success, out.branch)
        ]
