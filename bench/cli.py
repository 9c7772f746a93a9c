"""`python -m bench`: run the benchmark steps and write results/.

    python -m bench run [--full] [--robots op3 ...] [--libraries pinocchio ...] [--out results]
    python -m bench report [--out results]
    python -m bench conformance | timing | ik | lecture  [same options]   (one step)
    python -m bench run --shard K/N ...     (this machine's share of the run, bench/shard.py)
    python -m bench compare [OLD] [NEW]     (two results folders; OLD: the committed results)
    python -m bench merge A B ... --out C   (runs or shards into one results folder)

`run` does every step of STEPS in order; a step that fails is reported and
the others still run (exit status 1). Each step prints its elapsed time; the
long ones show progress. A step is one line of STEPS: a name, the function
"module:function" (imported only when the step runs, so `report` never
imports torch), and a help text. The function takes the RunContext and
returns the paths it wrote.
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]
RUNS_FLOAT_FORMAT = "%.10g"  # per-solve errors and times: 10 significant digits are plenty
DEFAULT_SEED = 20240601


# -- profiles: every size and budget of a run, as data ---------------------------------


@dataclass(frozen=True)
class Profile:
    """Sizes and budgets of one run profile."""

    name: str
    conformance_configs: int
    ik_reachable: int  # targets per library/method/start policy/tolerance profile
    ik_near_singular: int  # per near-singular family
    ik_unreachable: int
    ik_tolerance_profiles: tuple[str, ...]
    ik_time_limit: float  # s per solve
    ik_robots: tuple[str, ...] | None  # None: every requested robot
    timing_robots: tuple[str, ...] | None
    timing_budget_s: float  # measuring time per benchmark
    timing_min_rounds: int
    timing_max_rounds: int
    batch_sizes: tuple[int, ...] = (1, 100, 10_000)
    # robots whose IK workloads are smaller than the profile's: (robot, reachable, near-singular, unreachable)
    ik_smaller: tuple[tuple[str, int, int, int], ...] = ()
    ik_runs_file: str = "ik_runs.csv"  # the full profile's per-solve table is gzip-compressed (~10x)

    @property
    def quick(self) -> bool:
        return self.name == "quick"

    def ik_sizes(self, robot: str) -> dict[str, int]:
        """Targets per IK workload of robot: reachable, near_singular (each of its families), unreachable."""
        sizes = (self.ik_reachable, self.ik_near_singular, self.ik_unreachable)
        sizes = next((tuple(row[1:]) for row in self.ik_smaller if row[0] == robot), sizes)
        return {"reachable": sizes[0], "near_singular": sizes[1], "unreachable": sizes[2]}


PROFILES = {
    "quick": Profile(
        name="quick",
        conformance_configs=200,
        ik_reachable=1000,
        ik_near_singular=50,
        ik_unreachable=50,
        ik_tolerance_profiles=("default",),
        ik_time_limit=1.0,
        ik_robots=("op3",),
        timing_robots=("op3",),
        timing_budget_s=0.2,
        timing_min_rounds=3,
        timing_max_rounds=1000,
    ),
    "full": Profile(
        name="full",
        conformance_configs=2000,
        ik_reachable=10_000,
        ik_near_singular=1000,
        ik_unreachable=1000,
        ik_tolerance_profiles=("strict", "default", "loose"),
        ik_time_limit=1.0,
        ik_robots=None,
        timing_robots=None,
        timing_budget_s=1.0,
        timing_min_rounds=5,
        timing_max_rounds=10_000,
        ik_runs_file="ik_runs.csv.gz",
        # the textbook biped "where cheap": at the quick sizes (its recursive reference
        # solvers, ~10 ms per solve, would otherwise add about an hour)
        ik_smaller=(("textbook_biped", 1000, 50, 50),),
    ),
}


@dataclass
class RunContext:
    """What every step gets: where to write, which profile, robots, libraries and seed."""

    out: Path
    profile: Profile
    robots: tuple[str, ...]
    libraries: tuple[str, ...]
    seed: int
    resume: bool = False
    robots_given: bool = False  # --robots on the command line overrides the profile's per-step robots
    shard: object = None  # bench.shard.Shard: this machine's share of the cells; None = all
    progress_stream: object = field(default_factory=lambda: sys.stderr, repr=False)

    def robots_for(self, per_step: tuple[str, ...] | None) -> tuple[str, ...]:
        if self.robots_given or per_step is None:
            return self.robots
        return tuple(r for r in self.robots if r in per_step)

    def metadata(self, step: str, **extra) -> dict:
        from .results import run_metadata

        shard = {"shard": str(self.shard)} if self.shard else {}
        return run_metadata(seed=self.seed, profile=self.profile.name, step=step,
                            extra={"robots": list(self.robots), "libraries": list(self.libraries), **shard, **extra})


class ProgressLine:
    """One updating status line (\\r on a terminal, a line every 10 s otherwise)."""

    def __init__(self, step: str, stream=None):
        self.step, self.stream = step, stream or sys.stderr
        self.start = time.perf_counter()
        self.last = 0.0
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, done: int, total: int, label: str) -> None:
        now = time.perf_counter()
        if now - self.last < (0.2 if self.tty else 10.0) and done < total:
            return
        self.last = now
        text = f"[{self.step}] {done}/{total} {label}  {now - self.start:.0f} s"
        if self.tty:
            print("\r" + text.ljust(100)[:120], end="", file=self.stream, flush=True)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)


# -- steps -------------------------------------------------------------------------------


def step_conformance(ctx: RunContext) -> list[Path]:
    """Every library against every other on random configurations → conformance.csv."""
    import pandas as pd

    from robots import get_robot_spec

    from .conformance import run_conformance
    from .results import write_table
    from .workloads import WorkloadSpec, generate

    tables = []
    for robot in ctx.robots:
        spec = get_robot_spec(robot)
        Q = generate(WorkloadSpec("random_configs", robot, ctx.profile.conformance_configs, ctx.seed)).q
        owned = ctx.shard.libraries(robot, ctx.libraries) if ctx.shard else ctx.libraries
        tables.append(run_conformance(spec, list(ctx.libraries), Q, list(spec.feet.values()),
                                      keep_pair=lambda a, b, owned=owned: a in owned))
        print(f"[conformance] {robot}: {len(Q)} configurations, {len(tables[-1])} rows", file=ctx.progress_stream)
    path = ctx.out / "conformance.csv"
    write_table(pd.concat(tables, ignore_index=True), path,
                ctx.metadata("conformance", n_configs=ctx.profile.conformance_configs))
    return [path]


def step_timing(ctx: RunContext) -> list[Path]:
    """pytest-benchmark over bench/timing in a subprocess → timing.csv (+ the raw JSON)."""
    from .results import atomic_write_text, write_summary
    from .threads import THREADS
    from .timing.config import ENV_VAR, TimingConfig
    from .timing_results import load_timing, machine_info, timing_frame

    robots = ctx.robots_for(ctx.profile.timing_robots)
    work = ctx.out / ".tmp-timing"
    work.mkdir(parents=True, exist_ok=True)
    raw, status = work / "benchmark.json", work / "status.json"
    for stale in (raw, status):
        stale.unlink(missing_ok=True)
    config = TimingConfig(
        robots=robots, libraries=ctx.libraries, batch_sizes=ctx.profile.batch_sizes,
        budget_s=ctx.profile.timing_budget_s, min_rounds=ctx.profile.timing_min_rounds,
        max_rounds=ctx.profile.timing_max_rounds, seed=ctx.seed, status_file=str(status),
        cells=tuple((r, lib) for r in robots for lib in ctx.shard.libraries(r, ctx.libraries)) if ctx.shard else None,
    )
    if config.cells == ():  # a shard without timing cells: an empty table, no pytest run
        work.rmdir()
        return [write_summary(timing_frame({}), ctx.out / "timing.csv",
                              ctx.metadata("timing", timing_config=json.loads(config.to_env())))]
    command = [
        sys.executable, "-m", "pytest", "bench/timing", "-p", "no:cacheprovider",
        "-o", "python_files=bench_*.py", "--benchmark-disable-gc", f"--benchmark-json={raw}",
        "--benchmark-columns=median,iqr,rounds,iterations", "--benchmark-sort=fullname", "-q",
    ]  # fmt: skip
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


def step_ik(ctx: RunContext) -> list[Path]:
    """The IK protocol on every workload → ik_runs.csv (per solve) and ik_summary.csv."""
    import pandas as pd

    from .adapters import make_adapter
    from .ik_protocol import RUN_COLUMNS, IKProtocolSettings, group_id, run_ik_protocol, summarize_runs
    from .results import write_summary, write_table
    from .threads import THREADS, single_thread
    from .workloads import START_POLICIES, TARGET_FAMILIES, WorkloadSpec, generate

    profile = ctx.profile
    settings = IKProtocolSettings(profiles=profile.ik_tolerance_profiles, time_limit=profile.ik_time_limit)
    runs_csv, summary_csv = ctx.out / profile.ik_runs_file, ctx.out / "ik_summary.csv"
    checkpoints = ctx.out / ".tmp-checkpoint"  # one CSV per finished group, each written atomically
    previous = _previous_runs(runs_csv, checkpoints, ctx) if ctx.resume else None

    def save_group(rows):
        write_table(pd.DataFrame(rows), checkpoints / f"{group_id(rows[0])}.csv", {"step": "ik checkpoint"},
                    RUNS_FLOAT_FORMAT)

    finished, status_rows = [], []
    robots = ctx.robots_for(profile.ik_robots)
    with single_thread():  # torch too: every library on one core (bench/threads.py)
        for robot in robots:
            sizes = profile.ik_sizes(robot)
            workloads = [generate(WorkloadSpec(family, robot, sizes.get(family, sizes["near_singular"]), ctx.seed))
                         for family in TARGET_FAMILIES]
            libraries = {name: (lambda name=name, robot=robot: make_adapter(name, robot)) for name in ctx.libraries}
            progress = ProgressLine(f"ik {robot}", ctx.progress_stream)
            keep = ctx.shard.ik_groups(robot, ctx.libraries, TARGET_FAMILIES, START_POLICIES,
                                       settings.profiles) if ctx.shard else None
            runs, status = run_ik_protocol(robot, libraries, workloads, START_POLICIES, settings, ctx.seed,
                                           progress=progress, previous=previous, on_group_done=save_group,
                                           keep=keep)
            progress.close()
            finished.append(runs)
            status_rows += status
    runs = pd.concat(finished, ignore_index=True) if finished else pd.DataFrame(columns=list(RUN_COLUMNS))
    meta = ctx.metadata("ik", ik_settings=settings.__dict__ | {"profiles": list(settings.profiles)},
                        torch_threads=THREADS, workload_sizes={robot: profile.ik_sizes(robot) for robot in robots})
    write_table(runs, runs_csv, meta, RUNS_FLOAT_FORMAT)
    write_summary(summarize_runs(runs, settings, status_rows), summary_csv, meta)
    for other in {p.ik_runs_file for p in PROFILES.values()} - {runs_csv.name}:
        (ctx.out / other).unlink(missing_ok=True)  # the other profile's per-solve table: an older run
    shutil.rmtree(checkpoints, ignore_errors=True)
    return [runs_csv, summary_csv]


def _previous_runs(runs_csv: Path, checkpoints: Path, ctx: RunContext):
    """Rows to resume from: the last complete ik_runs file, then the checkpoints (later wins)."""
    import pandas as pd

    from .ik_protocol import RUN_TEXT_COLUMNS
    from .results import read_table

    sources = ([runs_csv] if runs_csv.is_file() else []) + sorted(checkpoints.glob("*.csv"))
    if not sources:
        return None
    previous = pd.concat([read_table(p, text_columns=RUN_TEXT_COLUMNS) for p in sources], ignore_index=True)
    print(f"[ik] resuming: {len(previous)} solves from {len(sources)} file(s)", file=ctx.progress_stream)
    return previous


def _environ() -> dict:
    import os

    env = dict(os.environ)
    env["PYTHONPATH"] = str(PROJECT_ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


@dataclass(frozen=True)
class Step:
    name: str
    target: str  # "module:function(ctx) -> list[Path]", imported when the step runs
    help: str


STEPS = (
    Step("conformance", "bench.cli:step_conformance", "every library against every other (conformance.csv)"),
    Step("timing", "bench.cli:step_timing", "pytest-benchmark FK/Jacobian/IK/batch timings (timing.csv)"),
    Step("ik", "bench.cli:step_ik", "IK protocol over the workloads (ik_runs.csv, ik_summary.csv)"),
    Step("lecture", "bench.lecture:run_step", "the lecture's experiments and figures"),
    Step("fast_targets", "bench.fast_targets:run_step", "fast-path targets side by side (fast_targets.csv)"),
    Step("report", "bench.report:run_step", "REPORT.md and plots from the CSVs"),
)


def _resolve(step: Step):
    """The step's function, or None when its module is not written yet."""
    module, _, function = step.target.partition(":")
    try:
        return getattr(importlib.import_module(module), function)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            return None
        raise
    except AttributeError:
        return None


