"""The tracking step (issue 19): IK in the control loop, from the lecture's foot lift to a Kajita walk.

    run_step(ctx) -> [tracking_runs.csv, tracking_summary.csv]
    report_section(out_dir, robots) -> str       the report's tracking section (tables and figures)

loop.py runs one library tick by tick, modes.py holds converge / step / closed_form, measures.py
the per-tick measures and their summary, tables.py the columns, report.py the section.
"""
from __future__ import annotations

from .run import run_step


def report_section(out_dir, robots) -> str:
    from .report import report_section as section

    return section(out_dir, robots)


__all__ = ["report_section", "run_step"]
