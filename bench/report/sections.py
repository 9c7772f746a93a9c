"""The report's sections, each a function of the loaded Results returning markdown.

The per-robot detail (conformance, timing, IK tables and plots) comes after the
summary (bench/report/summary.py); the closing sections say how the IK
numbers are made, what each library was given, the machine and versions;
step_section plugs in a new step's own section (the known library issues are
issues.py's). Every time is in µs:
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

from ..results import MACHINE_COLUMN, STATUS_OK, atomic_write_bytes
from ..tables import TABLES
from . import plots
from .data import (MISSING, NEAR_SINGULAR, Results, conformance_baseline, fmt_pct, fmt_sci, fmt_us, is_multi_start,
                   markdown, position_only, settings_used, short_status)
from .issues import FAILURE_PREFIX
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
