"""Singular postures: how singular a Jacobian is, and which of the lecture's leg
singularities a posture is at.

    measures(J)                         det, rank, LU / QR pivots, σ_min, condition, manipulability
    classify_leg_posture(robot, roles)  [SingularFamily("straight knee", 0.0), ...]

roles names the leg's joints by the lecture's role, {"hip_yaw": "l_hip_yaw", ...,
"ank_roll": "l_ank_roll"} (RobotSpec.leg_roles[side] gives it for any robot).

The lecture's singular postures of the OP3 leg (6 joints, 6 × 6 Jacobian):
  * "straight knee": the three parallel pitch axes (hip, knee, ankle) lie in one
    plane, so their columns span only two directions;
  * "hip-yaw and ankle-roll axes aligned": the two axes on one line give equal
    columns (up to sign);
  * "hip-roll and ankle-roll axes aligned": likewise.
A leg that lacks a family's roles (FAMILY_ROLES: a 3-joint leg has no ankle roll,
tilted hip axes are neither yaw nor roll) does not have that family: it is left
out of the results, not an error.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from .geometry import typical_link_length

# The lecture's names of a leg's joints (its roles), hip to foot; a leg may lack some.
LEG_ROLES = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ank_pitch", "ank_roll")
STRAIGHT_KNEE = "straight knee"
# Each family and the roles of the joints that make it: the three pitch joints whose axes
# lie in one plane, or the two joints whose axes lie on one line.
FAMILY_ROLES = {
    STRAIGHT_KNEE: ("hip_pitch", "knee", "ank_pitch"),
    "hip-yaw and ankle-roll axes aligned": ("hip_yaw", "ank_roll"),
    "hip-roll and ankle-roll axes aligned": ("hip_roll", "ank_roll"),
}
FAMILIES = tuple(FAMILY_ROLES)


# -- measures of a Jacobian ----------------------------------------------------------------
def lu_pivots(A: np.ndarray) -> np.ndarray:
    """|U_ii| of the LU factorisation with partial (row) pivoting, PA = LU.

    For each column k: swap up the row of largest |a_ik| (i ≥ k), then subtract
    multiples of it from the rows below. Returns min(m, n) pivots; a zero column
    below the diagonal gives a zero pivot and no elimination.
    """
    U = np.array(A, dtype=float)
    m, n = U.shape
    pivots = np.zeros(min(m, n))
    for k in range(min(m, n)):
        i = k + int(np.argmax(np.abs(U[k:, k])))
        U[[k, i]] = U[[i, k]]
        pivots[k] = abs(U[k, k])
        if U[k, k] != 0.0:
            U[k + 1:, k:] -= np.outer(U[k + 1:, k] / U[k, k], U[k, k:])
    return pivots


def _relative_min(values: np.ndarray) -> float:
    largest = float(np.max(values)) if values.size else 0.0
    return float(np.min(values)) / largest if largest > 0.0 else 0.0


def measures(J) -> dict[str, float]:
    """Singularity measures of an m × n Jacobian (square or not).

    det            det J; square J only, NaN otherwise.
    rank           number of singular values above max(m, n)·eps·σ_max (numpy's rule).
    lu_min_pivot   smallest |U_ii| of partial-pivot LU relative to the largest; taken
                   of J if m ≥ n, else of Jᵀ (the tall orientation, whose min(m, n)
                   pivots vanish exactly when the rank drops). 0 at a singularity.
    qr_min_diag    the same for the |R_ii| of Householder QR (numpy.linalg.qr), of J
                   or Jᵀ likewise; their product is √det(JᵀJ) (resp. √det(JJᵀ)).
    sigma_min      smallest of the min(m, n) singular values (absolute units of J).
    condition      σ_max / σ_min (inf when σ_min = 0).
    manipulability Yoshikawa's √det(JJᵀ) = Π σ_i for m ≤ n; 0 for m > n (JJᵀ is
                   then rank-deficient by construction).
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or 0 in J.shape:
        raise ValueError(f"J must be a non-empty 2-D matrix, got shape {J.shape}")
    if not np.isfinite(J).all():
        raise ValueError("J has a non-finite entry (NaN or inf)")
    m, n = J.shape
    tall = J if m >= n else J.T
    sigma = np.linalg.svd(J, compute_uv=False)
    sigma_min, sigma_max = float(sigma[-1]), float(sigma[0])
    R = np.linalg.qr(tall, mode="r")
    return {
        "det": float(np.linalg.det(J)) if m == n else float("nan"),
        "rank": int(np.sum(sigma > max(m, n) * np.finfo(float).eps * sigma_max)),
        "lu_min_pivot": _relative_min(lu_pivots(tall)),
        "qr_min_diag": _relative_min(np.abs(np.diag(R))),
        "sigma_min": sigma_min,
        "condition": sigma_max / sigma_min if sigma_min > 0.0 else float("inf"),
        "manipulability": float(np.prod(sigma)) if m <= n else 0.0,
    }


# -- the lecture's leg singularities -----------------------------------------------------
class SingularFamily(NamedTuple):
    """One family a posture is at or near, and how near (0 = exactly singular)."""

    family: str
    distance: float


