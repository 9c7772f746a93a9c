"""`python -m bench`: run the benchmark steps and write results/.

    python -m bench run [--profile smoke|quick|full] [--robot op3 --robot my.urdf ...]
                        [--base LINK] [--feet LEFT RIGHT] [--library pinocchio ...] [--out results]
    python -m bench report [--out results]
    python -m bench conformance | timing | ik | lecture | fast_targets  [same options]   (one step)
    python -m bench list                 the robots, libraries, steps and profiles
    python -m bench run --shard K/N ...  this machine's share of the run's cells (bench/shard.py)
    python -m bench compare [OLD] [NEW]  two results folders (OLD: the committed results)
    python -m bench merge A B ... --out C   runs or shards into one results folder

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


from .profiles import DEFAULT_PROFILE, PROFILES, Profile  # noqa: F401 - re-exported for the steps


@dataclass
class RunContext:
    """What every step gets: where to write, which profile, robots, libraries and seed.

    robots are names that robots.get_robot_spec resolves (every robot of the run is
    resolved, and so registered, before the first step)."""

    out: Path
    profile: Profile
    robots: tuple[str, ...]
    libraries: tuple[str, ...]
    seed: int
    resume: bool = False
    shard: object = None  # bench.shard.Shard: this machine's share of the cells; None = all
    frames: tuple[str, ...] = ()  # fast_targets: links judged with the soles (--frames)
    progress_stream: object = field(default_factory=lambda: sys.stderr, repr=False)

    def specs(self):
        """The RobotSpec of each robot of the run."""
        from robots import get_robot_spec

        return [get_robot_spec(robot) for robot in self.robots]

    def metadata(self, step: str, **extra) -> dict:
        """Run metadata of a results file: the robots as discovered (base, feet, legs, nominal
        posture), so that the run can be reproduced from its results alone."""
        from .results import run_metadata

        shard = {"shard": str(self.shard)} if self.shard else {}
        return run_metadata(seed=self.seed, profile=self.profile.name, step=step,
                            extra={"robots": list(self.robots), "libraries": list(self.libraries),
                                   "robot_specs": {spec.name: spec.to_dict() for spec in self.specs()}, **shard,
                                   **extra})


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
        text = f"[{self.step}] {label}: {done}/{total}  {now - self.start:.0f} s"
        if self.tty:
            print("\r" + text.ljust(120)[:160], end="", file=self.stream, flush=True)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)


# -- steps -------------------------------------------------------------------------------


def step_conformance(ctx: RunContext) -> list[Path]:
    """Every library against every other on random configurations: the poses of every link,
    the soles' Jacobians, mass and COM → conformance.csv."""
    import pandas as pd

    from .conformance import COLUMNS, run_conformance
    from .results import write_table
    from .robot_models import reference_robot
    from .workloads import WorkloadSpec, generate

    if len(ctx.libraries) < 2:
        print(f"[conformance] compares libraries pairwise: it needs two or more, got {list(ctx.libraries)}; "
              "conformance.csv will have no rows", file=ctx.progress_stream)
    tables = []
    for spec in ctx.specs():
        Q = generate(WorkloadSpec("random_configs", spec.name, ctx.profile.conformance_configs, ctx.seed)).q
        links = reference_robot(spec.name).link_names
        owned = ctx.shard.libraries(spec.name, ctx.libraries) if ctx.shard else ctx.libraries
        tables.append(run_conformance(spec, list(ctx.libraries), Q, links, jacobian_frames=list(spec.feet.values()),
                                      keep_pair=lambda a, b, owned=owned: a in owned))
        print(f"[conformance] {spec.name}: {len(Q)} configurations, {len(links)} links, {len(tables[-1])} rows",
              file=ctx.progress_stream)
    path = ctx.out / "conformance.csv"
    table = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame(columns=COLUMNS)
    write_table(table, path, ctx.metadata("conformance", n_configs=ctx.profile.conformance_configs))
    return [path]


def step_timing(ctx: RunContext) -> list[Path]:
    """pytest-benchmark over bench/timing in a subprocess → timing.csv (+ the raw JSON)."""
    from .results import atomic_write_text, write_summary
    from .threads import THREADS
    from .timing.config import ENV_VAR, TimingConfig
    from .timing_results import load_timing, machine_info, timing_frame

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


