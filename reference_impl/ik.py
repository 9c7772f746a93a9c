"""Numerical inverse kinematics of the lecture: Newton-Raphson, Levenberg-Marquardt, DLS.

    from reference_impl import solve_ik
    res = solve_ik(robot, "l_leg_end", target, method="newton" | "lm" | "dls",
                   q0=None, max_iter=100, tol=1e-10, **method_options)

All three methods share the lecture's loop (calcInverseKinematics):

    err = calcVWerr(target, now)            the 6-vector [Δp; ω], see calc_vw_err
    while ‖err‖ ≥ tol and fewer than max_iter steps:
        J  = calcJacobian(route)            6 × k, rows [v; ω], world axes
        Δq = step(J, err)                   newton_step, lm_step or dls_step
        q  = q + Δq;  forwardKinematics();  err = calcVWerr(target, now)
    then the joint-limit check.

tol is a bound on ‖err‖ (Euclidean norm of the 6-vector, metres and radians mixed,
as in the lecture); ‖err‖ < tol implies position error < tol m and rotation
error < tol rad. Joint limits are not enforced during the iteration (the
lecture checks them afterwards); a solution outside them is reported with
within_limits False and success False. Variants that do respect the limits are
not the lecture's: they live in reference_impl.ik_limits and are passed in as
objects, solve_ik(..., method="lm", limits=InteriorLimits()).

Revolute angles are reported modulo 2π, in [mid − π, mid + π) around the centre
mid of their range (wrap_revolute; why: docs/lecture.md); wrap_angles=False keeps
the angles as the iteration left them.

State: like the lecture's MoveJoints, the solver moves the robot. On return the
robot holds the returned q (the last finite iterate) with forward kinematics
current; joints off the route keep their values (unless q0 set them).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import checks
from .checks import as_pose, start_vector
from .geometry import typical_link_length
from .ik_result import IKResult
from .rotation import rotation_angle, rotation_log

# Kajita's Levenberg-Marquardt weights (Introduction to Humanoid Robotics, ch. 2)
# for his biped whose typical link (thigh, shank) is 0.3 m long.
KAJITA_LINK = 0.3
KAJITA_W_POS = 1.0 / 0.3
KAJITA_W_ANG = 1.0 / (2.0 * np.pi)
LM_KAPPA = 1e-6  # w̄ relative to the weighted position curvature w_pos·l², see lm_weights


# -- the lecture's error and steps -----------------------------------------------------
def calc_vw_err(target: np.ndarray, now: np.ndarray) -> np.ndarray:
    """The lecture's calcVWerr: err = [p_target − p; R · (ln(Rᵀ R_target))ˇ].

    ln(·)ˇ is rotation.rotation_log (the lecture's rot2omega with its three cases);
    the R in front turns the error from the current frame into world axes, the
    axes of the Jacobian's ω rows.
    """
    R = now[:3, :3]
    p_err = target[:3, 3] - now[:3, 3]
    w_err = R @ rotation_log(R.T @ target[:3, :3])
    return np.concatenate([p_err, w_err])


def newton_step(J: np.ndarray, err: np.ndarray, *, step: float = 1.0) -> np.ndarray:
    """Newton-Raphson: Δq = η Jᵀ(JJᵀ)⁻¹ err, q(t+1) = q(t) + Δq, η the step scale.

    η = 1 is the lecture's calcInverseKinematics (Kajita's MATLAB uses 0.5, see
    docs/lecture.md). JJᵀ must be invertible (6 × 6 of rank 6, so k ≥ 6): an exactly
    singular one raises LinAlgError, which solve_ik reports as a failure.
    """
    return step * (J.T @ np.linalg.solve(J @ J.T, err))


def lm_step(J: np.ndarray, err: np.ndarray, *, W_E: np.ndarray, w_bar: float) -> np.ndarray:
    """Levenberg-Marquardt of Sugihara (2011), as in Kajita's chapter 2:

        E  = eᵀ W_E e
        H  = Jᵀ W_E J + (E + w̄) I
        Δq = H⁻¹ Jᵀ W_E e

    The damping E + w̄ is large far from the target and falls to w̄ near it.
    """
    weighted = W_E @ err
    E = err @ weighted
    H = J.T @ (W_E @ J) + (E + w_bar) * np.eye(J.shape[1])
    return np.linalg.solve(H, J.T @ weighted)


def dls_step(J: np.ndarray, err: np.ndarray, *, damping: float) -> np.ndarray:
    """Damped least squares (Buss): Δq = Jᵀ(JJᵀ + λ²I)⁻¹ e, λ = damping."""
    return J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(J.shape[0]), err)


METHODS = {"newton": newton_step, "lm": lm_step, "dls": dls_step}


# -- the loop --------------------------------------------------------------------------
def solve_ik(robot, link: str, target, method: str = "newton", q0=None,
             max_iter: int = 100, tol: float = 1e-10, wrap_angles: bool = True,
             limits=None, orientation: bool = True, **method_options) -> IKResult:
    """Pose of link (in the root frame) → joint angles of route_joints(link).

    The lecture's calcInverseKinematics (see the module docstring); method picks
    the step: "newton" (newton_step, option step=η), "lm" (lm_step, options W_E,
    w_bar; defaults from lm_weights), "dls" (dls_step, option damping=λ; default
    dls_damping). q0: see start_vector.

    limits: None, the lecture's rule (not enforced during the loop, checked after
    it); or a limits policy object that runs its own loop for its method, e.g.
    reference_impl.ik_limits.InteriorLimits() or FallbackLimits() for "lm" (not the
    lecture's). A policy has .method (the method it serves) and .solve(robot, link,
    target, *, max_iter, tol, wrap_angles, **options) -> IKResult, called with the
    robot at the start and the method's options.

    orientation=False: a position target (for a leg of fewer than six joints, which
    cannot reach every orientation): the loop keeps the position rows only,
    err = Δp and J = J_v (3 × k; for LM W_E's position block), and converges on
    ‖Δp‖ < tol; the rotation error is still reported.

    success = converged (‖err‖ < tol) AND finite AND within the joint limits;
    position_error and rotation_error are recomputed by forward kinematics from the
    returned q; wrap_angles=False skips the modulo-2π report (the joint-limit check
    then sees the raw angles). A singular or non-finite step ends the solve as a
    failure with a message (no exception). ValueError for an unknown link or
    method, a bad target (shape, NaN/inf, not a rotation), a bad q0 or limits.
    """
    robot.link_index(link)  # ValueError naming an unknown link
    target = as_pose(target)
    if not robot.route_joints(link):
        raise ValueError(f"link '{link}' has no movable joint between it and the root")
    options = _method_options(robot, link, method, method_options)
    max_iter, tol = checks.loop_settings(max_iter, tol)
    checks.limits_policy(limits, method)
    if limits is not None and not orientation:
        raise ValueError(f"{type(limits).__name__}: position-only targets are not supported by limits policies")
    robot.set_joint_angles(start_vector(robot, link, q0))
    if limits is not None:
        return limits.solve(robot, link, target, max_iter=max_iter, tol=tol, wrap_angles=wrap_angles, **options)
    step = METHODS[method]
    rows = slice(None) if orientation else slice(0, 3)
    if method == "lm" and not orientation:
        options["W_E"] = options["W_E"][rows, rows]
    iterations, converged, message = iterate(
        robot, link, target, lambda J, err, q, iteration: step(J, err, **options), max_iter, tol,
        step.__name__, rows)
    return make_result(robot, link, target, method, iterations, converged, message, wrap_angles)


def iterate(robot, link: str, target: np.ndarray, step: Callable, max_iter: int, tol: float,
            step_name: str, rows: slice = slice(None)) -> tuple[int, bool, str]:
    """The loop of the module docstring from the robot's current state.

    step(J, err, q, iteration) -> Δq, q the route angles (route_joints order), for
    steps that need them (the joint-limit policies); step_name names it in messages;
    rows: the rows of err and J the loop uses (slice(0, 3): position only).
    Returns (iterations, converged, failure message or "").
    """
    columns = [robot.joint_index(j) for j in robot.route_joints(link)]
    q = robot.joint_angles()
    robot.forward_kinematics()
    for iteration in range(max_iter + 1):
        err = calc_vw_err(target, robot.transform(link))[rows]
        if np.linalg.norm(err) < tol:
            return iteration, True, ""
        if iteration == max_iter:
            break
        try:
            with np.errstate(all="ignore"):
                dq = step(robot.jacobian(link)[rows], err, q[columns], iteration)
        except np.linalg.LinAlgError:
            return iteration, False, f"singular matrix in the {step_name} at iteration {iteration}"
        q_next = q.copy()
        q_next[columns] += dq
        if not np.isfinite(q_next).all():
            return iteration, False, f"non-finite step at iteration {iteration}"
        q = q_next
        robot.forward_kinematics(q)
    norm = np.linalg.norm(err)
    return max_iter, False, f"not converged: ‖err‖ = {norm:.3g} ≥ tol after {max_iter} iterations"


def make_result(robot, link: str, target: np.ndarray, method: str, iterations: int, converged: bool,
                message: str, wrap_angles: bool = True) -> IKResult:
    """The IKResult of the robot's current state after iterate: angles wrapped
    (wrap_revolute) unless wrap_angles is False, then the lecture's joint-limit check;
    the errors are recomputed by forward kinematics."""
    if wrap_angles:
        robot.forward_kinematics(wrap_revolute(robot, robot.joint_angles()))
    lower, upper = robot.joint_limits
    q_all = robot.joint_angles()
    route = robot.route_joints(link)
    index = [robot.joint_index(j) for j in route]
    q = {j: float(q_all[i]) for j, i in zip(route, index)}
    outside = [j for j, i in zip(route, index) if not lower[i] <= q_all[i] <= upper[i]]
    T = robot.transform(link)
    position_error = float(np.linalg.norm(T[:3, 3] - target[:3, 3]))
    rotation_error = rotation_angle(T[:3, :3], target[:3, :3])
    finite = bool(np.isfinite([position_error, rotation_error, *q.values()]).all())
    if converged and outside:
        message = "converged outside the joint limits of " + ", ".join(
            f"{j} ({q[j]:.4g} not in [{lower[robot.joint_index(j)]:.4g}, "
            f"{upper[robot.joint_index(j)]:.4g}])" for j in outside)
    elif converged:
        message = f"converged in {iterations} iterations"
    return IKResult(
        q=q, success=bool(converged and finite and not outside), converged=bool(converged),
        within_limits=not outside, iterations=int(iterations), position_error=position_error,
        rotation_error=rotation_error, message=message, method=method,
    )


def wrap_revolute(robot, q: np.ndarray) -> np.ndarray:
    """q with each revolute angle shifted by a multiple of 2π into [mid − π, mid + π),
    mid the centre of its limits (0 if unbounded); other joints unchanged."""
    q = np.array(q, dtype=float)
    lower, upper = robot.joint_limits
    movable = [link for link in robot.links if link.is_movable]  # joint_names order
    for i, link in enumerate(movable):
        if link.joint_type != "revolute":
            continue
        mid = (lower[i] + upper[i]) / 2.0 if np.isfinite(lower[i] + upper[i]) else 0.0
        turns = np.floor((q[i] - mid + np.pi) / (2.0 * np.pi))
        if turns != 0.0:
            q[i] -= 2.0 * np.pi * turns
    return q


# -- defaults scaled to the robot (derivation: docs/lecture.md, "LM weights") -------------
def lm_weights(robot, link: str) -> tuple[np.ndarray, float]:
    """Default W_E and w̄ for the robot at hand, from its typical link length l:

        s   = l / 0.3,   l = geometry.typical_link_length(robot, link)
        W_E = diag(1/0.3 ×3,  s²/(2π) ×3)          Kajita's weights when l = 0.3 m
        w̄   = κ · (1/0.3) · l²,  κ = LM_KAPPA

    Override by keyword: solve_ik(..., method="lm", W_E=..., w_bar=...).
    """
    l = typical_link_length(robot, link)
    s = l / KAJITA_LINK
    W_E = np.diag([KAJITA_W_POS] * 3 + [KAJITA_W_ANG * s**2] * 3)
    return W_E, LM_KAPPA * KAJITA_W_POS * l**2


def dls_damping(robot, link: str) -> float:
    """Default λ for DLS: 1e-3 × l (l = typical_link_length; why: docs/lecture.md).
    Override: solve_ik(..., method="dls", damping=...)."""
    return 1e-3 * typical_link_length(robot, link)


def _method_options(robot, link: str, method: str, options: dict) -> dict:
    """The keyword options of a method: defaults for the robot, overridden by options."""
    if method == "newton":
        defaults = {"step": 1.0}
    elif method == "lm":
        W_E, w_bar = lm_weights(robot, link)
        defaults = {"W_E": W_E, "w_bar": w_bar}
    elif method == "dls":
        defaults = {"damping": dls_damping(robot, link)}
    else:
        raise ValueError(f"unknown IK method {method!r}; known methods: {', '.join(METHODS)}")
    unknown = sorted(set(options) - set(defaults))
    if unknown:
        raise ValueError(
            f"unknown option(s) {', '.join(unknown)} for method {method!r}; "
            f"accepted: {', '.join(defaults)}"
        )
    merged = {**defaults, **options}
    if method == "lm":
        merged["W_E"] = checks.weight_matrix(merged["W_E"])
    return merged
