"""One thread for every library during measurements.

Pinocchio, PlaCo, the reference paths and the numba kernels each run on one
core; torch would otherwise use every core for its batched calls and compete
with every other process on the machine. So every measuring step runs torch on
one thread and records it (why: docs/lecture.md, "One thread while measuring").
"""

from __future__ import annotations

import contextlib

from ..adapters.pytorch_kinematics_adapter import set_torch_threads

THREADS = 1


@contextlib.contextmanager
def single_thread():
    """torch on one thread for the duration (if torch is installed); yields its previous count."""
    before = set_torch_threads(THREADS)
    try:
        yield before
    finally:
        if before is not None:
            set_torch_threads(before)


def use_single_thread() -> None:
    """torch on one thread from now on (if installed), for a process that only measures."""
    set_torch_threads(THREADS)
