"""The report's sections, each a function of the loaded Results returning markdown.

The per-robot detail (conformance, timing, IK tables and plots) comes after the
summary (bench/report/summary.py); then the known library issues (derived from
the data, and bench/adapters/known_issues.toml), how the IK numbers are made,
what each library was given, the machine and versions. Every time is in µs:
per call for single calls and IK solves, per configuration (call time / N) for
batched calls. No table has more than markdown.MAX_COLUMNS columns.
"""

from __future__ import annotations

import importlib
import math
import re
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from ..adapters import known_issues
from ..results import MACHINE_COLUMN, STATUS_OK, atomic_write_bytes
from ..tables import TABLES
from . import plots
from .data import (MISSING, NEAR_SINGULAR, UNREACHABLE, Results, conformance_baseline, fmt_pct, fmt_sci, fmt_us,
                   is_multi_start, is_near_singular, markdown, position_only, settings_used, short_status)
from .markdown import markdown_said_once
from .summary import summary_markdown


def fmt_time(seconds: float) -> str:
    """Seconds with a readable unit and 3 significant digits (captions and issue lines)."""
    if seconds is None or not np.isfinite(seconds):
        return MISSING
    return plots.seconds_label(seconds) or MISSING


# -- header and the answer -----------------------------------------------------------------


def header(results: Results) -> str:
    """Title, generation time, the run in one line, the robots and libraries of the folder."""
    lines = ["# Humanoid kinematics benchmark: results", "",
             f"Generated {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC} by `python -m bench report` from the "
             "CSVs in this folder (do not edit by hand; rerun `python -m bench run`).", ""]
    if not results.metas:
        return "\n".join(lines + ["No results yet: run `python -m bench run`.", ""])
    meta = next(iter(results.metas.values()))
    lines += [f"Run: profile {meta.get('profile', MISSING)}, {meta.get('utc_date', MISSING)}, "
              f"{meta.get('cpu', MISSING)} ({meta.get('cpu_count', MISSING)} cores), commit "
              f"{str(meta.get('git_commit', MISSING))[:12]} (details: *Machine and versions* at the end).", "",
              f"Robots: {', '.join(results.robots()) or MISSING}. "
              f"Libraries: {', '.join(results.libraries()) or MISSING}.",
              ""]
    return "\n".join(lines)


def answer_section(results: Results) -> str:
    """## Summary: every robot's table, before any detail."""
    lines = ["## Summary", "",
             "Per robot: three sentences generated from the CSVs (the most accurate library, the fastest FK "
             "and Jacobian, the most reliable IK, one-start and multi-start apart), then two compact tables, one "
             "row per library. A cell without a number says why, or points to a numbered note under its table; "
             "a library whose every cell has the same reason is named once under the table. The per-library "
             "detail follows the summaries.", ""]
    for robot in results.robots():
        lines += [summary_markdown(results, robot)]
    return "\n".join(lines)


# -- conformance ---------------------------------------------------------------------------


def conformance_section(results: Results, robot: str) -> str:
    lines = [f"### {robot}: conformance", ""]
    table = results.conformance
    if table is None:
        return "\n".join(lines + ["Not run yet (`python -m bench conformance` writes conformance.csv).", ""])
    part = table[(table["robot"] == robot) & (table["statistic"] == "max")].copy()
    names = results.conformance_libraries(robot)
    if len(names) == 1:
        return "\n".join(lines + [f"Conformance compares libraries with each other: it needs two or more, and "
                                  f"this run had only {names[0]}.", ""])
    if part.empty:
        return "\n".join(lines + [f"Not run for {robot}.", ""])
    part["cell"] = [fmt_sci(v) if np.isfinite(v) else (n or MISSING) for v, n in zip(part["value"], part["note"])]
    n_configs = int(part["n_configs"].max()) if "n_configs" in part else MISSING
    baseline = conformance_baseline(results, robot)
    lines += [f"Largest deviation over {n_configs} random configurations (position and rotation: every link, m "
              "and angle of R_aᵀR_b in rad; jacobian: largest entry of J_a − J_b at the soles; total_mass: kg; "
              "com: m). "
              "A cell without a number says why.", "",
              f"Each library vs `{baseline}`:", ""]
    versus = part[(part["library_a"] == baseline) | (part["library_b"] == baseline)].copy()
    versus["library"] = np.where(versus["library_a"] == baseline, versus["library_b"], versus["library_a"])
    lines += [markdown_said_once(versus.pivot_table(index="library", columns="quantity", values="cell",
                                                    aggfunc="first", sort=False)), ""]
    lines += [worst_partner_text(part, names), ""]
    return "\n".join(lines)


