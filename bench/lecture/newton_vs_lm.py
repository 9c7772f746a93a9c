"""Lecture figure "Newton vs Levenberg-Marquardt through the singularity".

The lecture (Kajita, ch. 2): the foot moves forward from a bent, non-singular
pose, past the straight-knee singularity and out of reach; each target is
warm-started from the previous solution with at most 10 iterations, Newton's
step scaled by 0.9. Newton's angles blow up (the slide: the knee "reaches over
8000 degrees"); LM (Sugihara's weights) stays bounded; the closed form is shown
dotted. Here the same sweep for the reference Newton, LM and DLS, the closed
form, and every peer library's IK (bench/adapters, same warm start and
iteration budget); errors are recomputed by the reference forward kinematics.

Setup (textbook biped, right leg, world = BODY): start hip pitch −25°, knee 50°,
ankle pitch −25° (spec.nominal_posture); targets = the start foot pose with x
moved forward by 0 … 0.4 m in 5 mm steps (81 targets), height and orientation
fixed. OP3: start at its nominal posture, the same 81 targets with the distance
scaled by the leg-length ratio (0.22015 m / 0.6 m: 0 … 0.1468 m in 1.83 mm steps).
LM uses reference_impl.ik.lm_weights: Kajita's W_E and w̄ on the textbook biped,
scaled by (l / 0.3 m)² on the OP3 (l = 0.11015 m, its thigh).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from reference_impl import ik
from reference_impl.rotation import rotation_angle

from ..adapters import IKSettings
from ..ik_protocol import IKProtocolSettings
from ._common import PEERS, PITCH_NAMES, Leg, exception_text, make_leg, open_adapters

TEXTBOOK_SWEEP = 0.4  # m, the lecture's forward distance
TEXTBOOK_STEP = 0.005  # m
MAX_ITER = 10  # iterations per target (warm start from the previous target's answer)
NEWTON_STEP = 0.9  # η, Newton's step scale in the lecture's figure
TOL = 1e-10  # the reference's ‖err‖ tolerance and the peers' position/rotation tolerances
REFERENCE_METHODS = ("newton", "lm", "dls")
BOUND_DEG = 180.0  # "bounded": every pitch angle finite and within ±180°
REACHED_TOL = 1e-6  # m and rad: a reachable target counts as reached below this
ANGLE_COLUMNS = [f"{n}_deg" for n in PITCH_NAMES]
LIMIT_TOL = IKProtocolSettings().joint_limit_tol  # rad beyond a limit still counted inside, as the IK protocol


@dataclass(frozen=True)
class Sweep:
    """The targets of one robot's sweep (right leg)."""

    leg: Leg
    dx: np.ndarray  # forward offsets from the start foot position, m
    targets: np.ndarray  # (n, 4, 4) foot poses in the root frame
    q_start: np.ndarray  # full joint vector (the nominal posture)
    scale: float  # leg length / textbook leg length


def make_sweep(robot_name: str, n_targets: int = 81, side: str = "right") -> Sweep:
    """Start at the nominal posture; move the foot forward by 0 … 0.4 m × leg-length ratio."""
    leg = make_leg(robot_name, side)
    scale = leg.leg_length() / make_leg("textbook_biped", side).leg_length()
    dx = np.linspace(0.0, TEXTBOOK_SWEEP * scale, n_targets)
    q_start = leg.nominal()
    start = leg.foot_pose(q_start)
    targets = np.repeat(start[None], n_targets, axis=0)
    targets[:, 0, 3] += dx
    return Sweep(leg, dx, targets, q_start, scale)


def default_targets(quick: bool) -> int:
    """81 targets (5 mm steps on the textbook biped); quick: 21 (20 mm steps)."""
    return 21 if quick else int(round(TEXTBOOK_SWEEP / TEXTBOOK_STEP)) + 1


