"""The report's answer: per robot, one row per library with its correctness, speed and IK numbers.

A cell is a (text, value) pair: value is the number the best-marking compares
(None for a cell that says why it has no number). In every column the best
value is set in bold: the lowest deviation, time and limit-violation rate, the
highest success rate. The IK columns are each library's best method on the
reachable targets (highest success, then lowest median time) from the first
start policy, at the `default` tolerances when the robot ran them; its
near-singular numbers are those of its hardest near-singular family (lowest
success, then slowest), its limit violations those of its worst reachable or
near-singular workload: every number is a cell of ik_summary.csv's tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .report_data import (MISSING, NEAR_SINGULAR, UNREACHABLE, Results, conformance_baseline, fmt_pct, fmt_sci,
                          fmt_us, ik_profile, is_near_singular, markdown, position_only, robot_line, short_status)
from .results import STATUS_OK
from .workloads import START_POLICIES


@dataclass(frozen=True)
class Column:
    title: str
    better: str  # "lower" | "higher" | "" (not compared)
    group: str  # the step whose data fills it (a group the step did not run for the robot is left out)


COLUMNS = (
    Column("FK dev. [m] ↓", "lower", "conformance"),
    Column("FK rot. dev. [rad] ↓", "lower", "conformance"),
    Column("Jac. dev. ↓", "lower", "conformance"),
    Column("FK [µs/call] ↓", "lower", "timing"),
    Column("Jac. [µs/call] ↓", "lower", "timing"),
    Column("FK batched [µs/config] ↓", "lower", "timing"),
    Column("Jac. batched [µs/config] ↓", "lower", "timing"),
    Column("IK method", "", "IK"),
    Column("reach. success [%] ↑", "higher", "IK"),
    Column("reach. median [µs] ↓", "lower", "IK"),
    Column("near-sing. success [%] ↑", "higher", "IK"),  # hardest family
    Column("near-sing. median [µs] ↓", "lower", "IK"),
    Column("limits violated [%] ↓", "lower", "IK"),
)
LEGEND = {  # column group -> its part of the legend line ("" always)
    "": "↓ lower is better, ↑ higher is better, **bold** = best of the column.",
    "conformance": "*dev.*: largest deviation from `{baseline}` over the conformance configurations (FK: every "
                   "link's position in m and rotation = angle of R_aᵀR_b in rad; Jacobian: largest entry of "
                   "J_a − J_b at the soles).",
    "timing": "*µs/call*: median of one call (FK of both soles, Jacobian of the left sole). *µs/config*: median "
              "batched call time / N at N = {n}.",
    "IK": "IK: *method* = the library's best on reachable targets ({start} start, {profile} tolerances); "
          "*success* = % of targets the independent check passes; *median* = µs per solve; *near-sing.* = the "
          "method's hardest near-singular family (named); *limits violated* = % of answers outside the joint "
          "limits on its worst reachable or near-singular workload.",
}
NOT_RUN = "not run"
BASELINE = "baseline"


def cell(text: str, value: float | None = None) -> tuple[str, float | None]:
    return text, (float(value) if value is not None and np.isfinite(value) else None)


# -- conformance ---------------------------------------------------------------------------


def conformance_cells(results: Results, robot: str, library: str) -> list:
    table = results.conformance
    if table is None:
        return [cell("not run (no conformance.csv)")] * 3
    part = table[(table["robot"] == robot) & (table["statistic"] == "max")]
    if len(results.conformance_libraries(robot)) == 1:
        return [cell("needs ≥ 2 libraries")] * 3
    if part.empty:
        return [cell(NOT_RUN)] * 3
    baseline = conformance_baseline(results, robot)
    if library == baseline:
        return [cell(BASELINE)] * 3
    pair = part[((part["library_a"] == baseline) & (part["library_b"] == library))
                | ((part["library_b"] == baseline) & (part["library_a"] == library))]
    cells = []
    for quantity in ("position", "rotation", "jacobian"):
        row = pair[pair["quantity"] == quantity]
        if row.empty:
            cells.append(cell(NOT_RUN))
        elif np.isfinite(row["value"].iloc[0]):
            cells.append(cell(fmt_sci(row["value"].iloc[0]), row["value"].iloc[0]))
        else:
            cells.append(cell(short_status(row["note"].iloc[0] or "no value")))
    return cells


# -- timing --------------------------------------------------------------------------------


def largest_batch(timing: pd.DataFrame | None, robot: str) -> int | None:
    if timing is None:
        return None
    sizes = timing[(timing["robot"] == robot) & (timing["operation"] == "fk_batch")]["setting"]
    return max((int(s) for s in sizes), default=None)


def _timing_cell(timing: pd.DataFrame, robot: str, library: str, operation: str, setting: str, metric: str):
    case = timing[(timing["robot"] == robot) & (timing["library"] == library) & (timing["operation"] == operation)]
    rows = case[case["setting"] == setting]
    if rows.empty:  # a case that could not run may keep one status row at another batch size
        failed = case[case["status"] != STATUS_OK]
        return cell(short_status(failed["status"].iloc[0]) if len(failed) else NOT_RUN)
    if (rows["status"] != STATUS_OK).all():
        return cell(short_status(rows["status"].iloc[0]))
    row = rows[rows["metric"] == metric]
    if row.empty or not np.isfinite(row["value"].iloc[0]):
        return cell("no data")
    loop = " (loop)" if row["note"].iloc[0] == "python loop" else ""
    return cell(fmt_us(row["value"].iloc[0]) + loop, row["value"].iloc[0])


def timing_cells(results: Results, robot: str, library: str) -> list:
    timing = results.timing
    if timing is None:
        return [cell("not run (no timing.csv)")] * 4
    n = largest_batch(timing, robot)
    cells = [_timing_cell(timing, robot, library, op, "1", "time_median") for op in ("fk", "jacobian")]
    for op in ("fk_batch", "jacobian_batch"):
        cells.append(_timing_cell(timing, robot, library, op, str(n), "time_per_config_median") if n
                     else cell(NOT_RUN))
    return cells


# -- IK ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IKChoice:
    """Which rows of ik_summary.csv the summary reports for one robot."""

    profile: str | None
    start: str | None


def ik_choice(results: Results, robot: str) -> IKChoice:
    """The tolerance profile ('default' when run) and the start policy (the first of START_POLICIES that
    ran) the summary reports for robot."""
    summary = results.summary
    if summary is None:
        return IKChoice(None, None)
    profile = ik_profile(summary, robot)
    ran = summary[(summary["robot"] == robot) & (summary["setting"] == profile) & (summary["workload"] != "")]
    starts = list(dict.fromkeys(ran["start_policy"]))
    return IKChoice(profile, next((s for s in START_POLICIES if s in starts), starts[0] if starts else None))


def _metric(frame: pd.DataFrame, metric: str) -> float:
    row = frame[(frame["metric"] == metric) & (frame["status"] == STATUS_OK)]
    return float(row["value"].iloc[0]) if len(row) else float("nan")


def _rank(success: float, median: float) -> tuple[float, float]:
    """Sort key: higher success first, then lower median time (NaN last)."""
    return -np.nan_to_num(success, nan=-1.0), np.nan_to_num(median, nan=np.inf)


def ik_cells(results: Results, robot: str, library: str, choice: IKChoice) -> list:
    summary = results.summary
    if summary is None:
        return [cell("not run (no ik_summary.csv)")] * 6
    mine = summary[(summary["robot"] == robot) & (summary["library"] == library)]
    if mine.empty:
        return [cell(NOT_RUN)] * 6
    failed = mine[(mine["workload"] == "") & (mine["status"] != STATUS_OK)]
    chosen = mine[(mine["setting"] == choice.profile) & (mine["start_policy"] == choice.start)]
    reach = chosen[chosen["workload"] == "reachable"]
    if reach.empty:
        why = short_status(failed["status"].iloc[0]) if len(failed) else NOT_RUN
        return [cell(why)] * 6
    scores = {method: (_metric(group, "success_rate"), _metric(group, "time_median"))
              for method, group in reach.groupby("method", sort=False)}
    method = min(scores, key=lambda m: _rank(*scores[m]))
    success, median = scores[method]
    cells = [cell(method), cell(fmt_pct(success), success), cell(fmt_us(median), median)]
    own = chosen[chosen["method"] == method]
    near = {workload: (_metric(group, "success_rate"), _metric(group, "time_median"))
            for workload, group in own[is_near_singular(own["workload"])].groupby("workload", sort=False)}
    if near:  # the hardest family: lowest success, then slowest
        family = max(near, key=lambda w: _rank(*near[w]))
        near_success, near_median = near[family]
        label = family.removeprefix(NEAR_SINGULAR).strip("_") or family
        cells += [cell(f"{fmt_pct(near_success)} ({label})", near_success), cell(fmt_us(near_median), near_median)]
    else:
        cells += [cell(NOT_RUN)] * 2
    judged = own[own["workload"] != UNREACHABLE]
    violations = [v for _, g in judged.groupby("workload") if np.isfinite(v := _metric(g, "limit_violation_rate"))]
    return cells + [cell(fmt_pct(max(violations)), max(violations)) if violations else cell("no data")]


# -- the table -----------------------------------------------------------------------------


def mark_best(rows: list[list[tuple[str, float | None]]]) -> list[list[str]]:
    """Cell texts with the best value of each compared column in bold (every tie)."""
    texts = [[text for text, _ in row] for row in rows]
    for j, column in enumerate(COLUMNS):
        values = [row[j][1] for row in rows if row[j][1] is not None]
        if not column.better or len(values) < 2:
            continue
        best = min(values) if column.better == "lower" else max(values)
        for i, row in enumerate(rows):
            if row[j][1] is not None and row[j][1] == best:
                texts[i][j] = f"**{texts[i][j]}**"
    return texts


def summary_table(results: Results, robot: str) -> pd.DataFrame:
    """The robot's summary: one row per library of the CSVs, every column of COLUMNS, best in bold."""
    choice = ik_choice(results, robot)
    libraries = results.libraries(robot)
    rows = [conformance_cells(results, robot, lib) + timing_cells(results, robot, lib)
            + ik_cells(results, robot, lib, choice) for lib in libraries]
    return pd.DataFrame(mark_best(rows), index=pd.Index(libraries, name="library"),
                        columns=[c.title for c in COLUMNS])


