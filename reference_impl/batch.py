"""Batched forward kinematics and Jacobians: the lecture's recursions on N states at once.

The robot's description (b, R̄, a, joint type, parent) is read once; the state is an
array Q of shape (N, dof) in joint_names order, never the LinkData state fields, so
the robot's own state is left untouched. The loop runs over the links (tree order:
a parent always comes before its children), never over the N states.

Attached to Robot as ``robot.forward_kinematics_batch(Q)`` and
``robot.jacobian_batch(Q, link)``.
"""

from __future__ import annotations

import numpy as np

from .checks import as_joint_batch
from .rotation import rotation_angle


def rodrigues_batch(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """exp(â q) = I + â sin q + â² (1 − cos q) for one unit axis a and angles q (N,) → (N,3,3)."""
    a_hat = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    return np.eye(3) + a_hat * s + (a_hat @ a_hat) * (1.0 - c)


def _positions_rotations(robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """p (N, L, 3) and R (N, L, 3, 3) of every link, by the chain rule

        p_j = p_i + R_i b_j,   R_j = R_i R̄_j exp(â_j q_j)          (revolute, continuous)
        p_j = p_i + R_i (b_j + R̄_j a_j q_j),   R_j = R_i R̄_j      (prismatic)
    """
    n = Q.shape[0]
    p = np.zeros((n, len(robot.links), 3))
    R = np.zeros((n, len(robot.links), 3, 3))
    R[:, 0] = np.eye(3)
    column = {name: i for i, name in enumerate(robot.joint_names)}
    for j, link in enumerate(robot.links[1:], start=1):
        i = link.parent
        Ri = R[:, i] @ link.R_origin
        p[:, j] = p[:, i] + R[:, i] @ link.b
        if link.joint_type in ("revolute", "continuous"):
            Ri = Ri @ rodrigues_batch(link.a, Q[:, column[link.joint_name]])
        elif link.joint_type == "prismatic":
            p[:, j] += (Ri @ link.a) * Q[:, column[link.joint_name], None]
        R[:, j] = Ri
    return p, R


def forward_kinematics_batch(robot, Q) -> np.ndarray:
    """4×4 poses of every link for each row of Q: (N, dof) → (N, len(link_names), 4, 4)."""
    p, R = _positions_rotations(robot, as_joint_batch(robot, Q))
    T = np.zeros(p.shape[:2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def jacobian_batch(robot, Q, link: str) -> np.ndarray:
    """Geometric Jacobians of link for each row of Q: (N, 6, k), k = len(route_joints(link)).

    Column of joint j (world axis a_j^w = R_j a_j, about the link origin p):
        revolute:  [a_j^w × (p − p_j); a_j^w]
        prismatic: [a_j^w; 0]
    """
    Q = as_joint_batch(robot, Q)
    target = robot.link_index(link)
    route = [j for j in robot.route(link) if robot.links[j].is_movable]
    p, R = _positions_rotations(robot, Q)
    J = np.zeros((Q.shape[0], 6, len(route)))
    for n, j in enumerate(route):
        a = R[:, j] @ robot.links[j].a
        if robot.links[j].joint_type == "prismatic":
            J[:, :3, n] = a
        else:
            J[:, :3, n] = np.cross(a, p[:, target] - p[:, j])
            J[:, 3:, n] = a
    return J


def rotation_angle_batch(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """rotation.rotation_angle for stacks (..., 3, 3): the angle of R_aᵀ R_b in [0, π]."""
    return np.asarray(rotation_angle(R_a, R_b))
