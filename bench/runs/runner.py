"""The step runner: STEPS in order, elapsed time per step, a failed step reported and the others run.

A step is one line of STEPS: a name, the function "module:function" (imported only when the
step runs, so `report` never imports torch), and a help text. The function takes the
RunContext and returns the paths it wrote.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from pathlib import Path

from .context import RunContext


@dataclass(frozen=True)
class Step:
    name: str
    target: str  # "module:function(ctx) -> list[Path]", imported when the step runs
    help: str


STEPS = (
    Step("conformance", "bench.steps.conformance:run_step", "every library against every other (conformance.csv)"),
    Step("timing", "bench.steps.timing:run_step", "pytest-benchmark FK/Jacobian/IK/batch timings (timing.csv)"),
    Step("ik", "bench.steps.ik:run_step", "IK protocol over the workloads (ik_runs.csv, ik_summary.csv)"),
    Step("ik_budget", "bench.steps.ik_budget:run_step", "IK success against time budget (ik_budget.csv)"),
    Step("lecture", "bench.lecture:run_step", "the lecture's experiments and figures"),
    Step("fast_targets", "bench.fast_targets:run_step", "fast-path targets side by side (fast_targets.csv)"),
    Step("report", "bench.report:run_step", "REPORT.md and plots from the CSVs"),
)


def resolve_step(step: Step):
    """The step's function (an import error is a bug of the suite, and propagates)."""
    module, _, function = step.target.partition(":")
    return getattr(importlib.import_module(module), function)


def run_steps(ctx: RunContext, steps) -> int:
    """Run steps in order; print elapsed time per step; 1 if any failed."""
    failed, written_so_far = [], []
    total = time.perf_counter()
    try:  # every step's function before any runs: a step that cannot be imported is a bug, said at once
        functions = [resolve_step(step) for step in steps]
    except (ImportError, AttributeError) as exc:
        print(f"== cannot run: {type(exc).__name__}: {exc}", file=ctx.progress_stream)
        return 1
    for step, function in zip(steps, functions):
        start = time.perf_counter()
        print(f"== {step.name}: {step.help}", file=ctx.progress_stream, flush=True)
        if ctx.shard and not ctx.shard.runs_step(step.name):
            print(f"== {step.name}: not in shard {ctx.shard} (one cell, another shard's)", file=ctx.progress_stream)
            continue
        try:
            written = function(ctx) or []
        except KeyboardInterrupt:
            _interrupted(ctx, step, written_so_far)
            raise
        except Exception as exc:  # noqa: BLE001 - one failing step must not stop the others
            import traceback

            traceback.print_exc()
            failed.append(step.name)
            print(f"== {step.name}: FAILED after {time.perf_counter() - start:.1f} s: {exc}", file=ctx.progress_stream)
            continue
        written_so_far += [Path(p) for p in written]
        names = ", ".join(_shown(p) for p in written)
        print(f"== {step.name}: done in {time.perf_counter() - start:.1f} s  {names}", file=ctx.progress_stream)
    print(f"== total {time.perf_counter() - total:.1f} s" + (f"; failed: {', '.join(failed)}" if failed else ""),
          file=ctx.progress_stream)
    return 1 if failed else 0


def _shown(path) -> str:
    """A written file as the user finds it: relative to the current folder when under it."""
    path = Path(path).resolve()
    return str(path.relative_to(Path.cwd())) if path.is_relative_to(Path.cwd()) else str(path)


def _interrupted(ctx: RunContext, step: Step, written: list[Path]) -> None:
    """What an interrupted run leaves behind and how to go on."""
    lines = [f"\n== {step.name}: interrupted."]
    if written:
        lines.append(f"   complete files of the steps before it: {', '.join(_shown(p) for p in written)}")
    checkpoints = ctx.out / ".tmp-checkpoint"
    groups = len(list(checkpoints.glob("*.csv"))) if checkpoints.is_dir() else 0
    if groups:
        lines.append(f"   the IK step saved {groups} finished groups in {_shown(checkpoints)}: rerun the same "
                     "command with --resume to go on from there (the ik step alone: python -m bench ik --resume ...)")
    lines.append("   files of this step and of the steps after it were not written; the report shows the old ones "
                 "or 'not run yet' (rebuild it with python -m bench report)")
    print("\n".join(lines), file=ctx.progress_stream, flush=True)
