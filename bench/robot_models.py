"""The models the benchmark builds from a RobotSpec, built once per process.

    robot = reference_robot("op3")                 # reference_impl.Robot of the spec's clean URDF
    geo = closed_form_leg("op3", "left")           # reference_impl.analytic.LegGeometry
    why = closed_form_unavailable("g1")            # "" or "not applicable: <why>"

The closed-form leg IK (Kajita's IK_leg, made exact in reference_impl.analytic)
applies to a leg of Kajita's structure: six revolute joints hip yaw (z), roll (x),
pitch (y), knee (y), ankle pitch (y), roll (x), hip axes meeting, ankle axes
meeting, within reference_impl.analytic.STRUCTURE_TOL. It is detected by reading
the leg (LegGeometry.from_robot); a leg of another structure gets the reason.
"""
from __future__ import annotations

from functools import lru_cache

from reference_impl import Robot, load_robot
from reference_impl.analytic import LegGeometry
from robots import SIDES, RobotSpec, get_robot_spec, register


class ClosedFormNotApplicable(ValueError):
    """The robot's leg is not of the structure the closed form assumes; str() is the table's status."""


def robot_name(robot: str | RobotSpec) -> str:
    """The name of a robot given by name or by spec (a spec built by hand is registered under it)."""
    if isinstance(robot, RobotSpec):
        if get_robot_spec_or_none(robot.name) is not robot:
            register(robot)
        return robot.name
    return robot


def get_robot_spec_or_none(name: str) -> RobotSpec | None:
    try:
        return get_robot_spec(name)
    except ValueError:
        return None


def reference_robot(robot: str | RobotSpec) -> Robot:
    """The reference Robot of a robot (cached per name: use it for FK, not as a solver's state)."""
    return _reference_robot(robot_name(robot))


@lru_cache(maxsize=None)
def _reference_robot(robot: str) -> Robot:
    return load_robot(get_robot_spec(robot).urdf)


@lru_cache(maxsize=None)
def _closed_form(robot: str, side: str) -> LegGeometry | str:
    spec = get_robot_spec(robot)
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    if side not in spec.feet or side not in spec.leg_joints:
        return f"not applicable: the robot has no {side} leg"
    try:
        return LegGeometry.from_robot(load_robot(spec.urdf), spec.feet[side], spec.leg_joints[side])
    except ValueError as exc:
        return f"not applicable: {side} leg: {exc}"


def closed_form_leg(robot: str | RobotSpec, side: str) -> LegGeometry:
    """The closed form's geometry of one leg; ClosedFormNotApplicable saying why when it has none."""
    geo = _closed_form(robot_name(robot), side)
    if isinstance(geo, str):
        raise ClosedFormNotApplicable(geo)
    return geo


def closed_form_unavailable(robot: str | RobotSpec) -> str:
    """"" when both legs of robot have the closed form's structure, else the first reason."""
    name = robot_name(robot)
    return next((geo for geo in (_closed_form(name, s) for s in SIDES) if isinstance(geo, str)), "")
