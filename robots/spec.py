"""RobotSpec: what every benchmark step needs to know about one robot (read-only data).

A spec comes out of robots.discover (for a registered robot, a user's URDF/xacro
file or an example-robot-data package alike) and is what flows into every step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from reference_impl.singularity import LEG_ROLES

SIDES = ("left", "right")
ROLES = LEG_ROLES  # the lecture's leg joints: hip_yaw, hip_roll, hip_pitch, knee, ank_pitch, ank_roll
FULL_POSE_DOF = 6  # a leg of at least this many joints gets 6-D pose targets; fewer: position only


def _frozen(mapping) -> Mapping:
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True)
class RobotSpec:
    """One robot: its clean description, base, feet, legs and nominal posture.

    urdf is the file every library loads: mesh-free, rooted at base_link (no
    floating root joint, no dummy root link), continuous joints as revolute
    joints in [-pi, pi], mimic joints off the legs frozen at their offset.
    source is the description it was made from (the same file when nothing
    had to change).
    """

    name: str                              # the `robot` column of every table
    description: str
    source: Path                           # the .urdf/.xacro the robot was given as
    urdf: Path                             # the clean URDF every library loads
    base_link: str                         # root link of urdf; world = its frame
    feet: Mapping[str, str]                # side -> sole frame (a link of urdf)
    leg_joints: Mapping[str, tuple[str, ...]]  # side -> movable joints, hip to foot
    knee_joints: Mapping[str, str | None]  # side -> the joint whose straightening is singular
    leg_roles: Mapping[str, Mapping[str, str]]  # side -> {role of ROLES: joint}, the roles the leg has
    nominal_posture: Mapping[str, float]   # every movable joint -> angle [rad]
    notes: tuple[str, ...] = ()            # what cleaning and discovery did
    xacro: Path | None = None              # xacro source of a registered URDF (regenerate_urdfs)
    overrides: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self):
        for name in ("feet", "leg_joints", "knee_joints", "nominal_posture", "overrides"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        object.__setattr__(self, "leg_joints", _frozen({s: tuple(j) for s, j in self.leg_joints.items()}))
        object.__setattr__(self, "leg_roles", _frozen({s: _frozen(r) for s, r in self.leg_roles.items()}))
        object.__setattr__(self, "notes", tuple(self.notes))

    def __hash__(self) -> int:  # the mappings are read-only views: hash what identifies the robot
        return hash((self.name, str(self.urdf), self.base_link, tuple(sorted(self.feet.items())),
                     tuple(sorted(self.leg_joints.items()))))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """All leg joints, right leg then left (the column order of the ROBOTIS C++ data)."""
        return self.leg_joints["right"] + self.leg_joints["left"]

    def leg_dof(self, side: str) -> int:
        return len(self.leg_joints[side])

    def full_pose(self, side: str) -> bool:
        """True when the leg can reach 6-D poses (≥ 6 joints); otherwise IK targets are positions."""
        return self.leg_dof(side) >= FULL_POSE_DOF

    def target_kind(self, side: str) -> str:
        return "pose" if self.full_pose(side) else "position"

    def role_joint(self, side: str, role: str) -> str | None:
        """The joint of a leg that plays role (one of ROLES), or None when the leg has no such joint."""
        return self.leg_roles[side].get(role)

    @classmethod
    def from_dict(cls, data: dict) -> RobotSpec:
        """The spec of to_dict's output (its urdf file must still exist)."""
        fields = {k: v for k, v in data.items() if k not in ("targets",)}
        fields["source"], fields["urdf"] = Path(fields["source"]), Path(fields["urdf"])
        if not fields["urdf"].is_file():
            raise FileNotFoundError(f"robot {data['name']!r}: its clean URDF {fields['urdf']} is gone; "
                                    f"resolve it again from {fields['source']}")
        fields["xacro"] = Path(fields["xacro"]) if fields.get("xacro") else None
        return cls(**fields)

    def to_dict(self) -> dict:
        """JSON-ready facts of the spec (written into every results file's metadata)."""
        return {
            "name": self.name, "description": self.description, "source": str(self.source),
            "urdf": str(self.urdf), "base_link": self.base_link, "feet": dict(self.feet),
            "leg_joints": {s: list(j) for s, j in self.leg_joints.items()},
            "knee_joints": dict(self.knee_joints),
            "leg_roles": {s: dict(r) for s, r in self.leg_roles.items()},
            "targets": {s: self.target_kind(s) for s in SIDES},
            "nominal_posture": dict(self.nominal_posture), "notes": list(self.notes),
            "overrides": dict(self.overrides), "xacro": str(self.xacro) if self.xacro else None,
        }

    def summary(self) -> str:
        """What discovery found, as printed before a run."""
        lines = [f"robot {self.name}: {self.description}", f"  source   {self.source}",
                 f"  base     {self.base_link}"]
        for side in SIDES:
            knee = self.knee_joints[side] or "none found"
            lines.append(f"  {side:<5} foot {self.feet[side]}, {self.leg_dof(side)} joints "
                         f"({self.target_kind(side)} targets), knee {knee}: {', '.join(self.leg_joints[side])}")
        moved = {j: round(v, 4) for j, v in self.nominal_posture.items() if v}
        lines.append(f"  nominal  {moved if moved else 'all joints at 0'}")
        lines += [f"  note     {note}" for note in self.notes]
        return "\n".join(lines)
