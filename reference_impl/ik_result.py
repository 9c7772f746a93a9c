"""The one result type of every IK method, reference or peer."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class IKResult:
    """Outcome of one inverse-kinematics solve.

    success is converged AND finite AND within joint limits; the errors are
    recomputed by forward kinematics from q, never taken from the solver.
    """

    q: dict[str, float]  # {joint name: angle} for route_joints(link)
    success: bool
    converged: bool
    within_limits: bool
    iterations: int
    position_error: float  # metres
    rotation_error: float  # radians, angle of R_resᵀ R_target
    message: str
    method: str = ""
    extra: dict = field(default_factory=dict)  # method-specific diagnostics