def run_steps(ctx: RunContext, steps) -> int:
    """Run steps in order; print elapsed time per step; 1 if any failed."""
    failed = []
    total = time.perf_counter()
    for step in steps:
        start = time.perf_counter()
        print(f"== {step.name}: {step.help}", file=ctx.progress_stream, flush=True)
        function = _resolve(step)
        if ctx.shard and not ctx.shard.runs_step(step.name):
            print(f"== {step.name}: not in shard {ctx.shard} (one cell, another shard's)", file=ctx.progress_stream)
            continue
        if function is None:
            print(f"== {step.name}: skipped ({step.target} not available yet)", file=ctx.progress_stream)
            continue
        try:
            written = function(ctx) or []
        except KeyboardInterrupt:
            print(f"\n== {step.name}: interrupted; files already written are complete", file=ctx.progress_stream)
            raise
        except Exception as exc:  # noqa: BLE001 - one failing step must not stop the others
            import traceback

            traceback.print_exc()
            failed.append(step.name)
            print(f"== {step.name}: FAILED after {time.perf_counter() - start:.1f} s: {exc}", file=ctx.progress_stream)
            continue
        names = ", ".join(str(Path(p).relative_to(ctx.out)) if Path(p).is_relative_to(ctx.out) else str(p)
                          for p in written)
        print(f"== {step.name}: done in {time.perf_counter() - start:.1f} s  {names}", file=ctx.progress_stream)
    print(f"== total {time.perf_counter() - total:.1f} s" + (f"; failed: {', '.join(failed)}" if failed else ""),
          file=ctx.progress_stream)
    return 1 if failed else 0


