"""The lecture section of results/REPORT.md, built only from the CSVs in the results folder."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..results import read_table
from .jacobian_speeds import SAGITTAL_COLUMNS as SAGITTAL
from .jacobian_speeds import SLIDE_SPEEDS

TEXT_COLUMNS = ("robot", "side", "posture", "pitch_deg", "approach", "kind", "library", "method", "status",
                "message", "family", "swept_joint", "posture_deg", "measure", "computed_by", "flagged",
                "missed", "false_alarms", "warm_start", "note", "classified")


def _read(out_dir: Path, name: str) -> pd.DataFrame | None:
    path = Path(out_dir) / f"{name}.csv"
    return read_table(path, text_columns=TEXT_COLUMNS) if path.is_file() else None


def _md(frame: pd.DataFrame, floatfmt: str = ".3g") -> str:
    return frame.to_markdown(index=False, floatfmt=floatfmt)


def _missing(name: str) -> str:
    return f"_Not run: results/{name}.csv is missing (run `python -m bench run` with the lecture step)._\n"


def jacobian_section(out_dir: Path) -> str:
    df = _read(out_dir, "lecture_jacobian_speeds")
    if df is None:
        return _missing("lecture_jacobian_speeds")
    lines = [
        "### Jacobian and joint velocity",
        "",
        "Lecture: right leg at hip pitch −30°, knee 60°, ankle pitch −30°; lifting the foot straight up "
        "at 0.1 m/s (q̇ = J⁻¹ẋ, ẋ = [0, 0, 0.1, 0, 0, 0], 6×6 foot Jacobian) takes about "
        "−0.33, 0.67, −0.33 rad/s. Computed (numpy.linalg.solve; angles about +y, the lecture's signs — "
        "the OP3 right leg's URDF hip-pitch and knee axes are −y, so its joint speeds have the opposite sign):",
        "",
    ]
    bent = df[(df["posture"] == "bent") & (df["approach"] == "solve")]
    table = bent[["robot", *SAGITTAL, "det", "sigma_min", "condition"]].copy()
    slide = pd.DataFrame([{"robot": "slide (textbook biped)", **dict(zip(SAGITTAL, SLIDE_SPEEDS))}])
    both = pd.concat([slide, table], ignore_index=True).astype(object).where(lambda f: f.notna(), "")
    lines += [_md(both, ".4g"), ""]
    lines += ["All six joint speeds (rad/s, URDF joint signs), bent posture:", ""]
    lines += [_md(bent[["robot", *[c for c in df.columns if c.startswith("dq_")]]], ".4g"), ""]
    lines += [
        "Straight leg (0°, 0°, 0°) — the slide shows NaN and \"matrix is singular to working precision\". "
        "What each approach does (IK steps: one iteration toward the foot 1 mm higher, Δq / 0.01 s; "
        "residual = ‖J q̇ − ẋ‖ at the posture):",
        "",
    ]
    straight = df[df["posture"] == "straight"]
    cols = ["robot", "approach", "status", "finite", "max_abs_dq", *SAGITTAL, "velocity_residual"]
    straight = straight.assign(status=[_outcome(r) for r in straight.to_dict("records")])
    lines += [_md(straight[cols], ".3g"), ""]
    return "\n".join(lines)


def _outcome(row: dict) -> str:
    """status, plus the library's first message clause for IK steps (e.g. "singular matrix ...")."""
    first = str(row.get("message", "")).split(";")[0].strip()
    return row["status"] + (f": {first}" if row["kind"] == "IK step" and first else "")


def singularity_section(out_dir: Path) -> str:
    df, cost = _read(out_dir, "singularity_measures"), _read(out_dir, "singularity_measure_cost")
    if df is None or cost is None:
        return _missing("singularity_measures" if df is None else "singularity_measure_cost")
    lines = [
        "### Singular postures and their detection",
        "",
        "Each family built exactly (knee 0, or the two axes made collinear), then one joint swept "
        "through it; the measures vs distance (results/singularity_measures.csv):",
        "",
        "![singularity measures](singularity_measures.png)",
        "",
        "At the singular posture (offset 0):",
        "",
    ]
    at = df[df["offset"] == 0]
    lines += [_md(at[["robot", "family", "swept_joint", "det", "rank", "lu_min_pivot", "qr_min_diag",
                      "sigma_min", "condition", "manipulability", "within_limits"]], ".3g"), ""]
    lines += [
        "Cost per 6×6 Jacobian (median of repeats, one run, this machine) and whether each measure "
        "flagged each singular point (rank < 6; condition > 1e10 × nominal; the others < 1e-10 × "
        "their nominal-posture value); `false_alarms` = sweep points at least 1e-6 rad from the singular "
        "posture that the measure flagged anyway:",
        "",
        _md(cost.assign(flagged_all=cost["flagged_all"].map({True: "yes", False: "no"}).fillna("")), ".3g"),
        "",
        verdict(cost),
        "",
    ]
    return "\n".join(lines)


