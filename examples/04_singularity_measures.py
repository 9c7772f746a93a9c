"""How singular is the leg? det, rank and σ_min along a knee straightening (lecture: singular postures).

At the straight knee the hip, knee and ankle pitch axes lie in one plane and their
three Jacobian columns span only two directions: J (6 × 6) loses rank. Measures of
how close a J is to that (reference_impl.singularity.measures):

    det J             0 at a singularity, but its size depends on the units of J
    rank              singular values above 6·eps·σ_max (numpy's rule)
    σ_min             smallest singular value: the slowest foot speed per unit joint speed
    cond = σ_max / σ_min

Here Kajita's biped, right leg bent by hip −k/2, knee k, ankle −k/2 (foot level,
directly below the hip) for k from 60° down to 0°.

    python examples/04_singularity_measures.py
"""

import numpy as np

from reference_impl import load_robot
from reference_impl.singularity import measures
from robots import get_robot_spec

spec = get_robot_spec("textbook_biped")
robot = load_robot(spec.urdf)
foot = spec.feet["right"]

print("  knee [°]      det J   rank      σ_min        cond")
for knee in (60.0, 30.0, 10.0, 3.0, 1.0, 0.1, 0.01, 0.0):
    k = np.radians(knee)
    q = robot.joint_vector({"r_hip_pitch": -k / 2, "r_knee": k, "r_ank_pitch": -k / 2})
    robot.forward_kinematics(q)
    m = measures(robot.jacobian(foot))
    singular = "  ← singular: rank < 6" if m["rank"] < 6 else ""
    print(f"  {knee:8.2f} {m['det']:10.3g} {m['rank']:6d} {m['sigma_min']:10.3g} {m['condition']:11.3g}{singular}")

# σ_min falls in proportion to the knee angle (a first-order zero): halve the bend,
# halve the slowest direction's speed, double the joint speed it needs.
ratios = []
for knee in (1.0, 0.5):
    k = np.radians(knee)
    robot.forward_kinematics(robot.joint_vector({"r_hip_pitch": -k / 2, "r_knee": k, "r_ank_pitch": -k / 2}))
    ratios.append(measures(robot.jacobian(foot))["sigma_min"])
print(f"σ_min(1°) / σ_min(0.5°) = {ratios[0] / ratios[1]:.3f}")
