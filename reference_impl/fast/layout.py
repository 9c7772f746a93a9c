"""The structure-of-arrays description a fast path compiles once from a Robot.

The lecture's LinkData holds description and state together (one link, one
state). A fast path needs the description only, as flat arrays indexed by link
(tree order: a parent always comes before its children), and keeps the states
of N configurations in arrays of its own. Model apart from data, as in
Pinocchio, so that one Layout serves any number of batches.

For a revolute joint with unit axis a (K = â) and origin rotation A = R̄, the
constant-axis form of Rodrigues' formula splits the joint's rotation into three
constant matrices and the two numbers sin q, cos q:

    A·exp(K q) = A(I + K²) + sin q · AK − cos q · AK²  =  C0 + sin q · C1 − cos q · C2

(from exp(Kq) = I + sin q K + (1 − cos q) K²). A fixed or prismatic joint has
C0 = A and C1 = C2 = 0. The chain rule of forward kinematics then reads

    R_j = R_i (C0 + s_j C1 − c_j C2),   p_j = p_i + R_i (b_j + A a_j q_j [prismatic]).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..robot import Robot, load_robot
from ..rotation import hat

FIXED, REVOLUTE, PRISMATIC = 0, 1, 2
JOINT_CODES = {"fixed": FIXED, "revolute": REVOLUTE, "continuous": REVOLUTE, "prismatic": PRISMATIC}


def read_only(array) -> np.ndarray:
    """A read-only C-contiguous view of array (its own flags untouched): every array the kernels
    take is read-only, because numba compiles a kernel again for a writable array of the same type."""
    view = np.ascontiguousarray(array).view()
    view.flags.writeable = False
    return view


@dataclass(frozen=True, eq=False)
class Layout:
    """A robot's kinematic description as arrays over its L links (index 0 = root).

    parent[j]   index of j's parent link (−1 for the root); parent[j] < j
    column[j]   position of j's joint in q (Robot.joint_names order), −1 if fixed
    joint[j]    FIXED, REVOLUTE (also continuous) or PRISMATIC
    b[j]        joint origin in the parent's frame (3,)
    C0, C1, C2  the constant matrices above (L, 3, 3)
    slide[j]    A a for a prismatic joint (its translation direction), else 0
    axis[j]     unit joint axis a in the link's frame
    aligned[j]  k when a = ±e_k and A = I (a revolute joint about a coordinate
                axis: the common case, which the compiled kernels specialise), else −1
    sign[j]     that ± (1.0 where aligned[j] = −1)
    lower, upper  joint limits in q order (±inf where unbounded)
    robot       the Robot it was compiled from (description only; its state is never used)
    """

    robot: Robot
    robot_name: str
    link_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    parent: np.ndarray
    column: np.ndarray
    joint: np.ndarray
    b: np.ndarray
    C0: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    slide: np.ndarray
    axis: np.ndarray
    aligned: np.ndarray
    sign: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def n_links(self) -> int:
        return len(self.link_names)

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def link_index(self, link: str) -> int:
        try:
            return self.link_names.index(link)
        except ValueError:
            raise ValueError(f"unknown link '{link}' in robot '{self.robot_name}'") from None

    def route(self, link: str) -> np.ndarray:
        """Movable links from the root to link (root side first): FindRoute, movable only.
        Read-only, like every index array the kernels take (numba types a writable array apart)."""
        j, route = self.link_index(link), []
        while j > 0:
            if self.joint[j] != FIXED:
                route.append(j)
            j = int(self.parent[j])
        return read_only(np.array(route[::-1], dtype=np.int64))

    def route_columns(self, link: str) -> np.ndarray:
        """q columns of route(link): the Jacobian's non-zero columns, in route order."""
        return self.column[self.route(link)]

    def chain(self, link: str) -> np.ndarray:
        """Every link from the root's first descendant to link (fixed ones too), in order."""
        j, chain = self.link_index(link), []
        while j > 0:
            chain.append(j)
            j = int(self.parent[j])
        return read_only(np.array(chain[::-1], dtype=np.int64))

    def check_batch(self, Q) -> np.ndarray:
        """Q as a finite float64 C-contiguous array (N, dof), or ValueError naming the problem."""
        try:
            Q = np.ascontiguousarray(Q, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError("Q must be an array of joint angles of shape (N, dof)") from None
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            raise ValueError(f"Q must have shape (N, {self.dof}) (joint_names order), got {Q.shape}")
        if not np.isfinite(Q).all():
            row, col = np.argwhere(~np.isfinite(Q))[0]
            raise ValueError(f"Q[{row}] joint '{self.joint_names[col]}' is not finite: {Q[row, col]}")
        return Q


def compile_layout(robot) -> Layout:
    """The Layout of a Robot, a RobotSpec (anything with .urdf) or a URDF/xacro path."""
    if not isinstance(robot, Robot):
        path = getattr(robot, "urdf", robot)
        if not isinstance(path, (str, Path)):
            raise TypeError(f"compile_layout needs a Robot, a RobotSpec or a path, got {robot!r}")
        robot = load_robot(path)
    links = robot.links
    L = len(links)
    parent = np.array([link.parent for link in links], dtype=np.int64)
    if parent[0] != -1 or np.any(parent[1:] >= np.arange(1, L)) or np.any(parent[1:] < 0):
        raise ValueError(f"robot '{robot.name}': links are not in tree order (parents first)")
    column = np.full(L, -1, dtype=np.int64)
    joint = np.zeros(L, dtype=np.int64)
    C0, C1, C2 = np.zeros((L, 3, 3)), np.zeros((L, 3, 3)), np.zeros((L, 3, 3))
    slide, aligned, sign = np.zeros((L, 3)), np.full(L, -1, dtype=np.int64), np.ones(L)
    C0[0] = np.eye(3)
    for j, link in enumerate(links[1:], start=1):
        A = link.R_origin
        joint[j] = JOINT_CODES[link.joint_type]
        C0[j] = A
        if link.is_movable:
            column[j] = robot.joint_index(link.joint_name)
        if joint[j] == REVOLUTE:
            K = hat(link.a)
            C0[j], C1[j], C2[j] = A @ (np.eye(3) + K @ K), A @ K, A @ K @ K
            k = int(np.argmax(np.abs(link.a)))
            if np.array_equal(A, np.eye(3)) and abs(link.a[k]) == 1.0:
                aligned[j], sign[j] = k, float(link.a[k])
        elif joint[j] == PRISMATIC:
            slide[j] = A @ link.a
    lower, upper = robot.joint_limits
    return Layout(
        robot=robot,
        robot_name=robot.name,
        link_names=tuple(robot.link_names),
        joint_names=tuple(robot.joint_names),
        parent=read_only(parent),
        column=read_only(column),
        joint=read_only(joint),
        b=read_only([link.b for link in links]),
        C0=read_only(C0),
        C1=read_only(C1),
        C2=read_only(C2),
        slide=read_only(slide),
        axis=read_only([link.a for link in links]),
        aligned=read_only(aligned),
        sign=read_only(sign),
        lower=read_only(lower),
        upper=read_only(upper),
    )
