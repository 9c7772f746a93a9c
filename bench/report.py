"""results/REPORT.md and its plots, generated from the CSVs (never hand-edited).

Sections: machine and versions; conformance (vs the reference, and the
pairwise position matrix); timing (single calls, batched per-config times,
plot); IK (one table per robot / tolerance profile / workload, plot); the
sections of EXTRA_SECTIONS (the lecture's); known library issues (derived
from the data, plus bench/adapters/known_issues.toml).
A missing CSV gives a line saying which step produces it.
"""

from __future__ import annotations

import math
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from . import plots
from .adapters import known_issues
from .results import atomic_write_bytes, atomic_write_text, read_metadata, read_table

MISSING = "—"
# Sections other modules contribute: "module:function(out_dir) -> markdown", imported lazily
# (a module not written yet is left out). One line per section.
EXTRA_SECTIONS = (
    "bench.lecture:report_section",
    "bench.fast_targets:report_section",
)


# -- formatting ----------------------------------------------------------------------------


def fmt_time(seconds: float) -> str:
    """Seconds with a readable unit and 3 significant digits."""
    if seconds is None or not np.isfinite(seconds):
        return MISSING
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if abs(seconds) >= scale or unit == "ns":
            return f"{seconds / scale:.3g} {unit}"
    return MISSING  # pragma: no cover


def fmt_sci(value: float) -> str:
    return MISSING if value is None or not np.isfinite(value) else f"{value:.1e}"


def fmt_pct(value: float) -> str:
    return MISSING if value is None or not np.isfinite(value) else f"{value:.1f}"


def markdown(frame: pd.DataFrame, index: bool = True) -> str:
    """pandas → GitHub markdown (tabulate), empty cells as MISSING."""
    return frame.fillna(MISSING).to_markdown(index=index)


# -- loading -------------------------------------------------------------------------------


CONFORMANCE_TEXT = ("library_a", "library_b", "robot", "quantity", "statistic", "unit", "note", "version_a",
                    "version_b")


def load(out: Path, name: str, text_columns=None) -> tuple[pd.DataFrame | None, dict]:
    """A results CSV and its metadata, or (None, {}) when the step has not run."""
    path = Path(out) / name
    if not path.is_file():
        return None, {}
    return read_table(path, text_columns), read_metadata(path)


# -- sections ------------------------------------------------------------------------------


def header(metas: dict[str, dict]) -> str:
    """Title, generation time, and the machine/versions each results file came from."""
    lines = ["# Humanoid-leg kinematics benchmark: results", "",
             f"Generated {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC} by `python -m bench report` from the "
             "CSVs in this folder (do not edit by hand; rerun `python -m bench run`).", ""]
    if not metas:
        return "\n".join(lines + ["No results yet: run `python -m bench run`.", ""])
    keys = ("utc_date", "profile", "seed", "git_commit", "cpu", "cpu_count", "platform", "python", "torch_threads")
    table = pd.DataFrame({name: {k: meta.get(k, MISSING) for k in keys} for name, meta in metas.items()})
    lines += ["## Machine and versions", "", markdown(table.rename_axis("file")), ""]
    versions: dict[str, str] = {}
    for meta in metas.values():
        versions.update(meta.get("versions", {}))
    if versions:
        lines += [markdown(pd.DataFrame({"version": versions}).rename_axis("distribution")), ""]
    return "\n".join(lines)


def conformance_section(table: pd.DataFrame | None) -> str:
    lines = ["## Conformance", ""]
    if table is None:
        return "\n".join(lines + ["Not run yet (`python -m bench conformance`).", ""])
    lines += ["Largest deviation over the configurations and both sole frames (position: m; rotation: angle "
              "of R_aᵀR_b, rad; jacobian: largest entry of J_a − J_b; total_mass: kg; com: m). "
              "A cell without a number says why.", ""]
    worst = table[table["statistic"] == "max"].copy()
    worst["cell"] = [fmt_sci(v) if np.isfinite(v) else (n or MISSING) for v, n in zip(worst["value"], worst["note"])]
    for robot, part in worst.groupby("robot", sort=False):
        versus = part[(part["library_a"] == "reference") | (part["library_b"] == "reference")].copy()
        versus["library"] = np.where(versus["library_a"] == "reference", versus["library_b"], versus["library_a"])
        lines += [f"### {robot}: each library vs the reference", "",
                  markdown(versus.pivot_table(index="library", columns="quantity", values="cell", aggfunc="first",
                                              sort=False)), ""]
        position = part[part["quantity"] == "position"]
        names = list(dict.fromkeys(list(position["library_a"]) + list(position["library_b"])))
        matrix = pd.DataFrame(MISSING, index=names, columns=names)
        for a, b, cell in zip(position["library_a"], position["library_b"], position["cell"]):
            matrix.loc[a, b] = matrix.loc[b, a] = cell
        lines += [f"### {robot}: pairwise largest position deviation [m]", "", markdown(matrix), ""]
    return "\n".join(lines)


