"""The three modes of the tracking step, as solve(side, target, q) -> IKOutcome for run_track.

  converge     adapter.ik to a tolerance profile (max_iter, the step's time limit per call), warm-started
  step         adapter.ik_step: one differential step with the tick's dt (velocity limits where the
               library has them: pink, mink, PlaCo; the reference: one LM or one DLS step)
  closed_form  reference_impl.analytic.leg_ik on bench.robot_models.closed_form_leg (Kajita's leg):
               the exact answer, the error floor; its branch is the closed form's canonical one

A leg of fewer than six joints gets position-only targets (IKSettings.orientation False).
"""
from __future__ import annotations

import numpy as np

from ...adapters.base import IKOutcome, IKSettings

MODES = ("converge", "step", "closed_form")
# what the reference runs in each mode (the issue): the lecture's three methods, its LM and DLS steps
REFERENCE_METHODS = {"converge": ("newton", "lm", "dls"), "step": ("lm", "dls")}
CLOSED_FORM_LIBRARY, CLOSED_FORM_METHOD = "reference", "analytic"


def setting_label(mode: str, profile: str = "") -> str:
    """The `setting` column: "converge/<tolerance profile>", "step" or "closed_form"."""
    return f"{mode}/{profile}" if mode == "converge" else mode


def default_method(adapter, methods: tuple[str, ...]) -> str:
    """The adapter's default IK method: the default of its ik(method=...) when it is one of
    methods, else the first of methods."""
    import inspect

    default = inspect.signature(adapter.ik).parameters.get("method")
    default = getattr(default, "default", None)
    return default if default in methods else methods[0]


def converge_methods(adapter, all_methods: bool) -> tuple[str, ...]:
    """Iterative IK methods run in converge (the closed form has its own mode): every one, or the
    library's default (default_method); the reference always runs the lecture's three."""
    methods = tuple(m for m in adapter.ik_methods if m != "analytic")
    if all_methods or not methods:
        return methods
    if adapter.name == "reference":
        return tuple(m for m in REFERENCE_METHODS["converge"] if m in methods)
    return (default_method(adapter, methods),)


def step_methods(adapter) -> tuple[str, ...]:
    return tuple(getattr(adapter, "step_methods", ()))


def converge_solver(adapter, spec, method: str, tolerance, max_iter: int, time_limit: float):
    settings = {side: IKSettings(position_tol=tolerance.position_tol, rotation_tol=tolerance.rotation_tol,
                                 max_iter=max_iter, time_limit=time_limit, orientation=spec.full_pose(side))
                for side in spec.feet}

    def solve(side, target, q):
        return adapter.ik(target, spec.feet[side], q, settings[side], method)

    return solve


def step_solver(adapter, spec, method: str, dt: float):
    def solve(side, target, q):
        return adapter.ik_step(target, spec.feet[side], q, dt, method, orientation=spec.full_pose(side))

    return solve


def closed_form_solver(spec, joint_names):
    from reference_impl.analytic import leg_ik

    from ...robot_models import closed_form_leg

    geometry = {side: closed_form_leg(spec, side) for side in spec.feet}
    index = {name: i for i, name in enumerate(joint_names)}

    def solve(side, target, q):
        result = leg_ik(geometry[side], target, tol=1e-9)
        out = np.array(q, dtype=float)
        for joint, angle in result.q.items():
            out[index[joint]] = angle
        return IKOutcome(q=out, library_success=bool(result.success), iterations=0, message=result.message,
                         settings_used="closed form (reference_impl.analytic.leg_ik), canonical branch")

    return solve