# -- command line ------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n\n")[0])
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--out", type=Path, default=Path("results"), help="results folder (default: ./results)")
    common.add_argument("--full", action="store_true", help="the full profile (default: quick)")
    common.add_argument("--robots", nargs="+", metavar="ROBOT", help="robots (default: all; quick runs "
                        "timing and IK on op3 only unless robots are given)")
    common.add_argument("--libraries", nargs="+", metavar="LIB", help="adapter names (default: all registered; "
                        "unavailable ones give 'not run' rows)")
    common.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"workload seed (default {DEFAULT_SEED})")
    common.add_argument("--resume", action="store_true", help="ik: reuse finished groups of an interrupted run")
    common.add_argument("--shard", metavar="K/N", help="run shard K of N of the run's cells (merge the N "
                        "folders with `merge`; bench/shard.py)")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("run", parents=[common], help="every step: " + ", ".join(s.name for s in STEPS))
    for step in STEPS:
        sub.add_parser(step.name, parents=[common], help=step.help)
    _add_compare_merge(sub)
    return parser


def _add_compare_merge(sub) -> None:
    from .compare import DEFAULT_FACTOR

    compare = sub.add_parser("compare", help="compare two results folders (OLD default: results/ at git HEAD)")
    compare.add_argument("folders", nargs="*", type=Path, metavar="[OLD] NEW",
                         help="NEW alone: compared with the committed results; none: ./results with them")
    compare.add_argument("--rev", default="HEAD", help="git revision whose results/ is OLD when OLD is not given")
    compare.add_argument("--factor", type=float, default=DEFAULT_FACTOR,
                         help=f"a time or deviation changes beyond this ratio (default {DEFAULT_FACTOR})")
    compare.add_argument("--out", type=Path, help="where compare.md/.csv go (default: NEW/compare)")
    compare.add_argument("--fail-on-regression", action="store_true",
                         help="exit status 1 when a case got slower or less accurate beyond the noise")
    merge = sub.add_parser("merge", help="merge runs or shards into one results folder and rebuild the report")
    merge.add_argument("folders", nargs="+", type=Path, metavar="FOLDER", help="results folders of runs or shards")
    merge.add_argument("--out", type=Path, required=True, help="the merged results folder (new or empty)")