def timing_section(timing: pd.DataFrame | None, out: Path) -> str:
    lines = ["## Timing", ""]
    if timing is None:
        return "\n".join(lines + ["Not run yet (`python -m bench timing`).", ""])
    lines += ["pytest-benchmark, GC disabled, calibrated pedantic rounds (many iterations per round for fast "
              "calls). Cells: median per call (IQR); batched rows are per configuration. "
              "`loop` = the library has no batch API and the adapter loops in Python. Every call goes "
              "through the suite's adapter (joint order by name, 4×4 poses, 6×n Jacobians), so single "
              "calls include that conversion; the bare library calls, side by side, are in "
              "*Fast-path targets* below.", ""]
    for robot, part in timing.groupby("robot", sort=False):
        lines += [f"### {robot}", ""]
        cells = _timing_cells(part)
        single = cells[cells["operation"].isin(["fk", "jacobian"])]
        if not single.empty:
            lines += ["Single call (FK: both soles; Jacobian: left sole):", "",
                      markdown(single.pivot_table(index="operation", columns="library", values="cell",
                                                  aggfunc="first")), ""]
        ik = cells[cells["operation"] == "ik"]
        if not ik.empty:
            lines += ["One IK solve (reachable left-foot target, nominal start, default tolerances; the library's "
                      "own flag in the note):", "",
                      markdown(ik.pivot_table(index=["library", "method"], columns="operation", values="cell",
                                              aggfunc="first").join(_ik_notes(part)).reset_index(), index=False),
                      ""]
        batch = cells[cells["operation"].isin(["fk_batch", "jacobian_batch"])].copy()
        if not batch.empty:
            batch["N"] = batch["setting"].astype(int)
            lines += ["Batched, per configuration:", "",
                      markdown(batch.pivot_table(index=["operation", "N"], columns="library", values="cell",
                                                 aggfunc="first").reset_index(), index=False), ""]
        lines += _figure(out, f"timing_batch_{robot}.png", plots.timing_vs_batch(timing, robot),
                         f"per-configuration time vs batch size, {robot}")
    return "\n".join(lines)


def _figure(out: Path, name: str, png: bytes | None, caption: str) -> list[str]:
    """Write a plot next to the report and return its markdown lines ([] without a plot)."""
    if not png:
        return []
    atomic_write_bytes(out / name, png)
    return [f"![{caption}]({name})", ""]


def _timing_cells(part: pd.DataFrame) -> pd.DataFrame:
    """One cell per case: per-config median (IQR), or the reason it did not run."""
    keys = ["library", "operation", "method", "setting"]
    wide = part.pivot_table(index=keys, columns="metric", values="value", aggfunc="first", dropna=False)
    status = part.groupby(keys)["status"].first()
    note = part.groupby(keys)["note"].first()
    rows = []
    for key in status.index:
        if status[key] != "ok":
            cell = status[key]
        else:
            med = wide.loc[key, "time_per_config_median"]
            iqr = wide.loc[key].get("time_per_config_iqr", math.nan)
            cell = f"{fmt_time(med)} ({fmt_time(iqr)})" + (" loop" if note[key] == "python loop" else "")
        rows.append(dict(zip(keys, key), cell=cell))
    return pd.DataFrame(rows, columns=keys + ["cell"])


def _ik_notes(part: pd.DataFrame) -> pd.Series:
    ik = part[(part["operation"] == "ik") & (part["metric"] == "time_per_config_median")]
    return ik.set_index(["library", "method"])["note"].rename("note")


