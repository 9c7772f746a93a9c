"""The report on tiny results, and the CLI's step machinery."""

from __future__ import annotations

import os
from dataclasses import replace

import pytest
from fake_adapters import FakeAdapter, LiarAdapter, RaisingAdapter

from bench import report
from bench.cli import PROFILES, RunContext, Step, main, run_steps, step_ik
from bench.conformance import run_conformance
from bench.ik_protocol import IKProtocolSettings, run_ik_protocol, summarize_runs
from bench.results import read_table, run_metadata, validate_summary, write_summary, write_table
from bench.timing_results import timing_frame
from robots import get_robot_spec

SPEC = get_robot_spec("op3")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _timing_report():
    def bench(library, operation, n, median, note=""):
        return {"extra_info": {"library": library, "library_version": "1", "robot": "op3", "operation": operation,
                               "method": "", "batch_size": n, "note": note},
                "stats": {"median": median, "iqr": median / 9, "min": median, "mean": median, "stddev": 0.0,
                          "rounds": 5, "iterations": 1}}

    benchmarks = [bench("reference", "fk", 1, 1.5e-4), bench("reference", "jacobian", 1, 3e-4)]
    benchmarks += [bench("reference", "fk_batch", n, 1.5e-4 * n, "python loop") for n in (1, 100)]
    benchmarks += [bench("reference_batched", "fk_batch", n, 1e-4 + 4e-6 * n, "native batch") for n in (1, 100)]
    outcomes = [{"library": "pytorch_kinematics_cuda", "robot": "op3", "operation": "fk", "method": "",
                 "batch_size": 1, "outcome": "skipped", "reason": "not run: no GPU"}]
    return {"benchmarks": benchmarks}, outcomes


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory, tiny_reachable):
    out = tmp_path_factory.mktemp("results")
    meta = run_metadata(seed=7, profile="quick", step="test")
    settings = IKProtocolSettings(time_limit=0.05, hang_grace_s=0.05)
    libraries = {cls.name: (lambda cls=cls: cls(SPEC, tiny_reachable))
                 for cls in (FakeAdapter, LiarAdapter, RaisingAdapter)}
    runs, status = run_ik_protocol("op3", libraries, [tiny_reachable], ("nominal", "random"), settings, seed=7)
    write_table(runs, out / "ik_runs.csv", meta)
    write_summary(summarize_runs(runs, settings, status), out / "ik_summary.csv",
                  {**meta, "ik_settings": settings.__dict__})
    write_summary(timing_frame(*_timing_report()), out / "timing.csv", meta)
    table = run_conformance(SPEC, ["reference", FakeAdapter(SPEC), "pytorch_kinematics_cuda"], tiny_reachable.q,
                            list(SPEC.feet.values()))
    write_table(table, out / "conformance.csv", meta)
    report.write_report(out)
    return out


def test_report_has_every_section(results_dir):
    """The end-to-end report on real (fake-adapter) steps has the summary, the robot's sections and the issues."""
    text = (results_dir / "REPORT.md").read_text()
    for heading in ("## Summary", "### op3", "## Robot: op3", "### op3: conformance", "### op3: timing",
                    "### op3: inverse kinematics", "#### op3, default tolerances, reachable targets",
                    "## Known library issues", "## How the IK numbers are made", "## Machine and versions"):
        assert heading in text, heading
    assert "Intel" in text or "AMD" in text or "cpu" in text
    assert "not run: no GPU" in text  # unavailable libraries are cells, not gaps
    assert "| fake_liar" in text and "| fake_raises" in text
    assert "claims success where the independent check fails in 100.0 % of solves" in text
    assert "raises in 100.0 % of solves" in text
    assert "not supported" in text  # the fake adapter has no mass (capability off): a conformance cell


def test_report_plots_are_pngs_and_linked(results_dir):
    """Every plot the report makes is a PNG next to it and linked from it."""
    pngs = sorted(p.name for p in results_dir.glob("*.png"))
    assert pngs == ["ik_methods_op3_default.png", "ik_success_vs_time_op3_default.png", "timing_batch_op3.png"]
    text = (results_dir / "REPORT.md").read_text()
    for name in pngs:
        assert (results_dir / name).read_bytes()[:8] == PNG_MAGIC
        assert f"]({name})" in text