def _compare_or_merge(args) -> int:
    if args.command == "compare":
        from .compare import main_compare

        return main_compare(args.folders, rev=args.rev, factor=args.factor, out=args.out,
                            fail_on_regression=args.fail_on_regression)
    from .merge import main_merge

    return main_merge(args.folders, args.out)


def _context(args) -> RunContext:
    from robots import robot_names

    from .adapters import ADAPTERS

    for kind, given, known in (("robot", args.robots, robot_names()), ("library", args.libraries, tuple(ADAPTERS))):
        unknown = sorted(set(given or ()) - set(known))
        if unknown:
            raise SystemExit(f"unknown {kind}(s) {unknown}; known: {', '.join(known)}")
    return RunContext(
        out=args.out.resolve(),
        profile=PROFILES["full" if args.full else "quick"],
        robots=tuple(args.robots or robot_names()),
        libraries=tuple(args.libraries or ADAPTERS),
        seed=args.seed,
        resume=args.resume,
        robots_given=bool(args.robots),
        shard=_shard(args.shard),
    )


def _shard(text):
    """--shard K/N → bench.shard.Shard (None without the flag); a malformed value stops the run."""
    from .shard import parse_shard

    try:
        return parse_shard(text)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command in ("compare", "merge"):
        return _compare_or_merge(args)
    ctx = _context(args)
    ctx.out.mkdir(parents=True, exist_ok=True)
    steps = STEPS if args.command == "run" else [s for s in STEPS if s.name == args.command]
    print(f"profile {ctx.profile.name}, robots {', '.join(ctx.robots)}, seed {ctx.seed}, out {ctx.out}"
          + (f", shard {ctx.shard}" if ctx.shard else ""), file=ctx.progress_stream)
    try:
        return run_steps(ctx, steps)
    except KeyboardInterrupt:
        return 130
