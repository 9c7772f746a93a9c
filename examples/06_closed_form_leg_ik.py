"""Kajita's IK_leg: the leg's six angles in closed form, and all eight solutions (lecture: IK_leg).

For a sole pose T, IK_leg reads the angles off the geometry with no iteration:
the hip-to-ankle vector in the foot frame gives the ankle roll, the cosine rule the
knee, then the ankle pitch, and the rest of the rotation the hip yaw, roll and pitch
(reference_impl/analytic.py, leg_branch; the steps: docs/lecture.md). Three choices
(ankle roll ± π, hip yaw ± π, knee bent forward or back) give eight solutions.

Here: a sole target of the OP3 from a known posture, the closed form's answer, its
error by forward kinematics, and every branch with whether it is within the limits.

    python examples/06_closed_form_leg_ik.py
"""

import numpy as np

from reference_impl import load_robot
from reference_impl.analytic import LegGeometry, leg_ik
from robots import get_robot_spec

spec = get_robot_spec("op3")
robot = load_robot(spec.urdf)
foot, joints = spec.feet["left"], spec.leg_joints["left"]
geo = LegGeometry.from_robot(robot, foot)  # refuses legs whose axes do not meet as Kajita's do

q_true = dict(spec.nominal_posture) | {"l_hip_yaw": 0.2, "l_hip_roll": -0.1}
robot.forward_kinematics(robot.joint_vector(q_true))
target = robot.transform(foot)

res = leg_ik(geo, target)
print(f"target sole position: {np.round(target[:3, 3], 4)} m")
print(f"{res.message}: success {res.success}")
print("joint        posture     closed form")
for joint in joints:
    print(f"{joint:12s} {q_true.get(joint, 0.0):+.6f}   {res.q[joint]:+.6f}")
print(f"FK error of the answer: position {res.position_error:.1e} m, rotation {res.rotation_error:.1e} rad")

print("\nbranch  roll yaw knee   within limits   angles [rad]")
for b, (q, inside) in enumerate(zip(res.extra["solutions"], res.extra["solutions_within_limits"])):
    flags = " ".join("±π" if b & bit else "  " for bit in (4, 2)) + (" back" if b & 1 else " fwd ")
    print(f"  {b}     {flags}   {str(bool(inside)):5s}           {np.round(q, 3)}")
