"""Numerical inverse kinematics of the lecture: Newton-Raphson, Levenberg-Marquardt, DLS.

    from reference_impl import solve_ik
    res = solve_ik(robot, "l_leg_end", target, method="newton" | "lm" | "dls",
                   q0=None, max_iter=100, tol=1e-10, **method_options)

All three methods share the lecture's loop (calcInverseKinematics):

    err = calcVWerr(target, now)            the 6-vector [Δp; ω], see calc_vw_err
    while ‖err‖ ≥ tol and fewer than max_iter steps:
        J  = calcJacobian(route)            6 × k, rows [v; ω], world axes
        Δq = step(J, err)                   the method's formula
        q  = q + Δq;  forwardKinematics();  err = calcVWerr(target, now)
    then the joint-limit check.

tol is a bound on ‖err‖ (Euclidean norm of the 6-vector, metres and radians mixed,
as in the lecture); ‖err‖ < tol implies position error < tol m and rotation
error < tol rad. Joint limits are not enforced during the iteration (the
lecture checks them afterwards); a solution outside them is reported with
within_limits False and success False. The opt-in exceptions are
solve_ik(..., method="lm", limits="interior"), a joint-limit-aware LM whose iterates
never leave the limits (lm_interior_step; not the lecture's), and limits="fallback":
the lecture's LM, then that joint-limit-aware LM from the same start where the
lecture's answer fails.

Revolute angles are reported modulo 2π, in [mid − π, mid + π) around the centre
mid of their range (see wrap_revolute): a full turn is the same pose, and the
lecture's limit check would otherwise reject q + 2π for a reachable q. Pass
wrap_angles=False for the angles as the iteration left them (as the lecture's
MATLAB does: its Newton-vs-LM figure shows the knee at thousands of degrees).

State: like the lecture's MoveJoints, the solver moves the robot. On return the
robot holds the returned q (the last finite iterate) with forward kinematics
current; joints off the route keep their values (unless q0 set them).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .ik_result import IKResult
from .rotation import rotation_angle, rotation_log

ROTATION_TOL = 1e-9  # a target rotation must satisfy ‖RᵀR − I‖∞ and |det R − 1| below this

# Kajita's Levenberg-Marquardt constants (Introduction to Humanoid Robotics, ch. 2)
# for his biped whose typical link (thigh, shank) is 0.3 m long.
KAJITA_LINK = 0.3
KAJITA_W_POS = 1.0 / 0.3
KAJITA_W_ANG = 1.0 / (2.0 * np.pi)
KAJITA_W_BAR = 0.002
LM_KAPPA = 1e-6  # w̄ relative to the weighted position curvature w_pos·l², see lm_weights


# -- input checks ------------------------------------------------------------------------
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

    η = 1 is the lecture's calcInverseKinematics (ROBOTIS's C++); Kajita's MATLAB
    InverseKinematics scales by 0.5, slower near the target but far steadier from
    far away. JJᵀ must be invertible (6 × 6 of rank 6, so k ≥ 6): an exactly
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


class LMInterior(NamedTuple):
    """Constants of lm_interior_step (limits="interior"); mu0 and mu_min relative to w_pos·l²."""

    mu0: float = 0.25  # barrier weight at iteration 0, × w_pos·l²
    mu_decay: float = 0.7  # β: μ_{k+1} = β μ_k
    mu_min: float = 2.5e-5  # × w_pos·l²; a μ_k below it is used as 0 (plain LM from then on)
    rot0: float = 0.03  # ρ_0: rotation weight factor at iteration 0
    rot_growth: float = 1.2  # γ: ρ_{k+1} = min(1, γ ρ_k)  (ρ = 1 from iteration 20 on)
    energy: float = 0.1  # c in the damping c·E_k + w̄_k
    boundary: float = 0.95  # τ, fraction to the boundary
    bias_fade: float = 0.01  # ε, × √w_pos·l: w̄_k = w̄·min(1, √E_k / ε) (w̄ fades near the target)


LM_INTERIOR = LMInterior()
LM_LIMITS = ("check", "interior", "fallback")


def check_lm_limits(limits: str) -> str:
    """limits itself if it is one of LM_LIMITS (the "lm" option), else ValueError naming them."""
    if limits not in LM_LIMITS:
        raise ValueError(f"limits must be one of {', '.join(map(repr, LM_LIMITS))}, got {limits!r}")
    return limits


class InteriorConstants(NamedTuple):
    """LM_INTERIOR's relative constants made absolute for one robot and link."""

    mu0: float  # μ_0
    mu_min: float  # μ_min
    bias_fade: float  # ε of the bias fade w̄_k = w̄·min(1, √E_k / ε)


