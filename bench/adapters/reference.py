"""The lecture's reference implementation (reference_impl), recursive path.

Conventions: already the suite's own (float64, root link = world, 4×4 poses,
Jacobian rows [v; ω] about the frame origin in world axes, joints in
Robot.joint_names order). The Robot holds its state (the lecture's LinkData),
so fk / jacobian set q and then read the links; one Robot per adapter.

Jacobian: Robot.jacobian(link) has one column per route joint; they are placed
by name into the full 6 × n matrix (zeros off the route).

IK methods:
  * "newton", "lm", "dls": reference_impl.solve_ik(robot, link, target,
    method=..., q0=..., max_iter=..., tol=...). It takes one tolerance; we pass
    min(position_tol, rotation_tol) and record it. Joint limits are not enforced
    (the result reports within_limits; capabilities.ik_joint_limits=False).
    The loop is the lecture's, with no clock in it: max_iter alone bounds it
    (recorded in settings_used).
  * "lm_restarts" (multi-start): "lm" from q0, then from seeded random starts inside the
    joint limits (reference_impl.ik_limits.Restarts, numpy's default_rng((settings.seed,
    settings.target_index))) until a start succeeds (converged and within the limits), the
    time limit (settings.time_limit, read between starts) or Restarts.max_starts starts.
  * "analytic": the closed form of the lecture for a leg (reference_impl.analytic.leg_ik
    on bench.robot_models.closed_form_leg); offered only for robots whose legs have
    Kajita's structure and only for their foot frames (spec.feet). No iteration
    (iterations 0); its success flag includes an FK check of the solution at
    tol = min(position_tol, rotation_tol); for an unreachable target it fails
    (q is then whatever the closed form answers).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from reference_impl.analytic import leg_ik

from ..robot_models import closed_form_leg, closed_form_unavailable
from .common import as_configuration, as_pose, check_method, frame_list, scatter_columns, unknown_frame
from .base import Adapter, Capabilities, IKOutcome, IKSettings, NotSupported

ITERATIVE_METHODS = ("newton", "lm", "dls")
RESTART_METHODS = ("lm_restarts",)  # multi-start: "lm" with seeded random restarts


def side_of(spec, frame: str) -> str:
    """'left'/'right' for a foot frame; NotSupported for any other frame."""
    for side, foot in spec.feet.items():
        if foot == frame:
            return side
    raise NotSupported(f"analytic IK is only for the foot frames {dict(spec.feet)}, not {frame!r}")


def full_configuration(result_q: dict, q0: np.ndarray, joint_names: Sequence[str]) -> np.ndarray:
    """The IKResult's {joint: angle} (route joints) over q0 for the other joints."""
    q = np.array(q0, dtype=float)
    index = {name: i for i, name in enumerate(joint_names)}
    for joint, angle in result_q.items():
        q[index[joint]] = angle
    return q


