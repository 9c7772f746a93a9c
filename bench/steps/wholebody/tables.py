"""The step's tables: wholebody_runs.csv (one row per solve / tick) and wholebody_summary.csv
(long schema: per robot × library × method × workload, and the conformance rows)."""

from __future__ import annotations

import numpy as np

from ...results import STATUS_OK, summary_row

RUNS_FILE, SUMMARY_FILE = "wholebody_runs.csv", "wholebody_summary.csv"
OPERATION, CONFORMANCE = "wholebody_ik", "wholebody_conformance"


def summarize(runs, version_of) -> list[dict]:
    """Long rows of the per-solve table: success (feet first), library-flag agreement, latency,
    the worst residual of each task, joint-limit violations, failures."""
    rows = []
    for (library, robot, method, workload), group in runs.groupby(["library", "robot", "method", "workload"],
                                                                   sort=False):
        def row(metric, value, unit, note=""):
            rows.append(summary_row(library=library, library_version=version_of(library), robot=robot,
                                    operation=OPERATION, method=method, workload=workload, metric=metric,
                                    value=value, unit=unit, note=note))
        success = group["success"].astype(bool)
        row("n_solves", float(len(group)), "count", "static targets, or control ticks of a loop")
        row("success_rate", 100.0 * success.mean(), "%", "every task within tolerance, stance feet first")
        row("library_flag_agreement", 100.0 * (group["library_success"].astype(bool) == success).mean(), "%")
        row("time_median", float(np.median(group["time_s"])), "s")
        row("time_p99", float(np.percentile(group["time_s"], 99)), "s")
        row("iterations_median", float(np.median(group["iterations"])), "count")
        for column, metric, unit in (("stance_slip_m", "stance_slip_max", "m"),
                                     ("sole_position_m", "sole_position_max", "m"),
                                     ("sole_rotation_rad", "sole_rotation_max", "rad"),
                                     ("com_error_m", "com_error_max", "m"),
                                     ("body_error_rad", "body_error_max", "rad")):
            values = group[column].astype(float)
            if values.notna().any():
                row(metric, float(values.max()), unit)
            else:
                rows.append(summary_row(library=library, library_version=version_of(library), robot=robot,
                                        operation=OPERATION, method=method, workload=workload, metric=metric,
                                        value=np.nan, unit=unit, status="error: no finite result"))
        row("limit_violations", float(group["limit_violations"].fillna(0).sum()), "count")
        failed = group.loc[~success]
        kinds = "; ".join(f"{name} ×{n}" for name, n in failed["failure"].value_counts().items())
        said = f"; the library said: {failed['message'].iloc[0]}" if len(failed) and failed["message"].iloc[0] else ""
        row("failures", float(len(failed)), "count", (kinds + said)[:300])
    return rows


def status_rows(library, version, robot, workloads, status, method: str = "") -> list[dict]:
    return [summary_row(library=library, library_version=version, robot=robot, operation=OPERATION, method=method,
                        workload=w, metric="success_rate", value=np.nan, unit="%", status=status) for w in workloads]


def is_ok(status: str) -> bool:
    return status == STATUS_OK
