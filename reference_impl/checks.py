"""Input checks of the reference implementation: one function per input shape.

    as_pose(target)               a 4×4 proper rigid transform
    as_poses(targets)             (N, 4, 4) of them
    start_vector(robot, link, q0) a start configuration (None, a dict, a full or a route vector)
    as_joint_batch(robot, Q)      (N, dof) finite joint angles
    loop_settings(max_iter, tol)  the IK loop's iteration bound and tolerance
    weight_matrix(W_E)            a finite 6×6 weight (or its 6 diagonal entries)
    limits_policy(limits, method) None or a limits policy object serving method

Each returns the checked value or raises ValueError naming the input, the index of the
first bad entry and what is wrong with it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

ROTATION_TOL = 1e-9  # a target rotation must satisfy ‖RᵀR − I‖∞ and |det R − 1| below this


def as_poses(targets, name: str = "targets") -> np.ndarray:
    """targets as a float array (N, 4, 4) of proper rigid transforms, or ValueError.

    Checked: shape, finiteness, bottom row (0, 0, 0, 1), RᵀR = I and det R = 1 to
    ROTATION_TOL. The message names the first bad pose by its index.
    """
    try:
        T = np.array(targets, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 4×4 homogeneous matrices") from None
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"{name} must have shape (N, 4, 4), got shape {T.shape}")
    R = T[:, :3, :3]
    with np.errstate(invalid="ignore", over="ignore"):
        orthonormal = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
        det_error = np.abs(np.linalg.det(R) - 1.0) if len(T) else np.zeros(0)
    checks = (
        (~np.isfinite(T).all(axis=(1, 2)), "has a non-finite entry (NaN or inf)"),
        (np.abs(T[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) > 0.0, "bottom row is not (0, 0, 0, 1)"),
        (~(orthonormal <= ROTATION_TOL), f"rotation is not orthonormal (RᵀR ≠ I to {ROTATION_TOL:g})"),
        (~(det_error <= ROTATION_TOL), "rotation has det ≠ +1 (a reflection)"),
    )
    for bad, what in checks:
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{name}[{i}] {what}: {T[i].tolist()}")
    return T


def as_pose(target, name: str = "target") -> np.ndarray:
    """target as a float 4×4 proper rigid transform, or ValueError naming the problem."""
    try:
        T = np.array(target, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 4×4 homogeneous matrix") from None
    if T.shape != (4, 4):
        raise ValueError(f"{name} must be a 4×4 homogeneous matrix, got shape {T.shape}")
    try:
        return as_poses(T[None], name)[0]
    except ValueError as exc:
        raise ValueError(str(exc).replace(f"{name}[0]", name, 1)) from None


def start_vector(robot, link: str, q0) -> np.ndarray:
    """The full joint vector (joint_names order) to start from.

    q0 may be None (the robot's current state), a dict {joint: angle} (others keep
    their current values), a full array in joint_names order, or an array of
    len(route_joints(link)) in route order (joints off the route keep their values).
    """
    if q0 is None:
        return robot.joint_angles()
    if isinstance(q0, Mapping):
        return robot.joint_vector(q0)
    route = robot.route_joints(link)
    try:
        values = np.asarray(q0, dtype=float)
    except (TypeError, ValueError):
        values = None
    if values is None or values.ndim != 1 or len(values) not in (robot.dof, len(route)):
        shape = "not numeric" if values is None else f"shape {values.shape}"
        raise ValueError(
            f"q0 has {shape}; expected {robot.dof} angles (joint_names order) or "
            f"{len(route)} (route_joints('{link}') order), or a dict"
        )
    if len(values) == robot.dof:
        return robot.joint_vector(values)
    return robot.joint_vector(dict(zip(route, values)))


def as_joint_batch(robot, Q) -> np.ndarray:
    """Q as a finite float array of shape (N, dof), joint_names order; ValueError naming the problem."""
    try:
        Q = np.asarray(Q, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("Q must be an array of joint angles of shape (N, dof)") from None
    if Q.ndim != 2 or Q.shape[1] != robot.dof:
        raise ValueError(
            f"Q must have shape (N, {robot.dof}) (joint_names order), got shape {Q.shape}"
        )
    bad = ~np.isfinite(Q)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ValueError(f"Q[{row}] joint '{robot.joint_names[col]}' is not finite: {Q[row, col]}")
    return Q


def loop_settings(max_iter, tol) -> tuple[int, float]:
    """(max_iter, tol) of the IK loop: a non-negative integer and a positive number."""
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 0:
        raise ValueError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol!r}")
    return int(max_iter), tol


def weight_matrix(W_E) -> np.ndarray:
    """W_E as a finite 6×6 matrix; 6 numbers are its diagonal."""
    W = np.asarray(W_E, dtype=float)
    if W.shape == (6,):
        W = np.diag(W)
    if W.shape != (6, 6) or not np.isfinite(W).all():
        raise ValueError(f"W_E must be a finite 6×6 matrix or 6 diagonal weights, got {W_E!r}")
    return W


def limits_policy(limits, method: str):
    """limits unchanged if it is None or a policy object (.method, .solve) serving method."""
    if limits is None:
        return None
    if not callable(getattr(limits, "solve", None)) or not isinstance(getattr(limits, "method", None), str):
        raise ValueError(
            f"limits must be None (the lecture's check after the loop) or a limits policy object "
            f"such as reference_impl.ik_limits.InteriorLimits(), got {limits!r}")
    if limits.method != method:
        raise ValueError(f"{type(limits).__name__} is a limits policy of method {limits.method!r}, "
                         f"not of {method!r}")
    return limits
