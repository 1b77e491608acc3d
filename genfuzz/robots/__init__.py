"""The robot catalogue: arms by name, and planar arms made to order."""

from .catalogue import (
    CATALOGUE,
    RobotSpec,
    available_robots,
    example_robot_data_share,
    load_robot,
    robot_spec,
)
from .planar import planar, planar_urdf

__all__ = [
    "CATALOGUE",
    "RobotSpec",
    "available_robots",
    "example_robot_data_share",
    "load_robot",
    "planar",
    "planar_urdf",
    "robot_spec",
]
