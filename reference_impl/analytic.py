"""Closed-form inverse kinematics of a 6-DOF humanoid leg: Kajita's IK_leg, made exact.

    from reference_impl.analytic import LegGeometry, leg_ik
    geo = LegGeometry.from_robot(robot, "l_leg_end")   # ValueError if the leg is not of this form
    res = leg_ik(geo, target)                           # IKResult; target: sole pose in the root frame

The leg is hip yaw (z), hip roll (x), hip pitch (y), knee (y), ankle pitch (y), ankle
roll (x); each model axis is ± that axis and the angles carry the model's signs.
Kajita's IK_leg (Introduction to Humanoid Robotics, ch. 2), step by step as leg_branch
computes it, with C the yaw axis at hip height and A the ankle point:

    r  = Rᵀ (C − A)                                      the hip seen from the ankle, foot frame
    q₇ = atan2(r_y, r_z)                                 ankle roll
    q₂ = atan2(e_y, e_x),  e = (n × e_z)/|n × e_z|,  n = R Rx(q₇)ᵀ e_y        hip yaw
    cos(q₅ − β) = (|u|² − |t|² − |s|²) / 2|t||s|,  u = Rx(q₇) Rᵀ (H − A)   knee (cosine rule)
    q₆ = ∠(Ry(−q₅) t + s) − ∠(−u)                         ankle pitch
    Rz(q₂)ᵀ R Rx(q₇)ᵀ Ry(q₅ + q₆)ᵀ = Rx(q₃) Ry(q₄)         hip roll, hip pitch

H = C + d·e is the hip point (d = hip_offset, 0 in Kajita's leg), t and s the thigh and
shank in the pitch plane. Why these steps are exact for legs with offsets (the OP3),
and how they reduce to the book's: docs/lecture.md, "The closed form".

Each of three choices gives a second solution: ankle roll q₇ ± π, hip yaw ± π (e → −e),
knee β ∓ acos(·). Branch b = 4·roll + 2·yaw + knee (the natural bend first). leg_ik
returns the first branch that is reachable and within the joint limits. The batched
form of the same steps is reference_impl/fast/analytic_batch.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import rotation_angle_batch
from .checks import as_pose
from .ik_result import IKResult
from .robot import Robot
from .rotation import rot_x, rot_y, rot_z

AXES = ("z", "x", "y", "y", "y", "x")  # hip yaw, roll, pitch, knee, ankle pitch, ankle roll
_UNIT = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}
STRUCTURE_TOL = 1e-12  # how exactly a model must have the assumed structure (m)
COS_SLACK = 1e-10  # |cos knee| up to 1 + this counts as reachable (straight knee, rounding)
N_BRANCHES = 8


@dataclass(frozen=True, eq=False)
class LegGeometry:
    """What the closed form needs of one leg, read from a loaded robot (which it keeps,
    for the FK check; the batched FK leaves that robot's state alone).

    Frames as in the model; y offsets along the (parallel) pitch axes cancel.
    """

    robot: Robot
    foot: str
    joints: tuple[str, ...]
    signs: np.ndarray  # model axis = sign × canonical axis (z, x, y, y, y, x)
    yaw_origin: np.ndarray  # hip-yaw joint origin in the root frame
    hip_height: float  # z of the hip point in the yaw frame (hip_roll origin z)
    hip_offset: float  # d: x of the hip point in the yaw frame
    thigh: np.ndarray  # (x, z) of the knee from the hip-pitch origin
    shank: np.ndarray  # (x, z) of the ankle pitch from the knee
    ankle_offset: float  # x of the ankle-roll origin from the ankle point
    T_sole: np.ndarray  # 4×4 pose of the foot frame in the ankle-roll link
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_robot(cls, robot: Robot, foot: str, joints=None) -> LegGeometry:
        """Read the leg ending at link foot; ValueError if it is not of the assumed form."""
        route = [robot.links[j] for j in robot.route(foot)]
        movable = [link for link in route if link.is_movable]
        names = tuple(link.joint_name for link in movable)
        if joints is not None and tuple(joints) != names:
            raise ValueError(f"the route to '{foot}' has joints {names}, not {tuple(joints)}")
        if len(movable) != 6 or route[:6] != movable:
            found = tuple(link.joint_name + ("" if link.is_movable else " (fixed)") for link in route)
            raise ValueError(f"'{foot}': expected 6 revolute joints then fixed ones, got {found}")
        signs = np.array([_axis_sign(link, axis) for link, axis in zip(movable, AXES)])
        yaw, roll, pitch, knee, ankle, ankle_roll = (link.b for link in movable)
        y_offsets = pitch[1] + knee[1] + ankle[1] + ankle_roll[1]
        for ok, what in (
            (abs(roll[1]) < STRUCTURE_TOL, "the hip roll axis must meet the yaw axis (hip_roll y = 0)"),
            (abs(pitch[2]) < STRUCTURE_TOL, "hip roll and pitch axes must meet (hip_pitch z = 0)"),
            (abs(ankle_roll[2]) < STRUCTURE_TOL, "ankle pitch and roll axes must meet (ankle_roll z = 0)"),
            (abs(y_offsets) < STRUCTURE_TOL, f"y offsets along the pitch axes add up to {y_offsets}, not 0"),
        ):
            _require(ok, foot, what)
        for link in movable:
            _require(np.allclose(link.R_origin, np.eye(3), atol=STRUCTURE_TOL), foot,
                     f"joint '{link.joint_name}' has an origin rotation")
        T_sole = np.eye(4)
        for link in route[6:]:
            step = np.eye(4)
            step[:3, :3], step[:3, 3] = link.R_origin, link.b
            T_sole = T_sole @ step
        lower, upper = robot.joint_limits
        index = [robot.joint_index(n) for n in names]
        return cls(
            robot=robot, foot=foot, joints=names, signs=signs, yaw_origin=yaw.copy(),
            hip_height=float(roll[2]), hip_offset=float(roll[0] + pitch[0]),
            thigh=knee[[0, 2]].copy(), shank=ankle[[0, 2]].copy(),
            ankle_offset=float(ankle_roll[0]), T_sole=T_sole, lower=lower[index], upper=upper[index],
        )


def _axis_sign(link, axis: str) -> float:
    sign = float(link.a @ _UNIT[axis])
    if abs(abs(sign) - 1.0) > STRUCTURE_TOL:
        raise ValueError(f"joint '{link.joint_name}': axis {link.a} is not ±{axis}")
    return sign


def _require(ok: bool, foot: str, what: str) -> None:
    if not ok:
        raise ValueError(f"leg ending at '{foot}' has no closed form here: {what}")


# -- Kajita's IK_leg, one branch, one target ----------------------------------------------
def ankle_pose(geo: LegGeometry, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, A: the ankle-roll link's rotation (T · T_sole⁻¹) and the ankle point
    A = p_ankle_roll − R (a, 0, 0), where the ankle pitch and roll axes meet."""
    T_ankle = T @ np.linalg.inv(geo.T_sole)
    R = T_ankle[:3, :3]
    return R, T_ankle[:3, 3] - R[:, 0] * geo.ankle_offset


def plane_angle(v: np.ndarray) -> float:
    """∠v = atan2(v_x, v_z), the angle of v in the xz-plane: Ry(α) adds α to it."""
    return float(np.arctan2(v[0], v[2]))


def flip_by_pi(angle: float) -> float:
    """angle ± π, back into (−π, π]."""
    return angle - np.pi if angle > 0 else angle + np.pi


def leg_branch(geo: LegGeometry, R: np.ndarray, A: np.ndarray, roll_flip: bool, yaw_flip: bool,
               knee_minus: bool) -> tuple[np.ndarray, bool]:
    """One solution (q₂..q₇ in canonical signs, unwrapped) for the ankle pose R, A
    (ankle_pose of the target), and whether it reaches the target.

    The steps of the module docstring, one line each. Unreachable (|cos| > 1): the
    cosine is clipped, the knee straight and the leg pointed at the target.
    """
    C = geo.yaw_origin + [0.0, 0.0, geo.hip_height]
    r = R.T @ (C - A)                                        # the hip seen from the ankle, foot frame
    q7 = np.arctan2(r[1], r[2])                              # ankle roll, taken into [−π/2, π/2]
    q7 = flip_by_pi(q7) if abs(q7) > np.pi / 2 else q7
    q7 = flip_by_pi(q7) if roll_flip else q7
    n = R @ rot_x(q7).T @ [0.0, 1.0, 0.0]                   # the pitch axes' direction
    e = np.array([n[1], -n[0]])                              # hip-roll axis e = n × e_z (xy)
    e = e / np.linalg.norm(e) if np.linalg.norm(e) > 1e-12 else np.array([1.0, 0.0])
    e = -e if (e[0] < 0) != yaw_flip else e                  # forward first (|q₂| ≤ π/2)
    q2 = np.arctan2(e[1], e[0])                              # hip yaw
    H = C + geo.hip_offset * np.array([e[0], e[1], 0.0])     # hip point
    u = rot_x(q7) @ R.T @ (H - A)                            # ankle-to-hip, in the pitch plane
    t, s = np.array([geo.thigh[0], 0.0, geo.thigh[1]]), np.array([geo.shank[0], 0.0, geo.shank[1]])
    beta = np.arctan2(t[0] * s[2] - t[2] * s[0], t @ s)      # thigh-to-shank angle at knee 0
    cos_knee = (u @ u - t @ t - s @ s) / (2.0 * np.linalg.norm(t) * np.linalg.norm(s))
    bend = np.arccos(np.clip(cos_knee, -1.0, 1.0))
    q5 = beta - bend if knee_minus else beta + bend          # knee, by the cosine rule
    q6 = plane_angle(rot_y(-q5) @ t + s) - plane_angle(-u)   # ankle pitch
    M = rot_z(q2).T @ R @ rot_x(q7).T @ rot_y(q5 + q6).T     # = Rx(q₃) Ry(q₄)
    q3, q4 = np.arctan2(M[2, 1], M[1, 1]), np.arctan2(M[0, 2], M[0, 0])   # hip roll, hip pitch
    return np.array([q2, q3, q4, q5, q6, q7]), bool(abs(cos_knee) <= 1.0 + COS_SLACK)


def wrap(q):
    """Angles into [−π, π): (q + π) mod 2π − π."""
    return (q + np.pi) % (2.0 * np.pi) - np.pi


def leg_solutions(geo: LegGeometry, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All N_BRANCHES solutions (8, 6) in model signs, wrapped, and (8,) reachable flags."""
    R, A = ankle_pose(geo, T)
    solutions, reachable = np.empty((N_BRANCHES, 6)), np.empty(N_BRANCHES, dtype=bool)
    for b in range(N_BRANCHES):
        q, reachable[b] = leg_branch(geo, R, A, roll_flip=bool(b & 4), yaw_flip=bool(b & 2), knee_minus=bool(b & 1))
        solutions[b] = wrap(q * geo.signs)
    return solutions, reachable


def pick_branch(reachable: np.ndarray, finite: np.ndarray, within: np.ndarray) -> int:
    """The first branch reachable, finite and within the limits; else the first reachable
    and finite one; else the first within the limits; else 0."""
    for ok in (reachable & finite & within, reachable & finite, within):
        if ok.any():
            return int(np.argmax(ok))
    return 0


def fk_errors(geo: LegGeometry, q: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and rotation errors of the foot at leg angles q (N, 6) against T (N, 4, 4),
    by the batched FK (the robot's state is left alone)."""
    robot = geo.robot
    Q = np.zeros((len(q), robot.dof))
    Q[:, [robot.joint_index(j) for j in geo.joints]] = q
    T_fk = robot.forward_kinematics_batch(Q)[:, robot.link_index(geo.foot)]
    return np.linalg.norm(T_fk[:, :3, 3] - T[:, :3, 3], axis=1), rotation_angle_batch(T_fk[:, :3, :3], T[:, :3, :3])


def leg_ik(geo: LegGeometry, target, tol: float = 1e-10) -> IKResult:
    """Closed-form IK for one sole target (4×4, root frame) → IKResult.

    success = reachable AND finite AND within the joint limits AND FK error ≤ tol
    (converged = reachable AND FK error ≤ tol); the errors are recomputed by FK.
    extra: "branch", "solutions" (8 × 6, NaN rows where a branch cannot reach) and
    "solutions_within_limits" (8 bools: reachable, finite and within the limits).
    """
    T = as_pose(target)
    solutions, reachable = leg_solutions(geo, T)
    finite = np.isfinite(solutions).all(1)
    within = finite & ((solutions >= geo.lower) & (solutions <= geo.upper)).all(1)
    branch = pick_branch(reachable, finite, within)
    q = solutions[branch]
    position_error, rotation_error = (float(e[0]) for e in fk_errors(geo, q[None], T[None]))
    exact = position_error <= tol and rotation_error <= tol
    any_reachable = bool((reachable & finite).any())
    return IKResult(
        q={j: float(v) for j, v in zip(geo.joints, q)},
        success=bool(reachable[branch] and within[branch] and exact),
        converged=any_reachable and exact, within_limits=bool(within[branch]),
        iterations=0, position_error=position_error, rotation_error=rotation_error,
        message=_message(geo, q, any_reachable, bool(within[branch]),
                         position_error, rotation_error, tol, branch),
        method="analytic",
        extra={"branch": branch, "solutions": np.where((reachable & finite)[:, None], solutions, np.nan),
               "solutions_within_limits": reachable & within},
    )


def _message(geo: LegGeometry, q, reachable: bool, within: bool, position_error: float,
             rotation_error: float, tol: float, branch: int) -> str:
    if not reachable:
        return (f"target out of reach of '{geo.foot}': no knee angle gives the hip-to-ankle distance "
                f"(thigh {np.linalg.norm(geo.thigh):.5g} m, shank {np.linalg.norm(geo.shank):.5g} m); "
                f"the clipped answer misses by {position_error:.3g} m")
    if not within:
        bad = [f"{j} ({v:.4g} not in [{lo:.4g}, {hi:.4g}])"
               for j, v, lo, hi in zip(geo.joints, q, geo.lower, geo.upper) if not lo <= v <= hi]
        return "reachable only outside the joint limits; the preferred solution violates " + ", ".join(bad)
    if not (position_error <= tol and rotation_error <= tol):
        return (f"closed form inexact: position error {position_error:.3g} m, "
                f"rotation error {rotation_error:.3g} rad > tol {tol:g}")
    return f"closed form, branch {branch}"
