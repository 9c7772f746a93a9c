"""Paired timing: callables measured in alternating rounds, so that drifts in machine load
hit every side alike. The mode the fast-path targets need beside pytest-benchmark's
calibrated rounds (bench/timing/conftest.py); the garbage collector is off while timing,
as the CLI runs pytest-benchmark (--benchmark-disable-gc).

    t = interleaved({"fast": f, "peer": g}, repeats=15)        # median s per call of each
    t = paired({"numba": f}, {"pinocchio": g, "torch": h}, 15)  # {(fast, peer): (t_fast, t_peer)}
    t = alternating_calls({"fast": f, "peer": g}, targets)     # s of each call, per input

Median of the rounds: robust to the rounds a shared machine slows down.
"""

from __future__ import annotations

import gc
import time
from contextlib import contextmanager

import numpy as np


@contextmanager
def gc_disabled():
    """The garbage collector off for the block (restored as it was)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def interleaved(callables: dict, repeats: int) -> dict[str, float]:
    """Median seconds per call of each callable: one warm-up call each, then `repeats`
    rounds in which they run in turn, nothing else between them."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    times = {name: [] for name in callables}
    with gc_disabled():
        for f in callables.values():
            f()
        for _ in range(repeats):
            for name, f in callables.items():
                start = time.perf_counter()
                f()
                times[name].append(time.perf_counter() - start)
    return {name: float(np.median(t)) for name, t in times.items()}


def paired(fast: dict, peers: dict, repeats: int) -> dict[tuple[str, str], tuple[float, float]]:
    """{(fast name, peer name): (fast's median s, peer's)}: each pair measured by
    `interleaved` on its own, the two alternating and nothing else between them."""
    return {(f, p): tuple(interleaved({f: fast[f], p: peers[p]}, repeats).values()) for f in fast for p in peers}


def alternating_calls(callables: dict, inputs) -> dict[str, np.ndarray]:
    """Seconds of each call f(x), for every x of inputs, the callables in turn on each x
    (one warm-up call each on the first input): {name: (len(inputs),) seconds}."""
    inputs = list(inputs)
    times = {name: np.empty(len(inputs)) for name in callables}
    with gc_disabled():
        if inputs:
            for f in callables.values():
                f(inputs[0])
        for i, x in enumerate(inputs):
            for name, f in callables.items():
                start = time.perf_counter()
                f(x)
                times[name][i] = time.perf_counter() - start
    return times