def _row(sweep: Sweep, i: int, library: str, method: str, q: np.ndarray, iterations, converged,
         message: str, warm_start: str, ik_joint_limits: bool = False) -> dict:
    leg = sweep.leg
    q = np.asarray(q, dtype=float)
    finite = bool(np.isfinite(q[leg.columns]).all())
    pos_err = rot_err = np.nan
    if finite:
        T = leg.foot_pose(q)
        pos_err = float(np.linalg.norm(T[:3, 3] - sweep.targets[i][:3, 3]))
        rot_err = rotation_angle(T[:3, :3], sweep.targets[i][:3, :3])
    lower, upper = leg.robot.joint_limits
    cols = leg.columns
    within = bool(finite and np.all((lower[cols] - LIMIT_TOL <= q[cols]) & (q[cols] <= upper[cols] + LIMIT_TOL)))
    return {
        "robot": leg.name, "side": leg.side, "library": library, "method": method, "step": i,
        "dx": float(sweep.dx[i]), "target_x": float(sweep.targets[i][0, 3]),
        **dict(zip(ANGLE_COLUMNS, np.degrees(leg.sagittal(q)))),
        "position_error": pos_err, "rotation_error": rot_err, "finite": finite,
        "within_limits": within, "iterations": iterations, "converged": converged,
        "warm_start": warm_start, "ik_joint_limits": ik_joint_limits, "message": message,
    }


def lecture_solve(leg: Leg, target: np.ndarray, method: str, q0: np.ndarray, max_iter: int = MAX_ITER,
                  tol: float = TOL) -> tuple[np.ndarray, int, bool, str]:
    """The lecture's calcInverseKinematics with the angles left as they come (as in MATLAB).

    reference_impl.ik.solve_ik with wrap_angles=False: the modulo-2π report would hide exactly
    what this figure shows (Newton's knee at thousands of degrees). Returns (q, iterations,
    converged, message) with q the full joint vector (the last finite iterate).
    """
    options = {"step": NEWTON_STEP} if method == "newton" else {}
    if method not in REFERENCE_METHODS:
        raise ValueError(f"unknown reference method {method!r}; known: {', '.join(REFERENCE_METHODS)}")
    robot = leg.robot
    res = ik.solve_ik(robot, leg.foot, target, method=method, q0=np.asarray(q0, dtype=float),
                      max_iter=max_iter, tol=tol, wrap_angles=False, **options)
    return robot.joint_angles(), res.iterations, res.converged, res.message


def reference_sweep(sweep: Sweep, method: str, max_iter: int = MAX_ITER) -> list[dict]:
    """The reference method along the path (lecture_solve), each target warm-started from the last answer."""
    q, rows = sweep.q_start.copy(), []
    for i, target in enumerate(sweep.targets):
        q, iterations, converged, message = lecture_solve(sweep.leg, target, method, q, max_iter)
        rows.append(_row(sweep, i, "reference", method, q, iterations, converged, message, "previous answer"))
    return rows


def analytic_sweep(sweep: Sweep) -> list[dict]:
    """The closed form per target (no warm start): the lecture's dotted line. Out of reach,
    reference_impl.analytic says so (success False) and returns its fallback answer, recorded as is
    (the summary's note says which: NaN, or Kajita's clipped straight leg)."""
    from reference_impl.analytic import leg_ik

    from ..robot_models import closed_form_leg

    leg, rows = sweep.leg, []
    for i, target in enumerate(sweep.targets):
        q = sweep.q_start.copy()
        try:
            res = leg_ik(closed_form_leg(leg.spec.name, leg.side), target)
            for joint, angle in res.q.items():
                q[leg.robot.joint_index(joint)] = angle
            iterations, converged, message = res.iterations, res.success, res.message
        except Exception as exc:  # e.g. no closed form for this robot
            q[leg.columns] = np.nan
            iterations, converged, message = 0, False, exception_text(exc)
        rows.append(_row(sweep, i, "reference", "analytic", q, iterations, converged, message, "none (closed form)"))
    return rows


def adapter_sweep(sweep: Sweep, name: str, adapter, method: str, max_iter: int = MAX_ITER) -> list[dict]:
    """A library's IK along the path, warm-started from its previous (last finite) answer."""
    settings = IKSettings(position_tol=TOL, rotation_tol=TOL, max_iter=max_iter, time_limit=10.0)
    leg, q_warm, rows = sweep.leg, sweep.q_start.copy(), []
    warm, limited = "previous answer", adapter.capabilities.ik_joint_limits
    for i, target in enumerate(sweep.targets):
        try:
            out = adapter.ik(target, leg.foot, q_warm, settings, method)
            q, iterations, ok, message = np.asarray(out.q, dtype=float), out.iterations, out.library_success, out.message
        except Exception as exc:
            q, iterations, ok, message = np.full(leg.robot.dof, np.nan), 0, False, exception_text(exc)
        rows.append(_row(sweep, i, name, method, q, iterations, ok, message, warm, limited))
        if np.isfinite(q).all():
            q_warm, warm = q, "previous answer"
        else:
            warm = "last finite answer (previous was not finite)"
    return rows


