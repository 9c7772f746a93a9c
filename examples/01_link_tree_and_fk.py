"""The link tree and forward kinematics (lecture: LinkData, ForwardKinematics).

The lecture stores a robot as links that point to their parent, first child and
next sibling, each with its joint: b (offset from the parent), a (axis), q (angle).
Forward kinematics walks that tree from the root, parents first:

    p_j = p_i + R_i b_j,    R_j = R_i · R̄_j · exp(â_j q_j)    (i the parent of j)

Here: the OP3 legs as that tree, their mass, and the pose of each sole at the zero
posture (legs straight) and at the nominal posture (knees bent).

    python examples/01_link_tree_and_fk.py
"""

import numpy as np

from reference_impl import load_robot
from reference_impl.rotation import rotation_angle
from robots import get_robot_spec

spec = get_robot_spec("op3")
robot = load_robot(spec.urdf)
print(robot)
print(robot.render_tree())
print(f"total mass: {robot.total_mass():.5f} kg")

postures = {
    "zero": np.zeros(robot.dof),
    "nominal": robot.joint_vector(dict(spec.nominal_posture)),  # knees bent, soles kept level
}
np.set_printoptions(precision=5, suppress=True)
for name, q in postures.items():
    robot.forward_kinematics(q)  # the lecture's ForwardKinematics(1): every link's p and R
    bent = ", ".join(f"{j} {np.degrees(v):.1f}°" for j, v in zip(robot.joint_names, q) if v)
    print(f"\n{name} posture: {bent or 'every joint at 0'}")
    for side, sole in spec.feet.items():
        T = robot.transform(sole)  # 4×4 pose [R p; 0 1] in the body frame
        tilt = np.degrees(rotation_angle(T[:3, :3], np.eye(3)))
        print(f"  {side:5s} sole {sole}: p = {T[:3, 3]} m, tilt from level {tilt:.3g}°")

# The sole sits lower with the legs straight than with the knees bent.
robot.forward_kinematics(postures["zero"])
z_straight = robot.transform(spec.feet["left"])[2, 3]
robot.forward_kinematics(postures["nominal"])
z_bent = robot.transform(spec.feet["left"])[2, 3]
print(f"\nleft sole height: straight {z_straight:.5f} m, bent {z_bent:.5f} m "
      f"(bending the knee lifts it by {z_bent - z_straight:.5f} m)")
