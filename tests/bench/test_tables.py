"""The results-table registry (bench/tables.py): names, columns, keys and readers of every table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench import tables
from bench.results import MACHINE_COLUMN, SUMMARY_COLUMNS, run_metadata, summary_row, write_summary, write_table

RESULTS = Path(__file__).resolve().parents[2] / "results"


def test_registry_matches_the_writers_constants():
    """The columns the registry declares are those the steps write (no second spelling drifts)."""
    from bench.steps.conformance.pairs import COLUMNS
    from bench.steps.ik.protocol import GROUP_KEY, RUN_COLUMNS, RUN_TEXT_COLUMNS

    runs = tables.TABLES["ik_runs.csv"]
    assert runs.columns == RUN_COLUMNS and runs.text_columns == RUN_TEXT_COLUMNS
    assert runs.row_keys[:len(GROUP_KEY)] == GROUP_KEY and runs.gzip
    assert tables.TABLES["conformance.csv"].columns == tuple(COLUMNS)
    for name in ("timing.csv", "ik_summary.csv", "ik_budget.csv", "tracking_summary.csv", "wholebody_summary.csv",
                 "scaling.csv", "fast_targets.csv"):
        assert tables.TABLES[name].columns == SUMMARY_COLUMNS and tables.TABLES[name].long_schema, name
    for table in tables.TABLE_LIST:
        columns, text, keys = table.resolved()
        assert set(text) <= set(columns) and set(keys) <= set(columns), table.name
        assert MACHINE_COLUMN not in columns, table.name


def test_file_names_find_their_table():
    """Exact names first (plain or .gz), then the per-robot patterns; an unknown name is a clear error."""
    assert tables.table_for("ik_runs.csv.gz").name == "ik_runs.csv"
    assert tables.table_for("results/newton_vs_lm_op3.csv").name == "newton_vs_lm_*.csv"
    assert tables.table_for("newton_vs_lm_summary.csv").name == "newton_vs_lm_summary.csv"
    with pytest.raises(tables.UnknownTable, match="notes.csv: not a registered results table"):
        tables.table_for("notes.csv")
    with pytest.raises(tables.UnknownTable):
        tables.table_for("timing.csv.gz")  # timing is never gzipped


def test_committed_results_are_registered_tables():
    """Every CSV of the committed results/ is a registered table with exactly its columns (+ machine)."""
    found = sorted(p for p in RESULTS.glob("*.csv*") if p.name.endswith((".csv", ".csv.gz")))
    assert found, RESULTS
    for path in found:
        table = tables.table_for(path.name)
        header = list(pd.read_csv(path, nrows=0).columns)
        assert header == [*table.resolved()[0], MACHINE_COLUMN], path.name


def test_small_committed_tables_have_unique_row_keys():
    for path in sorted(RESULTS.glob("*.csv")):
        if path.stat().st_size > 2_000_000:
            continue  # the per-solve table: its key is checked by merge
        table = tables.table_for(path.name)
        frame = table.read(path)
        assert not frame.duplicated(list(table.resolved()[2])).any(), path.name


def test_reader_gives_text_and_numbers(tmp_path):
    """Text columns are str with '' for empty, the others numeric with NaN for empty; a file without the
    table's columns is an error naming the file."""
    rows = [summary_row(library="a", library_version="1", robot="r", operation="fk", metric="time_median",
                        value=1e-6, unit="s", setting=1),
            summary_row(library="b", library_version="", robot="r", operation="fk", metric="time_median",
                        value=float("nan"), unit="s", status="not run: no GPU", setting=1)]
    path = write_summary(pd.DataFrame(rows), tmp_path / "timing.csv", run_metadata(seed=1, profile="q", step="t"))
    frame = tables.read(path)
    assert frame["setting"].tolist() == ["1", "1"] and frame["library_version"].tolist() == ["1", ""]
    assert frame["value"].dtype == np.float64 and np.isnan(frame["value"][1])
    assert tables.TABLES["timing.csv"].path(tmp_path) == path
    bad = tmp_path / "conformance.csv"
    write_table(pd.DataFrame({"x": [1]}), bad, {})
    with pytest.raises(ValueError, match="conformance.csv: not a conformance.csv table: it lacks the columns"):
        tables.read(bad)


def test_plain_file_before_gzip_and_patterns_list_every_robot(tmp_path):
    for name in ("ik_runs.csv.gz", "ik_runs.csv", "newton_vs_lm_a.csv", "newton_vs_lm_b.csv",
                 "newton_vs_lm_summary.csv"):
        (tmp_path / name).write_text("x\n")
    assert tables.TABLES["ik_runs.csv"].path(tmp_path).name == "ik_runs.csv"
    assert [p.name for p in tables.TABLES["newton_vs_lm_*.csv"].paths(tmp_path)] == ["newton_vs_lm_a.csv",
                                                                                     "newton_vs_lm_b.csv"]


def test_the_writers_and_the_run_machinery_use_the_registry_s_declarations():
    """The steps write the columns declared here (the same objects, not a second spelling), and
    shard / merge take their row keys and text columns from the registry."""
    from bench.runs import merge, shard
    from bench.steps.conformance import pairs
    from bench.steps.ik import protocol
    from bench.steps.tracking import tables as tracking
    from bench.steps.wholebody import measure as wholebody

    assert protocol.RUN_COLUMNS is tables.RUNS_COLUMNS and protocol.GROUP_KEY is tables.RUNS_GROUP
    assert tracking.RUN_COLUMNS is tables.TRACKING_RUNS_COLUMNS
    assert wholebody.RUN_COLUMNS is tables.WHOLEBODY_RUNS_COLUMNS
    assert tuple(pairs.COLUMNS) == tables.CONFORMANCE_COLUMNS
    for name in ("conformance.csv", "timing.csv", "ik_summary.csv", "tracking_runs.csv", "tracking_runs.csv.gz",
                 "wholebody_runs.csv", "wholebody_summary.csv", "ik_budget.csv"):
        assert shard.ROW_KEYS[name] == tables.table_for(name).row_keys, name
    assert "fast_targets.csv" not in shard.ROW_KEYS  # one shard's step: not split
    header = list(tables.TRACKING_RUNS_COLUMNS) + ["machine"]
    assert merge.text_columns("tracking_runs.csv", header) == list(tables.TRACKING_RUNS_TEXT)
    assert merge.text_columns("timing.csv", list(tables.LONG)) is None  # the long schema's own reader