def sweep_frame(robot_name: str, n_targets: int, adapters: Sequence[str] = PEERS) -> pd.DataFrame:
    """The newton_vs_lm_<robot> table: every method's angles and errors per target."""
    sweep = make_sweep(robot_name, n_targets)
    rows = []
    for method in REFERENCE_METHODS:
        rows += reference_sweep(sweep, method)
    rows += analytic_sweep(sweep)
    for name, adapter, reason in open_adapters(adapters, robot_name):
        if adapter is None:
            rows.append({"robot": robot_name, "library": name, "method": "", "step": -1, "finite": False,
                         "ik_joint_limits": False, "message": reason})
            continue
        for method in adapter.ik_methods:
            rows += adapter_sweep(sweep, name, adapter, method)
    frame = pd.DataFrame(rows)
    reachable = _reachable(frame)
    frame["reachable"] = frame["step"].map(reachable).fillna(False).astype(bool)
    return frame


def _reachable(frame: pd.DataFrame) -> dict[int, bool]:
    """step -> whether some solver in the table (the closed form included) met the target to
    REACHED_TOL: reachable for sure; the others are out of reach or missed by every solver."""
    ran = frame[frame["step"] >= 0]
    met = (ran["position_error"] <= REACHED_TOL) & (ran["rotation_error"] <= REACHED_TOL)
    return met.groupby(ran["step"]).any().to_dict()


def summarize(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per robot × library × method: who diverges, who stays bounded, how far off it ends."""
    rows, bound = [], BOUND_DEG + np.degrees(LIMIT_TOL)  # a solver resting on a ±π limit is bounded
    ran = frame[frame["step"] >= 0]
    for (robot, library, method), g in ran.groupby(["robot", "library", "method"], sort=False):
        g = g.sort_values("step")
        pitch = g[ANGLE_COLUMNS].abs()
        reach = g[g["reachable"]]
        reached = (reach["position_error"] <= REACHED_TOL) & (reach["rotation_error"] <= REACHED_TOL)
        nonfinite = int((~g["finite"]).sum())
        closed_form = method == "analytic"  # out of reach it has no answer: NaN is not a divergence
        rows.append({
            "robot": robot, "library": library, "method": method, "targets": len(g),
            "reachable_targets": len(reach), "reachable_reached": int(reached.sum()),
            "max_abs_knee_deg": float(g["knee_deg"].abs().max()),
            "max_abs_pitch_deg": float(pitch.max().max()),
            "bounded": bool((nonfinite == 0 or closed_form) and pitch.max().max() <= bound),
            "steps_beyond_180deg": int((pitch > bound).any(axis=1).sum()),
            "steps_nonfinite": nonfinite,
            "final_position_error_m": float(g["position_error"].iloc[-1]),
            "final_rotation_error_rad": float(g["rotation_error"].iloc[-1]),
            "max_position_error_reachable_m": float(reach["position_error"].max()) if len(reach) else np.nan,
            "all_within_limits": bool(g["within_limits"].all()),
            "status": "ok",
            "note": (_closed_form_note(g) if closed_form
                     else "its IK keeps to the joint limits" if g["ik_joint_limits"].any() else ""),
        })
    for _, r in frame[frame["step"] < 0].iterrows():
        rows.append({"robot": r["robot"], "library": r["library"], "method": "", "status": r["message"]})
    return pd.DataFrame(rows)


def _closed_form_note(g: pd.DataFrame) -> str:
    """What the closed form returned where it reports no solution (out of reach)."""
    out = g[~g["converged"].astype(bool)]
    if out.empty:
        return "every target solved"
    answer = "no answer (NaN)" if (~out["finite"]).all() else (
        "its clipped answer (knee straight, leg pointed at the target)" if out["finite"].all()
        else "NaN at some, a finite fallback at others")
    return f"out of reach at {len(out)} targets from dx = {out['dx'].min():.4g} m: {answer}"
