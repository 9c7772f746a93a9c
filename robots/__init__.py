"""Robot descriptions (URDF/xacro) and what the benchmark needs to know about them."""
from .registry import (ROBOTS_DIR, RobotSpec, expand_xacro, get_robot_spec,
                       regenerate_urdfs, robot_names)

__all__ = ["ROBOTS_DIR", "RobotSpec", "expand_xacro", "get_robot_spec",
           "regenerate_urdfs", "robot_names"]
