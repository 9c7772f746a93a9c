"""One library in the control loop: every tick, both legs' IK from the previous tick's answer.

    track = run_track(solve, spec, joint_names, trajectory, start)
    track.Q[k], track.latency[k], track.iterations[k]; track.error ("" or what the library raised)

solve(side, target, q) -> IKOutcome is the mode (modes.py). Warm starts are handed over the same way
to every library: tick k starts from tick k − 1's answer (the nominal posture at tick 0), the
previous finite answer when a library returned NaN. Latency is the wall time of both legs' calls
through the public API (perf_counter), on one thread. A library that raises ends its trajectory
there: the tick carries the error and the step goes on with the next one. A track whose summed
latency passes budget_s (the profile's tracking_track_budget_s) stops there and says so (stopped).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from robots import SIDES


@dataclass
class Track:
    Q: np.ndarray           # (T, n) answers, reference joint order (NaN after an error)
    latency: np.ndarray     # (T,) s (NaN for ticks not run)
    iterations: np.ndarray  # (T,) steps both legs took (NaN for ticks not run)
    ticks_run: int          # ticks with an answer
    error: str = ""         # "error at tick k: <type>: <message>", or ""
    settings_used: str = ""
    stopped: str = ""       # "stopped after k of T ticks: ..." when the track ran out of budget


def leg_columns(spec, joint_names) -> dict[str, np.ndarray]:
    """{side: positions of the leg's joints in joint_names} (by name)."""
    index = {name: i for i, name in enumerate(joint_names)}
    return {side: np.array([index[j] for j in spec.leg_joints[side]], dtype=int) for side in SIDES}


def run_track(solve, spec, joint_names, trajectory, start: np.ndarray, budget_s: float = np.inf) -> Track:
    T, n = len(trajectory), len(joint_names)
    Q = np.full((T, n), np.nan)
    latency, iterations = np.full(T, np.nan), np.full(T, np.nan)
    legs = leg_columns(spec, joint_names)
    q = np.array(start, dtype=float)
    settings_used = ""
    clock = time.perf_counter
    for k in range(T):
        q_next, steps = q.copy(), 0
        began = clock()
        try:
            for side in SIDES:
                out = solve(side, trajectory.targets[side][k], q)
                q_next[legs[side]] = np.asarray(out.q, dtype=float)[legs[side]]
                steps += int(out.iterations)
                settings_used = settings_used or out.settings_used
        except Exception as exc:  # noqa: BLE001 - a library that throws gives rows carrying the error
            latency[k] = clock() - began
            message = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
            return Track(Q, latency, iterations, k, f"error at tick {k}: {message}", settings_used)
        latency[k] = clock() - began
        Q[k], iterations[k] = q_next, steps
        if np.all(np.isfinite(q_next)):
            q = q_next
        if k + 1 < T and np.nansum(latency) > budget_s:
            return Track(Q, latency, iterations, k + 1, "", settings_used,
                         f"stopped after {k + 1} of {T} ticks: summed latency over the track budget {budget_s:g} s")
    return Track(Q, latency, iterations, T, "", settings_used)
