"""The fast-target table: how a row is judged, and its markdown and report section."""

import math

import pytest

from bench import fast_targets
from bench.results import write_table


@pytest.fixture
def rows():
    rows = fast_targets.Rows("test machine")
    rows.target("fk_batch", "numba", "time per configuration", 0.3e-6, "pinocchio", 1.2e-6, "<=", 1 / 3, "s")
    rows.target("fk_batch", "numpy", "time per configuration", 0.6e-6, "pinocchio", 1.2e-6, "<=", 1 / 3, "s")
    rows.target("equality", "numpy", "max |Δ| FK vs the reference", 4e-16, "", None, "<=", 1e-12, "")
    rows.target("lm", "numba", "success rate", 94.7, "", None, ">=", 99.9, "%")
    rows.info("compile", "numba", "first-call compile time: total", 19.7, "s")
    return rows


def test_rows_are_judged_against_their_thresholds(rows):
    frame = rows.frame()
    judged = dict(zip(zip(frame["target"], frame["path"]), frame["reached"]))
    assert judged[("fk_batch", "numba")] and not judged[("fk_batch", "numpy")]
    assert judged[("equality", "numpy")] and not judged[("lm", "numba")]
    assert frame.loc[0, "ratio"] == pytest.approx(0.25)
    assert frame["reached"].isna().sum() == 1  # the informational compile row


def test_missing_peer_value_is_not_reached(rows):
    rows.target("fk_batch", "numba", "time per configuration", 0.3e-6, "placo", math.nan, "<=", 1 / 3, "s")
    assert not rows.frame()["reached"].iloc[-1]


def test_report_section_rebuilds_the_table_from_the_csv(rows, tmp_path):
    assert "Not run" in fast_targets.report_section(tmp_path)
    write_table(rows.frame(), tmp_path / "fast_targets.csv", {"cpu": "test cpu", "cpu_count": 2})
    text = fast_targets.report_section(tmp_path)
    assert text.startswith("## Fast-path targets") and "test cpu, 2 cores" in text
    table = [line for line in text.splitlines() if line.startswith("| ")]
    assert len(table) == 1 + 4  # header + the four judged rows; the compile row is informational
    assert all(line.count(" | ") == table[0].count(" | ") for line in table)  # "|Δ|" is escaped
    assert sum("NOT reached" in line for line in table) == 2


def test_paired_alternates_each_fast_path_with_one_peer_only():
    log = []
    calls = {name: (lambda name=name: log.append(name)) for name in ("a", "b", "p", "q")}
    times = fast_targets.paired({"a": calls["a"], "b": calls["b"]}, {"p": calls["p"], "q": calls["q"]}, 3)
    assert set(times) == {("a", "p"), ("a", "q"), ("b", "p"), ("b", "q")}
    assert all(len(pair) == 2 and min(pair) >= 0 for pair in times.values())
    # four runs of 2 × (1 warm-up + 3 rounds), in order, each of one pair alternating
    assert [log[i:i + 8] for i in range(0, 32, 8)] == [[x, y] * 4 for x, y in times]
