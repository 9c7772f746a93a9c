"""Helpers shared by the lecture experiments: one leg of a robot, peers, timing, files.

A `Leg` is one leg of a registered robot loaded into its own reference
`Robot` (the solvers move the robot's state, so no experiment shares one).
Angles "about +y" are the lecture's sagittal convention (hip pitch −, knee +,
ankle pitch − for a bent leg); a joint whose URDF axis is −y (the OP3's
right hip pitch and knee, its left ankle pitch) has the opposite sign, and
`Leg.joint_angles_from_sagittal` / `Leg.sagittal` convert by the axis sign.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from reference_impl import Robot, load_robot
from robots import get_robot_spec
from robots import RobotSpec
from robots.spec import ROLES as LEG_JOINT_SUFFIXES

from ..results import run_metadata, write_table
from ..workloads import HIP_PITCH, KNEE, ANK_PITCH, nominal_configuration, world_axis

ROBOTS = ("textbook_biped", "op3")
PEERS = ("pinocchio", "placo", "pytorch_kinematics_cpu")  # IK through bench/adapters only
PITCH_ROLES = (HIP_PITCH, KNEE, ANK_PITCH)
PITCH_NAMES = ("hip_pitch", "knee", "ank_pitch")


@dataclass
class Leg:
    """One 6-DOF leg of a robot: its reference Robot, foot frame and joints."""

    spec: RobotSpec
    robot: Robot
    side: str

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def foot(self) -> str:
        return self.spec.feet[self.side]

    @property
    def joints(self) -> tuple[str, ...]:
        """hip_yaw … ank_roll (robots.registry.LEG_JOINT_SUFFIXES order)."""
        return self.spec.leg_joints[self.side]

    @property
    def columns(self) -> list[int]:
        """Positions of the leg's joints in robot.joint_names."""
        return [self.robot.joint_index(j) for j in self.joints]

    @property
    def pitch_signs(self) -> np.ndarray:
        """+1 where the hip-pitch / knee / ankle-pitch URDF axis is +y at the zero posture, else −1."""
        self.robot.forward_kinematics(np.zeros(self.robot.dof))
        return np.array([np.sign(world_axis(self.robot, self.joints[r])[1]) for r in PITCH_ROLES])

    def nominal(self) -> np.ndarray:
        """The robot's nominal (knees-bent) posture, full joint vector."""
        return nominal_configuration(self.robot, self.name)

    def sagittal_posture(self, pitch_deg: Sequence[float]) -> np.ndarray:
        """Full joint vector: this leg's hip pitch, knee, ankle pitch at pitch_deg about +y, all else 0."""
        q = np.zeros(self.robot.dof)
        cols = self.columns
        for role, angle in zip(PITCH_ROLES, self.joint_angles_from_sagittal(np.radians(pitch_deg))):
            q[cols[role]] = angle
        return q

    def joint_angles_from_sagittal(self, angles: Sequence[float]) -> np.ndarray:
        return np.asarray(angles, dtype=float) * self.pitch_signs

    def sagittal(self, q: np.ndarray) -> np.ndarray:
        """(hip pitch, knee, ankle pitch) of full vector q, about +y (rad)."""
        q = np.asarray(q, dtype=float)
        return q[[self.columns[r] for r in PITCH_ROLES]] * self.pitch_signs

    def foot_pose(self, q: np.ndarray) -> np.ndarray:
        self.robot.forward_kinematics(q)
        return self.robot.transform(self.foot)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6×6 Jacobian of the foot frame, columns hip_yaw … ank_roll (rows [v; ω], world axes)."""
        self.robot.forward_kinematics(q)
        J = self.robot.jacobian(self.foot)
        route = self.robot.route_joints(self.foot)
        return J[:, [route.index(j) for j in self.joints]]

    def leg_length(self) -> float:
        """Thigh + shank: |knee origin| + |ankle-pitch origin| (0.6 m textbook, 0.22015 m OP3)."""
        return float(sum(np.linalg.norm(self.robot.link(self._link_of(self.joints[r])).b)
                         for r in (KNEE, ANK_PITCH)))

    def _link_of(self, joint: str) -> str:
        return next(link.name for link in self.robot.links if link.joint_name == joint)


def make_leg(robot_name: str, side: str = "right") -> Leg:
    spec = get_robot_spec(robot_name)
    return Leg(spec, load_robot(spec.urdf), side)


def joint_columns(prefix: str = "dq_") -> list[str]:
    return [prefix + s for s in LEG_JOINT_SUFFIXES]


# -- peers ----------------------------------------------------------------------------
def open_adapters(names: Sequence[str], robot_name: str) -> list[tuple[str, object | None, str]]:
    """[(name, adapter or None, "" or why it cannot run)] for each name, never raising."""
    from ..adapters import AdapterUnavailable, make_adapter

    out = []
    for name in names:
        try:
            out.append((name, make_adapter(name, robot_name), ""))
        except AdapterUnavailable as exc:
            out.append((name, None, str(exc)))
        except Exception as exc:  # a library that fails to load is a table cell, not a crash
            out.append((name, None, f"error: {type(exc).__name__}: {exc}"))
    return out


def exception_text(exc: BaseException) -> str:
    return f"raised {type(exc).__name__}: {exc}"


# -- timing ---------------------------------------------------------------------------
def median_time_us(fn: Callable[[], object], repeats: int, number: int) -> float:
    """Median over `repeats` of the mean time of `number` calls, in µs (one warm-up call)."""
    fn()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - start) / number)
    return float(np.median(samples) * 1e6)


# -- files ----------------------------------------------------------------------------
def write_csv(frame: pd.DataFrame, out_dir: Path, name: str, quick: bool, extra: dict | None = None) -> Path:
    """results/<name>.csv and its metadata sidecar, atomically (bench.results)."""
    meta = run_metadata(seed=None, profile="quick" if quick else "full", step="lecture", extra=extra)
    return write_table(frame, Path(out_dir) / f"{name}.csv", meta)