def verdict(cost: pd.DataFrame) -> str:
    """Does the lecture's claim (SVD computationally demanding, QR less expensive) hold in this table?"""
    t = cost.set_index("measure")
    if not {"sigma_min", "qr_min_diag"} <= set(t.index):
        return ""
    svd, qr = t.loc["sigma_min"], t.loc["qr_min_diag"]

    def compare(column: str, how: str) -> str:
        a, b = qr[column], svd[column]
        if not (pd.notna(a) and pd.notna(b)):
            return ""
        word = "cheaper" if a < b else "dearer"
        return f"{how}, QR {a:.3g} µs vs SVD {b:.3g} µs (QR {word}, ×{b / a:.2g})"

    parts = [p for p in (compare("time_us", "one numpy call per 6×6 matrix"),
                         compare("time_us_stacked", "per matrix in one stacked call")) if p]
    flagged = all(bool(m.get("flagged_all")) for m in (qr, svd))
    quiet = all(str(m.get("false_alarms", "")).startswith("0/") for m in (qr, svd))
    return ("Lecture claim (SVD \"computationally demanding\", QR \"less expensive and more numerically "
            "robust\"), checked here: " + "; ".join(parts) + ". Both flagged every singular point: "
            + ("yes" if flagged else "no") + "; false alarms: " + ("none." if quiet else "some, see the table.")
            + " The stacked time is the factorisation itself; the one-call time adds numpy's per-call overhead.")


def sweep_section(out_dir: Path) -> str:
    summary = _read(out_dir, "newton_vs_lm_summary")
    if summary is None:
        return _missing("newton_vs_lm_summary")
    robots = [r for r in dict.fromkeys(summary["robot"]) if isinstance(r, str)]
    lines = [
        "### Newton vs Levenberg-Marquardt through the singularity",
        "",
        "The foot moves forward from the nominal posture past the straight-knee singularity and out of "
        f"reach ({_sweep_extent(out_dir, robots)}; the lecture: 0 … 0.4 m in 5 mm steps on the textbook "
        "biped, scaled here by the leg length, 0.22015/0.6, on the OP3); each "
        "target warm-started from the previous answer, at most 10 iterations, Newton's step × 0.9; LM with "
        "Sugihara's weights (Kajita's on the textbook biped, scaled by (l/0.3)² on the OP3: "
        "reference_impl.ik.lm_weights). The slide: Newton's knee \"reaches over 8000 degrees\", LM stays "
        "bounded. Dotted: the closed form (reference_impl.analytic); where the target is out of reach it is "
        "drawn as the closed form returns it (the table's note says what that is). `bounded`: every pitch "
        "angle finite and within ±180°; errors by the reference forward kinematics; `reachable`: met to "
        "1e-6 by at least one solver.",
        "",
    ]
    for robot in robots:
        lines += [f"![Newton vs LM, {robot}](newton_vs_lm_{robot}.png)", ""]
    cols = ["robot", "library", "method", "max_abs_knee_deg", "bounded", "steps_beyond_180deg",
            "steps_nonfinite", "reachable_reached", "reachable_targets", "final_position_error_m",
            "all_within_limits", "status", "note"]
    lines += [_md(summary[[c for c in cols if c in summary.columns]], ".4g"), ""]
    return "\n".join(lines)


def _sweep_extent(out_dir: Path, robots) -> str:
    """ "robot: 0 … x m, n targets (step mm)" for each robot's sweep CSV."""
    parts = []
    for robot in robots:
        sweep = _read(out_dir, f"newton_vs_lm_{robot}")
        if sweep is None:
            continue
        dx = sweep.loc[sweep["step"] >= 0, "dx"].drop_duplicates().sort_values()
        if len(dx) > 1:
            parts.append(f"{robot}: 0 … {dx.max():.4g} m, {len(dx)} targets ({(dx.iloc[1] - dx.iloc[0]) * 1e3:.3g} mm)")
    return "; ".join(parts) or "sweep tables missing"


def report_section(out_dir: Path) -> str:
    """Markdown for REPORT.md: the three lecture experiments, tables from the CSVs, PNGs linked."""
    out_dir = Path(out_dir)
    parts = ["## The lecture's experiments", "",
             "Each lecture claim with a number or a figure, recomputed (bench/lecture).", ""]
    parts += [jacobian_section(out_dir), singularity_section(out_dir), sweep_section(out_dir)]
    return "\n".join(parts).rstrip() + "\n"
