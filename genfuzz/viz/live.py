"""Live view: a robot in the browser, animated while the simulation runs.

:class:`LiveViewer` starts a loopback :class:`~.server.MeshcatServer`, draws
the robot, its ghost (the desired configuration), the end-effector path and
a label, and animates them from frames a simulation hands to
:meth:`LiveViewer.observer`. Frames are shown at ``speed`` × real time by a
player thread: a simulation faster than that is buffered, never slowed;
several controllers are shown one after another, the label naming the one
playing.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .. import _checks
from ..exceptions import VizError
from ..result import SimResult
from ..robot import Robot
from . import scene
from .replay import joint_matrix
from .scene import ROOT, Command, RobotDrawing
from .server import MeshcatServer

#: An observer of a simulation: called with t [s], q (n,) and q_des (n,).
Observer = Callable[[float, np.ndarray, np.ndarray], None]

#: Most points kept in a live end-effector path.
MAX_PATH_POINTS = 4000

_SLOT = f"{ROOT}/live"


class LiveViewer:
    """A browser view of ``robot`` on a loopback meshcat server.

    Args:
        robot: The robot to draw.
        speed: Playback speed, simulated seconds per wall-clock second (> 0).
        fps: Frames shown per simulated second.
        drawing: A prepared drawing of ``robot`` (built if None).

    Attributes:
        url: The page to open (``http://127.0.0.1:PORT/static/``).
        server: The server process.

    Raises:
        MeshcatNotFound: meshcat is not installed.
        VizError: The server did not start.

    """

    def __init__(
        self,
        robot: Robot,
        *,
        speed: float = 1.0,
        fps: float = 30.0,
        drawing: RobotDrawing | None = None,
    ) -> None:
        self.speed = _checks.positive("speed", speed)
        self.fps = _checks.positive("fps", fps)
        self.robot = robot
        self.drawing = drawing or RobotDrawing(robot)
        self.server = MeshcatServer()
        self.url = self.server.web_url
        try:
            self._connection = _Connection(self.server.zmq_url)
            self._queue: queue.Queue[tuple[Any, ...]] = queue.Queue()
            self._error: BaseException | None = None
            self._stopping = threading.Event()
            self._draw_scene()
        except BaseException:
            self.server.close()
            raise
        self._thread = threading.Thread(target=self._play, name="genfuzz-viz", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------ public
    def observer(self, name: str) -> Observer:
        """An observer for one simulation labelled ``name``: pass it to ``simulate``.

        Frames are kept every 1 / fps simulated seconds and played in order.
        """
        self._queue.put(("start", name))
        period = 1.0 / self.fps
        next_t = [0.0]

        def observe(t: float, q: np.ndarray, q_des: np.ndarray) -> None:
            if t + 1e-12 >= next_t[0]:
                next_t[0] = t + period
                self._queue.put(("frame", float(t), np.array(q, float), np.array(q_des, float)))

        return observe

    def play(self, results: Sequence[SimResult], *, wait: bool = True) -> None:
        """Play finished ``results`` one after another (blocks until shown if ``wait``)."""
        for result in results:
            observe = self.observer(result.controller)
            q = joint_matrix(self.robot, result, result.q)
            q_des = joint_matrix(self.robot, result, result.q_des)
            for k, t in enumerate(result.t):
                observe(float(t), q[k], q_des[k])
        if wait:
            self.wait()

    def show(self, q: np.ndarray | None = None, q_des: np.ndarray | None = None) -> None:
        """Place the robot at ``q`` [rad] (and the ghost at ``q_des``) now."""
        q = self.robot.home if q is None else _checks.vector("q", q, self.robot.n)
        q_des = q if q_des is None else _checks.vector("q_des", q_des, self.robot.n)
        self._queue.put(("pose", np.array(q), np.array(q_des)))
        self.wait()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until every queued frame is shown; False if ``timeout`` [s] ran out."""
        done = threading.Event()
        self._queue.put(("mark", done))
        finished = done.wait(timeout)
        if self._error is not None:
            raise self._error
        return finished

    def close(self) -> None:
        """Stop playing (dropping queued frames) and stop the server."""
        self._stopping.set()
        self._queue.put(("stop",))
        self._thread.join(5)
        self._connection.close()
        self.server.close()

    def _repr_html_(self) -> str:  # a notebook cell shows the live page
        return (
            f'<iframe src="{self.url}" style="width: 100%; height: 420px; border: none"></iframe>'
        )

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------- private
    def _draw_scene(self) -> None:
        d = self.drawing
        reach = d.reach()
        commands: list[Command] = [scene.delete(ROOT)]
        commands += d.objects(f"{_SLOT}/robot")
        commands += d.objects(f"{_SLOT}/ghost", ghost=True)
        q0 = self.robot.home
        commands += d.poses(f"{_SLOT}/robot", q0)
        commands += d.poses(f"{_SLOT}/ghost", q0)
        commands += self._label(self.robot.name)
        centre = np.array([0.0, 0.0, 0.35 * reach])
        commands += scene.camera(centre, 1.8 * reach * np.array([0.25, -1.0, 0.45]))
        for command in commands:
            self._connection.send(command)

    def _label(self, text: str) -> list[Command]:
        reach = self.drawing.reach()
        where = np.eye(4)
        where[:3, 3] = [0.0, -0.2 * reach, 1.2 * reach]
        return [
            scene.label(f"{_SLOT}/label", text, 0.12 * reach),
            scene.set_transform(f"{_SLOT}/label", where),
        ]

    def _play(self) -> None:
        d, send = self.drawing, self._connection.send
        clock: float | None = None  # wall time of simulated t = 0 of the current run
        path: list[np.ndarray] = []
        runs = 0
        unsent = 0  # path points not yet drawn

        def draw_path() -> None:
            nonlocal unsent
            if unsent and len(path) > 1:
                color = scene.PATH_COLORS[(runs - 1) % len(scene.PATH_COLORS)]
                send(scene.line(f"{_SLOT}/path", np.array(path), color))
            unsent = 0

        try:
            while True:
                item = self._queue.get()
                kind = item[0]
                if kind == "stop" or self._stopping.is_set():
                    if kind == "mark":
                        item[1].set()
                    if kind == "stop":
                        return
                    continue
                if kind == "mark":
                    draw_path()
                    item[1].set()
                elif kind == "start":
                    draw_path()
                    clock, path, runs = None, [], runs + 1
                    for command in self._label(f"{self.robot.name}: {item[1]}"):
                        send(command)
                    send(scene.delete(f"{_SLOT}/path"))
                elif kind == "pose":
                    for command in d.poses(f"{_SLOT}/robot", item[1], d.moving):
                        send(command)
                    for command in d.poses(f"{_SLOT}/ghost", item[2], d.moving):
                        send(command)
                elif kind == "frame":
                    _, t, q, q_des = item
                    now = time.monotonic()
                    late = -1.0 if clock is None else now - (clock + t / self.speed)
                    if clock is None or (late > 0.25 and self._queue.empty()):
                        clock = now - t / self.speed  # a slow simulation: show it as it comes
                    elif late > 1.0 / self.fps and not self._queue.empty():
                        continue  # drawing is the bottleneck (high speed): drop, keep the pace
                    delay = clock + t / self.speed - now
                    if delay > 0 and self._stopping.wait(delay):
                        continue
                    placed, ee = d.placements(q)
                    for link in d.moving:
                        send(scene.set_transform(f"{_SLOT}/robot/{link}", placed[link]))
                    for command in d.poses(f"{_SLOT}/ghost", q_des, d.moving):
                        send(command)
                    path.append(ee)
                    if len(path) > MAX_PATH_POINTS:
                        path = path[::2]
                    unsent += 1
                    if unsent >= 5:  # the whole line is sent again: about 6 times a second
                        draw_path()
        except Exception as exc:  # reported by wait(); the run itself goes on
            self._error = VizError(f"the live viewer stopped: {type(exc).__name__}: {exc}")
            while True:  # release waiters
                item = self._queue.get()
                if item[0] == "mark":
                    item[1].set()
                elif item[0] == "stop":
                    return


class _Connection:
    """A ZMQ request socket to a meshcat server; commands packed as meshcat packs them."""

    def __init__(self, zmq_url: str, timeout_s: float = 10.0) -> None:
        import zmq

        self._socket: Any = zmq.Context.instance().socket(zmq.REQ)
        self._socket.setsockopt(zmq.RCVTIMEO, int(timeout_s * 1000))
        self._socket.setsockopt(zmq.SNDTIMEO, int(timeout_s * 1000))
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(zmq_url)
        self._lock = threading.Lock()

    def send(self, command: Command) -> None:
        import umsgpack

        data = umsgpack.packb(_msgpack_ready(command))
        with self._lock:
            self._socket.send_multipart(
                [command["type"].encode("utf-8"), command.get("path", "").encode("utf-8"), data]
            )
            self._socket.recv()

    def close(self) -> None:
        self._socket.close(0)


_EXT = {"float32": 0x17, "uint32": 0x16, "uint8": 0x12, "int32": 0x15}


def _msgpack_ready(value: Any) -> Any:
    """Buffers as meshcat's msgpack extension types, numpy scalars as Python's."""
    import umsgpack

    if isinstance(value, np.ndarray):
        return umsgpack.Ext(_EXT[value.dtype.name], np.ascontiguousarray(value).tobytes())
    if isinstance(value, dict):
        return {k: _msgpack_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_msgpack_ready(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value