def test_report_without_results_says_what_to_run(tmp_path):
    """An empty folder gives a report that says which commands write the results."""
    text = report.build_report(tmp_path)
    assert "No results yet" in text and "`python -m bench timing`" in text


def test_fmt_time():
    """Times get a readable unit and 3 significant digits."""
    assert report.fmt_time(1.234e-7) == "123 ns"
    assert report.fmt_time(2.5e-5) == "25 µs"
    assert report.fmt_time(0.5) == "500 ms"
    assert report.fmt_time(float("nan")) == report.MISSING


def test_cli_report_command(results_dir, capsys):
    """`report --out DIR` exits 0, prints the real paths in DIR and the robots its CSVs hold."""
    assert main(["report", "--out", str(results_dir)]) == 0
    err = capsys.readouterr().err
    assert "report: done in" in err and str(results_dir / "REPORT.md") in err
    assert f"robots in {results_dir}: op3;" in err and "textbook_biped" not in err


def test_step_failures_do_not_stop_the_run(tmp_path, capsys):
    ctx = RunContext(out=tmp_path, profile=PROFILES["quick"], robots=("op3",), libraries=(), seed=1)
    steps = [Step("broken", "bench.report:no_such_function", "missing function"),
             Step("absent", "bench.no_such_module:run_step", "not written yet"),
             Step("fails", "tests_helpers_that_do_not_exist.x:y", "missing package"),
             Step("report", "bench.report:run_step", "report")]
    assert run_steps(ctx, steps) == 0  # missing modules/functions are skipped, not failures
    err = capsys.readouterr().err
    assert err.count("skipped") == 3 and "report: done" in err
    ctx_fail = replace(ctx, out=tmp_path / "file-not-dir")
    (tmp_path / "file-not-dir").write_text("x")
    assert run_steps(ctx_fail, [Step("report", "bench.report:run_step", "report")]) == 1
    assert "FAILED" in capsys.readouterr().err


def test_ik_step_end_to_end(tmp_path):
    """step_ik with a tiny profile: a real library, and one that cannot be built (a status row)."""
    tiny = replace(PROFILES["quick"], ik_reachable=4, ik_near_singular=2, ik_unreachable=2)
    (tmp_path / PROFILES["full"].ik_runs_file).write_text("an older full run")  # replaced, not left beside
    with open(os.devnull, "w") as quiet:
        ctx = RunContext(out=tmp_path, profile=tiny, robots=("op3",), libraries=("pinocchio", "no_such_lib"), seed=3,
                         robots_given=True, progress_stream=quiet)
        written = step_ik(ctx)
    runs = read_table(written[0])
    assert len(runs) == 2 * (4 + 3 * 2 + 2) and set(runs["library"]) == {"pinocchio"}
    summary = read_table(written[1])
    validate_summary(summary)
    missing = summary[summary["library"] == "no_such_lib"]
    assert missing["status"].str.startswith("error: ValueError: unknown adapter").all()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ik_runs.csv", "ik_runs.meta.json", "ik_summary.csv",
                                                          "ik_summary.meta.json"]


def test_profile_ik_sizes():
    full, quick = PROFILES["full"], PROFILES["quick"]
    assert full.ik_sizes("op3") == {"reachable": 10_000, "near_singular": 1000, "unreachable": 1000}
    assert full.ik_sizes("textbook_biped") == quick.ik_sizes("op3") == {"reachable": 1000, "near_singular": 50,
                                                                         "unreachable": 50}


def test_ik_step_resume_reuses_solves(tmp_path):
    """--resume: groups found in the last ik_runs.csv (or checkpoints) are not solved again."""
    tiny = replace(PROFILES["quick"], ik_reachable=2, ik_near_singular=1, ik_unreachable=1)
    with open(os.devnull, "w") as quiet:
        ctx = RunContext(out=tmp_path, profile=tiny, robots=("op3",), libraries=("pinocchio",), seed=3,
                         robots_given=True, progress_stream=quiet)
        first = read_table(step_ik(ctx)[0])
        again = read_table(step_ik(replace(ctx, resume=True))[0])
    assert first["time_s"].tolist() == again["time_s"].tolist()  # same measured times: reused
    assert not (tmp_path / ".tmp-checkpoint").exists()
