"""The robot catalogue: arms by name, and planar arms made to order."""

from .catalogue import (
    CATALOGUE,
    CatalogueEntry,
    available_robots,
    catalogue_entry,
    example_robot_data_share,
    load_robot,
)
from .planar import planar, planar_urdf

__all__ = [
    "CATALOGUE",
    "CatalogueEntry",
    "available_robots",
    "catalogue_entry",
    "example_robot_data_share",
    "load_robot",
    "planar",
    "planar_urdf",
]
