"""One thread for every library during measurements.

Pinocchio, PlaCo, the reference paths and the numba kernels each run on one
core; torch would otherwise use every core for its batched calls. On the
project's shared 2-core machine two torch threads next to any other process
made pytorch-kinematics' batched IK ~30× slower (0.33 → 11 ms per target,
1000 targets), so every measuring step runs torch on one thread and records it.
"""

from __future__ import annotations

import contextlib

THREADS = 1


@contextlib.contextmanager
def single_thread():
    """torch on one thread for the duration (if torch is installed); yields its previous count."""
    try:
        import torch
    except ImportError:
        yield None
        return
    before = torch.get_num_threads()
    torch.set_num_threads(THREADS)
    try:
        yield before
    finally:
        torch.set_num_threads(before)


def use_single_thread() -> None:
    """torch on one thread from now on (if installed), for a process that only measures."""
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(THREADS)
