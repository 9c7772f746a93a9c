"""The registry of measures: one function per `measure` of fast_targets.toml."""

from __future__ import annotations

from .ik import (analytic_rate, analytic_round_trip, analytic_unreachable, lm_latency, lm_success, lm_time,
                 restart_success, restart_time, single_solve, tracking_latency)
from .kinematics import fk_batch, fk_deviation, jacobian_batch, jacobian_deviation, single_call

MEASURES = {f.__name__: f for f in (
    fk_deviation, jacobian_deviation, fk_batch, jacobian_batch, single_call, analytic_rate, analytic_round_trip,
    analytic_unreachable, lm_success, lm_time, lm_latency, restart_success, restart_time, single_solve,
    tracking_latency)}
