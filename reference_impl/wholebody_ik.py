"""Whole-body IK on a floating base: the lecture's LM on stacked, weighted tasks.

    from reference_impl.floating_base import FloatingBase
    from reference_impl.wholebody_ik import WholeBodyTarget, solve_wholebody
    body = FloatingBase(robot); body.forward_kinematics(q0, p_B, R_B)
    target = WholeBodyTarget(soles={"l_leg_end": T_l, "r_leg_end": T_r}, com=c, body_rotation=R)
    result = solve_wholebody(body, target, moving=leg_joints)

Tasks (each an error e_t and its Jacobian J_t over x = [ν_B; q̇_moving], floating_base.py):
    sole s:  e_s = calc_vw_err(T_s*, T_s)  (6, the lecture's [Δp; ω])   J_s = body.jacobian(s)
    COM:     e_c = (c* − c)[axes]          (2 for "xy", 3 for "xyz")    J_c = com_jacobian[axes]
    body:    e_b = R_B ln(R_Bᵀ R_B*)ˇ      (3)                          J_b = [0 I | 0]

Stacked, e = [e_s1; e_s2; e_c; e_b], J likewise, W = diag(W_s1, W_s2, w_p I, w_a I)
(W_s = ik.lm_weights of the sole, w_p and w_a its position and angle weights), the
step is the lecture's LM (ik.lm_step), Sugihara's:

    E = eᵀ W e,   H = Jᵀ W J + (E + w̄) I,   Δx = H⁻¹ Jᵀ W e,   w̄ = κ w_p l²
    (p_B, R_B, q) ← floating_base.integrate(p_B, R_B, q, Δx)

The unknowns are the base pose and the joints named in `moving` (the legs); every other
joint (arms, torso, head) keeps its value. Moving more joints is the caller's variant.

Joint limits: limits=None is the lecture's rule (checked afterwards: within_limits);
limits=ik_limits.InteriorLimits() runs ik_limits.lm_interior_step instead, the LM on
the log-barrier objective with the base's coordinates unbounded (±∞: no barrier
term, no bound on their step), μ_k = μ_0 β^k (0 below μ_min) and no rotation-weight
ramp (ρ = 1: the tasks mix positions and angles already).

The loop stops when every task is within its tolerance (position_tol on each sole's
and the COM's position error, rotation_tol on each sole's and the body's angle), or
after max_iter steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import ik
from .floating_base import BASE_DOF, integrate
from .ik_limits import interior_start, lm_interior_step
from .rotation import rotation_angle, rotation_log

COM_AXES = {"xy": (0, 1), "xyz": (0, 1, 2)}


@dataclass(frozen=True)
class WholeBodyTarget:
    """World-frame targets: sole poses (4×4 by link), the COM, the body's orientation."""

    soles: dict
    com: np.ndarray
    com_axes: str = "xyz"
    body_rotation: np.ndarray | None = None  # None: no body-orientation task

    def __post_init__(self):
        if self.com_axes not in COM_AXES:
            raise ValueError(f"com_axes must be one of {sorted(COM_AXES)}, got {self.com_axes!r}")
        for link, T in self.soles.items():
            ik.as_pose(T, f"sole target of '{link}'")
        com = np.asarray(self.com, dtype=float)
        if com.shape != (3,) or not np.isfinite(com).all():
            raise ValueError(f"COM target must be 3 finite numbers, got {self.com!r}")


@dataclass(frozen=True)
class WholeBodyResult:
    p: np.ndarray  # base position, world
    R: np.ndarray  # base orientation, world
    q: np.ndarray  # every joint, robot.joint_names order
    converged: bool
    within_limits: bool
    iterations: int
    message: str
    residuals: dict = field(default_factory=dict)  # task -> (position m, angle rad) or COM m

    @property
    def success(self) -> bool:
        return self.converged and self.within_limits


def task_residuals(body, target: WholeBodyTarget) -> dict:
    """{"sole <link>": (position error m, angle rad), "com": m, "body": rad} at the current state."""
    out = {}
    for link, T_star in target.soles.items():
        T = body.transform(link)
        out[f"sole {link}"] = (float(np.linalg.norm(T_star[:3, 3] - T[:3, 3])),
                               rotation_angle(T[:3, :3], T_star[:3, :3]))
    axes = list(COM_AXES[target.com_axes])
    out["com"] = float(np.linalg.norm((np.asarray(target.com) - body.center_of_mass())[axes]))
    if target.body_rotation is not None:
        out["body"] = rotation_angle(body.R, target.body_rotation)
    return out


