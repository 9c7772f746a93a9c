"""The scaling table across robots: per-configuration time against the joints an operation moves."""
from __future__ import annotations

import pandas as pd

from bench.report import scaling
from bench.results import read_table, run_metadata, summary_row, write_summary

SPECS = {  # RobotSpec.to_dict()'s keys that scaling reads
    "small": {"leg_joints": {"left": ["a", "b", "c"], "right": ["d", "e", "f"]},
              "nominal_posture": dict.fromkeys("abcdef", 0.0)},
    "big": {"leg_joints": {"left": list("abcdef"), "right": list("ghijkl")},
            "nominal_posture": dict.fromkeys("abcdefghijklmnopqrst", 0.0)},
}


def _timing() -> pd.DataFrame:
    rows = []
    for robot, per_joint in (("small", 1e-7), ("big", 1e-7)):
        for operation, scope in (("fk_batch", "both legs"), ("fk_tree_batch", "the whole tree")):
            joints = scaling.joint_count(SPECS[robot], scope)
            for n in (1, 100):  # the largest batch is the one kept
                rows.append(summary_row(library="lib", library_version="1", robot=robot, operation=operation,
                                        setting=n, metric="time_per_config_median", unit="s",
                                        value=per_joint * joints * (2 if n == 1 else 1)))
    rows.append(summary_row(library="gone", library_version="", robot="big", operation="fk_batch", setting=100,
                            metric="time_per_config_median", value=float("nan"), unit="s", status="not installed: x"))
    return pd.DataFrame(rows)


def test_table_takes_the_largest_batch_and_counts_the_joints_moved():
    """One row per library/robot/operation at the largest N, setting = the joints that operation moves."""
    table = scaling.scaling_table(_timing(), SPECS).set_index(["robot", "operation"])
    assert int(table.loc[("big", "fk_tree_batch"), "setting"]) == 20
    assert int(table.loc[("small", "fk_batch"), "setting"]) == 6
    assert table.loc[("big", "fk_tree_batch"), "value"] == 20 * 1e-7  # N = 100, not the N = 1 row
    assert "gone" not in set(table["library"])  # rows without a time are the timing table's business


def test_report_section_writes_the_table_and_plot(tmp_path):
    """The report step rebuilds scaling.csv and scaling.png from timing.csv and renders them."""
    meta = run_metadata(seed=1, profile="quick", step="timing") | {"robot_specs": SPECS}
    write_summary(_timing(), tmp_path / "timing.csv", meta)
    text = scaling.report_section(tmp_path)
    assert "small (6)" in text and "big (20)" in text and "![scaling](scaling.png)" in text
    assert (tmp_path / "scaling.png").read_bytes().startswith(b"\x89PNG")
    assert len(read_table(tmp_path / "scaling.csv")) == 4


def test_without_timing_the_section_says_what_to_run(tmp_path):
    """No timing.csv: the section names the step that writes it."""
    assert "python -m bench timing" in scaling.report_section(tmp_path)