def worst_partner_text(part: pd.DataFrame, names: list[str]) -> str:
    """Every pair's largest position deviation, as one row per library: the library it differs from most
    (a 15 × 15 matrix does not fit a screen)."""
    position = part[(part["quantity"] == "position") & np.isfinite(part["value"])]
    if position.empty:
        return "No pair has a position deviation."
    rows = {}
    for name in names:
        mine = position[(position["library_a"] == name) | (position["library_b"] == name)]
        if mine.empty:
            continue
        worst = mine.loc[mine["value"].idxmax()]
        other = worst["library_b"] if worst["library_a"] == name else worst["library_a"]
        rows[name] = {"differs most from": other, "by [m]": fmt_sci(worst["value"]), "pairs": len(mine)}
    frame = pd.DataFrame.from_dict(rows, orient="index").rename_axis("library")
    return "\n".join(["Every pair compared: per library, the one it differs from most in position [m]:", "",
                      markdown(frame)])


# -- timing --------------------------------------------------------------------------------


def _robot_rows(table: pd.DataFrame | None, robot: str, step: str, csv: str) -> tuple[pd.DataFrame | None, str]:
    """The robot's rows of a summary table, or None and the line saying why there are none."""
    part = None if table is None else table[table["robot"] == robot]
    if part is None or part.empty:
        why = f"`python -m bench {step}` writes {csv}" if table is None else f"the {step} step ran without {robot}"
        return None, f"Not run ({why}).\n"
    return part, ""


def timing_section(results: Results, robot: str, colors: dict) -> str:
    timing = results.timing
    part, why = _robot_rows(timing, robot, "timing", "timing.csv")
    lines = [f"### {robot}: timing", ""]
    if part is None:
        return "\n".join(lines + [why])
    lines += ["pytest-benchmark, GC disabled, calibrated rounds (many iterations per round for fast calls). "
              "**Units: µs per call** for single calls and IK solves; **µs per configuration** (call time / N) "
              "for batched calls. Cells: median (IQR). `loop` = the library has no batch API and the adapter "
              "loops in Python. Every call goes through the suite's adapter (joint order by name, 4×4 poses, "
              "6×n Jacobians), so single calls include that conversion.", ""]
    cells = _timing_cells(part)
    rows = _machine_index(part)
    if len(rows) > 1:
        lines += [f"Timings from {part['machine'].nunique()} machines (a merged run): each row names the machine "
                  "its timings came from.", ""]
    single = cells[cells["operation"].isin(["fk", "fk_tree", "jacobian"])]
    if not single.empty:
        lines += ["Single call [µs per call] (fk: both soles; fk_tree: every link; jacobian: left sole):", "",
                  markdown_said_once(single.pivot_table(index=rows, columns="operation", values="cell",
                                                        aggfunc="first", sort=False)), ""]
    ik = cells[cells["operation"] == "ik"]
    if not ik.empty:
        lines += ["One IK solve [µs per call] (reachable left-foot target, nominal start, default tolerances; "
                  "the library's own flag in the note):", "",
                  markdown(ik.pivot_table(index=[*rows, "method"], columns="operation", values="cell",
                                          aggfunc="first", sort=False).join(_ik_notes(part)).reset_index(),
                           index=False), ""]
    for operation in ("fk_batch", "fk_tree_batch", "jacobian_batch"):
        batch = cells[cells["operation"] == operation].copy()
        if batch.empty:
            continue
        batch["case"] = [f"N={n}" for n in batch["setting"]]
        lines += [f"Batched {operation.removesuffix('_batch')} [µs per configuration]:", "",
                  markdown_said_once(batch.pivot_table(index=rows, columns="case", values="cell",
                                                       aggfunc="first", sort=False)), ""]
    lines += _figure(results.out, plot_name("timing_batch", robot), plots.timing_vs_batch(timing, robot, colors),
                     f"{robot}: time per configuration vs batch size",
                     "Time per configuration against batch size N (both axes logarithmic; lower is better; "
                     "dashed: the adapter loops in Python).")
    return "\n".join(lines)


