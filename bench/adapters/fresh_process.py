"""An adapter opened in a fresh Python process: numba's compile on the other core, or timed from an empty cache.

The child imports the same bench and reference_impl as this process (it starts in the folder
they were imported from), reads the robot spec as JSON from its command line, opens the adapter with the
given options and prints one JSON line: the value of the adapter attribute `report` (or null).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

_SCRIPT = ("import json, sys; from robots import RobotSpec; from bench.adapters import make_adapter; "
           "job = json.loads(sys.argv[1]); spec = RobotSpec.from_dict(job['spec']); "
           "adapter = make_adapter(job['name'], spec, **job['options']); "
           "print(json.dumps(getattr(adapter, job['report']) if job['report'] else None))")
_IMPORT_ROOT = Path(__file__).resolve().parents[2]  # the folder holding this bench package


def start(name: str, spec, options: dict | None = None, *, report: str = "", env: dict | None = None
          ) -> subprocess.Popen:
    """Start the child (stdout piped, stderr too); finish() reads its answer."""
    job = json.dumps({"name": name, "spec": spec.to_dict(), "options": options or {}, "report": report})
    return subprocess.Popen([sys.executable, "-c", _SCRIPT, job], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=_IMPORT_ROOT, env={**os.environ, **(env or {})})


def finish(child: subprocess.Popen):
    """The child's answer (the JSON value of its report attribute); RuntimeError with its stderr if it failed."""
    out, err = child.communicate()
    if child.returncode != 0:
        raise RuntimeError(f"the adapter's fresh process failed (exit {child.returncode}): {err[-2000:]}")
    return json.loads(out.strip().splitlines()[-1])
