"""The report's answer per robot: a few generated sentences, then two compact tables.

The sentences name the most accurate library (conformance), the fastest FK
and Jacobian (timing) and the most reliable IK with its time, one-start and
multi-start methods apart (ik_summary; multi-start: data.is_multi_start).
Every name and number in them is read from the CSVs. The tables have the
libraries as rows and at most 8 columns: correctness and speed, then IK (a
library with multi-start methods gets a second row for them). A reason that
replaces numbers is said once, as a numbered note under the table.

A cell is a (text, value, reason) triple: value is the number the best-marking
compares (None for a cell that says why it has no number, reason=True). In every column the best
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

from .data import (MISSING, NEAR_SINGULAR, is_multi_start, UNREACHABLE, Results, conformance_baseline, fmt_pct, fmt_sci,
                          fmt_us, ik_profile, is_near_singular, markdown, position_only, robot_line, short_status)
from ..results import STATUS_OK
from ..workloads import START_POLICIES


@dataclass(frozen=True)
class Column:
    title: str
    better: str  # "lower" | "higher" | "" (not compared)
    group: str  # the step whose data fills it (a group the step did not run for the robot is left out)


ACCURACY_SPEED = (
    Column("FK dev. [m] ↓", "lower", "conformance"),
    Column("FK rot. dev. [rad] ↓", "lower", "conformance"),
    Column("Jac. dev. ↓", "lower", "conformance"),
    Column("FK [µs/call] ↓", "lower", "timing"),
    Column("Jac. [µs/call] ↓", "lower", "timing"),
    Column("FK batched [µs/config] ↓", "lower", "timing"),
    Column("Jac. batched [µs/config] ↓", "lower", "timing"),
)
IK = (
    Column("IK method", "", "IK"),
    Column("reach. success [%] ↑", "higher", "IK"),
    Column("reach. median [µs] ↓", "lower", "IK"),
    Column("near-sing. success [%] ↑", "higher", "IK"),  # hardest family
    Column("near-sing. median [µs] ↓", "lower", "IK"),
    Column("limits violated [%] ↓", "lower", "IK"),
)
COLUMNS = ACCURACY_SPEED + IK
MULTI_START_LABEL = " (multi-start)"
FOOTNOTE_MIN_LENGTH = 12  # a shorter reason ("not run", "no data") stays in its cell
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


@dataclass(frozen=True)
class Cell:
    text: str
    value: float | None = None
    reason: bool = False  # the text says why there is no number


def cell(text: str, value: float | None = None) -> Cell:
    return Cell(text, float(value) if value is not None and np.isfinite(value) else None)


def why(text: str) -> Cell:
    """A cell without a number: its text is the reason."""
    return Cell(text, None, True)


# -- conformance ---------------------------------------------------------------------------


def conformance_cells(results: Results, robot: str, library: str) -> list:
    table = results.conformance
    if table is None:
        return [why("not run (no conformance.csv)")] * 3
    part = table[(table["robot"] == robot) & (table["statistic"] == "max")]
    if len(results.conformance_libraries(robot)) == 1:
        return [why("needs ≥ 2 libraries")] * 3
    if part.empty:
        return [why(NOT_RUN)] * 3
    baseline = conformance_baseline(results, robot)
    if library == baseline:
        return [cell(BASELINE)] * 3
    pair = part[((part["library_a"] == baseline) & (part["library_b"] == library))
                | ((part["library_b"] == baseline) & (part["library_a"] == library))]
    cells = []
    for quantity in ("position", "rotation", "jacobian"):
        row = pair[pair["quantity"] == quantity]
        if row.empty:
            cells.append(why(NOT_RUN))
        elif np.isfinite(row["value"].iloc[0]):
            cells.append(cell(fmt_sci(row["value"].iloc[0]), row["value"].iloc[0]))
        else:
            cells.append(why(short_status(row["note"].iloc[0] or "no value", 200)))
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
        return why(short_status(failed["status"].iloc[0], 200) if len(failed) else NOT_RUN)
    if (rows["status"] != STATUS_OK).all():
        return why(short_status(rows["status"].iloc[0], 200))
    row = rows[rows["metric"] == metric]
    if row.empty or not np.isfinite(row["value"].iloc[0]):
        return why("no data")
    loop = " (loop)" if row["note"].iloc[0] == "python loop" else ""
    return cell(fmt_us(row["value"].iloc[0]) + loop, row["value"].iloc[0])


def timing_cells(results: Results, robot: str, library: str) -> list:
    timing = results.timing
    if timing is None:
        return [why("not run (no timing.csv)")] * 4
    n = largest_batch(timing, robot)
    cells = [_timing_cell(timing, robot, library, op, "1", "time_median") for op in ("fk", "jacobian")]
    for op in ("fk_batch", "jacobian_batch"):
        cells.append(_timing_cell(timing, robot, library, op, str(n), "time_per_config_median") if n
                     else why(NOT_RUN))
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


def multi_start_methods(summary: pd.DataFrame, robot: str, library: str) -> set[str]:
    """The library's methods on robot that are multi-start (a row's note or multi_start.toml)."""
    mine = summary[(summary["robot"] == robot) & (summary["library"] == library) & (summary["method"] != "")]
    notes = mine.groupby("method", sort=False)["note"].agg(lambda n: " ".join(map(str, n)))
    return {m for m, note in notes.items() if is_multi_start(library, m, note)}


def ik_cells(results: Results, robot: str, library: str, choice: IKChoice, multi: bool | None = None) -> list:
    """The library's IK cells: its best method on reachable targets (only its multi-start methods when
    multi is True, only one-start ones when False, any when None) with that method's near-singular and
    limit numbers. [] when multi is given and the library has no method of that kind."""
    summary = results.summary
    if summary is None:
        return [why("not run (no ik_summary.csv)")] * 6
    mine = summary[(summary["robot"] == robot) & (summary["library"] == library)]
    if mine.empty:
        return [why(NOT_RUN)] * 6
    failed = mine[(mine["workload"] == "") & (mine["status"] != STATUS_OK)]
    chosen = mine[(mine["setting"] == choice.profile) & (mine["start_policy"] == choice.start)]
    reach = chosen[chosen["workload"] == "reachable"]
    if multi is not None and not reach.empty:
        several = multi_start_methods(summary, robot, library)
        reach = reach[reach["method"].isin(several) == multi]
        if reach.empty:
            return []
    if reach.empty and multi:
        return []
    if reach.empty:
        text = short_status(failed["status"].iloc[0], 200) if len(failed) else NOT_RUN
        return [why(text)] * 6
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
        cells += [why(NOT_RUN)] * 2
    judged = own[own["workload"] != UNREACHABLE]
    violations = [v for _, g in judged.groupby("workload") if np.isfinite(v := _metric(g, "limit_violation_rate"))]
    return cells + [cell(fmt_pct(max(violations)), max(violations)) if violations else why("no data")]




# -- the tables ------------------------------------------------------------------------------


def mark_best(rows: list[list[Cell]], columns) -> list[list[str]]:
    """Cell texts with the best value of each compared column in bold (every tie)."""
    texts = [[c.text for c in row] for row in rows]
    for j, column in enumerate(columns):
        values = [row[j].value for row in rows if row[j].value is not None]
        if not column.better or len(values) < 2:
            continue
        best = min(values) if column.better == "lower" else max(values)
        for i, row in enumerate(rows):
            if row[j].value is not None and row[j].value == best:
                texts[i][j] = f"**{texts[i][j]}**"
    return texts


@dataclass
class CompactTable:
    """A summary table: the shown rows, the rows left out (label -> the one reason of all their cells)
    and the numbered notes (reason -> number) its cells point to."""

    frame: pd.DataFrame
    left_out: dict[str, str]
    notes: dict[str, int]

    def markdown(self) -> str:
        lines = [markdown(self.frame) if len(self.frame) else "_No library has numbers here._", ""]
        lines += [f"({n}) {short_status(reason, 300)}" + "  " for reason, n in self.notes.items()]
        if self.left_out:
            by_reason: dict[str, list[str]] = {}
            for label, reason in self.left_out.items():
                by_reason.setdefault(reason, []).append(label)
            lines += ["Not in the table (every cell would say the same): "
                      + "; ".join(f"{', '.join(labels)}: {short_status(reason, 300)}"
                                  for reason, labels in by_reason.items()) + "."]
        return "\n".join(lines + [""])


def compact_table(rows: dict[str, list[Cell]], columns) -> CompactTable:
    """rows (label -> cells of columns) as a CompactTable: a row whose every cell is the same reason is
    left out and named under the table; a long reason elsewhere becomes a note number '(n)'."""
    shown, left_out, notes = {}, {}, {}
    for label, cells in rows.items():
        reasons = {c.text for c in cells if c.reason}
        if len(reasons) == 1 and all(c.reason or c.text in reasons for c in cells):
            left_out[label] = reasons.pop()
        else:
            shown[label] = cells
    texts = mark_best(list(shown.values()), columns)
    for cells, row in zip(shown.values(), texts):
        for j, c in enumerate(cells):
            if c.reason and len(c.text) >= FOOTNOTE_MIN_LENGTH:
                number = notes.setdefault(c.text, len(notes) + 1)
                row[j] = f"({number})"
    frame = pd.DataFrame(texts, index=pd.Index(list(shown), name="library"), columns=[c.title for c in columns])
    return CompactTable(frame, left_out, notes)


def accuracy_speed_rows(results: Results, robot: str) -> dict[str, list[Cell]]:
    return {lib: conformance_cells(results, robot, lib) + timing_cells(results, robot, lib)
            for lib in results.libraries(robot)}


def ik_rows(results: Results, robot: str) -> dict[str, list[Cell]]:
    """Per library its best one-start method (label: the library) and, when it has multi-start methods,
    its best multi-start one (label: 'library (multi-start)')."""
    choice, rows = ik_choice(results, robot), {}
    for lib in results.libraries(robot):
        single = ik_cells(results, robot, lib, choice, multi=False)
        several = ik_cells(results, robot, lib, choice, multi=True)
        if not single and not several:
            single = ik_cells(results, robot, lib, choice)
        if single:
            rows[lib] = single
        if several:
            rows[lib + MULTI_START_LABEL] = several
    return rows


def summary_table(results: Results, robot: str) -> pd.DataFrame:
    """Every cell of the robot's two tables side by side (one row per library, its best method of any
    kind), best in bold: the data the compact tables show, for tests and reuse."""
    choice = ik_choice(results, robot)
    libraries = results.libraries(robot)
    rows = [conformance_cells(results, robot, lib) + timing_cells(results, robot, lib)
            + ik_cells(results, robot, lib, choice) for lib in libraries]
    return pd.DataFrame(mark_best(rows, COLUMNS), index=pd.Index(libraries, name="library"),
                        columns=[c.title for c in COLUMNS])


def skipped_groups(rows: dict[str, list[Cell]], columns) -> list[str]:
    """The column groups whose every cell starts with 'not run' (the step skipped the robot)."""
    groups = dict.fromkeys(c.group for c in columns)
    return [g for g in groups if rows and all(cells[j].text.startswith(NOT_RUN) for cells in rows.values()
                                              for j, c in enumerate(columns) if c.group == g)]


def _drop_groups(rows: dict[str, list[Cell]], columns, skipped) -> tuple[dict[str, list[Cell]], tuple]:
    keep = [j for j, c in enumerate(columns) if c.group not in skipped]
    return {k: [v[j] for j in keep] for k, v in rows.items()}, tuple(columns[j] for j in keep)


# -- the sentences ---------------------------------------------------------------------------


def _names(pairs: list[tuple[str, float]], fmt, unit: str, limit: int = 3) -> str:
    """'a (1.0e-16 m)', or 'a, b and c (1.0e-16 m)' for a tie at the printed precision; '… and N others'."""
    best = fmt(pairs[0][1])
    tied = [name for name, value in pairs if fmt(value) == best]
    shown = tied[:limit] + ([f"{len(tied) - limit} other" + ("s" if len(tied) - limit > 1 else "")] if len(tied) > limit else [])
    names = shown[0] if len(shown) == 1 else ", ".join(shown[:-1]) + " and " + shown[-1]
    return f"{names} tie at {best}{unit}" if len(tied) > 1 else f"{names} ({best}{unit})"


def same_distribution(library: str, other: str) -> bool:
    """Two adapters of one distribution (the reference and its batched and compiled variants)."""
    from ..adapters import ADAPTERS

    a, b = ADAPTERS.get(library), ADAPTERS.get(other)
    return a is not None and b is not None and bool(a.library) and a.library == b.library


def accuracy_sentence(results: Results, robot: str) -> str:
    """The most (and least) accurate library against the conformance baseline, from conformance.csv."""
    table = results.conformance
    baseline = conformance_baseline(results, robot)
    if table is None or baseline is None:
        return "Accuracy: conformance not run for this robot."
    part = table[(table["robot"] == robot) & (table["statistic"] == "max") & (table["quantity"] == "position")]
    part = part[(part["library_a"] == baseline) | (part["library_b"] == baseline)]
    pairs = sorted(((b if a == baseline else a, v) for a, b, v in zip(part["library_a"], part["library_b"],
                                                                     part["value"]) if np.isfinite(v)),
                   key=lambda p: p[1])
    if not pairs:
        return f"Accuracy: no library has an FK deviation from `{baseline}` on {robot}."
    own = [p for p in pairs if same_distribution(p[0], baseline)]
    others = [p for p in pairs if not same_distribution(p[0], baseline)]
    text = f"**Most accurate** (largest FK position deviation from `{baseline}` over every link): "
    if own and others:
        text += (f"of the other libraries {_names(others, fmt_sci, ' m')}; of `{baseline}`'s own variants "
                 f"{_names(own, fmt_sci, ' m')}")
    else:
        text += _names(pairs, fmt_sci, " m")
    if len(pairs) > 1 and fmt_sci(pairs[-1][1]) != fmt_sci(pairs[0][1]):
        text += f"; the least: {pairs[-1][0]} ({fmt_sci(pairs[-1][1])} m)"
    return text + "."


def _fastest(timing: pd.DataFrame, robot: str, operation: str, setting: str, metric: str) -> list[tuple[str, float]]:
    rows = timing[(timing["robot"] == robot) & (timing["operation"] == operation) & (timing["setting"] == setting)
                  & (timing["metric"] == metric) & (timing["status"] == STATUS_OK)]
    best = rows.groupby("library", sort=False)["value"].min()
    return sorted(((lib, v) for lib, v in best.items() if np.isfinite(v)), key=lambda p: p[1])


def _fastest_text(pairs: list[tuple[str, float]], unit: str) -> str:
    if not pairs:
        return "no measurement"
    text = f"{pairs[0][0]} ({fmt_us(pairs[0][1])} {unit})"
    return text + (f", next {pairs[1][0]} ({fmt_us(pairs[1][1])})" if len(pairs) > 1 else "")


def speed_sentence(results: Results, robot: str) -> str:
    """The fastest single-call FK and Jacobian and the fastest batched ones, from timing.csv."""
    timing = results.timing
    if timing is None or timing[timing["robot"] == robot].empty:
        return "Speed: timing not run for this robot."
    single = [f"FK {_fastest_text(_fastest(timing, robot, 'fk', '1', 'time_median'), 'µs')}",
              f"Jacobian {_fastest_text(_fastest(timing, robot, 'jacobian', '1', 'time_median'), 'µs')}"]
    text = "**Fastest** single call: " + "; ".join(single)
    n = largest_batch(timing, robot)
    if n:
        batched = [f"FK {_fastest_text(_fastest(timing, robot, 'fk_batch', str(n), 'time_per_config_median'), 'µs')}",
                   f"Jacobian {_fastest_text(_fastest(timing, robot, 'jacobian_batch', str(n), 'time_per_config_median'), 'µs')}"]
        text += f". Batched, per configuration at N = {n}: " + "; ".join(batched)
    return text + "."


def _reliable_text(rows: dict[str, list[Cell]], multi: bool) -> str:
    """The most reliable (highest reachable success, then fastest) of the rows of one kind."""
    ranked = []
    for label, cells in rows.items():
        if label.endswith(MULTI_START_LABEL) != multi or len(cells) < 3 or cells[1].value is None:
            continue
        ranked.append((_rank(cells[1].value, cells[2].value if cells[2].value is not None else np.nan),
                       label.removesuffix(MULTI_START_LABEL), cells))
    if not ranked:
        return "no method of this kind ran" if multi else "no method ran"
    ranked.sort(key=lambda r: r[0])
    _, library, cells = ranked[0]
    ties = sum(1 for r in ranked if r[2][1].value == cells[1].value)
    text = f"{library}/{cells[0].text}, {fmt_pct(cells[1].value)} % at a median {cells[2].text} µs per solve"
    if ties > 1:
        text += f" (the fastest of {ties} libraries at {fmt_pct(cells[1].value)} %)"
    return text


def ik_sentence(results: Results, robot: str) -> str:
    """The most reliable IK on reachable targets, one-start and multi-start apart, from ik_summary.csv."""
    choice = ik_choice(results, robot)
    if results.summary is None or choice.profile is None:
        return "IK: not run for this robot."
    rows = ik_rows(results, robot)
    return (f"**Most reliable IK** on reachable targets ({choice.profile} tolerances, {choice.start} start): "
            f"one start: {_reliable_text(rows, False)}; multi-start: {_reliable_text(rows, True)}.")


def robot_sentences(results: Results, robot: str) -> list[str]:
    return [accuracy_sentence(results, robot), speed_sentence(results, robot), ik_sentence(results, robot)]


# -- the robot's summary ---------------------------------------------------------------------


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
    """The robot's summary: its legs, the generated sentences, the two compact tables and the legend;
    column groups the steps did not run for the robot are left out, with a line saying so."""
    lines = [f"{heading} {title or robot}", "", robot_line(results, robot), ""]
    lines += [f"- {sentence}" for sentence in robot_sentences(results, robot)] + [""]
    skipped = []
    for caption, rows, columns in (("Correctness and speed", accuracy_speed_rows(results, robot), ACCURACY_SPEED),
                                   ("IK (each library's best method)", ik_rows(results, robot), IK)):
        gone = skipped_groups(rows, columns)
        skipped += gone
        rows, shown = _drop_groups(rows, columns, gone)
        if not shown:
            continue
        lines += [f"{caption}:", "", compact_table(rows, shown).markdown()]
    lines += [legend(results, robot, skipped), ""]
    if skipped:
        lines += [f"Not in these tables: {', '.join(skipped)} (not run for {robot}).", ""]
    note = ik_note(results, robot)
    return "\n".join(lines + ([note, ""] if note else []))