def plot_name(*parts: str) -> str:
    """A PNG file name from a plot's parts (robot names are free text: anything but letters, digits,
    '-' and '.' becomes '_', so the markdown link and the file system both take it)."""
    return re.sub(r"[^A-Za-z0-9.-]+", "_", "_".join(parts)) + ".png"


def _figure(out: Path, name: str, png: bytes | None, alt: str, caption: str) -> list[str]:
    """Write a plot next to the report and return its markdown lines ([] without a plot)."""
    if not png:
        return []
    atomic_write_bytes(Path(out) / name, png)
    return [f"![{alt}]({name})", "", f"*{caption}*", ""]


def _machine_index(part: pd.DataFrame) -> list[str]:
    """The timing tables' row keys: the library, and the machine where the rows come from several."""
    several = MACHINE_COLUMN in part and part[MACHINE_COLUMN].nunique() > 1
    return ["library", MACHINE_COLUMN] if several else ["library"]


def _timing_cells(part: pd.DataFrame) -> pd.DataFrame:
    """One cell per case: median (IQR) in µs (per configuration for batches), or why it did not run."""
    keys = ["library", *_machine_index(part)[1:], "operation", "method", "setting"]
    wide = part.pivot_table(index=keys, columns="metric", values="value", aggfunc="first", dropna=False, sort=False)
    status = part.groupby(keys, sort=False)["status"].first()
    note = part.groupby(keys, sort=False)["note"].first()
    rows = []
    for key in status.index:
        if status[key] != STATUS_OK:
            text = short_status(status[key])
        else:
            prefix = "time_per_config" if dict(zip(keys, key))["operation"].endswith("_batch") else "time"
            row = wide.loc[key]
            text = (f"{fmt_us(row.get(prefix + '_median', math.nan))} ({fmt_us(row.get(prefix + '_iqr', math.nan))})"
                    + (" loop" if note[key] == "python loop" else ""))
        rows.append(dict(zip(keys, key), cell=text))
    return pd.DataFrame(rows, columns=keys + ["cell"])


def _ik_notes(part: pd.DataFrame) -> pd.Series:
    ik = part[(part["operation"] == "ik") & (part["metric"] == "time_per_config_median")]
    return ik.drop_duplicates(["library", "method"]).set_index(["library", "method"])["note"].rename("note")


# -- IK ------------------------------------------------------------------------------------


# Two tables per workload, each at most 8 columns: what came out, and how good the answers were.
OUTCOME_COLUMNS = {  # metric -> (column title, formatter)
    "success_rate": ("success %", fmt_pct),
    "time_median": ("median [µs]", fmt_us),
    "time_p95": ("p95 [µs]", fmt_us),
    "limit_violation_rate": ("limits violated %", fmt_pct),
}
ANSWER_COLUMNS = {
    "flag_agreement": ("flag right %", fmt_pct),
    "flag_false_success": ("false success %", fmt_pct),
    "position_error_p95": ("pos err p95 [m]", fmt_sci),
    "rotation_error_p95": ("rot err p95 [rad]", fmt_sci),
    "time_sgm_normalized": ("SGM ×best", lambda v: MISSING if not np.isfinite(v) else f"{v:.2f}"),
}
FAILURE_PREFIX = "failure_"
NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", re.IGNORECASE)


def message_pattern(message: str) -> str:
    """A library message with its numbers replaced by '#' (messages that differ only in numbers group)."""
    return NUMBER.sub("#", str(message)).strip()


def failure_messages(runs: pd.DataFrame | None) -> pd.DataFrame:
    """Failed solves counted per (robot, profile, workload, start, library, method, message pattern),
    with one message of the pattern as it was written; most frequent first."""
    columns = ["robot", "profile", "workload", "start_policy", "library", "method", "pattern", "example", "count"]
    if runs is None or runs.empty:
        return pd.DataFrame(columns=columns)
    failed = runs[~runs["success"].astype(bool)].copy()
    failed["pattern"] = failed["message"].fillna("").map(message_pattern)
    keys = columns[:7]
    counted = failed.groupby(keys, sort=False).agg(example=("message", "first"), count=("message", "size"))
    return counted.reset_index().sort_values("count", ascending=False, kind="stable")


