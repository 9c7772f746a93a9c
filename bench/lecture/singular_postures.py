"""Lecture §"Singular postures and their detection".

The lecture names three singular posture families of the OP3 leg: the straight
knee, hip-yaw and ankle-roll axes aligned, hip-roll and ankle-roll axes
aligned; it detects them with the Jacobian's determinant, rank, LU pivots, QR
diagonal or singular values, and says SVD is "computationally demanding" and
QR "less expensive and more numerically robust". Here each family is built
exactly (knee = 0; or the two axes made collinear by Gauss-Newton), one joint
is swept through it, and every measure of reference_impl.singularity is
tabulated against the distance to the singular posture; then each measure is
timed on the same 6×6 Jacobians and checked for flagging each singular point.
The collinear-axes solver is bench.workloads.collinear_axes, the one the
near-singular IK workloads start from.

"Aligned" means collinear (the same line): two joints on one line have equal
Jacobian columns up to sign, so J loses rank. Parallel but apart is not
singular in general (measured: σ_min 0.003-0.2 at random configurations with parallel
axes, on both robots).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from reference_impl import singularity

from ..workloads import ANK_PITCH, ANK_ROLL, HIP_ROLL, HIP_YAW, KNEE, collinear_axes
from ._common import Leg, make_leg, median_time_us

# short key -> the family's name in reference_impl.singularity (its classifier's words)
FAMILIES = dict(zip(("straight_knee", "yaw_roll_aligned", "roll_roll_aligned"), singularity.FAMILIES))
MEASURE_COLUMNS = ("det", "rank", "lu_min_pivot", "qr_min_diag", "sigma_min", "condition", "manipulability")
SWEPT_ROLE = {"straight_knee": KNEE, "yaw_roll_aligned": ANK_PITCH, "roll_roll_aligned": ANK_PITCH}
ALIGNED_ROLES = {"yaw_roll_aligned": (HIP_YAW, ANK_ROLL), "roll_roll_aligned": (HIP_ROLL, ANK_ROLL)}
# Starting guesses (hip pitch, knee, ankle pitch about +y, degrees) that Gauss-Newton makes exact:
# the ankle-roll axis vertical below the hip (total pitch 90°), or horizontal at hip height
# behind it, sole upside down (total pitch 180°, hip pitch 70°: inside the OP3's ±72° limit).
SAGITTAL_GUESS = {
    "straight_knee": (0.0, 0.0, 0.0),
    "yaw_roll_aligned": (-17.19, 34.38, 72.81),
    "roll_roll_aligned": (70.0, 40.0, 70.0),
}
RELATIVE_FLAG = 1e-10  # a measure flags when it falls below 1e-10 × its nominal-posture value


def measure_values(J: np.ndarray) -> dict[str, float]:
    """reference_impl.singularity.measures(J) as floats (LU and QR minima are relative to the largest)."""
    return {k: float(v) for k, v in singularity.measures(J).items()}


# -- the singular postures ------------------------------------------------------------
def singular_posture(leg: Leg, family: str) -> np.ndarray:
    """The exact singular posture of a family (full joint vector, inside the joint limits):
    the sagittal guess, made exactly collinear by bench.workloads.collinear_axes for the
    aligned-axes families."""
    q = leg.sagittal_posture(SAGITTAL_GUESS[family])
    if family in ALIGNED_ROLES:
        Q, ok = collinear_axes(leg.robot, leg.joints, q[None], ALIGNED_ROLES[family])
        if not ok[0]:
            raise RuntimeError(f"{leg.name}: could not make the axes {ALIGNED_ROLES[family]} collinear "
                               f"from the guess {SAGITTAL_GUESS[family]}")
        q = Q[0]
    return q


def sweep_offsets(n: int, smallest: float = 1e-9, largest: float = 0.3) -> np.ndarray:
    """0 and ±logspace(smallest … largest) rad: dense near the singularity, for a log-log plot."""
    magnitudes = np.logspace(np.log10(smallest), np.log10(largest), n)
    return np.concatenate([-magnitudes[::-1], [0.0], magnitudes])


def family_sweep(leg: Leg, family: str, offsets: np.ndarray) -> list[dict]:
    """Measures of the foot Jacobian as the family's swept joint passes its singular value."""
    q_sing = singular_posture(leg, family)
    column = leg.columns[SWEPT_ROLE[family]]
    lower, upper = leg.robot.joint_limits
    rows = []
    for offset in offsets:
        q = q_sing.copy()
        q[column] += offset
        cols = leg.columns
        rows.append({
            "robot": leg.name, "side": leg.side, "family": family, "swept_joint": leg.joints[SWEPT_ROLE[family]],
            "offset": float(offset), "distance": abs(float(offset)),
            "swept_angle": float(q[column]),
            **measure_values(leg.jacobian(q)),
            "family_distance": singularity.leg_posture_distances(leg.robot, leg.side, q, leg.joints)[FAMILIES[family]],
            "classified": "; ".join(f.family for f in singularity.classify_leg_posture(
                leg.robot, leg.side, q, joints=leg.joints)),
            "within_limits": bool(np.all((lower[cols] <= q[cols]) & (q[cols] <= upper[cols]))),
            "posture_deg": " ".join(f"{np.degrees(v):.6g}" for v in q[cols]),
        })
    return rows


def singularity_measures(robots: Sequence[str] = ("op3", "textbook_biped"), n: int = 30,
                         side: str = "right") -> pd.DataFrame:
    """The singularity_measures table: robot × family × offset → every measure."""
    offsets = sweep_offsets(n)
    rows = []
    for robot_name in robots:
        leg = make_leg(robot_name, side)
        for family in FAMILIES:
            rows += family_sweep(leg, family, offsets)
    return pd.DataFrame(rows)