def step_ik(ctx: RunContext) -> list[Path]:
    """The IK protocol on every workload → ik_runs.csv (per solve) and ik_summary.csv."""
    import pandas as pd

    from .adapters import make_adapter
    from .ik_protocol import RUN_COLUMNS, IKProtocolSettings, group_id, run_ik_protocol, summarize_runs
    from .results import adapter_library_version, summary_row, write_summary, write_table
    from .threads import THREADS, single_thread
    from .workloads import START_POLICIES, TARGET_FAMILIES, FamilyNotApplicable, WorkloadSpec, generate

    profile = ctx.profile
    settings = IKProtocolSettings(profiles=profile.ik_tolerance_profiles, time_limit=profile.ik_time_limit)
    runs_csv, summary_csv = ctx.out / profile.ik_runs_file, ctx.out / "ik_summary.csv"
    checkpoints = ctx.out / ".tmp-checkpoint"  # one CSV per finished group, each written atomically
    previous = _previous_runs(runs_csv, checkpoints, ctx) if ctx.resume else None

    def save_group(rows):
        write_table(pd.DataFrame(rows), checkpoints / f"{group_id(rows[0])}.csv", {"step": "ik checkpoint"},
                    RUNS_FLOAT_FORMAT)

    finished, status_rows = [], []
    with single_thread():  # torch too: every library on one core (bench/threads.py)
        for robot in ctx.robots:
            workloads = []
            for family in TARGET_FAMILIES:
                try:
                    workloads.append(generate(WorkloadSpec(family, robot, profile.ik_size(family), ctx.seed)))
                except FamilyNotApplicable as exc:
                    print(f"[ik {robot}] {family}: {exc}", file=ctx.progress_stream)
                    status_rows += [summary_row(library=name, library_version=adapter_library_version(name),
                                                robot=robot, operation="ik", workload=family, metric="success_rate",
                                                value=float("nan"), unit="%", status=str(exc).split(": ", 1)[1])
                                    for name in (ctx.shard.libraries(robot, ctx.libraries) if ctx.shard
                                                 else ctx.libraries)]
            libraries = {name: (lambda name=name, robot=robot: make_adapter(name, robot)) for name in ctx.libraries}
            progress = ProgressLine(f"ik {robot}", ctx.progress_stream)
            keep = ctx.shard.ik_groups(robot, ctx.libraries, [w.spec.family for w in workloads], START_POLICIES,
                                       settings.profiles) if ctx.shard else None
            runs, status = run_ik_protocol(robot, libraries, workloads, START_POLICIES, settings, ctx.seed,
                                           progress=progress, previous=previous, on_group_done=save_group,
                                           keep=keep)
            progress.close()
            finished.append(runs)
            status_rows += status
    runs = pd.concat(finished, ignore_index=True) if finished else pd.DataFrame(columns=list(RUN_COLUMNS))
    meta = ctx.metadata("ik", ik_settings=settings.__dict__ | {"profiles": list(settings.profiles)},
                        torch_threads=THREADS, workload_sizes=profile.ik_sizes())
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
    """The step's function (an import error is a bug of the suite, and propagates)."""
    module, _, function = step.target.partition(":")
    return getattr(importlib.import_module(module), function)


def run_steps(ctx: RunContext, steps) -> int:
    """Run steps in order; print elapsed time per step; 1 if any failed."""
    failed, written_so_far = [], []
    total = time.perf_counter()
    try:  # every step's function before any runs: a step that cannot be imported is a bug, said at once
        functions = [_resolve(step) for step in steps]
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


# -- command line ------------------------------------------------------------------------


def _listing() -> str:
    """Robots, libraries, steps and profiles, as `list` and --help show them."""
    from robots import default_robots, example_robot_data_names, robot_names

    from .adapters import ADAPTERS

    rows = [("robots (default)", ", ".join(default_robots())),
            ("robots (registered)", ", ".join(robot_names())),
            ("robots (example-robot-data)", ", ".join(example_robot_data_names())),
            ("robots (your own)", "any path to a .urdf or .xacro file"),
            ("libraries", ", ".join(ADAPTERS)),
            ("steps of run", ", ".join(s.name for s in STEPS)),
            ("profiles", ", ".join(f"{p.name}{' (default)' if p.name == DEFAULT_PROFILE else ''}"
                                   for p in PROFILES.values()))]
    return "\n".join(f"  {name + ':':<30}{value}" for name, value in rows)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n\n")[0],
                                     epilog="names:\n" + _listing(), formatter_class=argparse.RawDescriptionHelpFormatter)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--out", type=Path, default=Path("results"), help="results folder (default: ./results)")
    common.add_argument("--profile", choices=tuple(PROFILES), default=DEFAULT_PROFILE,
                        help="; ".join(f"{p.name}: {p.help}" for p in PROFILES.values()))
    common.add_argument("--full", dest="profile", action="store_const", const="full", help="the same as --profile full")
    common.add_argument("--robot", "--robots", dest="robots", action="extend", nargs="+", metavar="ROBOT",
                        help="a registered robot, an example-robot-data robot or a .urdf/.xacro path; repeatable "
                             "(default: the robots of robots/default_robots.toml)")
    common.add_argument("--base", metavar="LINK", help="the base link of the robot file given (default: found)")
    common.add_argument("--feet", nargs=2, metavar=("LEFT", "RIGHT"),
                        help="the two sole frames of the robot file given (default: found)")
    common.add_argument("--frames", nargs="+", metavar="LINK", default=(),
                        help="fast_targets: links whose batched FK is judged with the soles' (each robot: those it has)")
    common.add_argument("--library", "--libraries", dest="libraries", action="extend", nargs="+", metavar="LIB",
                        help="adapter names (default: all; unavailable ones give 'not installed'/'no GPU' rows)")
    common.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"workload seed (default {DEFAULT_SEED})")
    common.add_argument("--resume", action="store_true",
                        help="ik: reuse the finished groups of an interrupted run in the same --out")
    common.add_argument("--shard", metavar="K/N", help="run shard K of N of the run's cells (merge the N "
                        "folders with `merge`; bench/shard.py)")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the robots, libraries, steps and profiles the suite knows")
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


