"""numba's first-call compile times, measured in a fresh process."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .case import RobotCase, Rows, Unavailable
from .targets import NUMBA


def compile_seconds(spec) -> dict[str, float]:
    """Seconds of each numba kernel's first call, in a fresh Python process with an empty numba
    cache (this process and numba's on-disk cache may hold them already, which would time a
    load, not a compile): the reference_fast_numba adapter's compile_seconds for spec."""
    import json
    import os
    import subprocess
    import tempfile

    script = ("import json, sys; from robots import RobotSpec; from bench.adapters import make_adapter; "
              "spec = RobotSpec.from_dict(json.loads(sys.stdin.read())); "
              f"print(json.dumps(make_adapter({NUMBA!r}, spec).compile_seconds))")
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as empty_cache:
        done = subprocess.run([sys.executable, "-c", script], input=json.dumps(spec.to_dict()), capture_output=True,
                              text=True, check=False, cwd=Path(__file__).resolve().parents[1],
                              env={**os.environ, "NUMBA_CACHE_DIR": empty_cache})
    if done.returncode != 0:
        raise RuntimeError(f"measuring numba's compile times in a fresh process failed: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compile_rows(rows: Rows, case: RobotCase) -> None:
    try:
        case.adapter(NUMBA)
    except Unavailable as exc:
        rows.info(NUMBA, case.name, "compile", "compile_time", np.nan, "s", status=str(exc))
        return
    times = compile_seconds(case.spec)
    for kernel, seconds in times.items():
        rows.info(NUMBA, case.name, "compile", "compile_time", seconds, "s", method=kernel,
                  note="first call in a fresh process with an empty numba cache (a compile; later processes load the "
                       "cache): outside every timing")
    rows.info(NUMBA, case.name, "compile", "compile_time", sum(times.values()), "s", method="total",
              note="every kernel above")
