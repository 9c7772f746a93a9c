"""Small helpers shared by the adapters (no third-party library imported here).

* require: import a library or raise AdapterUnavailable("not installed: <dist>").
* JointMap: the name-based permutation between the reference joint order and a
  library's own order (vectors and Jacobian columns), never by position.
* as_configuration / as_batch / as_pose: input validation with clear errors.
* pose_error / rotation_angles: position distance and the angle of R_aᵀR_b.
* IKClock: the stopping rule of an IK loop that is ours (max_iter and time limit).
"""

from __future__ import annotations

import importlib
import time
import warnings
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np

from .base import AdapterUnavailable, IKSettings, NotSupported


def require(module: str, dist: str | None = None):
    """Import `module`; a missing library becomes AdapterUnavailable("not installed: dist").

    The DeprecationWarning that pin 3.8's bundled hppfcl emits on import ("Please
    update your 'hppfcl' imports to 'coal'") is not ours to fix and is silenced.
    """
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*hppfcl.*", category=DeprecationWarning)
            return importlib.import_module(module)
    except ImportError as exc:
        raise AdapterUnavailable(f"not installed: {dist or module}") from exc


def import_reason(module: str, dist: str | None = None) -> str:
    """"" when `module` imports, else "not installed: dist" (for unavailable_reason)."""
    try:
        require(module, dist)
    except AdapterUnavailable as exc:
        return str(exc)
    return ""


@lru_cache(maxsize=None)
def _reference_joint_names(urdf: str, mtime: float) -> tuple[str, ...]:
    from reference_impl import load_robot

    return tuple(load_robot(urdf).joint_names)


def reference_joint_names(spec) -> list[str]:
    """The joint order every caller sees: the reference robot's joint_names."""
    path = Path(spec.urdf)
    return list(_reference_joint_names(str(path), path.stat().st_mtime))


class JointMap:
    """Name-based map between the reference joint order and a library's order.

    `slots[i]` is the position, in the library's vector, of reference joint i
    (for Pinocchio/PlaCo an index into q or v, offset by their floating base).
    """

    def __init__(self, joint_names: Sequence[str], slot_of: dict[str, int], library: str):
        missing = [name for name in joint_names if name not in slot_of]
        if missing:
            raise ValueError(f"{library}: the model has no joint(s) {missing}")
        self.joint_names = list(joint_names)
        self.slots = np.array([slot_of[name] for name in joint_names], dtype=int)

    @classmethod
    def from_order(cls, joint_names: Sequence[str], library_order: Sequence[str], library: str):
        """Map for a library whose vector is exactly its `library_order` of names."""
        extra = sorted(set(library_order) - set(joint_names))
        if extra:
            raise ValueError(f"{library}: joints {extra} are not in the reference model")
        return cls(joint_names, {name: i for i, name in enumerate(library_order)}, library)

    def scatter(self, q: np.ndarray, size: int, fill: np.ndarray | None = None) -> np.ndarray:
        """Reference-order q (..., n) -> library vector (..., size), other slots from fill."""
        q = np.asarray(q, dtype=float)
        out = np.zeros(q.shape[:-1] + (size,)) if fill is None else np.array(
            np.broadcast_to(fill, q.shape[:-1] + (size,)), dtype=float)
        out[..., self.slots] = q
        return out

    def gather(self, v: np.ndarray) -> np.ndarray:
        """Library vector (..., size) -> reference order (..., n)."""
        return np.asarray(v)[..., self.slots]

    def columns(self, J: np.ndarray) -> np.ndarray:
        """Library Jacobian (..., 6, nv) -> (..., 6, n) columns in reference order."""
        return np.asarray(J)[..., self.slots]


def scatter_columns(J_route: np.ndarray, route: Sequence[str], joint_names: Sequence[str]) -> np.ndarray:
    """(..., 6, len(route)) Jacobian of a route -> (..., 6, len(joint_names)), zeros off it."""
    J_route = np.asarray(J_route, dtype=float)
    index = {name: i for i, name in enumerate(joint_names)}
    J = np.zeros(J_route.shape[:-1] + (len(joint_names),))
    J[..., [index[name] for name in route]] = J_route
    return J


