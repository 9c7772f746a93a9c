"""PyBullet (`pybullet`) behind the suite's interface.

Library conventions handled here:
  * Model: its own physics client per adapter, connect(DIRECT) (no GUI), then
    loadURDF(spec.urdf, useFixedBase=True) of the clean, mesh-free URDF; the client is
    disconnected by close() (and __del__). Importing pybullet prints a build-time banner and
    loadURDF prints b3Warning lines ("No inertial data for link, using mass=1, ...") from
    C++ to fd 1: both are captured (load_messages) and never reach the progress lines.
  * Indices: a link's index is that of the joint whose child it is (getJointInfo item 12);
    the base link is -1. calculateJacobian's columns and calculateInverseKinematics' output
    run over the movable (non-fixed) joints in joint-index order; they are matched by name
    into the reference order (JointMap).
  * World: getBasePositionAndOrientation is the base's centre of mass, not its link frame.
    The base link frame is that COM pose composed with the inverse of the base's local
    inertial frame (getDynamicsInfo(body, -1) items 3-4); every pose and Jacobian is
    expressed in that frame (world = the base link's frame).
  * FK: resetJointState of every movable joint, then getLinkState(body, link,
    computeForwardKinematics=True). Its link-frame items (4: worldLinkFramePosition, 5:
    worldLinkFrameOrientation) come out in float32 precision (known_issues.toml says how
    far off), while the COM items (0, 1) and the local inertial frame (2, 3) are double:
    the adapter composes T_link = T_com · T_inertial⁻¹, double precision throughout.
    Rotations through getMatrixFromQuaternion.
  * Jacobian: calculateJacobian(body, link, localPosition=[0, 0, 0], q, dq=0, ddq=0) with
    every movable joint's q (its docs: the point "in link local coordinates around its
    center of mass"; checked against the reference: localPosition 0 gives the link frame's origin, as bullet3
    issue 4668 found). Rows (linear; angular) in PyBullet's world axes about that point,
    rotated into the base frame's axes: the suite's convention.
  * Mass / COM: not offered (capabilities.mass=False): a link without <inertial> gets
    mass 1 and the fixed base mass 0 in PyBullet's dynamics info.
  * IK: calculateInverseKinematics(body, link, position, orientation (x y z w), ...) with
    the target expressed in PyBullet's world; it returns every movable joint and starts
    from the current joint state, so q0 is written with resetJointState first. It returns
    no success flag: library_success is the adapter's residual check through PyBullet's own
    FK (the tolerances of the settings), the protocol's judge decides. Its solver is its
    default (IK_DLS, damped least squares, jointDamping default). Methods:
      - "single_call": one call with maxNumIterations = max_iter and residualThreshold =
        min(position_tol, rotation_tol) (position_tol for position-only targets);
      - "accurate_loop": the loop of its examples ("accurate IK"): call, write the answer
        with resetJointState, read the link pose, until the pose meets the tolerances, at
        max_iter calls or at the time limit; each call as "single_call";
      - "nullspace": the same loop with its documented null-space form, lowerLimits /
        upperLimits (the reference limits), jointRanges (upper - lower) and restPoses (the
        robot's nominal posture), which biases the answer toward the rest pose inside the
        limits (the limits are not hard constraints).
    Position-only targets: no targetOrientation (its position-only call).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .common import (JointMap, as_configuration, as_pose, check_method, frame_list, import_reason,
                      iterate_to_target, reached, reference_joint_limits, reference_joint_names, require,
                      tolerance_text, unknown_frame)
from ._quiet import captured_output
from .base import Adapter, Capabilities, IKOutcome, IKSettings, NotSupported

BASE_INDEX = -1
IK_METHODS = ("accurate_loop", "single_call", "nullspace")  # the first is the one a caller gets by default


def _import_pybullet():
    with captured_output():  # its import prints "pybullet build time: ..."
        return require("pybullet", "pybullet")


def rotation_to_quaternion(R: np.ndarray) -> list[float]:
    """Unit quaternion (x, y, z, w) of rotation matrix R (Shepperd's method, largest pivot)."""
    R = np.asarray(R, dtype=float)
    trace = np.trace(R)
    candidates = [trace, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s]
    q = np.array(q)
    return list(q / np.linalg.norm(q))


class PybulletAdapter(Adapter):
    name = "pybullet"
    library = "pybullet"
    capabilities = Capabilities(fk=True, jacobian=True, batched=False, mass=False, ik_joint_limits=False)
    ik_methods = IK_METHODS

    @classmethod
    def unavailable_reason(cls) -> str:
        with captured_output():
            return import_reason("pybullet", "pybullet")

    def __init__(self, spec):
        super().__init__(spec)
        self.client = None
        p = self.p = _import_pybullet()
        self.joint_names = reference_joint_names(spec)
        self.joint_limits = reference_joint_limits(spec)
        with captured_output() as printed:
            self.client = p.connect(p.DIRECT)
            try:
                self.body = p.loadURDF(str(spec.urdf), useFixedBase=True, physicsClientId=self.client)
            except p.error as exc:
                self.close()
                raise ValueError(f"{self.name}: loadURDF cannot load {spec.urdf}: {exc}") from None
        self.load_messages = printed
        info = [p.getJointInfo(self.body, i, physicsClientId=self.client)
                for i in range(p.getNumJoints(self.body, physicsClientId=self.client))]
        self.link_index = {spec.base_link: BASE_INDEX}
        self.link_index.update({row[12].decode(): row[0] for row in info})
        self.movable = [row[0] for row in info if row[2] != p.JOINT_FIXED]
        movable_names = [info[i][1].decode() for i in self.movable]
        self.q_map = JointMap.from_order(self.joint_names, movable_names, self.name)
        self._size = len(self.movable)
        lower, upper = self.joint_limits
        self._lower = list(self.q_map.scatter(lower, self._size))
        self._upper = list(self.q_map.scatter(upper, self._size))
        self._ranges = [hi - lo for lo, hi in zip(self._lower, self._upper)]
        nominal = np.array([spec.nominal_posture.get(j, 0.0) for j in self.joint_names])
        self._rest = list(self.q_map.scatter(nominal, self._size))
        com_position, com_orientation = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        local_position, local_orientation = p.getDynamicsInfo(self.body, BASE_INDEX, physicsClientId=self.client)[3:5]
        self.T_world_base = self._pose(com_position, com_orientation) @ np.linalg.inv(
            self._pose(local_position, local_orientation))
        self.T_base_world = np.linalg.inv(self.T_world_base)

    def close(self) -> None:
        """Disconnect this adapter's physics client (idempotent)."""
        if getattr(self, "client", None) is not None:
            try:
                self.p.disconnect(physicsClientId=self.client)
            except Exception:  # noqa: BLE001 - already disconnected (interpreter exit)
                pass
            self.client = None

    def __del__(self):
        self.close()

    def _pose(self, position, quaternion) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = np.reshape(self.p.getMatrixFromQuaternion(quaternion), (3, 3))
        T[:3, 3] = position
        return T

    def _index(self, frame) -> int:
        if not isinstance(frame, str) or frame not in self.link_index:
            raise unknown_frame(self.name, frame, self.spec.name)
        return self.link_index[frame]

    def _set_state(self, q_library) -> None:
        for joint, value in zip(self.movable, q_library):
            self.p.resetJointState(self.body, joint, float(value), physicsClientId=self.client)

    def _state(self) -> np.ndarray:
        states = self.p.getJointStates(self.body, self.movable, physicsClientId=self.client)
        return np.array([s[0] for s in states], dtype=float)

    def _link_pose(self, index: int) -> np.ndarray:
        """Link frame in the base frame: COM pose (double) · local inertial frame⁻¹ (docstring)."""
        if index == BASE_INDEX:
            return np.eye(4)
        state = self.p.getLinkState(self.body, index, computeForwardKinematics=True, physicsClientId=self.client)
        T_com = self._pose(state[0], state[1])
        return self.T_base_world @ T_com @ np.linalg.inv(self._pose(state[2], state[3]))

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        q = as_configuration(q, len(self.joint_names))
        indices = [self._index(f) for f in frame_list(frames)]
        self._set_state(self.q_map.scatter(q, self._size))
        return np.stack([self._link_pose(i) for i in indices])

    def jacobian(self, q, frame: str) -> np.ndarray:
        q = as_configuration(q, len(self.joint_names))
        index = self._index(frame)
        q_library = list(self.q_map.scatter(q, self._size))
        zeros = [0.0] * self._size
        linear, angular = self.p.calculateJacobian(self.body, index, [0.0, 0.0, 0.0], q_library, zeros, zeros,
                                                   physicsClientId=self.client)
        R = self.T_base_world[:3, :3]
        J = np.vstack([R @ np.array(linear, dtype=float), R @ np.array(angular, dtype=float)])
        return self.q_map.columns(J)

    # -- IK: calculateInverseKinematics -----------------------------------------------------
    def ik(self, target, frame: str, q0, settings: IKSettings, method: str = "accurate_loop") -> IKOutcome:
        check_method(self, method)
        index = self._index(frame)
        if index == BASE_INDEX:
            raise NotSupported(f"{self.name}: frame {frame!r} has no joints to solve for")
        target = as_pose(target)
        q0 = as_configuration(q0, len(self.joint_names))
        T_world = self.T_world_base @ target
        threshold = min(settings.position_tol, settings.rotation_tol) if settings.orientation else settings.position_tol
        options = dict(maxNumIterations=int(settings.max_iter), residualThreshold=float(threshold),
                       physicsClientId=self.client)
        if settings.orientation:
            options["targetOrientation"] = rotation_to_quaternion(T_world[:3, :3])
        null_space = ""
        if method == "nullspace":
            options.update(lowerLimits=self._lower, upperLimits=self._upper, jointRanges=self._ranges,
                           restPoses=self._rest)
            null_space = ", null space: lowerLimits/upperLimits (reference), jointRanges, restPoses (nominal posture)"
        position = list(T_world[:3, 3])
        self._set_state(self.q_map.scatter(q0, self._size))

        def call():
            self._set_state(self.p.calculateInverseKinematics(self.body, index, position, **options))

        settings_used = (f"calculateInverseKinematics (IK_DLS, default damping), maxNumIterations {settings.max_iter}, "
                         f"residualThreshold {threshold:g}, "
                         f"{'pose' if settings.orientation else 'position only'}{null_space}; ")
        if method == "single_call":
            call()
            T = self._link_pose(index)
            ok = reached(T, target, settings)
            return IKOutcome(
                q=self.q_map.gather(self._state()), library_success=ok, iterations=1,
                message=("no success flag from PyBullet; the adapter's check through its FK: "
                         f"{'within' if ok else 'outside'} the tolerances after one call"),
                settings_used=settings_used + f"one call; success = the adapter's check, {tolerance_text(settings)}")
        return iterate_to_target(
            target, settings, lambda: self._link_pose(index), call, lambda: self.q_map.gather(self._state()),
            self.joint_names, self.joint_limits,
            settings_used=settings_used + (f"reset-state/IK loop of its examples, at most max_iter "
                                           f"{settings.max_iter} calls, time limit {settings.time_limit:g} s, "
                                           f"success = the loop's check through PyBullet's FK, "
                                           f"{tolerance_text(settings)}"))
