"""The Jacobian and the joint speeds that lift a foot (lecture: CalcJacobian, q̇ = J⁻¹ ξ).

Column j of the foot's 6 × 6 Jacobian is what joint j alone does to the foot:

    J_j = [a_j × (p_foot − p_j); a_j]      (a_j, p_j: joint j's world axis and position)

so ξ = J q̇ maps joint speeds to the foot's velocity ξ = [v; ω], and the joint speeds
for a wanted foot velocity are q̇ = J⁻¹ ξ. The slide: Kajita's biped, right leg at hip
pitch −30°, knee 60°, ankle pitch −30°, foot lifted straight up at 0.1 m/s; then the
same with the leg straight, where J is singular and has no inverse.

    python examples/02_jacobian_foot_lift.py
"""

import numpy as np

from reference_impl import load_robot
from reference_impl.ik import dls_damping, dls_step
from robots import get_robot_spec

spec = get_robot_spec("textbook_biped")
robot = load_robot(spec.urdf)
foot = spec.feet["right"]
xi = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0])  # [v; ω]: up at 0.1 m/s, not turning
np.set_printoptions(precision=3, suppress=True)
print(f"foot {foot}, joints {robot.route_joints(foot)}\nξ = {xi}")

for posture, (hip, knee, ankle) in {"bent": (-30, 60, -30), "straight": (0, 0, 0)}.items():
    q = robot.joint_vector(dict(zip(("r_hip_pitch", "r_knee", "r_ank_pitch"), np.radians([hip, knee, ankle]))))
    robot.forward_kinematics(q)
    J = robot.jacobian(foot)  # rows [v; ω] in world axes, one column per joint of the route
    print(f"\n{posture} leg (hip {hip}°, knee {knee}°, ankle {ankle}°): det J = {np.linalg.det(J):.4g}\nJ =\n{J}")
    try:
        qdot = np.linalg.solve(J, xi)  # q̇ = J⁻¹ ξ (MATLAB's J \ ξ)
        print(f"q̇ = J⁻¹ξ = {qdot} rad/s")
        print(f"  hip pitch, knee, ankle pitch: {qdot[2]:.2f}, {qdot[3]:.2f}, {qdot[4]:.2f} rad/s")
    except np.linalg.LinAlgError as exc:
        print(f"q̇ = J⁻¹ξ: numpy.linalg.LinAlgError: {exc}; the v_z row of J is {J[2]}: "
              "no joint speed lifts a straight leg's foot")
    # Damped least squares always answers: q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ ξ minimises ‖J q̇ − ξ‖² + λ²‖q̇‖²
    damping = dls_damping(robot, foot)
    qdot = dls_step(J, xi, damping=damping)
    print(f"DLS (λ = {damping:.2g}): q̇ = {qdot} rad/s, foot velocity reached J q̇ = {J @ qdot}")
