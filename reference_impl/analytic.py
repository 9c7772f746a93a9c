"""Closed-form inverse kinematics of a 6-DOF humanoid leg (Kajita's IK_leg, made exact).

    from reference_impl.analytic import LegGeometry, leg_ik, leg_ik_batch
    geo = LegGeometry.from_robot(robot, "l_leg_end")   # ValueError if the leg is not of this form
    res = leg_ik(geo, target)                  # IKResult; target: sole pose in the root frame
    out = leg_ik_batch(geo, targets)           # targets (N, 4, 4) -> out.q (N, 6), out.success

The leg is hip yaw (z), hip roll (x), hip pitch (y), knee (y), ankle pitch (y), ankle
roll (x); each model axis is ± that axis and the angles carry the model's signs.

Kajita's IK_leg (Introduction to Humanoid Robotics, chapter 2), for intersecting hip axes
at p₁ = hip point, thigh A, shank B, ankle at p₇ with orientation R₇:

    r  = R₇ᵀ (p₁ − p₇),  C = |r|
    q₅ = acos((C² − A² − B²) / 2AB)                                   knee
    q₆ = −atan2(r_x, sign(r_z)·√(r_y² + r_z²)) − asin(A sin(π − q₅)/C)   ankle pitch
    q₇ = atan2(r_y, r_z), shifted by ±π into [−π/2, π/2]              ankle roll
    R  = R₁ᵀ R₇ Rx(q₇)ᵀ Ry(q₅ + q₆)ᵀ
    q₂ = atan2(−R₁₂, R₂₂),  q₃ = atan2(R₃₂, −R₁₂ sin q₂ + R₂₂ cos q₂),
    q₄ = atan2(−R₃₁, R₃₃)                                             hip yaw, roll, pitch

The OP3 is not quite that leg: its hip-pitch axis passes d = 0.0001 m in front of the
hip-yaw axis (hip_roll x −0.024 + hip_pitch x 0.0241), and the sole is not at the
ankle: the ankle-roll origin is 0.0241 m behind the ankle point (ank_roll origin
(−0.0241, −0.019, 0)) and the sole (0.024, 0, −0.0305) from that origin. We keep
Kajita's steps and make them exact for this geometry, with no iteration (the FK round
trip is exact to rounding; tests/test_analytic.py checks it):

  1. The ankle-roll link pose from the target (T · T_sole⁻¹), then A, the ankle
     point where the ankle pitch and roll axes meet: A = p_ankle_roll − R (b_x, 0, 0),
     b_x the ankle-roll origin's x.
  2. The hip point H (where roll and pitch axes meet) lies at C + d·e_x, C the point
     of the yaw axis at hip height and e_x the hip-roll axis, which turns with the yaw.
     The three pitch axes are parallel (direction n) and H − A ⊥ n; since e_x ⊥ n,
     (H − A)·n = (C − A)·n: the ankle roll follows from C alone, as in Kajita,
     q₇ = atan2(r_y, r_z) (in [−π/2, π/2]) with r = Rᵀ(C − A), and so does
     n = R Rx(q₇)ᵀ e_y.
  3. The hip-roll axis is horizontal and ⊥ n: e_x = ±(n × e_z)/|n × e_z|, which
     gives the hip yaw exactly; then H = C + d·e_x is known.
  4. Knee and ankle pitch from the planar chain H → knee → A (thigh t, shank s as
     2-D vectors, so x offsets along them are allowed): u = Rx(q₇)Rᵀ(H − A),
     cos(q₅ − β) = (|u|² − |t|² − |s|²)/(2|t||s|), q₆ from the angle of u.
  5. Hip roll and pitch from Rz(q₂)ᵀ R Rx(q₇)ᵀ Ry(q₅ + q₆)ᵀ = Rx(q₃) Ry(q₄).

Every solution of the leg comes from three binary choices, in this order: ankle
roll q₇ in [−π/2, π/2] or q₇ ± π; hip yaw in [−π/2, π/2] (e_x forward) or ± π;
knee β + acos(·) or β − acos(·) (the natural bend, knee forward, first).
Branch b = 4·roll + 2·yaw + knee, so branch 0 is Kajita's answer when his yaw is
within ±π/2. All 8 are computed; the first one that is reachable and within the
joint limits is returned. Unreachable targets (|cos| > 1) and targets reachable only
outside the limits give success False with a message.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .batch import rotation_angle_batch
from .ik import as_pose, as_poses
from .ik_result import IKResult
from .robot import Robot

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
            raise ValueError(f"'{foot}': expected 6 revolute joints then fixed ones, got {names}")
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


class LegIKBatch(NamedTuple):
    """Result of leg_ik_batch, one row per target; unpacks as (q, success, ...)."""

    q: np.ndarray  # (N, 6) joint angles (model signs) of the chosen branch
    success: np.ndarray  # (N,) reachable, finite, within limits (and verified by FK if asked)
    reachable: np.ndarray  # (N,) some branch reaches the target (limits aside)
    within_limits: np.ndarray  # (N,) q is within the joint limits
    branch: np.ndarray  # (N,) index in 0..7 of the chosen branch (order: module docstring)
    position_error: np.ndarray  # (N,) m, by forward kinematics (NaN if not verified)
    rotation_error: np.ndarray  # (N,) rad, by forward kinematics (NaN if not verified)
    solutions: np.ndarray  # (N, 8, 6) every branch, NaN where that branch cannot reach
    solutions_within_limits: np.ndarray  # (N, 8) bool


# -- the closed form, vectorised over targets and branches --------------------------------
def _rx(angle):
    """Rx(angle) for an array of angles → (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def _ry(angle):
    """Ry(angle) for an array of angles → (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _rz(angle):
    """Rz(angle) for an array of angles → (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _plane_angle(v):
    """Angle of a vector in the xz-plane, atan2(x, z): Ry(α) adds α to it."""
    return np.arctan2(v[..., 0], v[..., 2])


def _ankle_point(geo: LegGeometry, T: np.ndarray):
    """Step 1: ankle-roll link orientation R (N, 3, 3) and ankle point A (N, 3)."""
    T_ankle = T @ np.linalg.inv(geo.T_sole)
    R = T_ankle[:, :3, :3]
    return R, T_ankle[:, :3, 3] - R[:, :, 0] * geo.ankle_offset


def _ankle_rolls(R, A, C):
    """Step 2: q₇ = atan2(r_y, r_z) in [−π/2, π/2] and q₇ ± π, r = Rᵀ(C − A): (N, 2)."""
    r = np.einsum("nji,nj->ni", R, C - A)
    roll = np.arctan2(r[:, 1], r[:, 2])
    roll = np.where(roll > np.pi / 2, roll - np.pi, np.where(roll < -np.pi / 2, roll + np.pi, roll))
    return np.stack([roll, np.where(roll > 0, roll - np.pi, roll + np.pi)], 1)


def _hip_roll_axes(R, ankle_roll):
    """Step 3: e_x = ±(n × e_z)/|n × e_z|, n = R Rx(q₇)ᵀ e_y: (N, 2, 2, 2), xy only.

    Axis 2 is the yaw branch: first the e_x pointing forward (|yaw| ≤ π/2). Where n
    is vertical (hip roll ±π/2) any yaw fits; we take e_x = (1, 0).
    """
    n = (R[:, None, :, 1] * np.cos(ankle_roll)[..., None]
         - R[:, None, :, 2] * np.sin(ankle_roll)[..., None])
    horizontal = np.stack([n[..., 1], -n[..., 0]], -1)
    length = np.linalg.norm(horizontal, axis=-1, keepdims=True)
    e_x = np.where(length > 1e-12, horizontal / np.where(length > 0, length, 1.0), [1.0, 0.0])
    e_x = e_x * np.where(e_x[..., :1] < 0, -1.0, 1.0)
    return np.stack([e_x, -e_x], 2)


def _knee_and_ankle_pitch(geo: LegGeometry, u):
    """Step 4, the planar chain H → knee → A with u = Rx(q₇)Rᵀ(H − A):

        cos(q₅ − β) = (|u|² − |t|² − |s|²) / (2|t||s|),  q₅ = β ± acos(·)
        q₆ = ∠(Ry(−q₅) t + s) − ∠(−u),  ∠v = atan2(v_x, v_z)

    β is the angle from thigh to shank at zero knee (0 for the OP3). Returns knee,
    ankle pitch (…, 2) for the two knee branches and the reachable flag (…).
    """
    t, s = geo.thigh, geo.shank
    lt, ls = np.linalg.norm(t), np.linalg.norm(s)
    beta = np.arctan2(t[0] * s[1] - t[1] * s[0], t @ s)
    cos_knee = (np.einsum("...i,...i", u, u) - lt**2 - ls**2) / (2.0 * lt * ls)
    bend = np.arccos(np.clip(cos_knee, -1.0, 1.0))
    knee = beta + np.stack([bend, -bend], -1)
    m = np.einsum("...ij,j->...i", _ry(-knee), [t[0], 0.0, t[1]]) + [s[0], 0.0, s[1]]
    ankle_pitch = _plane_angle(m) - _plane_angle(-u)[..., None]
    return knee, ankle_pitch, np.abs(cos_knee) <= 1.0 + COS_SLACK


def _hip_roll_and_pitch(R, yaw, q7, knee, ankle_pitch):
    """Step 5: Rz(q₂)ᵀ R Rx(q₇)ᵀ Ry(q₅ + q₆)ᵀ = Rx(q₃) Ry(q₄) → q₃, q₄."""
    R_hip = (R[:, None, None, None] @ np.swapaxes(_rx(q7), -1, -2)[..., None, :, :]
             @ np.swapaxes(_ry(knee + ankle_pitch), -1, -2))
    M = np.swapaxes(_rz(yaw), -1, -2)[..., None, :, :] @ R_hip
    return np.arctan2(M[..., 2, 1], M[..., 1, 1]), np.arctan2(M[..., 0, 2], M[..., 0, 0])


def _canonical_solutions(geo: LegGeometry, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All 8 solutions (N, 8, 6) in canonical signs, and (N, 8) reachable flags.

    Arrays carry the branch axes (roll, yaw, knee) after the target axis N.
    """
    n = len(T)
    R, A = _ankle_point(geo, T)
    C = geo.yaw_origin + np.array([0.0, 0.0, geo.hip_height])  # yaw axis at hip height
    ankle_roll = _ankle_rolls(R, A, C)                            # (N, 2)
    e_x = _hip_roll_axes(R, ankle_roll)                           # (N, 2, 2, 2)
    yaw = np.arctan2(e_x[..., 1], e_x[..., 0])                    # (N, 2, 2)
    q7 = np.broadcast_to(ankle_roll[:, :, None], yaw.shape)
    H = C + geo.hip_offset * np.concatenate([e_x, np.zeros(yaw.shape + (1,))], -1)
    u = np.einsum("nbcij,nbcj->nbci", _rx(q7) @ np.swapaxes(R, 1, 2)[:, None, None],
                  H - A[:, None, None])
    knee, ankle_pitch, reachable = _knee_and_ankle_pitch(geo, u)  # (N, 2, 2, 2)
    hip_roll, hip_pitch = _hip_roll_and_pitch(R, yaw, q7, knee, ankle_pitch)
    full = lambda x: np.broadcast_to(x[..., None], knee.shape)  # noqa: E731
    q = np.stack([full(yaw), hip_roll, hip_pitch, knee, ankle_pitch, full(q7)], -1)
    return q.reshape(n, N_BRANCHES, 6), full(reachable).reshape(n, N_BRANCHES)


def _wrap(q):
    return (q + np.pi) % (2.0 * np.pi) - np.pi


def leg_ik_batch(geo: LegGeometry, targets, verify: bool = True, tol: float = 1e-10) -> LegIKBatch:
    """Closed-form IK for N sole targets (N, 4, 4) in the root frame, vectorised.

    See the module docstring for the formulas. The chosen branch is the first that
    reaches the target within the joint limits, else the first that reaches it;
    for an unreachable target q is Kajita's clipped answer (|cos| clipped to 1: the
    knee straight, the leg pointed at the target; first branch within the limits),
    with success False. With verify, the chosen solution's forward kinematics
    (robot.forward_kinematics_batch) gives position_error and rotation_error, and
    success also needs both ≤ tol.
    """
    T = as_poses(targets)
    canonical, reachable = _canonical_solutions(geo, T)
    solutions = _wrap(canonical * geo.signs)
    finite = np.isfinite(solutions).all(-1)
    limits = finite & ((solutions >= geo.lower) & (solutions <= geo.upper)).all(-1)
    ok = reachable & finite
    inside = ok & limits
    branch = np.where(inside.any(1), np.argmax(inside, 1),
                      np.where(ok.any(1), np.argmax(ok, 1), np.argmax(limits, 1)))
    q = solutions[np.arange(len(T)), branch]
    position_error = rotation_error = np.full(len(T), np.nan)
    success = inside.any(1)
    if verify and len(T):
        position_error, rotation_error = _fk_errors(geo, q, T)
        success = success & (position_error <= tol) & (rotation_error <= tol)
    return LegIKBatch(q, success, ok.any(1), limits[np.arange(len(T)), branch], branch,
                      position_error, rotation_error,
                      np.where(ok[..., None], solutions, np.nan), inside)


def _fk_errors(geo: LegGeometry, q: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and rotation errors of the foot at q (N, 6) against T (N, 4, 4)."""
    robot = geo.robot
    Q = np.zeros((len(q), robot.dof))
    Q[:, [robot.joint_index(j) for j in geo.joints]] = q
    T_fk = robot.forward_kinematics_batch(Q)[:, robot.link_index(geo.foot)]
    position_error = np.linalg.norm(T_fk[:, :3, 3] - T[:, :3, 3], axis=1)
    return position_error, rotation_angle_batch(T_fk[:, :3, :3], T[:, :3, :3])


def leg_ik(geo: LegGeometry, target, tol: float = 1e-10) -> IKResult:
    """Closed-form IK for one sole target (4×4, root frame) → IKResult.

    success = reachable AND finite AND within the joint limits AND FK error ≤ tol
    (converged = reachable AND FK error ≤ tol); the errors are recomputed by FK.
    extra holds "branch" and "solutions" (8 × 6, every branch; NaN rows where a
    branch cannot reach) with "solutions_within_limits" (8 bools).
    """
    T = as_pose(target)
    out = leg_ik_batch(geo, T[None], verify=True, tol=tol)
    q = out.q[0]
    message = _message(geo, out, q, tol)
    return IKResult(
        q={j: float(v) for j, v in zip(geo.joints, q)}, success=bool(out.success[0]),
        converged=bool(out.reachable[0] and out.position_error[0] <= tol and out.rotation_error[0] <= tol),
        within_limits=bool(out.within_limits[0]), iterations=0,
        position_error=float(out.position_error[0]), rotation_error=float(out.rotation_error[0]),
        message=message, method="analytic",
        extra={"branch": int(out.branch[0]), "solutions": out.solutions[0],
               "solutions_within_limits": out.solutions_within_limits[0]},
    )


def _message(geo: LegGeometry, out: LegIKBatch, q: np.ndarray, tol: float) -> str:
    if not out.reachable[0]:
        return (f"target out of reach of '{geo.foot}': no knee angle gives the hip-to-ankle distance "
                f"(thigh {np.linalg.norm(geo.thigh):.5g} m, shank {np.linalg.norm(geo.shank):.5g} m); "
                f"the clipped answer misses by {out.position_error[0]:.3g} m")
    if not out.within_limits[0]:
        bad = [f"{j} ({v:.4g} not in [{lo:.4g}, {hi:.4g}])"
               for j, v, lo, hi in zip(geo.joints, q, geo.lower, geo.upper) if not lo <= v <= hi]
        return "reachable only outside the joint limits; the preferred solution violates " + ", ".join(bad)
    if not out.success[0]:
        return (f"closed form inexact: position error {out.position_error[0]:.3g} m, "
                f"rotation error {out.rotation_error[0]:.3g} rad > tol {tol:g}")
    return f"closed form, branch {int(out.branch[0])}"