class UsageError(Exception):
    """A command line the suite cannot run; str() says what is wrong and what to give instead."""


def _resolve_robots(args, stream) -> tuple[str, ...]:
    """Resolve (discover) every robot asked for and print what was found; the names."""
    from robots import default_robots, resolve_robot, robot_names

    asked = list(dict.fromkeys(args.robots or default_robots()))
    overridden = [r for r in asked if r not in robot_names()] if (args.base or args.feet) else []
    if (args.base or args.feet) and len(overridden) != 1:
        raise UsageError("--base and --feet apply to one robot file: give exactly one --robot FILE (or "
                         f"example-robot-data name) with them; got {overridden or 'none'}")
    names = []
    for robot in asked:
        extra = {"base": args.base, "feet": tuple(args.feet) if args.feet else None} if robot in overridden else {}
        try:
            spec = resolve_robot(robot, **extra)
        except (ValueError, OSError) as exc:  # DiscoveryError, URDFError, unknown name: say it, no traceback
            named = robot in str(exc) or str(Path(robot).resolve()) in str(exc)  # the message names it already
            raise UsageError(f"--robot: {exc}" if named else f"--robot {robot}: {exc}") from None
        print(spec.summary(), file=stream)
        names.append(spec.name)
    return tuple(names)


def _frames(frames, robots) -> tuple[str, ...]:
    """--frames, each a link of at least one robot of the run (UsageError naming the others)."""
    from .robot_models import reference_robot

    links = {link for robot in robots for link in reference_robot(robot).link_names}
    unknown = [f for f in frames if f not in links]
    if unknown:
        raise UsageError(f"--frames: {', '.join(unknown)} is a link of no robot of the run")
    return tuple(frames)


def _context(args) -> RunContext:
    from .adapters import ADAPTERS
    from .shard import parse_shard

    try:
        shard = parse_shard(args.shard)
    except ValueError as exc:
        raise UsageError(str(exc)) from None

    unknown = sorted(set(args.libraries or ()) - set(ADAPTERS))
    if unknown:
        raise UsageError(f"unknown librar{'y' if len(unknown) == 1 else 'ies'} {', '.join(unknown)}; "
                         f"known: {', '.join(ADAPTERS)}")
    out = args.out.resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {args.out}: cannot create the results folder: {exc.strerror or exc}") from None
    robots = () if args.command == "report" else _resolve_robots(args, sys.stderr)  # report: the CSVs' robots
    return RunContext(out=out, profile=PROFILES[args.profile], robots=robots,
                      libraries=tuple(dict.fromkeys(args.libraries or ADAPTERS)), seed=args.seed,
                      resume=args.resume, shard=shard, frames=_frames(args.frames, robots))


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "list":
        print(_listing())
        return 0
    if args.command in ("compare", "merge"):
        return _compare_or_merge(args)
    try:
        ctx = _context(args)
    except UsageError as exc:
        print(f"python -m bench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    steps = STEPS if args.command == "run" else [s for s in STEPS if s.name == args.command]
    if args.command != "report":  # the report names the robots its CSVs hold
        print(f"profile {ctx.profile.name}, robots {', '.join(ctx.robots)}, libraries {', '.join(ctx.libraries)}, "
              f"seed {ctx.seed}, out {ctx.out}" + (f", shard {ctx.shard}" if ctx.shard else ""), file=ctx.progress_stream)
    try:
        return run_steps(ctx, steps)
    except KeyboardInterrupt:
        return 130