def leg_roles(robot, roles: Mapping[str, str]) -> dict[str, str]:
    """roles checked: a mapping role -> joint name (e.g. RobotSpec.leg_roles[side]) whose
    roles are LEG_ROLES and whose joints the robot has; ValueError naming the problem."""
    if not isinstance(roles, Mapping):
        raise ValueError(f"roles must be a mapping role -> joint name (roles: {', '.join(LEG_ROLES)}), "
                         f"got {type(roles).__name__} {roles!r}")
    unknown = [role for role in roles if role not in LEG_ROLES]
    if unknown:
        raise ValueError(f"unknown leg role(s) {', '.join(map(repr, unknown))}; roles are {', '.join(LEG_ROLES)}")
    for joint in roles.values():
        robot.joint_index(joint)  # ValueError naming an unknown joint
    return dict(roles)


def applicable_families(roles: Mapping[str, str]) -> tuple[str, ...]:
    """The families of FAMILIES whose roles (FAMILY_ROLES) the leg has, in FAMILIES order."""
    return tuple(f for f in FAMILIES if all(role in roles for role in FAMILY_ROLES[f]))


def _leg_state(robot, joints, q) -> np.ndarray:
    """Full joint vector: current state, a dict, a full array, or one angle per role joint."""
    if q is None:
        return robot.joint_angles()
    if not isinstance(q, Mapping) and np.ndim(q) == 1 and len(q) == len(joints) != robot.dof:
        return robot.joint_vector(dict(zip(joints, q)))
    return robot.joint_vector(q)


def _axis_lines(robot, names, Q) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World (point, unit direction) of each joint axis at joint vector Q."""
    T = robot.forward_kinematics_batch(Q[None])[0]
    lines = {}
    for name in names:
        j = robot.link_index(robot.joint_link(name))
        lines[name] = (T[j, :3, 3], T[j, :3, :3] @ robot.links[j].a)
    return lines


def axis_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two axis directions, sign ignored: in [0, π/2]."""
    c = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    s = np.linalg.norm(np.cross(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.arctan2(s, c))


def _line_distance(line_a, line_b, length: float) -> float:
    """How far two axis lines are from coinciding: max(angle, offset / length).

    offset is the distance of line_b's point from line_a, in units of a typical
    link length, so that both parts are dimensionless and 0 only for one line.
    """
    (p_a, a), (p_b, b) = line_a, line_b
    offset = np.linalg.norm(np.cross(p_b - p_a, a)) / np.linalg.norm(a)
    return float(max(axis_angle(a, b), offset / length))


def _knee_distance(hip, knee, ankle) -> float:
    """Angle at the knee between thigh and shank, seen along the pitch axes, from 0 or π.

    The pitch axes are parallel; they lie in one plane exactly when their points,
    projected on the plane ⊥ to them, are collinear.
    """
    axis = knee[1] / np.linalg.norm(knee[1])
    flat = lambda v: v - (v @ axis) * axis  # noqa: E731
    thigh, shank = flat(knee[0] - hip[0]), flat(ankle[0] - knee[0])
    if np.linalg.norm(thigh) == 0.0 or np.linalg.norm(shank) == 0.0:
        return 0.0
    return axis_angle(thigh, shank)


def leg_posture_distances(robot, roles: Mapping[str, str], q=None) -> dict[str, float]:
    """Distance of the leg posture from each of the lecture's singular families the leg has.

    roles: the leg's joints by role, {"hip_yaw": joint, ..., "ank_roll": joint}
    (RobotSpec.leg_roles[side]); a family whose roles (FAMILY_ROLES) the leg lacks
    is left out of the result. "straight knee": angle (rad) between thigh and shank
    seen along the pitch axes (0 straight, also 0 folded flat). The aligned-axes
    families: max(angle between the two axes, offset between the lines / l),
    l = typical link length on the route to the ankle-roll joint
    (geometry.typical_link_length). q: None (current state), a dict, a full array in
    joint_names order, or one angle per entry of roles, in its order. The robot's
    state is not changed.
    """
    roles = leg_roles(robot, roles)
    lines = _axis_lines(robot, roles.values(), _leg_state(robot, tuple(roles.values()), q))
    line = {role: lines[joint] for role, joint in roles.items()}
    distances = {}
    for family in applicable_families(roles):
        if family == STRAIGHT_KNEE:
            distances[family] = _knee_distance(*(line[role] for role in FAMILY_ROLES[family]))
        else:
            first, second = FAMILY_ROLES[family]
            length = typical_link_length(robot, robot.joint_link(roles[second]))
            distances[family] = _line_distance(line[first], line[second], length)
    return distances


def classify_leg_posture(robot, roles: Mapping[str, str], q=None, tol: float = 1e-3) -> list[SingularFamily]:
    """The lecture's singular families the leg is at or near (distance ≤ tol), nearest first.

    Geometric tests on the joint axes (see leg_posture_distances): knee angle for
    "straight knee", coincidence of axis lines for the two aligned-axes families.
    An empty list means none is within tol. roles: the leg's joints by role
    (RobotSpec.leg_roles[side]); only the families whose roles the leg has are tested.
    """
    distances = leg_posture_distances(robot, roles, q)
    hits = [SingularFamily(name, d) for name, d in distances.items() if d <= tol]
    return sorted(hits, key=lambda hit: hit.distance)