def lm_interior_constants(robot, link: str) -> InteriorConstants:
    """(μ_0, μ_min, ε) of lm_interior_step for the robot: LM_INTERIOR's relative values
    × w_pos·l² (l = typical_link_length), the scale of the position block of JᵀW_E J,
    as for w̄ in lm_weights, and ε × √w_pos·l, the weighted error of one link length
    (OP3: μ_0 ≈ 0.0101, μ_min ≈ 1.0e-6, ε ≈ 2.0e-3, a position error of about 1.1 mm)."""
    l = typical_link_length(robot, link)
    scale = KAJITA_W_POS * l**2
    return InteriorConstants(LM_INTERIOR.mu0 * scale, LM_INTERIOR.mu_min * scale,
                             LM_INTERIOR.bias_fade * np.sqrt(KAJITA_W_POS) * l)


def lm_interior_start(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The route angles q moved strictly inside their limits (the barrier needs it): clipped
    to [l + 10⁻³(u − l), u − 10⁻³(u − l)] where both limits are finite, to
    (l + 10⁻³, u − 10⁻³) where one is; a start already inside that band is unchanged."""
    finite = np.isfinite(lower) & np.isfinite(upper)
    band = np.where(finite, 1e-3 * np.where(finite, upper - lower, 1.0), 1e-3)
    return np.minimum(np.maximum(q, lower + band), upper - band)


def lm_interior_weights(W_E: np.ndarray, rho: float) -> np.ndarray:
    """W_k = S W_E S, S = diag(1, 1, 1, √ρ, √ρ, √ρ): the rotation rows and columns of W_E
    scaled (for a diagonal W_E: the rotation weights × ρ)."""
    r = np.sqrt(rho)
    s = np.array([1.0, 1.0, 1.0, r, r, r])
    return W_E * (s[:, None] * s[None, :])


def lm_interior_step(J: np.ndarray, err: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                     *, W_k: np.ndarray, w_bar: float, mu: float, energy: float = LM_INTERIOR.energy,
                     boundary: float = LM_INTERIOR.boundary, bias_fade: float = 0.0) -> np.ndarray:
    """One step of the joint-limit-aware LM (solve_ik(..., method="lm", limits="interior")).

    Sugihara's LM (lm_step) on the log-barrier objective of an interior-point method
    with a decreasing barrier weight μ_k (Fiacco & McCormick 1968, "Nonlinear
    Programming: Sequential Unconstrained Minimization Techniques"; the
    fraction-to-the-boundary rule τ as in IPOPT, Wächter & Biegler 2006), and the
    rotation weights of W_E ramped up from ρ_0 = 0.03 to 1 (position first). The ramp
    is this study's own homotopy on the weights, not taken from a paper; it only
    shapes the path, since the loop still stops on the unweighted ‖e‖ < tol:

        Φ_k(q) = ½ eᵀ W_k e + μ_k B(q),   B(q) = −Σ_i [ln(u_i − q_i) + ln(q_i − l_i)]
        g  = Jᵀ W_k e − μ_k ∇B,            ∇B_i  = 1/(u_i − q_i) − 1/(q_i − l_i)
        H  = Jᵀ W_k J + μ_k diag(∇²B) + (c E_k + w̄_k) I,   ∇²B_ii = 1/(u_i − q_i)² + 1/(q_i − l_i)²
        E_k = eᵀ W_k e,   w̄_k = w̄·min(1, √E_k / ε),   Δq = H⁻¹ g
        then per joint  |Δq_i| ≤ τ·(distance from q_i to the limit it moves toward)

    The bias fade: Sugihara's damping falls to w̄ near the target, and at a target near
    a singular posture (a straight knee; hip-yaw and ankle-roll axes aligned) the error
    along a direction of singular value σ ≪ √w̄ then shrinks by only σ²/(σ² + w̄) per
    step. Letting w̄ fall with the error once it is below ε (damping ∝ ‖e‖ there, as
    in Fan & Yuan 2005, "On the quadratic convergence of the Levenberg-Marquardt
    method without nonsingularity assumption") restores fast convergence there; far
    from the target nothing changes. ε = 0 (this function's default) keeps w̄.

    W_k = lm_interior_weights(W_E, ρ_k). An infinite limit contributes no barrier term
    and no bound on the step. With μ = 0, ρ = 1, c = 1 and τ = ∞ this is lm_step.
    The schedules (LM_INTERIOR, lm_interior_schedule): μ_k = β^k μ_0, used as 0 once
    below μ_min (OP3: from iteration 26 on); ρ_k = min(1, γ^k ρ_0) (1 from iteration 20).

    Measured on the benchmark's 10 000 reachable OP3 sole targets from the nominal
    posture (one start, tol 1e-10, max_iter 100): 99.76 % success (99.78 % on a
    second seed; default "check": 94.71 %), none converged outside the limits,
    median 28 iterations. Without the bias fade 99.66 %: the 10 targets it adds lie
    near a straight knee or aligned axes and crept towards ‖e‖ < 1e-10 too slowly.
    The remaining failures stop with ‖e‖ ≈ 0.03–1.5 and one to three joints pressed
    against a limit: local minima of the residual on the box of the limits, whose
    basin holds the start (often the mirror branch of a solution close to a limit:
    the knee bent the other way, or the hip yaw turned by about π); more iterations
    do not help (max_iter 300: also 99.76 %).
    Each ingredient alone does less (clamping into the limits: 93.2 %; barrier with
    full rotation weights: ≤ 98.2 %; rotation ramp with clamping: ≤ 98.7 %).
    """
    weighted = W_k @ err
    E = err @ weighted
    du, dl = upper - q, q - lower
    H = J.T @ (W_k @ J) + (energy * E + faded_bias(w_bar, E, bias_fade)) * np.eye(J.shape[1])
    g = J.T @ weighted
    if mu > 0.0:  # (μ = 0: no barrier terms, also for a q that has reached a limit in rounding)
        H = H + np.diag(mu * (1.0 / (du * du) + 1.0 / (dl * dl)))
        g = g - mu * (1.0 / du - 1.0 / dl)
    dq = np.linalg.solve(H, g)
    room = boundary * np.where(dq > 0.0, du, dl)
    return np.where(np.abs(dq) > room, np.copysign(room, dq), dq)


def faded_bias(w_bar, E, bias_fade: float):
    """w̄_k = w̄·min(1, √E_k / ε) of lm_interior_step (E_k a number or an array); ε = 0: w̄."""
    if bias_fade <= 0.0:
        return w_bar + 0.0 * E
    return w_bar * np.minimum(1.0, np.sqrt(E) / bias_fade)


def dls_step(J: np.ndarray, err: np.ndarray, *, damping: float) -> np.ndarray:
    """Damped least squares (Buss): Δq = Jᵀ(JJᵀ + λ²I)⁻¹ e, λ = damping."""
    return J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(J.shape[0]), err)


# -- geometry-scaled defaults ----------------------------------------------------------
def typical_link_length(robot, link: str) -> float:
    """l: the longest joint offset |b_j| on the route to link (the OP3 thigh, 0.11015 m;
    Kajita's biped: 0.3 m, so his constants are reproduced on his robot)."""
    lengths = [np.linalg.norm(robot.links[j].b) for j in robot.route(link)]
    return float(max(lengths, default=0.0)) or 1.0  # 1 m if every offset is zero


def lm_weights(robot, link: str) -> tuple[np.ndarray, float]:
    """Default W_E and w̄ for the robot at hand, from its typical link length l.

    W_E: Kajita's weights for links of l₀ = 0.3 m, diag(1/0.3 ×3, 1/(2π) ×3), carried
    over by similarity. Scaling a robot by s = l/l₀ scales position errors and the
    Jacobian's v rows by s, so the LM iterates stay the same if the position weight
    scales by 1/s². Multiplying W_E and w̄ by one common factor changes no iterate
    (E scales along), so we write the same weighting as

        s   = l / 0.3,   l = typical_link_length (the longest link on the route)
        W_E = diag(1/0.3 ×3,  s²/(2π) ×3)

    (for l = 0.3 exactly Kajita's). An error of one link length then counts against
    one radian as it does on Kajita's robot.

    w̄ = κ · w_pos · l², κ = 1e-6. w_pos·l² is the size of the position block of
    JᵀW_E J (a typical link length squared, weighted), so w̄ scales with l² as the
    shared README says. κ is set by two bounds:
      * rate: near the target E → 0 and the error along a direction of weighted
        singular value σ shrinks by w̄/(σ² + w̄) per step, at most ½ unless
        σ² < κ·w_pos·l², i.e. unless the target is within about √κ = 0.1 % of a
        singularity; tol = 1e-10 in 100 iterations needs w̄ this small;
      * conditioning: at a singular target cond(H) ≈ σ_max²/w̄, about 1/κ = 1e6,
        so solving with H still leaves ~10 of float64's 16 digits.
    Kajita's w̄ = 0.002 is κ ≈ 0.067; his loop stops at E < 1e-12 (‖e‖ ≈ 1e-6), not
    1e-10. Measured on 1 000 OP3 targets from the nominal posture (tests/
    test_ik.py): reached 72.7 % with Kajita's constants, 87.0 % with them carried
    over (κ ≈ 0.067), 97.9 % with κ = 1e-4, 99.1 % with κ = 1e-5, 99.6 % with 1e-6.
    Override by keyword: solve_ik(..., method="lm", W_E=..., w_bar=...).
    """
    l = typical_link_length(robot, link)
    s = l / KAJITA_LINK
    W_E = np.diag([KAJITA_W_POS] * 3 + [KAJITA_W_ANG * s**2] * 3)
    return W_E, LM_KAPPA * KAJITA_W_POS * l**2


def dls_damping(robot, link: str) -> float:
    """Default λ for DLS: 1e-3 × l (l = typical_link_length): small beside the position
    singular values (≈ l) so the iteration ends at ‖err‖ < 1e-10, yet it keeps the
    step bounded (|Δq| ≤ ‖e‖/(2λ)) at a singularity. Override: damping=..."""
    return 1e-3 * typical_link_length(robot, link)


def _method_options(robot, link: str, method: str, options: dict) -> dict:
    """The keyword options of a method: defaults for the robot, overridden by options."""
    if method == "newton":
        defaults = {"step": 1.0}
    elif method == "lm":
        W_E, w_bar = lm_weights(robot, link)
        defaults = {"W_E": W_E, "w_bar": w_bar, "limits": "check"}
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
        merged["W_E"] = _weight_matrix(merged["W_E"])
        check_lm_limits(merged["limits"])
    return merged


def _weight_matrix(W_E) -> np.ndarray:
    W = np.asarray(W_E, dtype=float)
    if W.shape == (6,):
        W = np.diag(W)
    if W.shape != (6, 6) or not np.isfinite(W).all():
        raise ValueError(f"W_E must be a finite 6×6 matrix or 6 diagonal weights, got {W_E!r}")
    return W


METHODS = {"newton": newton_step, "lm": lm_step, "dls": dls_step}


# -- the solver ------------------------------------------------------------------------
def solve_ik(robot, link: str, target, method: str = "newton", q0=None,
             max_iter: int = 100, tol: float = 1e-10, wrap_angles: bool = True,
             **method_options) -> IKResult:
    """Pose of link (in the root frame) → joint angles of route_joints(link).

    The lecture's calcInverseKinematics (see the module docstring); method picks
    the step: "newton" (newton_step, option step=η), "lm" (lm_step, options W_E,
    w_bar; defaults from lm_weights), "dls" (dls_step, option damping=λ; default
    dls_damping). "lm" also takes limits="check" (the default: the lecture's loop,
    limits checked afterwards), limits="interior" (lm_interior_step: the start is
    moved inside the limits by lm_interior_start; every iterate stays within them,
    strictly inside while the barrier is on, afterwards a joint pressed against a
    limit may come to rest on it in rounding; not the lecture's) or
    limits="fallback" ("check", and where its answer fails, "interior" from the same
    start; iterations counts both; not the lecture's).
    success = converged (‖err‖ < tol) AND finite AND within the joint limits; position_error and rotation_error are recomputed by forward
    kinematics from the returned q; wrap_angles=False skips the modulo-2π report
    (the joint-limit check then sees the raw angles). A singular or non-finite step ends the solve
    as a failure with a message (no exception). ValueError for an unknown link or
    method, a bad target (shape, NaN/inf, not a rotation), or a bad q0.
    """
    robot.link_index(link)  # ValueError naming an unknown link
    target = as_pose(target)
    route = robot.route_joints(link)
    if not route:
        raise ValueError(f"link '{link}' has no movable joint between it and the root")
    options = _method_options(robot, link, method, method_options)
    limits = options.pop("limits", "check")
    step = METHODS[method]
    if not isinstance(max_iter, (int, np.integer)) or max_iter < 0:
        raise ValueError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol!r}")
    if limits == "fallback":
        return _solve_with_fallback(robot, link, target, start_vector(robot, link, q0), max_iter, tol,
                                    wrap_angles, options)
    robot.set_joint_angles(start_vector(robot, link, q0))
    columns = [robot.joint_index(j) for j in route]
    if limits == "interior":
        q = robot.joint_angles()
        q[columns] = lm_interior_start(q[columns], *(limit[columns] for limit in robot.joint_limits))
        robot.set_joint_angles(q)
        step_at = _interior_steps(robot, link, options, columns, int(max_iter))
    else:
        def step_at(J, err, q, iteration):
            return step(J, err, **options)
        step_at.__name__ = step.__name__
    iterations, converged, message = _iterate(robot, link, target, step_at, columns, int(max_iter), tol)
    if wrap_angles:
        robot.forward_kinematics(wrap_revolute(robot, robot.joint_angles()))
    return _result(robot, link, target, route, method, iterations, converged, message)


def _solve_with_fallback(robot, link, target, start, max_iter, tol, wrap_angles, options) -> IKResult:
    """limits="fallback": the lecture's LM (limits="check") from start; where its answer
    fails (outside the limits, not converged), limits="interior" from the same start.
    iterations counts both runs."""
    first = solve_ik(robot, link, target, "lm", start, max_iter, tol, wrap_angles, limits="check", **options)
    if first.success:
        return first
    second = solve_ik(robot, link, target, "lm", start, max_iter, tol, wrap_angles, limits="interior", **options)
    return replace(second, iterations=first.iterations + second.iterations,
                   message=f"{second.message} (limits=\"interior\" after limits=\"check\": {first.message})")


def _iterate(robot, link, target, step_at, columns, max_iter, tol):
    """The Newton-type loop; step_at(J, err, q on the route, iteration) -> Δq.
    Returns (iterations, converged, failure message or "")."""
    q = robot.joint_angles()
    robot.forward_kinematics()
    for iteration in range(max_iter + 1):
        err = calc_vw_err(target, robot.transform(link))
        if np.linalg.norm(err) < tol:
            return iteration, True, ""
        if iteration == max_iter:
            break
        try:
            with np.errstate(all="ignore"):
                dq = step_at(robot.jacobian(link), err, q[columns], iteration)
        except np.linalg.LinAlgError:
            return iteration, False, f"singular matrix in the {step_at.__name__} at iteration {iteration}"
        q_next = q.copy()
        q_next[columns] += dq
        if not np.isfinite(q_next).all():
            return iteration, False, f"non-finite step at iteration {iteration}"
        q = q_next
        robot.forward_kinematics(q)
    norm = np.linalg.norm(err)
    return max_iter, False, f"not converged: ‖err‖ = {norm:.3g} ≥ tol after {max_iter} iterations"


def lm_interior_schedule(robot, link: str, max_iter: int) -> list[tuple[float, float]]:
    """(ρ_k, μ_k) of limits="interior" for k < max_iter: ρ_{k+1} = min(1, γ ρ_k) from
    ρ_0, μ_{k+1} = β μ_k from μ_0 (lm_interior_constants), a μ_k below μ_min given as 0
    (LM_INTERIOR). The fast paths run the same recurrences in the same order."""
    mu, mu_min, _ = lm_interior_constants(robot, link)
    rho = LM_INTERIOR.rot0
    schedule = []
    for _ in range(max_iter):
        schedule.append((rho, mu if mu >= mu_min else 0.0))
        rho, mu = min(1.0, LM_INTERIOR.rot_growth * rho), LM_INTERIOR.mu_decay * mu
    return schedule


def _interior_steps(robot, link, options, columns, max_iter):
    """step_at for limits="interior": lm_interior_step with (ρ_k, μ_k) of lm_interior_schedule."""
    lower, upper = (limit[columns] for limit in robot.joint_limits)
    schedule = lm_interior_schedule(robot, link, max_iter)
    bias_fade = lm_interior_constants(robot, link).bias_fade

    def lm_interior(J, err, q, iteration):
        rho, mu = schedule[iteration]
        return lm_interior_step(J, err, q, lower, upper, W_k=lm_interior_weights(options["W_E"], rho),
                                w_bar=options["w_bar"], mu=mu, bias_fade=bias_fade)

    lm_interior.__name__ = "lm_interior_step"
    return lm_interior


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


def _result(robot, link, target, route, method, iterations, converged, message) -> IKResult:
    lower, upper = robot.joint_limits
    q_all = robot.joint_angles()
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
