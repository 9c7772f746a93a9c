"""Whether the packages the benchmark needs are installed: the `bench` extra of the suite's own metadata.

Standard library only: `python -m bench` asks this before it imports anything else, so that an
install without the extra (`pip install .`) gets a line saying what to install, not an ImportError.
"""

from __future__ import annotations

import re
from importlib import metadata

DISTRIBUTION = "humanoid-leg-kinematics-bench"


def missing_requirements(extra: str = "bench") -> list[str]:
    """The distributions the suite's `extra` lists that are not installed here (the suite's own
    extras it names aside). Empty where the suite itself is not installed (a checkout put on
    sys.path by hand): there is no metadata to compare with."""
    try:
        requirements = metadata.requires(DISTRIBUTION) or []
    except metadata.PackageNotFoundError:
        return []
    missing = []
    for requirement in requirements:
        spec, _, marker = requirement.partition(";")
        if not re.search(rf"""extra\s*==\s*["']{re.escape(extra)}["']""", marker):
            continue
        name = re.match(r"[A-Za-z0-9._-]+", spec.strip()).group(0)
        if name == DISTRIBUTION:
            continue
        try:
            metadata.version(name)
        except metadata.PackageNotFoundError:
            missing.append(name)
    return missing


def install_hint(missing: list[str]) -> str:
    """The line `python -m bench` prints when the extra is incomplete."""
    return (f"python -m bench: error: the benchmark needs the suite's 'bench' extra, which is not installed here "
            f"(missing: {', '.join(missing)}); install it with: python -m pip install "
            f"'{DISTRIBUTION}[bench]' (from a checkout: python -m pip install '.[bench]')")
