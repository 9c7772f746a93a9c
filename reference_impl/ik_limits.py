"""Joint-limit policies for the LM of ik.py: research variants, not the lecture's.

The lecture's loop ignores the joint limits and checks them after it (solve_ik's
default, limits=None). A policy here replaces that loop for method="lm" and is passed
in as an object, as mink and pink pass ConfigurationLimit(model) to their solvers:

    from reference_impl import solve_ik
    from reference_impl.ik_limits import FallbackLimits, InteriorLimits
    solve_ik(robot, "l_leg_end", target, method="lm", limits=InteriorLimits())
    solve_ik(robot, "l_leg_end", target, method="lm", limits=FallbackLimits())

    InteriorLimits   Sugihara's LM on a log-barrier objective: iterates stay inside
    FallbackLimits   the lecture's LM, then InteriorLimits from the same start where it fails
    Restarts         multi-start: seeded random starts inside the limits after a failure,
                     until a success, the time limit or max_starts (solve_with_restarts)

A policy has .method ("lm") and .solve(robot, link, target, *, W_E, w_bar, max_iter,
tol, wrap_angles) -> IKResult, with the robot at the start (solve_ik sets it). The
batched paths (reference_impl.fast.lm_batch.lm_batch, kernels_numba.lm_batch_solve)
take the same two objects.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from . import ik
from .ik_result import IKResult


class InteriorConstants(NamedTuple):
    """An InteriorLimits' relative constants made absolute for one robot and link."""

    mu0: float  # μ_0
    mu_min: float  # μ_min
    bias_fade: float  # ε of the bias fade w̄_k = w̄·min(1, √E_k / ε)


