"""Compiled closed-form leg IK (numba): analytic_batch.leg_branch compiled as it is, one target at a time."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload, register_jitable

from . import analytic_batch
from .fk_numba import INLINE, JIT

# -- closed-form leg IK -----------------------------------------------------------------------
# analytic_batch.leg_branch is compiled as it is; only its `select` (np.where on arrays)
# gets a scalar implementation here.
@overload(analytic_batch.select)
def _select_scalar(condition, a, b):
    def impl(condition, a, b):
        return a if condition else b
    return impl


register_jitable(analytic_batch._wrap)
_leg_branch = njit(**INLINE)(analytic_batch.leg_branch)


@njit(**JIT)
def _leg_ik_batch(g, T, q, branch, found, reachable):
    """analytic_batch.leg_ik_batch one target at a time: the same branches in the same
    order, stopping at the first reachable one within the limits."""
    for t in range(T.shape[0]):
        Tt = T[t]
        level_best = -1
        for b in range(8):
            angles, cos_knee = _leg_branch(g, Tt, (b & 4) != 0, (b & 2) != 0, (b & 1) != 0)
            finite = True
            limits = True
            for i in range(6):
                if not math.isfinite(angles[i]):
                    finite = False
                if not (g.lower[i] <= angles[i] <= g.upper[i]):
                    limits = False
            ok = finite and abs(cos_knee) <= 1.0 + analytic_batch.COS_SLACK
            level = 3 if (ok and limits) else (2 if ok else (1 if (limits and finite) else 0))
            if ok:
                reachable[t] = True
            if level > level_best:
                level_best = level
                branch[t] = b
                for i in range(6):
                    q[t, i] = angles[i]
            if level == 3:
                break
        found[t] = level_best


def leg_ik_batch(g: analytic_batch.LegConstants, targets) -> analytic_batch.FastLegIK:
    """analytic_batch.leg_ik_batch, compiled (the same results)."""
    T = np.ascontiguousarray(analytic_batch.as_targets(targets))
    n = len(T)
    q, branch = np.zeros((n, 6)), np.zeros(n, dtype=np.int64)
    found, reachable = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_)
    _leg_ik_batch(g, T, q, branch, found, reachable)
    within = ((q >= np.array(g.lower)) & (q <= np.array(g.upper))).all(axis=1)
    return analytic_batch.FastLegIK(q, found == 3, reachable, within, branch)

