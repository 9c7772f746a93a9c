"""Small synthetic results folders for the compare and merge tests, written with bench/results.py."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from bench.steps.conformance.pairs import COLUMNS as CONFORMANCE_COLUMNS
from bench.results import run_metadata, summary_frame, summary_row, write_summary, write_table

SEED = 7


def metadata(step: str, machine: str = "m1", profile: str = "quick", seed: int = SEED, **extra) -> dict:
    """Run metadata as a step writes it, with the machine and any field overridden."""
    return run_metadata(seed=seed, profile=profile, step=step,
                        extra={"machine": machine, "robots": ["op3"], "libraries": [], **extra})


def timing_rows(cases) -> pd.DataFrame:
    """cases: (library, operation, batch size, per-config median s, per-config IQR s[, status])."""
    rows = []
    for library, operation, n, median, iqr, *status in cases:
        common = dict(library=library, library_version="1.0", robot="op3", operation=operation, setting=n)
        if status:
            rows.append(summary_row(**common, metric="time_per_config_median", value=float("nan"), unit="s",
                                    status=status[0]))
            continue
        rows += [summary_row(**common, metric="time_per_config_median", value=median, unit="s"),
                 summary_row(**common, metric="time_per_config_iqr", value=iqr, unit="s"),
                 summary_row(**common, metric="rounds", value=20, unit="count")]
    return summary_frame(rows)


def ik_rows(cases) -> pd.DataFrame:
    """cases: (library, method, n_solves, success %, limit violation %, median time s)."""
    rows = []
    for library, method, n, success, violations, median in cases:
        common = dict(library=library, library_version="1.0", robot="op3", operation="ik", method=method,
                      setting="default", workload="reachable", start_policy="nominal")
        rows += [summary_row(**common, metric="n_solves", value=n, unit="count"),
                 summary_row(**common, metric="success_rate", value=success, unit="%"),
                 summary_row(**common, metric="limit_violation_rate", value=violations, unit="%"),
                 summary_row(**common, metric="time_median", value=median, unit="s")]
    return summary_frame(rows)


def conformance_rows(cases) -> pd.DataFrame:
    """cases: (library_a, library_b, quantity, unit, max deviation)."""
    rows = [{"library_a": a, "library_b": b, "robot": "op3", "quantity": q, "statistic": "max", "value": v,
             "unit": unit, "n_configs": 10, "n_frames": 2, "note": "", "version_a": "1.0", "version_b": "1.0"}
            for a, b, q, unit, v in cases]
    return pd.DataFrame(rows, columns=CONFORMANCE_COLUMNS)


def write_folder(out: Path, timing=None, ik=None, conformance=None, **meta) -> Path:
    """A results folder of the given tables (each with its metadata sidecar)."""
    out.mkdir(parents=True, exist_ok=True)
    if timing is not None:
        write_summary(timing, out / "timing.csv", metadata("timing", **meta))
    if ik is not None:
        write_summary(ik, out / "ik_summary.csv", metadata("ik", **meta))
    if conformance is not None:
        write_table(conformance, out / "conformance.csv", metadata("conformance", **meta))
    return out
