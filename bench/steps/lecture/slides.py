"""The lecture's slide figures a robot reproduces, from its data (the [lecture] table of a
registered robot's robots/<name>/robot.toml); robots without one have none.

    lecture_figures(spec)   {"foot_lift_speeds": [...], "sweep_direction": [...], ...} or {}

Keys (all optional): foot_lift_speeds (rad/s, hip pitch, knee, ankle pitch at the slide's
bent posture); sweep_direction (a 3-vector in the base frame) and sweep_distance (m) of
the Newton-vs-LM figure.
"""
from __future__ import annotations

import tomllib
from functools import lru_cache

from robots import ROBOTS_DIR, RobotSpec, robot_names

KEYS = ("foot_lift_speeds", "sweep_direction", "sweep_distance")


@lru_cache(maxsize=None)
def _registered_figures(name: str) -> dict:
    path = ROBOTS_DIR / name / "robot.toml"
    with path.open("rb") as f:
        figures = tomllib.load(f).get("lecture", {})
    unknown = sorted(set(figures) - set(KEYS))
    if unknown:
        raise ValueError(f"{path}: [lecture] has unknown key(s) {', '.join(unknown)}; known: {', '.join(KEYS)}")
    return figures


def lecture_figures(spec: RobotSpec) -> dict:
    """The [lecture] table of a registered robot's robot.toml ({} for any other robot)."""
    if spec.name not in robot_names() or spec.source.parent != ROBOTS_DIR / spec.name:
        return {}
    return dict(_registered_figures(spec.name))