class ReferenceAdapter(Adapter):
    """reference_impl.Robot, one configuration at a time (the lecture's recursions)."""

    name = "reference"
    library = "humanoid-leg-kinematics-bench"
    capabilities = Capabilities(batched=False, mass=True, ik_joint_limits=False)
    ik_methods = ITERATIVE_METHODS + RESTART_METHODS + ("analytic",)
    multi_start_methods = RESTART_METHODS
    step_methods = ("lm", "dls")

    def __init__(self, spec):
        super().__init__(spec)
        from reference_impl import load_robot

        self.robot = load_robot(spec.urdf)
        self.joint_names = list(self.robot.joint_names)
        if closed_form_unavailable(spec):
            self.ik_methods = ITERATIVE_METHODS + RESTART_METHODS

    # -- kinematics ---------------------------------------------------------------------
    def _set(self, q) -> None:
        self.robot.forward_kinematics(as_configuration(q, len(self.joint_names)))

    def _check_frame(self, frame: str) -> None:
        if frame not in self.robot.link_names:
            raise unknown_frame(self.name, frame, self.robot.name)

    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        frames = frame_list(frames)
        for frame in frames:
            self._check_frame(frame)
        self._set(q)
        return np.stack([self.robot.transform(frame) for frame in frames])

    def jacobian(self, q, frame: str) -> np.ndarray:
        self._check_frame(frame)
        self._set(q)
        return scatter_columns(self.robot.jacobian(frame), self.robot.route_joints(frame), self.joint_names)

    def total_mass(self) -> float:
        return float(self.robot.total_mass())

    def center_of_mass(self, q) -> np.ndarray:
        self._set(q)
        return np.asarray(self.robot.center_of_mass(), dtype=float)

    # -- IK -----------------------------------------------------------------------------
    def ik(self, target, frame: str, q0, settings: IKSettings, method: str) -> IKOutcome:
        check_method(self, method)
        self._check_frame(frame)
        target = as_pose(target)
        q0 = as_configuration(q0, len(self.joint_names))
        if method == "analytic":
            tol = min(settings.position_tol, settings.rotation_tol)
            result = leg_ik(closed_form_leg(self.spec, side_of(self.spec, frame)), target, tol=tol)
            settings_used = f"closed form (no iteration), its FK check at tol {tol:g}"
        elif method in RESTART_METHODS:
            result, settings_used = self._solve_restarts(target, frame, q0, settings)
        else:
            result, settings_used = self._solve_iterative(target, frame, q0, settings, method)
        return IKOutcome(
            q=full_configuration(result.q, q0, self.joint_names),
            library_success=bool(result.success),
            iterations=int(result.iterations),
            message=result.message,
            settings_used=settings_used,
        )

    def _solve_iterative(self, target, frame, q0, settings: IKSettings, method: str):
        from reference_impl import solve_ik

        tol = min(settings.position_tol, settings.rotation_tol) if settings.orientation else settings.position_tol
        result = solve_ik(self.robot, frame, target, method=method, q0=dict(zip(self.joint_names, q0)),
                          max_iter=settings.max_iter, tol=tol, orientation=settings.orientation)
        used = (f"tol {tol:g} (one tolerance, min of position/rotation), max_iter {settings.max_iter}, "
                "no time limit (reference loop)") if settings.orientation else (
                f"position only: tol {tol:g} on |Δp|, max_iter {settings.max_iter}, no time limit (reference loop)")
        return result, used

    def ik_step(self, target, frame: str, q, dt: float, method: str, orientation: bool = True) -> IKOutcome:
        """One step of the lecture's loop (solve_ik with max_iter 1): Δq of lm_step or dls_step; no
        velocity limit and no dt (the lecture's step is a displacement)."""
        from reference_impl import solve_ik

        if method not in self.step_methods:
            raise NotSupported(f"{self.name}: one-step method {method!r} not offered; use one of {self.step_methods}")
        self._check_frame(frame)
        q = as_configuration(q, len(self.joint_names))
        result = solve_ik(self.robot, frame, as_pose(target), method=method, q0=dict(zip(self.joint_names, q)),
                          max_iter=1, tol=np.finfo(float).tiny, orientation=orientation)
        return IKOutcome(q=full_configuration(result.q, q, self.joint_names), library_success=True,
                         iterations=int(result.iterations), message=result.message,
                         settings_used=f"one {method} step of the lecture's loop, default weights, no velocity "
                                       f"limit, dt unused{'' if orientation else ', position only'}")

    def _solve_restarts(self, target, frame, q0, settings: IKSettings):
        """"lm" with reference_impl.ik_limits.Restarts (see the module docstring)."""
        from reference_impl.ik_limits import Restarts, solve_with_restarts

        restarts = Restarts()
        columns = [self.joint_names.index(j) for j in self.robot.route_joints(frame)]
        lower, upper = (limit[columns] for limit in self.robot.joint_limits)
        result, starts = solve_with_restarts(
            lambda q: self._solve_iterative(target, frame, q, settings, "lm")[0], q0, columns, lower, upper,
            seed=settings.seed, index=settings.target_index, time_limit=settings.time_limit, restarts=restarts)
        used = (f"multi-start: the lecture's LM from q0, then seeded random starts inside the limits "
                f"(default_rng(({settings.seed}, {settings.target_index}))) until success, the time limit "
                f"{settings.time_limit:g} s or {restarts.max_starts} starts; {starts} used; max_iter "
                f"{settings.max_iter} per start")
        return result, used