def _top_messages(messages: pd.DataFrame, limit: int = 2) -> str:
    """The most frequent library messages of some failed solves, with their counts."""
    if messages.empty:
        return ""
    grouped = messages.groupby("pattern", sort=False).agg(example=("example", "first"), count=("count", "sum"))
    grouped = grouped.sort_values("count", ascending=False, kind="stable")
    shown = [f"'{short_status(r.example or '(no message)', 60)}' ×{r.count}" for r in grouped.head(limit).itertuples()]
    rest = int(grouped["count"].iloc[limit:].sum())
    return "; ".join(shown) + (f"; {rest} with {len(grouped) - limit} other messages" if rest else "")


def ik_section(results: Results, robot: str, colors: dict) -> str:
    summary = results.summary
    mine, why = _robot_rows(summary, robot, "ik", "ik_summary.csv")
    lines = [f"### {robot}: inverse kinematics", ""]
    if mine is None:
        return "\n".join(lines + [why])
    lines += ["Definitions and settings: *How the IK numbers are made* and *What each library was given* below. "
              "Times: µs per solve. 'failures': the suite's verdict per kind (% of solves); the libraries' own "
              "messages on failed solves are under *Known library issues*. A method marked '(batch n)' got n "
              "targets per call from its native batch solver; '(multi-start)' restarts inside one solve.", ""]
    not_run = mine[(mine["status"] != STATUS_OK) & (mine["workload"] == "")]
    if not not_run.empty:
        lines += ["Not run: " + "; ".join(f"{r.library}: {short_status(r.status, 200)}"
                                          for r in not_run.drop_duplicates("library").itertuples()), ""]
    absent = mine[(mine["status"] != STATUS_OK) & (mine["workload"] != "") & (mine["setting"] == "")]
    for status, group in absent.groupby("status", sort=False):
        lines += [f"Not applicable on {robot}: {', '.join(dict.fromkeys(group['workload']))} targets "
                  f"({short_status(status, 200)}).", ""]
    ran = mine[(mine["workload"] != "") & (mine["setting"] != "")]
    rotation = "position only" if position_only(results, robot) else None
    for profile, part in ran.groupby("setting", sort=False):
        for workload, group in part.groupby("workload", sort=False):
            outcome, answers = _ik_tables(group, rotation)
            lines += [f"#### {robot}, {profile} tolerances, {workload} targets", "",
                      markdown(outcome, index=False), "", "Answers:", "", markdown(answers, index=False), ""]
        lines += _figure(results.out, plot_name("ik_success_vs_time", robot, profile),
                         plots.ik_success_vs_time(summary, robot, profile, colors),
                         f"{robot}: IK success vs time, {profile} tolerances",
                         "IK success against median time per solve, one panel per workload family, each library's "
                         "best method there (filled: nominal start; hollow: random start). **Up-left is better**: "
                         "more targets solved in less time.")
        lines += _figure(results.out, plot_name("ik_methods", robot, profile),
                         plots.ik_methods(summary, robot, profile, colors),
                         f"{robot}: every IK method, {profile} tolerances",
                         "Every method, one panel per library (colour: method; marker: workload family; filled: "
                         "nominal start; hollow: random start); shared axes. Up-left is better.")
    return "\n".join(lines)


def _method_label(library: str, method: str, batch: float, note: str) -> str:
    label = method + (f" (batch {batch:.0f})" if np.isfinite(batch) and batch > 1 else "")
    return label + (" (multi-start)" if is_multi_start(library, method, note) else "")


