"""Leg geometry read off a robot's link tree: lengths, reach, the straight knee, collinear axes.

    typical_link_length(robot, link)           l, the longest joint offset on the route to link
    reach_bound(robot, hip_joint, foot)        (hip point, Σ|b|): no foot pose lies farther
    straight_knee_angle(robot, joints, knee, foot)   the knee angle that straightens the leg
    line_residual(robot, joints, Q, roles)     how far two joint axes are from one line, and ∂/∂q
    collinear_axes(robot, joints, Q, roles)    Gauss-Newton onto that line (a singular posture)

joints: a leg's movable joints, hip to foot; roles = (i, j): positions in joints.
The robot's state is left untouched (the batched FK reads arrays of states).
"""

from __future__ import annotations

import numpy as np


def typical_link_length(robot, link: str) -> float:
    """l: the longest joint offset |b_j| on the route to link (1 m if every offset is 0)."""
    lengths = [np.linalg.norm(robot.links[j].b) for j in robot.route(link)]
    return float(max(lengths, default=0.0)) or 1.0


def finite_limits(robot) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits, with unbounded joints taken in [-π, π]."""
    lower, upper = robot.joint_limits
    return np.where(np.isfinite(lower), lower, -np.pi), np.where(np.isfinite(upper), upper, np.pi)


def reach_bound(robot, hip_joint: str, foot: str) -> tuple[np.ndarray, float]:
    """(hip point, bound): the origin of hip_joint, which no joint after it moves, and

        bound = Σ |b_j| over the links after it on the route to foot,

    which by the triangle inequality bounds the hip-to-foot distance in every configuration."""
    route = robot.route(foot)
    hip_link = robot.link_index(robot.joint_link(hip_joint))
    hip = robot.forward_kinematics_batch(np.zeros((1, robot.dof)))[0, hip_link, :3, 3]
    after = route[route.index(hip_link) + 1:]
    return hip.copy(), float(sum(np.linalg.norm(robot.links[j].b) for j in after))


def straight_knee_angle(robot, joints, knee: str, foot: str, samples: int = 3601) -> float | None:
    """The knee angle that straightens the leg (the other joints at 0), or None.

    Straight = the distance from the joint before the knee to the joint after it (the foot
    for a last-joint knee) is largest: sampled over a whole turn, refined by the parabola
    through the best sample and its neighbours. None if that angle lies outside the knee's
    limits (a knee that cannot hyperextend is straight at its limit, which is kept).
    """
    joints = list(joints)
    k = joints.index(knee)
    links = [robot.link_index(robot.joint_link(j)) for j in joints]
    column = robot.joint_index(knee)
    end = links[k + 1] if k + 1 < len(joints) else robot.link_index(foot)
    lower, upper = robot.joint_limits
    Q = np.zeros((samples, robot.dof))
    Q[:, column] = np.linspace(-np.pi, np.pi, samples)
    T = robot.forward_kinematics_batch(Q)
    reach = np.linalg.norm(T[:, end, :3, 3] - T[:, links[k - 1], :3, 3], axis=1)
    i = int(np.argmax(reach))
    step = 2 * np.pi / (samples - 1)
    left, mid, right = reach[(i - 1) % samples], reach[i], reach[(i + 1) % samples]
    curvature = left - 2 * mid + right
    best = float(Q[i, column] + (0.5 * step * (left - right) / curvature if curvature < 0 else 0.0))
    if not lower[column] - step <= best <= upper[column] + step:
        return None
    return float(np.clip(best, lower[column], upper[column]))


def line_residual(robot, joints, Q: np.ndarray, roles) -> tuple[np.ndarray, np.ndarray]:
    """Residual of axis collinearity and its derivative, for each row of Q (M, dof):

        r = [a_i × a_j;  a_i × (p_j − p_i)]                         (M, 6)
        ∂r/∂q_k = [a_i × (a_k × a_j);  a_i × (a_k × (p_j − p_k))]   (M, 6, j − i − 1)

    a, p: world axis and origin of the joints at positions roles = (i, j); r = 0 iff
    joint j's axis lies on joint i's line. The joints k between them move a_j by
    a_k × a_j and p_j by a_k × (p_j − p_k); a_i, p_i do not move.
    """
    links = [robot.link_index(robot.joint_link(j)) for j in joints]
    T = robot.forward_kinematics_batch(Q)[:, links]
    axes = np.stack([T[:, k, :3, :3] @ robot.links[link].a for k, link in enumerate(links)], axis=1)
    origins = T[:, :, :3, 3]
    i, j = roles
    a_i, p_i, a_j, p_j = axes[:, i], origins[:, i], axes[:, j], origins[:, j]
    r = np.concatenate([np.cross(a_i, a_j), np.cross(a_i, p_j - p_i)], axis=1)
    dr = np.stack([np.concatenate([np.cross(a_i, np.cross(axes[:, k], a_j)),
                                   np.cross(a_i, np.cross(axes[:, k], p_j - origins[:, k]))], axis=1)
                   for k in range(i + 1, j)], axis=2)
    return r, dr


def min_norm_steps(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimum-norm least-squares x of A x = b for stacks A (M, m, n), b (M, m), by SVD
    (singular values below max(m, n)·eps·σ_max count as zero, numpy.linalg.lstsq's rule)."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > max(A.shape[1:]) * np.finfo(float).eps * s[:, :1]
    inv = np.divide(1.0, s, out=np.zeros_like(s), where=keep)
    return np.einsum("mij,mi->mj", Vt, inv * np.einsum("mki,mk->mi", U, b))


def collinear_axes(robot, joints, Q: np.ndarray, roles, limits=None, tol: float = 1e-15,
                   accept: float = 1e-12, max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Make the axes of joints[i] and joints[j] (roles = (i, j)) one line, from each row of Q.

    Projected Gauss-Newton on line_residual over the joints between i and j:
    q ← clip(q − (∂r/∂q)⁺ r, limits) (minimum-norm steps; limits default finite_limits),
    a row stops once |r| < tol. Returns (Q', ok): the iterates (M, dof) and whether each
    row ended with |r| ≤ accept inside the limits. Other joints keep their start values.
    Collinear axes give equal Jacobian columns up to sign: the leg's Jacobian loses rank.
    """
    Q = np.array(Q, dtype=float, ndmin=2)
    lower, upper = finite_limits(robot) if limits is None else limits
    cols = [robot.joint_index(joints[k]) for k in range(roles[0] + 1, roles[1])]
    active = np.arange(len(Q))
    for _ in range(max_iter):
        r, dr = line_residual(robot, joints, Q[active], roles)
        moving = np.linalg.norm(r, axis=1) >= tol
        active, r, dr = active[moving], r[moving], dr[moving]
        if not len(active):
            break
        step = Q[np.ix_(active, cols)] - min_norm_steps(dr, r)
        Q[np.ix_(active, cols)] = np.clip(step, lower[cols], upper[cols])
    residual = np.linalg.norm(line_residual(robot, joints, Q, roles)[0], axis=1)
    ok = (residual <= accept) & np.all((Q >= lower) & (Q <= upper), axis=1)
    return Q, ok
