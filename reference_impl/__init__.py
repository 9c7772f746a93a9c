"""Reference implementation of the humanoid-kinematics lecture (numpy only)."""

from .errors import URDFError
from .ik import solve_ik
from .ik_result import IKResult
from .link import LinkData
from .robot import Robot, load_robot

__all__ = ["IKResult", "LinkData", "Robot", "URDFError", "load_robot", "solve_ik"]