def _ik_tables(group: pd.DataFrame, rotation: str | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One workload's two IK tables (library, method, start + OUTCOME_COLUMNS and the failure kinds;
    library, method, start + ANSWER_COLUMNS)."""
    keys = ["library", "method", "start_policy"]
    wide = group.pivot_table(index=keys, columns="metric", values="value", aggfunc="first", sort=False)
    notes = group.groupby(keys, sort=False)["note"].agg(lambda n: " ".join(map(str, n)))
    batch = wide.get("batch_size_median", pd.Series(np.nan, index=wide.index))
    index = pd.DataFrame({"library": [k[0] for k in wide.index],
                          "method": [_method_label(k[0], k[1], batch[k], notes.get(k, "")) for k in wide.index],
                          "start": [k[2] for k in wide.index]})
    tables = []
    for columns in (OUTCOME_COLUMNS, ANSWER_COLUMNS):
        table = index.copy()
        for metric, (title, fmt) in columns.items():
            table[title] = [fmt(v) for v in wide.get(metric, pd.Series(math.nan, index=wide.index))]
        tables.append(table)
    if rotation:
        tables[1][ANSWER_COLUMNS["rotation_error_p95"][0]] = rotation
    kinds = [m for m in wide.columns if m.startswith(FAILURE_PREFIX)]
    tables[0]["failures"] = [", ".join(f"{m.removeprefix(FAILURE_PREFIX)} {row[m]:.1f} %" for m in kinds
                                       if np.isfinite(row[m]) and row[m] > 0) for _, row in wide.iterrows()]
    return tables[0], tables[1]


def ik_method_section(results: Results) -> str:
    """How the IK numbers are made: the protocol in one paragraph, with this run's settings."""
    meta = results.meta("ik_summary.csv")
    settings, sizes = meta.get("ik_settings", {}), meta.get("workload_sizes", {})
    return "\n".join([
        "## How the IK numbers are made", "",
        "Success = finite angles inside the joint limits whose reference-FK pose meets the profile's position "
        "and rotation tolerances (position only where a leg has fewer than 6 joints) within the time limit; the "
        "library's own flag is not used (its agreement is 'flag right %'; 'false success %' = the library claimed "
        "success and the check disagreed). Times are per solve (all solves that returned). 'targets per call' "
        "> 1: the library's native batch solver got all targets of one foot in one call, as its users call it, "
        "and each target is charged the call's time over the batch size (single-call latency is in the timing "
        "tables). SGM ×best = shifted geometric mean of the time "
        f"(shift {settings.get('sgm_shift_s', 1e-5):g} s, failures charged the time limit) over the best in "
        f"the same table. Time limit {settings.get('time_limit', MISSING)} s per solve, max_iter "
        f"{settings.get('max_iter', MISSING)}; targets per workload: {_sizes_text(sizes)}. Unreachable targets "
        "are there to see how a library fails: nothing may succeed on them.", ""])


def _sizes_text(sizes: dict) -> str:
    """{robot: {workload: n}} (or a flat {workload: n}) as one line."""
    if not sizes:
        return MISSING
    if not all(isinstance(v, dict) for v in sizes.values()):
        sizes = {"": sizes}
    return "; ".join(f"{robot + ': ' if robot else ''}" + ", ".join(f"{k} {v}" for k, v in part.items())
                     for robot, part in sizes.items()) + f" ({NEAR_SINGULAR}: per family)"


# -- known issues --------------------------------------------------------------------------


ISSUE_CHECKS = (  # ik_summary metric -> what it says about the library
    ("flag_false_success", "claims success where the independent check fails in {:.1f} % of solves"),
    ("limit_violation_rate", "returns angles outside the joint limits in {:.1f} % of solves"),
    ("failure_exception", "raises in {:.1f} % of solves"),
    ("failure_non_finite", "returns non-finite angles in {:.1f} % of solves"),
    ("failure_time_limit", "exceeds the time limit in {:.1f} % of solves"),
)


