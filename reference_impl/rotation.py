"""Rotation helpers of the lecture: hat operator, Rodrigues' formula, log map.

All functions take and return float64 numpy arrays.
"""

from __future__ import annotations

import numpy as np

_EPS = np.finfo(float).eps


def hat(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix â with â·x = a × x."""
    return np.array(
        [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]], dtype=float
    )


def rodrigues(a: np.ndarray, q: float) -> np.ndarray:
    """Rodrigues' formula for a unit axis a and angle q.

        exp(â q) = I + â sin q + â² (1 - cos q)
    """
    a_hat = hat(a)
    return np.eye(3) + a_hat * np.sin(q) + a_hat @ a_hat * (1.0 - np.cos(q))


def rot_x(q: float) -> np.ndarray:
    """Rx(q) = [[1, 0, 0], [0, cos q, −sin q], [0, sin q, cos q]]."""
    c, s = np.cos(q), np.sin(q)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(q: float) -> np.ndarray:
    """Ry(q) = [[cos q, 0, sin q], [0, 1, 0], [−sin q, 0, cos q]]."""
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(q: float) -> np.ndarray:
    """Rz(q) = [[cos q, −sin q, 0], [sin q, cos q, 0], [0, 0, 1]]."""
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) · Ry(pitch) · Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_log(R: np.ndarray) -> np.ndarray:
    """The lecture's rot2omega: the vector ω with exp(ω̂) = R, |ω| ≤ π.

    Three cases, as on the slide:
      * general:  ω = atan2(|l|, tr R − 1) / |l| · l,  l = (R32−R23, R13−R31, R21−R12)
      * identity: ω = 0
      * diagonal (a rotation by π): the slide writes π/2·(R11+1, R22+1, R33+1),
        which is exact for π about a coordinate axis. We take the general form
        of that case: R + I = 2nnᵀ, so n is the largest column of (R + I)/2,
        normalised, and ω = π n.
    """
    R = np.asarray(R, dtype=float)
    el = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    norm_el = np.linalg.norm(el)
    cos_angle = (np.trace(R) - 1.0) / 2.0
    if norm_el > 1e-6 or (norm_el > _EPS and cos_angle > 0.0):
        return np.arctan2(norm_el, np.trace(R) - 1.0) / norm_el * el
    if cos_angle > 0.0:
        return np.zeros(3)
    # Angle at (or within ~1e-6 rad of) π: recover the axis from R + I = 2 n nᵀ
    # (plus an O(angle-π) skew part that the symmetric part removes).
    nnT = (R + R.T) / 4.0 + np.eye(3) / 2.0
    col = int(np.argmax(np.diag(nnT)))
    n = nnT[:, col] / np.sqrt(nnT[col, col])
    if norm_el > _EPS and n @ el < 0.0:  # keep the sign the skew part asks for
        n = -n
    angle = np.arctan2(norm_el, np.trace(R) - 1.0)
    return angle * n


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray):
    """Angle of R_aᵀ R_b, i.e. the norm of its log map (radians, in [0, π]).

    atan2(|axial part|, (tr − 1)/2), robust at 0 and π. Stacks (..., 3, 3) give
    an array of angles; a single pair gives a float.
    """
    R = np.swapaxes(np.asarray(R_a, dtype=float), -1, -2) @ np.asarray(R_b, dtype=float)
    cos_angle = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    sin_vec = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                        R[..., 1, 0] - R[..., 0, 1]], -1) / 2.0
    angle = np.arctan2(np.linalg.norm(sin_vec, axis=-1), cos_angle)
    return float(angle) if angle.ndim == 0 else angle