# -- detection and cost ---------------------------------------------------------------
def flags(values: dict[str, float], nominal: dict[str, float]) -> dict[str, bool]:
    """Does each measure call this Jacobian singular? rank < 6; condition above 1e10 × its
    nominal value; every other measure below 1e-10 × its nominal value (|det| for det)."""
    out = {}
    for k in MEASURE_COLUMNS:
        if k == "rank":
            out[k] = values[k] < 6
        elif k == "condition":
            out[k] = not values[k] < nominal[k] / RELATIVE_FLAG  # inf and NaN count as flagged
        else:
            out[k] = abs(values[k]) < RELATIVE_FLAG * abs(nominal[k])
    return out


def measure_functions() -> dict[str, tuple[str, Callable[[np.ndarray], object]]]:
    """measure -> (what computes it, f(J)): the factorisation reference_impl.singularity.measures
    uses for that measure (rank, σ_min, condition and manipulability all come from one SVD), plus
    LAPACK's LU (scipy, when installed) beside the reference's Python-loop LU, and measures() whole."""
    svd = ("numpy.linalg.svd(J, compute_uv=False)", lambda J: np.linalg.svd(J, compute_uv=False))
    out = {
        "det": ("numpy.linalg.det (LAPACK LU)", np.linalg.det),
        "rank": svd, "sigma_min": svd, "condition": svd, "manipulability": svd,
        "lu_min_pivot": ("reference_impl.singularity.lu_pivots (Python loop)", singularity.lu_pivots),
        "qr_min_diag": ("numpy.linalg.qr(J, mode='r') (LAPACK Householder)", lambda J: np.linalg.qr(J, mode="r")),
    }
    try:
        from scipy.linalg import lu_factor
    except ImportError:
        pass
    else:
        out["lu_min_pivot (LAPACK)"] = ("scipy.linalg.lu_factor (LAPACK getrf)", lu_factor)
    out["all measures"] = ("reference_impl.singularity.measures", singularity.measures)
    return out


def _cost_jacobians(robots: Sequence[str], side: str) -> tuple[list[np.ndarray], dict, dict]:
    """The Jacobians timed (nominal + each singular posture per robot), their measures and nominals."""
    Js, singular, nominal = [], {}, {}
    for robot_name in robots:
        leg = make_leg(robot_name, side)
        J_nom = leg.jacobian(leg.nominal())
        nominal[robot_name] = measure_values(J_nom)
        Js.append(J_nom)
        for family in FAMILIES:
            J = leg.jacobian(singular_posture(leg, family))
            singular[(robot_name, family)] = measure_values(J)
            Js.append(J)
    return Js, singular, nominal


def measure_cost(sweep: pd.DataFrame, robots: Sequence[str] = ("op3", "textbook_biped"),
                 repeats: int = 25, number: int = 200, side: str = "right",
                 far: float = 1e-6, stack: int = 1000) -> pd.DataFrame:
    """The singularity_measure_cost table, every measure timed in this one run.

    time_us: µs per 6×6 Jacobian, one call per matrix (median of `repeats`, each the mean of
    `number` passes over the timed Jacobians); time_us_stacked: µs per matrix when one call takes
    a stack of `stack` Jacobians (numpy's batched LAPACK; empty where the function takes one
    matrix), which separates the per-call overhead from the factorisation itself. Detection:
    flagged at each exact singular point, false alarms at sweep points ≥ `far` rad from it.
    """
    Js, singular, nominal = _cost_jacobians(robots, side)
    stacked = np.stack([Js[i % len(Js)] for i in range(stack)])
    away = sweep[sweep["distance"] >= far].to_dict("records")
    rows = []
    with warnings.catch_warnings():  # scipy warns on every exactly singular matrix it factorises
        warnings.simplefilter("ignore")
        timed: dict[str, tuple[float, float]] = {}  # one timing per computation (the SVD serves four)
        for name, (source, f) in measure_functions().items():
            if source not in timed:
                timed[source] = (median_time_us(lambda: [f(J) for J in Js], repeats, number) / len(Js),
                                 _stacked_time_us(f, stacked, repeats))
            row = {"measure": name, "computed_by": source,
                   "time_us": timed[source][0], "time_us_stacked": timed[source][1]}
            key = name.split(" ")[0]
            if key in MEASURE_COLUMNS:
                hit = {k: flags(values, nominal[k[0]])[key] for k, values in singular.items()}
                false = sum(flags(r, nominal[r["robot"]])[key] for r in away)
                row.update({
                    "flagged": f"{sum(hit.values())}/{len(hit)}", "flagged_all": all(hit.values()),
                    "missed": ", ".join(f"{r}:{fam}" for (r, fam), ok in hit.items() if not ok),
                    "false_alarms": f"{false}/{len(away)}",
                })
            rows.append(row)
    return pd.DataFrame(rows)


def _stacked_time_us(f, stacked: np.ndarray, repeats: int) -> float:
    """µs per matrix of one call on the whole stack, NaN if f does not take a stack."""
    try:
        out = f(stacked)
        out = out[0] if isinstance(out, tuple) else out  # e.g. lu_factor's (lu, piv)
        if np.shape(out)[:1] != (len(stacked),):
            return float("nan")
    except Exception:  # a one-matrix function (ValueError, LinAlgError, ...)
        return float("nan")
    return median_time_us(lambda: f(stacked), repeats, 1) / len(stacked)
