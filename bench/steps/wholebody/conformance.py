"""Floating-base conformance: each library that exposes them against the reference, on random
states (base anywhere, joints inside their limits): world FK of the soles, the soles' 6 × (6 + n)
Jacobians with the base's columns in world axes, the COM and the COM Jacobian.

Rows (wholebody_summary.csv, operation wholebody_conformance): the largest absolute difference
over the states, setting = the quantity, and a note "within 1e-12" or "ABOVE 1e-12"."""

from __future__ import annotations

import numpy as np

from reference_impl.rotation import rpy_to_matrix

from ...adapters.base import NotSupported
from ...adapters.wholebody.base import WholeBodyState
from ...results import summary_row
from .tables import CONFORMANCE

TOLERANCE = 1e-12
QUANTITIES = (("fk", "m"), ("frame_jacobian", ""), ("com", "m"), ("com_jacobian", ""))


def random_states(reference, n: int, seed: int) -> list[WholeBodyState]:
    rng = np.random.default_rng(seed)
    lower, upper = reference.body.robot.joint_limits
    states = []
    for _ in range(n):
        base = np.eye(4)
        base[:3, :3] = rpy_to_matrix(rng.uniform(-np.pi, np.pi, 3))
        base[:3, 3] = rng.normal(size=3)
        states.append(WholeBodyState(base, rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi))))
    return states


def conformance_rows(adapter, reference, spec, states, version: str) -> list[dict]:
    feet = list(spec.feet.values())
    quantities = {
        "fk": lambda a, s: a.fk(s, feet),
        "frame_jacobian": lambda a, s: np.stack([a.jacobian(s, f) for f in feet]),
        "com": lambda a, s: a.com(s),
        "com_jacobian": lambda a, s: a.com_jacobian(s),
    }
    rows = []
    for quantity, unit in QUANTITIES:
        kwargs = dict(library=adapter.name, library_version=version, robot=spec.name, operation=CONFORMANCE,
                      setting=quantity, metric="max_abs_diff_vs_reference", unit=unit)
        try:
            diff = max(float(np.abs(quantities[quantity](adapter, s) - quantities[quantity](reference, s)).max())
                       for s in states)
        except NotSupported as exc:
            rows.append(summary_row(value=np.nan, status=f"not supported: {exc}", **kwargs))
            continue
        except Exception as exc:  # noqa: BLE001 - a library that fails here gets a row, the step goes on
            message = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
            rows.append(summary_row(value=np.nan, status=f"error: {message}", **kwargs))
            continue
        rows.append(summary_row(value=diff, note=f"{'within' if diff <= TOLERANCE else 'ABOVE'} {TOLERANCE:g} "
                                                 f"({len(states)} states)", **kwargs))
    return rows
