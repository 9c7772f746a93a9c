"""Reference implementation of the humanoid-kinematics lecture (numpy only).

    link, urdf, robot   the link tree, read from URDF; FK, mass, COM, route, Jacobian
    rotation            hat, Rodrigues, Rx/Ry/Rz, the log map (rot2omega)
    ik                  the lecture's IK loop with its Newton, LM and DLS steps
    analytic            Kajita's IK_leg, made exact for legs with offsets
    singularity         measures of a Jacobian, the lecture's singular leg postures
    checks, geometry    input checks; leg lengths, reach, straight knee, collinear axes
    batch, fast/        the same recursions on N states at once; layouts and kernels
    ik_limits           joint-limit-aware LM variants (not the lecture's), passed to solve_ik

Which slide is where, and the derivations: docs/lecture.md.
"""

from .errors import URDFError
from .ik import solve_ik
from .ik_result import IKResult
from .link import LinkData
from .robot import Robot, load_robot

__all__ = ["IKResult", "LinkData", "Robot", "URDFError", "load_robot", "solve_ik"]