def not_run_groups(table: pd.DataFrame) -> list[str]:
    """The column groups whose every cell of the table starts with 'not run' (the step skipped the robot)."""
    groups = dict.fromkeys(c.group for c in COLUMNS)
    return [g for g in groups
            if all(str(v).startswith(NOT_RUN) for c in COLUMNS if c.group == g and c.title in table
                   for v in table[c.title])]


def legend(results: Results, robot: str, skipped=()) -> str:
    """One line: every column shown (groups not in skipped), its unit, and which way is better."""
    choice = ik_choice(results, robot)
    values = dict(baseline=conformance_baseline(results, robot) or "the reference",
                  n=largest_batch(results.timing, robot) or MISSING, start=choice.start or MISSING,
                  profile=choice.profile or MISSING)
    return " ".join(text.format(**values) for group, text in LEGEND.items() if group not in skipped)


def ik_note(results: Results, robot: str) -> str:
    if position_only(results, robot):
        return "Position-only IK targets on this robot: success ignores the sole's rotation."
    return ""


def summary_markdown(results: Results, robot: str, heading: str = "###", title: str = "") -> str:
    """The robot's summary table with its legend (markdown); column groups the steps did not run for
    the robot are left out, with a line saying so."""
    full = summary_table(results, robot)
    skipped = not_run_groups(full)
    table = full[[c.title for c in COLUMNS if c.group not in skipped]]
    lines = [f"{heading} {title or robot}", "", robot_line(results, robot), "", markdown(table), "",
             legend(results, robot, skipped), ""]
    if skipped:
        reason = ", ".join(dict.fromkeys(str(v) for g in skipped for c in COLUMNS if c.group == g
                                         for v in full[c.title]))
        lines += [f"Not in this table: {', '.join(skipped)} ({reason or 'no rows'} for {robot}).", ""]
    note = ik_note(results, robot)
    return "\n".join(lines + ([note, ""] if note else []))
