"""See it: a robot and its runs in meshcat, live or as a self-contained HTML replay.

meshcat is an optional dependency (``pip install 'genfuzz[viz]'``), imported
only when a viewer or a replay is asked for. Controllers and the simulation
know nothing of drawing: a live viewer follows a run through ``simulate``'s
``observer``.

Example::

    viewer = genfuzz.viz.show(robot)              # prints nothing; open viewer.url
    result = genfuzz.simulate(robot, controller, reference, 10.0,
                              observer=viewer.observer("afismc"))
    viewer.wait()                                  # until the browser caught up
    genfuzz.viz.write_replay(robot, [result], "replay.html")
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..result import SimResult
from ..robot import Robot
from ._meshcat import require as require_meshcat
from .live import LiveViewer, Observer
from .replay import replay_commands, replay_html, write_replay
from .run_files import load_run
from .scene import RobotDrawing
from .server import MeshcatServer
from .visuals import Shape, resolve_mesh, robot_shapes


def show(robot: Robot, q: np.ndarray | None = None, *, speed: float = 1.0) -> LiveViewer:
    """Start a live viewer of ``robot`` at ``q`` [rad] (home if None); open its ``url``.

    Raises:
        MeshcatNotFound: meshcat is not installed.

    """
    viewer = LiveViewer(robot, speed=speed)
    viewer.show(q)
    return viewer


def play(
    robot: Robot,
    results: Sequence[SimResult],
    *,
    speed: float = 1.0,
    viewer: LiveViewer | None = None,
) -> LiveViewer:
    """Play finished ``results`` live, one after another, at ``speed`` × real time.

    Blocks until played; returns the viewer (still serving; ``close()`` it).

    Raises:
        MeshcatNotFound: meshcat is not installed.

    """
    viewer = viewer or LiveViewer(robot, speed=speed)
    viewer.play(results)
    return viewer


__all__ = [
    "LiveViewer",
    "MeshcatServer",
    "Observer",
    "RobotDrawing",
    "Shape",
    "load_run",
    "play",
    "replay_commands",
    "replay_html",
    "require_meshcat",
    "resolve_mesh",
    "robot_shapes",
    "show",
    "write_replay",
]
