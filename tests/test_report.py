"""The report on tiny results, and the CLI's step machinery."""

from __future__ import annotations


import pytest
from fake_adapters import FakeAdapter, LiarAdapter, RaisingAdapter

from bench import report
from bench.cli import main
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
    text = (results_dir / "REPORT.md").read_text()
    for heading in ("## Machine and versions", "## Conformance", "## Timing", "## Inverse kinematics",
                    "## Known library issues", "### op3: each library vs the reference",
                    "### op3, default tolerances, reachable targets"):
        assert heading in text, heading
    assert "Intel" in text or "AMD" in text or "cpu" in text
    assert "not run: no GPU" in text  # unavailable libraries are cells, not gaps
    assert "| fake_liar" in text and "| fake_raises" in text
    assert "claims success where the independent check fails in 100.0 % of solves" in text
    assert "raises in 100.0 % of solves" in text
    assert "not supported" in text  # the fake adapter has no mass (capability off): a conformance cell


def test_report_plots_are_pngs_and_linked(results_dir):
    pngs = sorted(p.name for p in results_dir.glob("*.png"))
    assert pngs == ["ik_success_vs_time_op3_default.png", "timing_batch_op3.png"]
    text = (results_dir / "REPORT.md").read_text()
    for name in pngs:
        assert (results_dir / name).read_bytes()[:8] == PNG_MAGIC
        assert f"]({name})" in text


def test_report_without_results_says_what_to_run(tmp_path):
    text = report.build_report(tmp_path)
    assert "No results yet" in text and "Not run yet (`python -m bench timing`)" in text


def test_fmt_time():
    assert report.fmt_time(1.234e-7) == "123 ns"
    assert report.fmt_time(2.5e-5) == "25 µs"
    assert report.fmt_time(0.5) == "500 ms"
    assert report.fmt_time(float("nan")) == report.MISSING


def test_cli_report_command(results_dir, capsys):
    assert main(["report", "--out", str(results_dir)]) == 0
    assert "report: done in" in capsys.readouterr().err