IK_COLUMNS = {  # metric -> (column title, formatter)
    "batch_size_median": ("targets per call", lambda v: MISSING if not np.isfinite(v) else f"{v:.0f}"),
    "success_rate": ("success %", fmt_pct),
    "flag_agreement": ("flag right %", fmt_pct),
    "flag_false_success": ("false success %", fmt_pct),
    "time_median": ("median", fmt_time),
    "time_p95": ("p95", fmt_time),
    "time_sgm_normalized": ("SGM ×best", lambda v: MISSING if not np.isfinite(v) else f"{v:.2f}"),
    "limit_violation_rate": ("limits violated %", fmt_pct),
    "position_error_p95": ("pos err p95 [m]", fmt_sci),
    "rotation_error_p95": ("rot err p95 [rad]", fmt_sci),
}
FAILURE_COLUMNS = ("failure_exception", "failure_non_finite", "failure_time_limit", "failure_skipped",
                   "failure_bad_output")


def ik_section(summary: pd.DataFrame | None, meta: dict, out: Path) -> str:
    lines = ["## Inverse kinematics", ""]
    if summary is None:
        return "\n".join(lines + ["Not run yet (`python -m bench ik`).", ""])
    settings = meta.get("ik_settings", {})
    sizes = meta.get("workload_sizes", {})
    lines += [
        "Success = finite angles inside the joint limits whose reference-FK pose meets the profile's position "
        "and rotation tolerances within the time limit; the library's own flag is not used (its agreement is "
        "'flag right %'; 'false success %' = the library claimed success and the check disagreed). Times are "
        "per solve (all solves that returned). 'targets per call' > 1: the library's native batch solver got all "
        "targets of one foot in one call, as its users call it, and each target is charged the call's time over "
        "the batch size (per-target time as cuRobo and PyRoki report it; single-call latency is in the timing "
        "tables); SGM ×best = shifted geometric mean of the time "
        f"(shift {settings.get('sgm_shift_s', 1e-5):g} s, failures charged the time limit) over the best in "
        f"the same table. Time limit {settings.get('time_limit', MISSING)} s per solve, max_iter "
        f"{settings.get('max_iter', MISSING)}; targets per workload: {_sizes_text(sizes)}.", ""]
    not_run = summary[summary["status"] != "ok"]
    not_run = not_run[not_run["workload"] == ""]
    if not not_run.empty:
        lines += ["Not run: " + "; ".join(f"{r.library} ({r.robot}): {r.status}"
                                          for r in not_run.drop_duplicates(["library", "robot"]).itertuples()), ""]
    ran = summary[summary["workload"] != ""]
    for (robot, profile), part in ran.groupby(["robot", "setting"], sort=False):
        for workload, group in part.groupby("workload", sort=False):
            lines += [f"### {robot}, {profile} tolerances, {workload} targets", "",
                      markdown(_ik_table(group).reset_index(), index=False), ""]
        lines += _figure(out, f"ik_success_vs_time_{robot}_{profile}.png",
                         plots.ik_success_vs_time(summary, robot, profile),
                         f"IK success vs median time, {robot}, {profile}")
    return "\n".join(lines)


def _sizes_text(sizes: dict) -> str:
    """{robot: {workload: n}} (or an older flat {workload: n}) as one line."""
    if not sizes:
        return MISSING
    if not all(isinstance(v, dict) for v in sizes.values()):
        sizes = {"": sizes}
    return "; ".join(f"{robot + ': ' if robot else ''}" + ", ".join(f"{k} {v}" for k, v in part.items())
                     for robot, part in sizes.items()) + " (near_singular: per family)"


def _ik_table(group: pd.DataFrame) -> pd.DataFrame:
    wide = group.pivot_table(index=["library", "method", "start_policy"], columns="metric", values="value",
                             aggfunc="first", sort=False)
    table = pd.DataFrame(index=wide.index)
    for metric, (title, fmt) in IK_COLUMNS.items():
        table[title] = [fmt(v) for v in wide.get(metric, pd.Series(math.nan, index=wide.index))]
    table["other failures"] = [
        ", ".join(f"{m.removeprefix('failure_')} {row[m]:.1f} %" for m in FAILURE_COLUMNS
                  if m in row and np.isfinite(row[m]) and row[m] > 0) or ""
        for _, row in wide.iterrows()
    ]
    return table


