"""The floating base of reference_impl.floating_base on a Layout: every link at once.

    from reference_impl.fast import compile_layout
    from reference_impl.fast.floating_base import FastFloatingBase
    body = FastFloatingBase(compile_layout(robot))          # FK by the numba kernels when present
    solve_wholebody(body, target, moving)                   # wholebody_ik's LM, unchanged

Same quantities and conventions as floating_base.py and com.py (base columns [v_B; ω_B] in
world axes), computed from the Layout's FK of all links instead of the LinkData recursion:

    p_j^w = p_B + R_B p_j,  R_j^w = R_B R_j                  (p_j, R_j: fk_batch, root frame)
    c_j^w = p_j^w + R_j^w c̄_j,  M_S = D m,  (Mc)_S = D (m c^w)   (D[i, j] = 1: j in i's subtree)
    J_com column of joint j = a_j^w × ((Mc)_{S_j} − M_{S_j} p_j^w) / M   (revolute)
    frame column of joint j = [a_j^w × (p − p_j^w); a_j^w]               (revolute)

Tested equal to the recursive code (tests/reference_impl/test_floating_base.py).
"""

from __future__ import annotations

import numpy as np

from ..floating_base import BASE_DOF
from ..rotation import hat
from . import fk_numpy
from .availability import FastPathUnavailable, numba_kernels
from .layout import PRISMATIC, Layout


def descendants(layout: Layout) -> np.ndarray:
    """D (L, L): D[i, j] = 1 when link j is i or below it (parent[j] < j: one reverse pass)."""
    L = layout.n_links
    D = np.eye(L)
    for j in range(L - 1, 0, -1):
        D[layout.parent[j]] += D[j]
    return D


class FastFloatingBase:
    """FloatingBase's interface (forward_kinematics, transform, jacobian, center_of_mass,
    com_jacobian, p, R, q, dof, robot) on a Layout; robot is the Layout's (names and limits
    only: its state is never used)."""

    def __init__(self, layout: Layout, fk: str = "numba"):
        self.layout, self.robot = layout, layout.robot
        if fk == "numba":
            self._fk = numba_kernels().fk_batch  # FastPathUnavailable without numba
        elif fk == "numpy":
            self._fk = fk_numpy.fk_batch
        else:
            raise ValueError(f"fk must be 'numba' or 'numpy', got {fk!r}")
        links = [self.robot.link(name) for name in layout.link_names]  # the Layout's link order
        self.mass = np.array([link.mass for link in links])
        self.c_local = np.array([link.c for link in links])
        self.D = descendants(layout)
        self.movable = np.flatnonzero(layout.column >= 0)
        self.p, self.R = np.zeros(3), np.eye(3)
        self.q = np.zeros(layout.dof)
        self.forward_kinematics()

    @property
    def dof(self) -> int:
        return BASE_DOF + self.layout.dof

    def forward_kinematics(self, q=None, p_B=None, R_B=None) -> None:
        if q is not None:
            self.q = np.array(q, dtype=float)
        if p_B is not None:
            self.p = np.array(p_B, dtype=float)
        if R_B is not None:
            self.R = np.array(R_B, dtype=float)
        p, R = self._fk(self.layout, self.q[None, :])
        self.P = self.p + p[0] @ self.R.T
        self.Rw = self.R @ R[0]
        self.axes = np.einsum("jab,jb->ja", self.Rw[self.movable], self.layout.axis[self.movable])

    def transform(self, link: str) -> np.ndarray:
        j = self.layout.link_index(link)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.Rw[j], self.P[j]
        return T

    def jacobian(self, link: str) -> np.ndarray:
        layout, target = self.layout, self.layout.link_index(link)
        J = np.zeros((6, self.dof))
        J[:3, :3] = np.eye(3)
        J[:3, 3:6] = -hat(self.P[target] - self.p)
        J[3:, 3:6] = np.eye(3)
        on_route = self.D[self.movable, target] > 0  # joints whose subtree holds the link
        joints, a = self.movable[on_route], self.axes[on_route]
        columns = BASE_DOF + layout.column[joints]
        prismatic = layout.joint[joints] == PRISMATIC
        J[:3, columns] = np.where(prismatic[None, :], a.T, np.cross(a, self.P[target] - self.P[joints]).T)
        J[3:, columns] = np.where(prismatic[None, :], 0.0, a.T)
        return J

    def _moments(self):
        c_world = self.P + np.einsum("jab,jb->ja", self.Rw, self.c_local)
        return self.D @ self.mass, self.D @ (self.mass[:, None] * c_world)

    def center_of_mass(self) -> np.ndarray:
        mass, moment = self._moments()
        if mass[0] <= 0.0:
            raise ValueError(f"robot '{self.robot.name}' has no mass: centre of mass undefined")
        return moment[0] / mass[0]

    def com_jacobian(self) -> np.ndarray:
        mass, moment = self._moments()
        total = mass[0]
        if total <= 0.0:
            raise ValueError(f"robot '{self.robot.name}' has no mass: COM Jacobian undefined")
        J = np.zeros((3, self.dof))
        J[:, :3] = np.eye(3)
        J[:, 3:6] = -hat(moment[0] / total - self.p)
        j, a = self.movable, self.axes
        columns = BASE_DOF + self.layout.column[j]
        prismatic = self.layout.joint[j] == PRISMATIC
        revolute = np.cross(a, moment[j] - mass[j, None] * self.P[j]) / total
        J[:, columns] = np.where(prismatic[:, None], a * (mass[j, None] / total), revolute).T
        return J


__all__ = ["FastFloatingBase", "FastPathUnavailable", "descendants"]