def derived_issues(results: Results, messages: pd.DataFrame, position_tol: float = 1e-9) -> list[tuple[str, str]]:
    """Issues read off the data: wrong flags, limit violations, exceptions, FK deviations, failed timings,
    and per library/method the failure kinds and the library's own messages on reachable and near-singular
    targets (a weak solver reads differently from a misconfigured one)."""
    issues = []
    summary, conformance, timing = results.summary, results.conformance, results.timing
    if summary is not None:
        ran = summary[(summary["status"] == STATUS_OK) & (summary["workload"] != "")]
        for metric, text in ISSUE_CHECKS:
            rows = ran[(ran["metric"] == metric) & (ran["value"] > 0)]
            if metric == "limit_violation_rate":  # every unreachable solve fails: its angles say nothing
                rows = rows[rows["workload"] != UNREACHABLE]
            for (library, method, robot), group in rows.groupby(["library", "method", "robot"], sort=False):
                worst = group.loc[group["value"].idxmax()]
                mine = ran[(ran["library"] == library) & (ran["method"] == method) & (ran["robot"] == robot)]
                where = f"{worst['workload']} targets, {worst['start_policy']} start, {worst['setting']} tolerances"
                extra = ""
                if metric == "limit_violation_rate":
                    most = mine[mine["metric"] == "limit_violation_max"]["value"].max()
                    extra = f", by up to {most:.3g} rad"
                n_groups = int((mine["metric"] == metric).sum())
                issues.append((f"{library}/{method}", f"{robot}: {text.format(worst['value'])} at worst ({where}); "
                                                      f"affects {len(group)} of {n_groups} workload/start/profile "
                                                      f"groups{extra}."))
        issues += _failure_issues(results, messages)
    if conformance is not None:
        for robot in dict.fromkeys(conformance["robot"]):
            baseline = conformance_baseline(results, robot)
            pos = conformance[(conformance["robot"] == robot) & (conformance["quantity"] == "position")
                              & (conformance["statistic"] == "max")
                              & ((conformance["library_a"] == baseline) | (conformance["library_b"] == baseline))]
            for row in pos.itertuples():
                other = row.library_b if row.library_a == baseline else row.library_a
                if np.isfinite(row.value) and row.value > position_tol:
                    issues.append((other, f"{robot}: FK differs from {baseline} by up to {row.value:.2g} m."))
                elif str(row.note).startswith("failed"):
                    issues.append((other, f"{robot}: conformance {short_status(row.note, 200)}"))
    if timing is not None:
        broken = timing[timing["status"].str.startswith("error")]
        for row in broken.drop_duplicates(["library", "robot", "operation"]).itertuples():
            issues.append((row.library, f"{row.robot}: timing of {row.operation} failed: "
                                        f"{short_status(row.status, 200)}"))
    order = {name: i for i, name in enumerate(results.libraries())}  # one library's issues together
    return sorted(issues, key=lambda issue: order.get(issue[0].split("/")[0], len(order)))


def _failure_issues(results: Results, messages: pd.DataFrame) -> list[tuple[str, str]]:
    """Per robot/library/method: the failed solves on reachable + near-singular targets (every start and
    profile) counted by the suite's failure kind (ik_summary's failure_<kind> × n_solves), with the
    library's most frequent messages (from the per-solve table, when the folder has it)."""
    summary = results.summary
    judged = summary[(summary["status"] == STATUS_OK) & ((summary["workload"] == "reachable")
                                                          | is_near_singular(summary["workload"]))]
    keys = ["robot", "library", "method", "workload", "start_policy", "setting"]
    wide = judged.pivot_table(index=keys, columns="metric", values="value", aggfunc="first", sort=False)
    if wide.empty or "n_solves" not in wide:
        return []
    kinds = [m for m in wide.columns if m.startswith(FAILURE_PREFIX)]
    counts = wide[kinds].mul(wide["n_solves"], axis=0).div(100).round().fillna(0)
    issues = []
    for (robot, library, method), group in counts.groupby(level=[0, 1, 2], sort=False):
        total = int(wide.loc[group.index, "n_solves"].sum())
        by_kind = {k.removeprefix(FAILURE_PREFIX): int(n) for k, n in group.sum().items() if n > 0}
        failed = sum(by_kind.values())
        if not failed:
            continue
        said = messages[(messages["robot"] == robot) & (messages["library"] == library)
                        & (messages["method"] == method) & (messages["workload"] != UNREACHABLE)]
        text = (f"{robot}: {failed} of {total} reachable/near-singular solves fail ({100 * failed / total:.1f} %): "
                + ", ".join(f"{k} {n}" for k, n in sorted(by_kind.items(), key=lambda kv: -kv[1])))
        top = _top_messages(said)
        issues.append((f"{library}/{method}", text + (f"; the library says {top}." if top else ".")))
    return issues