def derived_issues(conformance, timing, summary, position_tol: float = 1e-9) -> list[tuple[str, str]]:
    """Issues read off the data: wrong flags, limit violations, exceptions, deviations."""
    issues = []
    if summary is not None:
        ran = summary[(summary["status"] == "ok") & (summary["workload"] != "")]
        checks = (
            ("flag_false_success", "claims success where the independent check fails in {:.1f} % of solves"),
            ("limit_violation_rate", "returns angles outside the joint limits in {:.1f} % of solves"),
            ("failure_exception", "raises in {:.1f} % of solves"),
            ("failure_non_finite", "returns non-finite angles in {:.1f} % of solves"),
            ("failure_time_limit", "exceeds the time limit in {:.1f} % of solves"),
        )
        for metric, text in checks:
            rows = ran[(ran["metric"] == metric) & (ran["value"] > 0)]
            if metric == "limit_violation_rate":  # every unreachable solve fails: its angles say nothing
                rows = rows[rows["workload"] != "unreachable"]
            for (library, method, robot), group in rows.groupby(["library", "method", "robot"], sort=False):
                worst = group.loc[group["value"].idxmax()]
                where = f"{worst['workload']} targets, {worst['start_policy']} start, {worst['setting']} tolerances"
                extra = ""
                if metric == "limit_violation_rate":
                    most = ran[(ran["metric"] == "limit_violation_max") & (ran["library"] == library)
                               & (ran["method"] == method) & (ran["robot"] == robot)]["value"].max()
                    extra = f", by up to {most:.3g} rad"
                n_groups = ran[(ran["metric"] == metric) & (ran["library"] == library) & (ran["method"] == method)
                               & (ran["robot"] == robot)].shape[0]
                issues.append((f"{library}/{method}", f"{robot}: {text.format(worst['value'])} at worst "
                                                      f"({where}); affects {len(group)} of {n_groups} "
                                                      f"workload/start/profile groups{extra}."))
    if conformance is not None:
        pos = conformance[(conformance["quantity"] == "position") & (conformance["statistic"] == "max")
                          & (conformance["library_a"] == "reference")]
        for row in pos.itertuples():
            if np.isfinite(row.value) and row.value > position_tol:
                issues.append((row.library_b, f"{row.robot}: FK differs from the reference by up to "
                                              f"{row.value:.2g} m."))
    if timing is not None:
        broken = timing[timing["status"].str.startswith("error")]
        for row in broken.drop_duplicates(["library", "operation"]).itertuples():
            issues.append((row.library, f"timing of {row.operation} failed: {row.status}"))
    return issues


def issues_section(issues: list[tuple[str, str]]) -> str:
    lines = ["## Known library issues", "", "From this run's data (limit violations counted on reachable and "
             "near-singular targets only):", ""]
    lines += [f"- **{who}**: {what}" for who, what in issues] or ["- none found"]
    lines += ["", "Found while writing the adapters (`bench/adapters/known_issues.toml`):", ""]
    lines += [f"- **{who}**: {what}" for who, what in known_issues()]
    return "\n".join(lines + [""])


# -- entry points --------------------------------------------------------------------------


def extra_sections(out: Path) -> list[str]:
    """The markdown of EXTRA_SECTIONS (a failing section says so instead of breaking the report)."""
    import importlib

    parts = []
    for target in EXTRA_SECTIONS:
        module, _, function = target.partition(":")
        try:
            render = getattr(importlib.import_module(module), function)
        except (ModuleNotFoundError, AttributeError):
            continue
        try:
            parts.append(render(out))
        except Exception as exc:  # noqa: BLE001 - one section must not lose the report
            parts.append(f"_Section {target} failed: {type(exc).__name__}: {exc}_\n")
    return parts


def build_report(out: Path) -> str:
    """The markdown of REPORT.md (writes the plots into out as a side effect, see PLOTS)."""
    out = Path(out)
    conformance, conf_meta = load(out, "conformance.csv", CONFORMANCE_TEXT)
    timing, timing_meta = load(out, "timing.csv")
    summary, ik_meta = load(out, "ik_summary.csv")
    metas = {name: meta for name, meta in (("conformance.csv", conf_meta), ("timing.csv", timing_meta),
                                           ("ik_summary.csv", ik_meta)) if meta}
    parts = [
        header(metas),
        conformance_section(conformance),
        timing_section(timing, out),
        ik_section(summary, ik_meta, out),
        *extra_sections(out),
        issues_section(derived_issues(conformance, timing, summary)),
    ]
    return "\n".join(parts)


def write_report(out: Path) -> Path:
    return atomic_write_text(Path(out) / "REPORT.md", build_report(out))


def run_step(ctx) -> list[Path]:
    """The CLI's report step: REPORT.md and the plots it links."""
    path = write_report(ctx.out)
    text = path.read_text(encoding="utf-8")
    return [path, *(p for p in sorted(ctx.out.glob("*.png")) if f"]({p.name})" in text)]
