"""The lecture's LinkData: one link and the joint that connects it to its parent.

Like the lecture's struct it holds both the description (b, a, mass, ...) and
the state (q, p, R, ...) so a student can read it next to the slides; the
batched path reads only the description fields.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MOVABLE_JOINT_TYPES = ("revolute", "continuous", "prismatic")


def _zeros3() -> np.ndarray:
    return np.zeros(3)


def _eye3() -> np.ndarray:
    return np.eye(3)


@dataclass
class LinkData:
    """A link; its joint is the one nearer the trunk (the root holds none)."""

    name: str
    joint_name: str | None = None  # None for the root link
    joint_type: str = "fixed"  # revolute | continuous | prismatic | fixed
    # Connecting rule: indices into the robot's link list, -1 for none.
    parent: int = -1
    sibling: int = -1
    child: int = -1
    # Description.
    b: np.ndarray = field(default_factory=_zeros3)  # joint origin in the parent's frame
    R_origin: np.ndarray = field(default_factory=_eye3)  # origin rpy (the slides assume I)
    a: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))  # unit axis
    mass: float = 0.0
    c: np.ndarray = field(default_factory=_zeros3)  # centre of mass in the link frame
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # about c, link axes
    q_min: float = -np.inf
    q_max: float = np.inf
    # State.
    q: float = 0.0
    dq: float = 0.0
    ddq: float = 0.0
    p: np.ndarray = field(default_factory=_zeros3)  # position in the root frame
    R: np.ndarray = field(default_factory=_eye3)  # orientation in the root frame

    @property
    def is_movable(self) -> bool:
        return self.joint_type in MOVABLE_JOINT_TYPES