@dataclass(frozen=True)
class InteriorLimits:
    """Joint-limit-aware LM: Sugihara's LM (ik.lm_step) on the log-barrier objective of
    an interior-point method, every iterate strictly inside the limits.

        Φ_k(q) = ½ eᵀ W_k e + μ_k B(q),   B(q) = −Σ_i [ln(u_i − q_i) + ln(q_i − l_i)]
        W_k = S W_E S,  S = diag(1, 1, 1, √ρ_k, √ρ_k, √ρ_k)        (interior_weights)
        μ_{k+1} = β μ_k from μ_0, used as 0 once below μ_min        (schedule)
        ρ_{k+1} = min(1, γ ρ_k) from ρ_0
        one step of Φ_k: lm_interior_step (damping c·E_k + w̄_k, w̄_k = w̄·min(1, √E_k / ε),
        each joint at most τ of the way to the limit it moves toward)

    A decreasing barrier weight is the classic sequential unconstrained minimisation
    (Fiacco & McCormick 1968, "Nonlinear Programming: Sequential Unconstrained
    Minimization Techniques"); the fraction-to-the-boundary rule τ is IPOPT's (Wächter &
    Biegler 2006). The rotation-weight ramp ρ is this study's own homotopy, not from a
    paper: the position is matched first and the orientation weight grows to W_E's
    afterwards. The ramp and the barrier only shape the path: the loop still stops on
    the unweighted ‖e‖ < tol, and once ρ = 1 (iteration 20) and μ_k < μ_min the step is
    lm_step's with the damping c·E_k + w̄_k and the bound τ.

    The bias fade: Sugihara's damping falls to w̄ near the target, and at a target near
    a singular posture (a straight knee; hip-yaw and ankle-roll axes aligned) the error
    along a direction of singular value σ ≪ √w̄ then shrinks by only σ²/(σ² + w̄) per
    step. Letting w̄ fall with the error once √E_k < ε (damping ∝ ‖e‖ there, as in Fan
    & Yuan 2005, "On the quadratic convergence of the Levenberg-Marquardt method without
    nonsingularity assumption") restores fast convergence there; far from the target
    nothing changes. bias_fade = 0 keeps w̄.

    mu0, mu_min are relative to w_pos·l² (l = ik.typical_link_length), the scale of the
    position block of JᵀW_E J, as w̄ is in ik.lm_weights; bias_fade is relative to
    √w_pos·l, the weighted error of one link length (scaled: absolute values).
    An infinite limit contributes no barrier term and no bound on the step.
    What it cannot do: a target whose only in-limit solutions lie behind a local minimum
    of ‖e‖ on the box of the limits (a joint pressed against a limit) stays unreached;
    FallbackLimits then tries the lecture's unconstrained path first.
    """

    mu0: float = 0.25  # barrier weight at iteration 0, × w_pos·l²
    mu_decay: float = 0.7  # β: μ_{k+1} = β μ_k
    mu_min: float = 2.5e-5  # × w_pos·l²; a μ_k below it is used as 0 (plain LM from then on)
    rot0: float = 0.03  # ρ_0: rotation weight factor at iteration 0
    rot_growth: float = 1.2  # γ: ρ_{k+1} = min(1, γ ρ_k)  (ρ = 1 from iteration 20 on)
    energy: float = 0.1  # c in the damping c·E_k + w̄_k
    boundary: float = 0.95  # τ, fraction to the boundary
    bias_fade: float = 0.01  # ε, × √w_pos·l: w̄_k = w̄·min(1, √E_k / ε) (w̄ fades near the target)
    method = "lm"  # the solve_ik method this policy serves

    def scaled(self, robot, link: str) -> InteriorConstants:
        """(μ_0, μ_min, ε) for the robot: mu0, mu_min × w_pos·l², bias_fade × √w_pos·l."""
        l = ik.typical_link_length(robot, link)
        scale = ik.KAJITA_W_POS * l**2
        return InteriorConstants(self.mu0 * scale, self.mu_min * scale,
                                 self.bias_fade * np.sqrt(ik.KAJITA_W_POS) * l)

    def schedule(self, robot, link: str, max_iter: int) -> list[tuple[float, float]]:
        """(ρ_k, μ_k) for k < max_iter: ρ_{k+1} = min(1, γ ρ_k) from ρ_0, μ_{k+1} = β μ_k
        from μ_0, a μ_k below μ_min given as 0. The fast paths run the same recurrences
        in the same order."""
        mu, mu_min, _ = self.scaled(robot, link)
        rho = self.rot0
        schedule = []
        for _ in range(max_iter):
            schedule.append((rho, mu if mu >= mu_min else 0.0))
            rho, mu = min(1.0, self.rot_growth * rho), self.mu_decay * mu
        return schedule

    def solve(self, robot, link: str, target, *, W_E, w_bar, max_iter: int, tol: float,
              wrap_angles: bool = True) -> IKResult:
        """ik.iterate with lm_interior_step, from the robot's state moved inside the
        limits (interior_start); see ik.solve_ik for the arguments and the result."""
        columns = [robot.joint_index(j) for j in robot.route_joints(link)]
        lower, upper = (limit[columns] for limit in robot.joint_limits)
        q = robot.joint_angles()
        q[columns] = interior_start(q[columns], lower, upper)
        robot.set_joint_angles(q)
        schedule, bias_fade = self.schedule(robot, link, max_iter), self.scaled(robot, link).bias_fade

        def step(J, err, q_route, iteration):
            rho, mu = schedule[iteration]
            return lm_interior_step(J, err, q_route, lower, upper, W_k=interior_weights(W_E, rho), w_bar=w_bar,
                                    mu=mu, energy=self.energy, boundary=self.boundary, bias_fade=bias_fade)

        iterations, converged, message = ik.iterate(robot, link, target, step, max_iter, tol, "lm_interior_step")
        return ik.make_result(robot, link, target, "lm", iterations, converged, message, wrap_angles)


@dataclass(frozen=True)
class FallbackLimits:
    """The lecture's LM (limits checked afterwards) from the start; where its answer
    fails (outside the limits, or not converged), interior (an InteriorLimits) from the
    same start. iterations counts both runs.

    Why both: the unconstrained path reaches targets behind the local minima that stop
    the interior one, and the interior one those whose unconstrained path leaves the
    limits; a target the first run solves costs no second run.
    """

    interior: InteriorLimits = field(default_factory=InteriorLimits)
    method = "lm"  # the solve_ik method this policy serves

    def solve(self, robot, link: str, target, *, W_E, w_bar, max_iter: int, tol: float,
              wrap_angles: bool = True) -> IKResult:
        """See the class docstring and ik.solve_ik."""
        start = robot.joint_angles()
        first = ik.solve_ik(robot, link, target, "lm", start, max_iter, tol, wrap_angles, W_E=W_E, w_bar=w_bar)
        if first.success:
            return first
        robot.set_joint_angles(start)
        second = self.interior.solve(robot, link, target, W_E=W_E, w_bar=w_bar, max_iter=max_iter, tol=tol,
                                     wrap_angles=wrap_angles)
        return replace(second, iterations=first.iterations + second.iterations,
                       message=f"{second.message} (InteriorLimits after the lecture's LM: {first.message})")


