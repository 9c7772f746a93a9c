"""Reference implementation of the humanoid-kinematics lecture (numpy only)."""

from .errors import URDFError
from .link import LinkData
from .robot import Robot, load_robot

__all__ = ["LinkData", "Robot", "URDFError", "load_robot"]
