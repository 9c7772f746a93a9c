"""The timing step: pytest-benchmark over bench/timing in a subprocess (timing.csv)."""

from __future__ import annotations

import json
import subprocess
import sys

from ..runs.context import PROJECT_ROOT, RunContext

def run_step(ctx: RunContext) -> list[Path]:
    """pytest-benchmark over bench/timing in a subprocess → timing.csv (+ the raw JSON)."""
    from ..results import atomic_write_text, write_summary
    from ..threads import THREADS
    from ..timing.config import ENV_VAR, TimingConfig
    from ..measure.timing_results import load_timing, machine_info, timing_frame

    work = ctx.out / ".tmp-timing"
    work.mkdir(parents=True, exist_ok=True)
    raw, status = work / "benchmark.json", work / "status.json"
    for stale in (raw, status):
        stale.unlink(missing_ok=True)
    config = TimingConfig(
        robots=ctx.robots, robot_specs=tuple(spec.to_dict() for spec in ctx.specs()),
        libraries=ctx.libraries, batch_sizes=ctx.profile.batch_sizes,
        budget_s=ctx.profile.timing_budget_s, min_rounds=ctx.profile.timing_min_rounds,
        max_rounds=ctx.profile.timing_max_rounds, seed=ctx.seed, status_file=str(status),
        cells=None if ctx.shard is None else tuple((r, lib) for r in ctx.robots
                                                   for lib in ctx.shard.libraries(r, ctx.libraries)),
    )
    if config.cells == ():  # a shard without timing cells: an empty table, no pytest run
        work.rmdir()
        return [write_summary(timing_frame({}), ctx.out / "timing.csv",
                              ctx.metadata("timing", timing_config=json.loads(config.to_env())))]
    command = [
        sys.executable, "-m", "pytest", "bench/timing", "-p", "no:cacheprovider",
        "-o", "python_files=bench_*.py", "--benchmark-disable-gc", f"--benchmark-json={raw}",
        "--benchmark-columns=median,iqr,rounds,iterations", "--benchmark-sort=fullname",
        "--benchmark-time-unit=us", "-q",
    ]  # fmt: skip
    # pytest-benchmark's table is µs per call (per call of a batch for *_batch); timing.csv and the
    # report add µs per configuration.
    print(f"[timing] {' '.join(command[2:])}", file=ctx.progress_stream, flush=True)
    env = {**_environ(), ENV_VAR: config.to_env()}
    completed = subprocess.run(command, cwd=PROJECT_ROOT, env=env)
    # pytest exit 1 = some cases failed: they are error rows. Anything else without JSON is fatal.
    if not raw.is_file():
        raise RuntimeError(f"pytest-benchmark wrote no JSON (pytest exit status {completed.returncode})")
    frame = load_timing(raw, status)
    csv = ctx.out / "timing.csv"
    meta = ctx.metadata("timing", timing_config=json.loads(config.to_env()), pytest_exit_status=completed.returncode,
                        torch_threads=THREADS,
                        machine_info=machine_info(raw))
    write_summary(frame, csv, meta)
    raw_out = atomic_write_text(ctx.out / "timing_pytest_benchmark.json", raw.read_text(encoding="utf-8"))
    for path in (raw, status):
        path.unlink(missing_ok=True)
    work.rmdir()
    return [csv, raw_out]


def _environ() -> dict:
    import os

    env = dict(os.environ)
    env["PYTHONPATH"] = str(PROJECT_ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env
