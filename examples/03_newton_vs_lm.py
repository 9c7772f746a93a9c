"""Newton-Raphson vs Levenberg-Marquardt through the straight knee (lecture figure).

The foot of Kajita's biped moves forward from a bent pose in 5 cm steps, past the
point where the leg is fully stretched (hip to foot 0.6 m) and out of reach. Each
target is solved from the previous answer with at most 10 iterations, as in the
lecture's figure:

    Newton  Δq = η Jᵀ(JJᵀ)⁻¹ e, η = 0.9         (ik.newton_step)
    LM      Δq = (JᵀW_E J + (E + w̄) I)⁻¹ JᵀW_E e,  E = eᵀW_E e   (ik.lm_step)

Within reach both converge. Past the stretch no q reaches the target: Newton's
undamped steps grow as J turns singular and the knee winds up by whole turns;
LM's damping E + w̄ grows with the error, so it stays at a straight leg with the
foot as close as it can get.

    python examples/03_newton_vs_lm.py
"""

import numpy as np

from reference_impl import load_robot, solve_ik
from robots import get_robot_spec

spec = get_robot_spec("textbook_biped")
robot = load_robot(spec.urdf)
foot = spec.feet["right"]
nominal = robot.joint_vector(dict(spec.nominal_posture))  # hip −25°, knee 50°, ankle −25°
robot.forward_kinematics(nominal)
start, hip = robot.transform(foot), robot.transform("r_hip_yaw_link")[:3, 3]
methods = {"newton": {"step": 0.9}, "lm": {}}
q = {method: nominal.copy() for method in methods}
knees = {method: [] for method in methods}

print("  dx [m]  hip-foot [m] | newton: iter  ‖Δp‖ [m]   knee [°] | lm: iter  ‖Δp‖ [m]   knee [°]")
for dx in np.arange(0.0, 0.401, 0.05):
    target = start.copy()
    target[0, 3] += dx
    row = f"  {dx:5.2f}   {np.linalg.norm(target[:3, 3] - hip):6.3f}      "
    for method, options in methods.items():
        # wrap_angles=False: the angles as the iteration left them, as the lecture's MATLAB shows them
        res = solve_ik(robot, foot, target, method=method, q0=q[method], max_iter=10, wrap_angles=False,
                       **options)
        q[method] = robot.joint_angles()
        knees[method].append(np.degrees(res.q["r_knee"]))
        row += f"|    {res.iterations:5d} {res.position_error:9.2e} {knees[method][-1]:10.1f} "
    print(row)

for method in methods:
    print(f"{method}: knee angle over the sweep from {min(knees[method]):.1f}° to {max(knees[method]):.1f}°")