def issues_section(results: Results, messages: pd.DataFrame) -> str:
    lines = ["## Known library issues", "", "From this run's data (limit violations and failure kinds counted on "
             "reachable and near-singular targets only; `accuracy` = returned angles whose pose misses the "
             "tolerance, `joint_limits` = angles outside the limits):", ""]
    lines += [f"- **{who}**: {what}" for who, what in derived_issues(results, messages)] or ["- none found"]
    lines += ["", "Found while writing the adapters (`bench/adapters/known_issues.toml`):", ""]
    lines += [f"- **{who}**: {' '.join(what.split())}" for who, what in known_issues()]
    return "\n".join(lines + [""])


def machine_section(results: Results) -> str:
    """The machine and versions the results files came from: one row per distinct run (files that share
    date, profile, seed, commit, machine and Python are one row)."""
    if not results.metas:
        return ""
    keys = ("utc_date", "profile", "seed", "git_commit", "cpu", "python")
    runs: dict[tuple, list[str]] = {}
    for name, meta in results.metas.items():
        cpu = f"{meta.get('cpu', MISSING)} ({meta.get('cpu_count', MISSING)} cores)"
        facts = tuple(cpu if k == "cpu" else str(meta.get(k, MISSING))[:12 if k == "git_commit" else None]
                      for k in keys)
        runs.setdefault(facts, []).append(name)
    table = pd.DataFrame([dict(zip(keys, facts), files=", ".join(names)) for facts, names in runs.items()])
    table = table[["files", *keys]]
    platforms = sorted({str(m.get("platform", MISSING)) for m in results.metas.values()})
    lines = ["## Machine and versions", "", markdown(table, index=False), "",
             f"Platform: {'; '.join(platforms)}.", ""]
    versions: dict[str, str] = {}
    for meta in results.metas.values():
        versions.update(meta.get("versions", {}))
    if versions:
        lines += [markdown(pd.DataFrame({"version": versions}).rename_axis("distribution")), ""]
    return "\n".join(lines)


def settings_section(results: Results) -> str:
    """What each library was given: its IK methods' settings_used (ik_runs.csv), once per library; methods
    given the same settings text are named together."""
    lines = ["## What each library was given", ""]
    given = settings_used(results)
    if not given:
        why = ("the folder has no per-solve table (ik_runs.csv or ik_runs.csv.gz)" if results.summary is not None
               else "the IK step has not run")
        return "\n".join(lines + [f"Not known: {why}.", ""])
    lines += ["Each IK method's settings as its adapter reported them (`settings_used`), for the first robot it "
              "ran on; multi-start methods are marked.", ""]
    for library, methods in given.items():
        by_text: dict[str, list[str]] = {}
        for method, text in methods.items():
            by_text.setdefault(text or "(no settings reported)", []).append(
                method + (" (multi-start)" if is_multi_start(library, method) else ""))
        parts = [f"{', '.join(names)}: {text}" for text, names in by_text.items()]
        lines.append(f"- **{library}**: " + ("; ".join(parts) if len(parts) == 1 else ""))
        if len(parts) > 1:
            lines += [f"  - {part}" for part in parts]
    return "\n".join(lines + [""])


def step_section(title: str, target: str, tables: tuple[str, ...], out: Path, robots: list[str]) -> str:
    """A step's own section: target(out, robots) when its module imports and its tables are in out;
    otherwise (its table is not in out, or its module is not in this checkout) a section saying "not
    run" and why. A module that exists but fails to import, a missing function or an error inside it
    propagates (a bug: the report names the failed section)."""
    heading = f"## {title}"
    module, _, function = target.partition(":")
    missing = [name for name in tables if TABLES.get(name) is None or TABLES[name].path(out) is None]
    if missing:
        return f"{heading}\n\nNot run: {', '.join(missing)} not in this folder (`python -m bench run` writes it).\n"
    try:
        loaded = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is None or not (module == exc.name or module.startswith(exc.name + ".")):
            raise  # the step's module exists and imports something missing: a bug, not an absent step
        return f"{heading}\n\nNot run: `{module}` is not in this checkout, so its section cannot be built.\n"
    return getattr(loaded, function)(out, robots)