def stacked_task(body, target: WholeBodyTarget, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(e, J) of the module docstring, J restricted to columns (base + moving joints)."""
    errors, rows = [], []
    for link, T_star in target.soles.items():
        errors.append(ik.calc_vw_err(T_star, body.transform(link)))
        rows.append(body.jacobian(link))
    axes = list(COM_AXES[target.com_axes])
    errors.append((np.asarray(target.com) - body.center_of_mass())[axes])
    rows.append(body.com_jacobian()[axes])
    if target.body_rotation is not None:
        errors.append(body.R @ rotation_log(body.R.T @ target.body_rotation))
        J_b = np.zeros((3, body.dof))
        J_b[:, 3:6] = np.eye(3)
        rows.append(J_b)
    return np.concatenate(errors), np.vstack(rows)[:, columns]


def task_weights(body, target: WholeBodyTarget) -> tuple[np.ndarray, float, float]:
    """(W, w̄, l): the diagonal W of the module docstring, w̄ = κ w_p l² and l, the longest
    joint offset on the soles' routes (ik.typical_link_length)."""
    robot = body.robot
    diagonal, lengths = [], []
    for link in target.soles:
        W_s, _ = ik.lm_weights(robot, link)
        diagonal += list(np.diag(W_s))
        lengths.append(ik.typical_link_length(robot, link))
    l = max(lengths, default=1.0)
    w_p = ik.KAJITA_W_POS
    w_a = ik.KAJITA_W_ANG * (l / ik.KAJITA_LINK) ** 2
    diagonal += [w_p] * len(COM_AXES[target.com_axes])
    if target.body_rotation is not None:
        diagonal += [w_a] * 3
    return np.diag(diagonal), ik.LM_KAPPA * w_p * l**2, l


def within_tolerance(residuals: dict, position_tol: float, rotation_tol: float) -> bool:
    for task, value in residuals.items():
        position, angle = value if isinstance(value, tuple) else ((value, 0.0) if task == "com" else (0.0, value))
        if not (position < position_tol and angle < rotation_tol):
            return False
    return True


def solve_wholebody(body, target: WholeBodyTarget, moving, *, max_iter: int = 100, position_tol: float = 1e-6,
                    rotation_tol: float = 1e-6, limits=None) -> WholeBodyResult:
    """The stacked LM of the module docstring from the body's current state.

    body: a floating_base.FloatingBase, or any object with its interface (forward_kinematics,
    transform, jacobian, center_of_mass, com_jacobian, p, R, q, dof, robot for names and limits),
    such as reference_impl.fast.floating_base.FastFloatingBase.
    moving: names of the joints that move (the legs). On return the body holds the
    result with forward kinematics current. ValueError for an unknown joint or sole."""
    robot = body.robot
    for link in target.soles:
        robot.link_index(link)
    joints = np.array([robot.joint_index(j) for j in moving], dtype=int)
    columns = np.concatenate([np.arange(BASE_DOF), BASE_DOF + joints])
    lower_all, upper_all = robot.joint_limits
    lower = np.concatenate([np.full(BASE_DOF, -np.inf), lower_all[joints]])
    upper = np.concatenate([np.full(BASE_DOF, np.inf), upper_all[joints]])
    W, w_bar, l = task_weights(body, target)
    q = body.q
    if limits is not None:
        q[joints] = interior_start(q[joints], lower[BASE_DOF:], upper[BASE_DOF:])
        scale = ik.KAJITA_W_POS * l**2
        mu, mu_min = limits.mu0 * scale, limits.mu_min * scale
        bias_fade = limits.bias_fade * np.sqrt(ik.KAJITA_W_POS) * l
    body.forward_kinematics(q)
    p, R = body.p, body.R
    iterations, converged, message = 0, False, ""
    for iteration in range(max_iter + 1):
        residuals = task_residuals(body, target)
        if within_tolerance(residuals, position_tol, rotation_tol):
            iterations, converged = iteration, True
            break
        if iteration == max_iter:
            iterations = max_iter
            message = f"not converged after {max_iter} iterations: {_worst(residuals)}"
            break
        err, J = stacked_task(body, target, columns)
        try:
            with np.errstate(all="ignore"):
                if limits is None:
                    dx = ik.lm_step(J, err, W_E=W, w_bar=w_bar)
                else:
                    x = np.concatenate([np.zeros(BASE_DOF), q[joints]])
                    dx = lm_interior_step(J, err, x, lower, upper, W_k=W, w_bar=w_bar,
                                          mu=mu if mu >= mu_min else 0.0, energy=limits.energy,
                                          boundary=limits.boundary, bias_fade=bias_fade)
                    mu *= limits.mu_decay
        except np.linalg.LinAlgError:
            iterations, message = iteration, f"singular matrix in the whole-body LM at iteration {iteration}"
            break
        if not np.isfinite(dx).all():
            iterations, message = iteration, f"non-finite step at iteration {iteration}"
            break
        full = np.zeros(BASE_DOF + robot.dof)
        full[columns] = dx
        p, R, q = integrate(p, R, q, full)
        body.forward_kinematics(q, p, R)
    q = body.q
    outside = [robot.joint_names[i] for i in joints if not lower_all[i] <= q[i] <= upper_all[i]]
    if converged:
        message = (f"converged outside the joint limits of {', '.join(outside)}" if outside
                   else f"converged in {iterations} iterations")
    return WholeBodyResult(p=body.p.copy(), R=body.R.copy(), q=q, converged=converged, within_limits=not outside,
                           iterations=iterations, message=message, residuals=task_residuals(body, target))


def _worst(residuals: dict) -> str:
    parts = []
    for task, value in residuals.items():
        if isinstance(value, tuple):
            parts.append(f"{task} {value[0] * 1e3:.3g} mm {np.degrees(value[1]):.3g} deg")
        elif task == "com":
            parts.append(f"com {value * 1e3:.3g} mm")
        else:
            parts.append(f"{task} {np.degrees(value):.3g} deg")
    return ", ".join(parts)


__all__ = ["WholeBodyResult", "WholeBodyTarget", "solve_wholebody", "stacked_task", "task_residuals"]