# -- the formulas, shared with the fast paths ----------------------------------------------
def lm_interior_step(J: np.ndarray, err: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                     *, W_k: np.ndarray, w_bar: float, mu: float, energy: float = InteriorLimits.energy,
                     boundary: float = InteriorLimits.boundary, bias_fade: float = 0.0) -> np.ndarray:
    """One step of InteriorLimits (c = energy, τ = boundary, ε = bias_fade):

        g  = Jᵀ W_k e − μ ∇B,          ∇B_i  = 1/(u_i − q_i) − 1/(q_i − l_i)
        H  = Jᵀ W_k J + μ diag(∇²B) + (c E + w̄_k) I,   ∇²B_ii = 1/(u_i − q_i)² + 1/(q_i − l_i)²
        E  = eᵀ W_k e,   w̄_k = faded_bias(w̄, E, ε),   Δq = H⁻¹ g
        then per joint  |Δq_i| ≤ τ·(distance from q_i to the limit it moves toward)

    With μ = 0, W_k = W_E, c = 1, ε = 0 and τ = ∞ this is ik.lm_step.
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
    """w̄_k = w̄·min(1, √E_k / ε) (E_k a number or an array); ε = 0: w̄."""
    if bias_fade <= 0.0:
        return w_bar + 0.0 * E
    return w_bar * np.minimum(1.0, np.sqrt(E) / bias_fade)


def interior_weights(W_E: np.ndarray, rho: float) -> np.ndarray:
    """W_k = S W_E S, S = diag(1, 1, 1, √ρ, √ρ, √ρ): the rotation rows and columns of W_E
    scaled (for a diagonal W_E: the rotation weights × ρ)."""
    r = np.sqrt(rho)
    s = np.array([1.0, 1.0, 1.0, r, r, r])
    return W_E * (s[:, None] * s[None, :])


def interior_start(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The route angles q moved strictly inside their limits (the barrier needs it): clipped
    to [l + 10⁻³(u − l), u − 10⁻³(u − l)] where both limits are finite, to
    (l + 10⁻³, u − 10⁻³) where one is; a start already inside that band is unchanged."""
    finite = np.isfinite(lower) & np.isfinite(upper)
    band = np.where(finite, 1e-3 * np.where(finite, upper - lower, 1.0), 1e-3)
    return np.minimum(np.maximum(q, lower + band), upper - band)


# -- multi-start -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Restarts:
    """Random restarts (TRAC-IK's and the Robotics Toolbox's answer to local minima): after
    the first start fails, starts drawn uniformly inside the joint limits ([−π, π] for an
    unbounded joint), until a start succeeds, the time limit is spent or max_starts starts
    (the first included) were tried. A multi-start method, not a one-start one.

    The draws are reproducible: the generator is numpy's default_rng((seed, index)), seed
    the benchmark's seed and index the target's position in its workload, so a target gets
    the same starts in every run and on every path (recursive, numpy, compiled).
    """

    max_starts: int = 100  # the Toolbox's default search limit (slimit)
    chunk: int = 16  # starts drawn per call of the generator

    def starts(self, lower: np.ndarray, upper: np.ndarray, seed: int, index: int) -> Iterator[np.ndarray]:
        """The random route starts after the first (at most max_starts − 1), drawn lazily."""
        lo = np.where(np.isfinite(lower), lower, -np.pi)
        hi = np.where(np.isfinite(upper), upper, np.pi)
        rng = np.random.default_rng((int(seed), int(index)))
        left = self.max_starts - 1
        while left > 0:
            block = rng.uniform(lo, hi, size=(min(self.chunk, left), len(lo)))
            left -= len(block)
            yield from block


def solve_with_restarts(solve_from: Callable[[np.ndarray], IKResult], q0: np.ndarray, columns, lower, upper, *,
                        seed: int, index: int, time_limit: float, restarts: Restarts = Restarts()
                        ) -> tuple[IKResult, int]:
    """(the first successful IKResult, or the last one; the starts used): solve_from(q) for the
    full configuration q0, then for q0 with its route columns from restarts.starts(...),
    stopping at the first success or once time_limit seconds have passed since the call."""
    began = time.perf_counter()
    result, used = solve_from(np.array(q0, dtype=float)), 1
    if result.success:
        return result, used
    start = np.array(q0, dtype=float)
    for route_start in restarts.starts(lower, upper, seed, index):
        if time.perf_counter() - began >= time_limit:
            break
        start[columns] = route_start
        result, used = solve_from(start.copy()), used + 1
        if result.success:
            break
    return result, used
