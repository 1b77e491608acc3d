"""See it: a robot and its runs in meshcat, live or as a self-contained HTML replay.

meshcat is an optional dependency (``pip install 'genfuzz[viz]'``), imported
only when a viewer or a replay is asked for. Nothing below ``genfuzz.viz``
imports it: controllers and the simulation know nothing of drawing.
"""

from .replay import replay_commands, replay_html, write_replay
from .scene import RobotDrawing
from .visuals import Shape, resolve_mesh, robot_shapes

__all__ = [
    "RobotDrawing",
    "Shape",
    "replay_commands",
    "replay_html",
    "resolve_mesh",
    "robot_shapes",
    "write_replay",
]
