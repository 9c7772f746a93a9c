"""The centre of mass and its Jacobian on a floating base, by the lecture's recursion.

    from reference_impl.com import center_of_mass, com_jacobian
    c = center_of_mass(body)          # body: a FloatingBase after forward_kinematics
    J = com_jacobian(body)            # 3 × (6 + dof), columns [v_B; ω_B; q̇] (floating_base.py)

    c     = Σ_i m_i c_i / M,           c_i = p_i + R_i c̄_i   (link i's COM in the world)
    J_com = Σ_i m_i J_{c_i} / M,       J_{c_i} the Jacobian of the point c_i

Joint j moves the links of its subtree S_j (link j and its descendants), so the sum
over i collapses into one column per joint:

    column of joint j = a_j^w × (c_{S_j} − p_j) · M_{S_j} / M     (revolute)
                      = a_j^w · M_{S_j} / M                       (prismatic)
    base columns      = [I, −(c − p_B)^]

with M_{S_j}, M_{S_j} c_{S_j} the mass and first moment of the subtree, summed by the
same child/sibling recursion as Robot.total_mass (subtree_moments).
"""

from __future__ import annotations

import numpy as np

from .rotation import hat


def center_of_mass(body) -> np.ndarray:
    """c = Σ m_i (p_i + R_i c̄_i) / M in the world (body after forward_kinematics)."""
    mass, moment = subtree_moments(body.robot)
    if mass[0] <= 0.0:
        raise ValueError(f"robot '{body.robot.name}' has no mass: centre of mass undefined")
    return moment[0] / mass[0]


def subtree_moments(robot) -> tuple[np.ndarray, np.ndarray]:
    """(M_S (n_links,), M_S c_S (n_links, 3)) of every link's subtree, by recursion:

        M_S(j) = m_j + Σ_{children k} M_S(k),   (M c)_S(j) = m_j c_j + Σ_{children k} (M c)_S(k)
    """
    n = len(robot.links)
    mass, moment = np.zeros(n), np.zeros((n, 3))

    def visit(j: int) -> None:
        link = robot.links[j]
        mass[j], moment[j] = link.mass, link.mass * (link.p + link.R @ link.c)
        k = link.child
        while k != -1:
            visit(k)
            mass[j] += mass[k]
            moment[j] += moment[k]
            k = robot.links[k].sibling

    visit(0)
    return mass, moment


def com_jacobian(body) -> np.ndarray:
    """J_com, 3 × (6 + dof): base columns [I, −(c − p_B)^], then one column per joint
    from its subtree (module docstring). Joints in robot.joint_names order."""
    robot = body.robot
    mass, moment = subtree_moments(robot)
    total = mass[0]
    if total <= 0.0:
        raise ValueError(f"robot '{robot.name}' has no mass: COM Jacobian undefined")
    c = moment[0] / total
    J = np.zeros((3, body.dof))  # the base's six columns, then the joints'
    base_columns = body.dof - robot.dof
    J[:, :3] = np.eye(3)
    J[:, 3:6] = -hat(c - body.p)
    for j, link in enumerate(robot.links):
        if not link.is_movable or mass[j] == 0.0:
            continue
        a = link.R @ link.a
        column = base_columns + robot.joint_index(link.joint_name)
        if link.joint_type == "prismatic":
            J[:, column] = a * mass[j] / total
        else:
            J[:, column] = np.cross(a, moment[j] - mass[j] * link.p) / total
    return J
