"""Helpers shared by the lecture experiments: one leg of a robot, peers, timing, files.

A `Leg` is one leg of any robot (its RobotSpec) loaded into its own reference
`Robot` (the solvers move the robot's state, so no experiment shares one). Its
joints are reached by the lecture's roles (spec.leg_roles: hip_pitch, knee,
ank_pitch, ...); an experiment that needs a role the leg lacks reports
`Leg.lacks(...)` ("not applicable: ...") instead of running. Angles "about +y"
are the lecture's sagittal convention (hip pitch −, knee +, ankle pitch − for a
bent leg); a joint whose URDF axis is −y at the zero posture has the opposite
sign, and `Leg.sagittal_posture` / `Leg.sagittal` convert by the axis sign.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from reference_impl import Robot, load_robot
from reference_impl.singularity import STRAIGHT_KNEE, applicable_families, leg_posture_distances
from robots import RobotSpec, get_robot_spec
from robots.spec import ROLES

from ...adapters import IKSettings
from ...results import run_metadata, write_table
from ...workloads import nominal_configuration, world_axis

PITCH_ROLES = ("hip_pitch", "knee", "ank_pitch")  # the sagittal joints of the lecture's figures


@dataclass
class Leg:
    """One leg of a robot: its reference Robot, foot frame, joints and their roles."""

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
        """The leg's movable joints, hip to foot (spec.leg_joints)."""
        return self.spec.leg_joints[self.side]

    @property
    def roles(self) -> dict[str, str]:
        """role -> joint for the roles the leg has (spec.leg_roles)."""
        return dict(self.spec.leg_roles[self.side])

    @property
    def columns(self) -> list[int]:
        """Positions of the leg's joints in robot.joint_names."""
        return [self.robot.joint_index(j) for j in self.joints]

    @property
    def full_pose(self) -> bool:
        """6-D pose targets (≥ 6 joints), else position-only targets (spec.full_pose)."""
        return self.spec.full_pose(self.side)

    def column(self, role: str) -> int:
        """Position in robot.joint_names of the joint playing role."""
        return self.robot.joint_index(self.roles[role])

    def lacks(self, roles: Sequence[str]) -> str:
        """"" when the leg has every role of roles, else "not applicable: <which it lacks>"."""
        missing = [r for r in roles if r not in self.roles]
        if not missing:
            return ""
        return (f"not applicable: the {self.side} leg of {self.name} has no {' or '.join(missing)} joint "
                f"(its {self.spec.leg_dof(self.side)} joints play {', '.join(self.roles) or 'no role of the lecture'})")

    @cached_property
    def pitch_signs(self) -> dict[str, float]:
        """role -> +1 where the pitch joint's URDF axis is +y at the zero posture, −1 where −y."""
        self.robot.forward_kinematics(np.zeros(self.robot.dof))
        return {r: float(np.sign(world_axis(self.robot, self.roles[r])[1])) for r in PITCH_ROLES if r in self.roles}

    def nominal(self) -> np.ndarray:
        """The robot's nominal (knees-bent) posture, full joint vector."""
        return nominal_configuration(self.robot, self.name)

    def sagittal_posture(self, pitch_deg: Sequence[float]) -> np.ndarray:
        """Full joint vector: the nominal posture with this leg's hip pitch, knee, ankle pitch at
        pitch_deg about +y (a pitch joint the leg lacks is skipped)."""
        q = self.nominal()
        for role, angle in zip(PITCH_ROLES, np.radians(pitch_deg)):
            if role in self.roles:
                q[self.column(role)] = angle * self.pitch_signs[role]
        return q

    def bend_sign(self) -> float:
        """+1 where the nominal posture bends the knee the lecture's way (knee + about +y), −1 where
        it bends it the other way (a knee whose limits allow only that, a base x pointing back)."""
        if "knee" not in self.roles:
            return 1.0
        return -1.0 if self.sagittal(self.nominal())[PITCH_ROLES.index("knee")] < 0 else 1.0

    def straightened(self, q: np.ndarray) -> np.ndarray:
        """q with the knee turned so that thigh and shank are exactly in line (the straight-knee
        family's distance 0); q itself where the leg lacks the family's roles. Turning the knee
        by δ turns the shank by δ about the parallel pitch axes, so one of knee ± distance is it."""
        if STRAIGHT_KNEE not in applicable_families(self.roles):
            return np.array(q, dtype=float)
        k = self.column("knee")
        candidates = []
        for sign in (1.0, -1.0):
            trial = np.array(q, dtype=float)
            trial[k] += sign * leg_posture_distances(self.robot, self.roles, q)[STRAIGHT_KNEE]
            candidates.append((leg_posture_distances(self.robot, self.roles, trial)[STRAIGHT_KNEE], sign, trial))
        return min(candidates, key=lambda c: c[:2])[2]

    def sagittal(self, q: np.ndarray) -> np.ndarray:
        """(hip pitch, knee, ankle pitch) of full vector q, about +y (rad); NaN for a role the leg lacks."""
        q = np.asarray(q, dtype=float)
        return np.array([q[self.column(r)] * self.pitch_signs[r] if r in self.roles else np.nan
                         for r in PITCH_ROLES])

    def foot_pose(self, q: np.ndarray) -> np.ndarray:
        self.robot.forward_kinematics(q)
        return self.robot.transform(self.foot)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6×n Jacobian of the foot frame, columns the leg's joints (rows [v; ω], world axes)."""
        self.robot.forward_kinematics(q)
        J = self.robot.jacobian(self.foot)
        route = self.robot.route_joints(self.foot)
        return J[:, [route.index(j) for j in self.joints]]

    def task_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The rows of the leg's IK task: all six for a full-pose leg, [v] (3×n) for a position-only one."""
        J = self.jacobian(q)
        return J if self.full_pose else J[:3]

    def ik_settings(self, **fields) -> IKSettings:
        """IKSettings for this leg's targets: 6-D poses, or positions only (orientation=False)."""
        return IKSettings(orientation=self.full_pose, **fields)

    def joint_point(self, role: str, q: np.ndarray) -> np.ndarray:
        """World origin of the joint playing role at q."""
        self.robot.forward_kinematics(q)
        return self.robot.link(self._link_of(self.roles[role])).p.copy()

    def ankle_point(self, q: np.ndarray) -> np.ndarray:
        """The shank's lower end: the ankle-pitch joint's origin, or the foot frame's where there is none."""
        if "ank_pitch" in self.roles:
            return self.joint_point("ank_pitch", q)
        return self.foot_pose(q)[:3, 3].copy()

    def leg_length(self) -> float:
        """Thigh + shank at the zero posture: |knee − hip pitch| + |ankle − knee| between the joint
        origins (the ankle as ankle_point): 0.6 m on Kajita's biped. Needs hip_pitch and knee."""
        q = np.zeros(self.robot.dof)
        hip, knee = self.joint_point("hip_pitch", q), self.joint_point("knee", q)
        return float(np.linalg.norm(knee - hip) + np.linalg.norm(self.ankle_point(q) - knee))

    def _link_of(self, joint: str) -> str:
        return next(link.name for link in self.robot.links if link.joint_name == joint)


def make_leg(robot_name: str, side: str = "right") -> Leg:
    spec = get_robot_spec(robot_name)
    return Leg(spec, load_robot(spec.urdf), side)


def joint_columns(prefix: str = "dq_") -> list[str]:
    """One column per role of the lecture (robots.spec.ROLES): dq_hip_yaw … dq_ank_roll."""
    return [prefix + s for s in ROLES]


# -- peers ----------------------------------------------------------------------------
def open_adapters(names: Sequence[str], robot_name: str) -> list[tuple[str, object | None, str]]:
    """[(name, adapter or None, "" or why it cannot run)] for each name (bench.adapters.open_adapter)."""
    from ...adapters import open_adapter

    return [(name, *open_adapter(name, robot_name)) for name in names]


def open_ik_adapters(names: Sequence[str], robot_name: str) -> list[tuple[str, object | None, str]]:
    """open_adapters, less the libraries that opened but offer no IK (an empty ik_methods)."""
    return [(name, adapter, why) for name, adapter, why in open_adapters(names, robot_name)
            if adapter is None or adapter.ik_methods]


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