# -- validation -------------------------------------------------------------------------
def as_configuration(q, n: int) -> np.ndarray:
    """q as a finite float64 vector of length n (reference joint order)."""
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"joint angles must be numbers, got {q!r}") from None
    if q.shape != (n,):
        raise ValueError(f"expected {n} joint angles (reference joint order), got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"joint angles must be finite, got {q}")
    return q


def as_batch(Q, n: int) -> np.ndarray:
    """Q as a finite float64 array (N, n)."""
    try:
        Q = np.asarray(Q, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("configurations must be numbers") from None
    if Q.ndim != 2 or Q.shape[1] != n:
        raise ValueError(f"expected configurations of shape (N, {n}), got {Q.shape}")
    if not np.all(np.isfinite(Q)):
        raise ValueError("configurations must be finite")
    return Q


def as_pose(T) -> np.ndarray:
    """T as a 4×4 rigid transform: finite, bottom row 0 0 0 1, a proper rotation
    (reference_impl.ik.as_pose; ValueError naming the problem otherwise)."""
    from reference_impl.ik import as_pose as checked_pose

    return checked_pose(T)


def as_starts(q0, n_targets: int, n: int) -> np.ndarray:
    """One start (n,) or one per target (N, n) -> validated (N, n)."""
    try:
        starts = np.broadcast_to(np.asarray(q0, dtype=float), (n_targets, n))
    except ValueError:
        raise ValueError(f"q0 must have shape ({n},) or ({n_targets}, {n}), got {np.shape(q0)}") from None
    return as_batch(starts, n)


def as_poses(targets) -> np.ndarray:
    """targets as a stack (N, 4, 4) of validated poses."""
    targets = np.asarray(targets, dtype=float)
    if targets.ndim != 3:
        raise ValueError(f"targets must have shape (N, 4, 4), got {targets.shape}")
    return np.stack([as_pose(T) for T in targets]) if len(targets) else targets


def check_method(adapter, method: str) -> None:
    """NotSupported unless method is one of the adapter's ik_methods."""
    if method not in adapter.ik_methods:
        raise NotSupported(f"{adapter.name}: IK method {method!r} not offered; use one of {adapter.ik_methods}")


def frame_list(frames) -> list[str]:
    """frames as a list of names (a single name is accepted)."""
    return [frames] if isinstance(frames, str) else list(frames)


def unknown_frame(library: str, frame, robot: str = "") -> ValueError:
    where = f" in robot '{robot}'" if robot else ""
    return ValueError(f"{library}: unknown frame {frame!r}{where}")


# -- pose errors ------------------------------------------------------------------------
def rotation_angles(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Angle of R_aᵀR_b for stacks (..., 3, 3), in [0, π] (the reference's formula)."""
    from reference_impl.rotation import rotation_angle

    return np.asarray(rotation_angle(R_a, R_b))


def pose_error(T: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(position distance in m, rotation angle in rad) between two 4×4 poses."""
    return (
        float(np.linalg.norm(np.asarray(T)[:3, 3] - np.asarray(target)[:3, 3])),
        float(rotation_angles(np.asarray(T)[:3, :3], np.asarray(target)[:3, :3])),
    )


def reached(T: np.ndarray, target: np.ndarray, settings: IKSettings) -> bool:
    pos, rot = pose_error(T, target)
    return pos <= settings.position_tol and rot <= settings.rotation_tol


class IKClock:
    """Stopping rule of an IK loop that is ours: at most max_iter steps, and no
    new step once time_limit has elapsed (checked before every step)."""

    def __init__(self, settings: IKSettings):
        self.settings = settings
        self.start = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def stop_reason(self, steps_done: int) -> str:
        """"" while another step is allowed, else why not."""
        if steps_done >= self.settings.max_iter:
            return f"max_iter {self.settings.max_iter} reached"
        if self.elapsed() >= self.settings.time_limit:
            return f"time limit {self.settings.time_limit:g} s reached after {steps_done} steps"
        return ""
