"""A self-contained HTML replay of one or more runs: meshcat's animation panel.

The file inlines meshcat's viewer script and every mesh; it opens offline by
double-click and requests nothing from any host. The controllers stand side
by side, each labelled, with the desired configuration as a translucent
ghost and the end-effector path as a line. ``replay.html#t=2.5`` opens
paused at 2.5 s.
"""

from __future__ import annotations

import base64
import hashlib
import html
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import VizError
from ..report.files import atomic_open
from ..result import SimResult
from ..robot import Robot
from . import scene
from ._meshcat import viewer_script
from .scene import ROOT, Command, RobotDrawing

#: Animation frames per simulated second of a replay.
DEFAULT_FPS = 30.0

#: Most animation frames per controller: longer runs get a lower frame rate.
MAX_FRAMES = 20_000


def replay_commands(
    robot: Robot,
    results: Sequence[SimResult],
    *,
    fps: float = DEFAULT_FPS,
    drawing: RobotDrawing | None = None,
    play: bool = True,
) -> list[Command]:
    """The scene and animation of ``results`` side by side, as viewer commands.

    Args:
        robot: The robot the results were computed on.
        results: One result per controller, all of ``robot``.
        fps: Animation frames per simulated second (lowered to keep at most
            ``MAX_FRAMES`` frames per controller).
        drawing: A prepared drawing of ``robot`` (built if None).
        play: Whether the animation starts playing when loaded.

    Raises:
        VizError: No result, or a result without samples or with other joints.

    """
    if not results:
        raise VizError("nothing to replay: no result given")
    drawing = drawing or RobotDrawing(robot)
    longest = max((float(r.t[-1] - r.t[0]) for r in results if r.t.size), default=0.0)
    fps = min(fps, MAX_FRAMES / longest) if longest > 0 else fps  # a 1 h soak: 5.6 fps
    frames = []
    for result in results:
        if result.t.size == 0:
            raise VizError(f"{result.controller}: the result has no sample to replay")
        times, index = _frame_times(result, fps)
        q = joint_matrix(robot, result, result.q)[index]
        q_des = joint_matrix(robot, result, result.q_des)[index]
        frames.append((result.controller, times, q, q_des))
    nodes = [_node(name) for name, _, _, _ in frames]
    nodes = [n if nodes.count(n) == 1 else f"{n}_{k}" for k, n in enumerate(nodes)]

    # What the arms sweep: shapes at a few frames, link origins at all of them.
    los, his = [], []
    for _, _, q, q_des in frames:
        qs = np.vstack([q, q_des])
        points = drawing.points(qs).reshape(-1, 3)
        some = qs[np.linspace(0, len(qs) - 1, min(len(qs), 12)).astype(int)]
        lo_k, hi_k = drawing.bounds(some)
        los += [points.min(axis=0), lo_k]
        his += [points.max(axis=0), hi_k]
    lo, hi = np.min(los, axis=0), np.max(his, axis=0)
    reach = drawing.reach()
    # Side by side across the wider horizontal extent, seen across the narrower one
    # (the two-link arm moves in x-z: laid out along x, seen from −y).
    view = _View(0 if hi[0] - lo[0] >= hi[1] - lo[1] else 1)
    spacing = float(hi[view.axis] - lo[view.axis]) + 0.5 * reach
    commands: list[Command] = [scene.delete(ROOT)]
    for k, (name, times, q, q_des) in enumerate(frames):
        slot = f"{ROOT}/{nodes[k]}"
        offset = np.eye(4)
        offset[view.axis, 3] = k * spacing
        commands.append(scene.set_transform(slot, offset))
        commands += drawing.objects(f"{slot}/robot")
        commands += drawing.objects(f"{slot}/ghost", ghost=True)
        commands += drawing.poses(f"{slot}/robot", q[0])
        commands += drawing.poses(f"{slot}/ghost", q_des[0])
        ee = np.array([drawing.placements(qk)[1] for qk in q])
        ee_des = np.array([drawing.placements(qk)[1] for qk in q_des])
        color = scene.PATH_COLORS[k % len(scene.PATH_COLORS)]
        commands.append(scene.line(f"{slot}/path", ee, color))
        commands.append(scene.line(f"{slot}/path_desired", ee_des, 0x2CA02C, 1.0))
        commands += _label(slot, name, lo, hi, reach, view)
    commands += _camera(lo, hi, spacing * (len(frames) - 1), reach, view)
    tracks: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for node, (_, times, q, q_des) in zip(nodes, frames):
        for part, qs in (("robot", q), ("ghost", q_des)):
            poses = [drawing.placements(qk)[0] for qk in qs]
            for link in drawing.moving:
                path = f"{ROOT}/{node}/{part}/{link}"
                tracks[path] = (times, np.array([p[link] for p in poses]))
    if tracks:
        commands.append(scene.animation(tracks, fps, play=play))
    return commands


def replay_html(
    robot: Robot,
    results: Sequence[SimResult],
    *,
    fps: float = DEFAULT_FPS,
    title: str | None = None,
) -> str:
    """The text of a self-contained HTML replay of ``results`` on ``robot``.

    Args:
        robot: The robot the results were computed on.
        results: One result per controller.
        fps: Animation frames per simulated second.
        title: Page title; ``"genfuzz replay: <robot>"`` by default.

    Raises:
        MeshcatNotFound: meshcat (whose viewer script is inlined) is missing.
        VizError: Nothing to replay.

    """
    script = viewer_script()
    commands = replay_commands(robot, results, fps=fps)
    payload, blobs = _encode(commands)
    names = ", ".join(
        f'<span style="color:#{scene.PATH_COLORS[k % len(scene.PATH_COLORS)]:06x}">'
        f"{html.escape(r.controller)}</span>"
        for k, r in enumerate(results)
    )
    duration = max(float(r.t[-1]) for r in results)
    info = (
        f"<b>{html.escape(robot.name)}</b>: {names} (lines: end-effector paths); "
        f'<span style="color:#2ca02c">green ghost and line: desired</span>; '
        f"{duration:.1f} s. Open Controls &rarr; Animations: play, pause, time."
    )
    return _TEMPLATE.format(
        title=html.escape(title or f"genfuzz replay: {robot.name}"),
        script=script,
        info=info,
        blobs=json.dumps(blobs),
        commands=_script_safe(payload),
    )


def write_replay(
    robot: Robot,
    results: Sequence[SimResult],
    path: str | Path,
    *,
    fps: float = DEFAULT_FPS,
) -> Path:
    """Write :func:`replay_html` of ``results`` to ``path`` (atomically); return the path."""
    text = replay_html(robot, results, fps=fps)
    path = Path(path)
    with atomic_open(path) as fh:
        fh.write(text)
    return path


def joint_matrix(robot: Robot, result: SimResult, values: np.ndarray) -> np.ndarray:
    """``values`` (T, n_result) as the robot's joints (T, n), matched by name.

    A joint of the robot that the result does not have is held at the
    robot's home position.

    Raises:
        VizError: The result shares no joint with the robot.

    """
    names = list(result.joint_names)
    shared = [j for j in robot.joint_names if j in names]
    if not shared:
        raise VizError(
            f"{result.controller}: joints {', '.join(names)} are not joints of "
            f"{robot.name} ({', '.join(robot.joint_names)})"
        )
    out = np.tile(robot.home, (values.shape[0], 1))
    for i, joint in enumerate(robot.joint_names):
        if joint in names:
            out[:, i] = values[:, names.index(joint)]
    return out


def _node(name: str) -> str:
    """A controller name as one scene-tree node (meshcat paths split at '/')."""
    return name.replace("/", "_") or "_"


def _frame_times(result: SimResult, fps: float) -> tuple[np.ndarray, np.ndarray]:
    end = float(result.t[-1])
    times = np.arange(0.0, end + 0.5 / fps, 1.0 / fps)
    times = times[times <= end + 1e-9]
    index = np.clip(np.searchsorted(result.t, times - 1e-9), 0, result.t.size - 1)
    return result.t[index] - result.t[0], index


class _View:
    """Robots laid out along ``axis`` (0: x, 1: y), the camera across the other."""

    def __init__(self, axis: int) -> None:
        self.axis = axis
        self.side = np.eye(3)[axis]  # screen right
        self.toward = np.array([0.0, -1.0, 0.0]) if axis == 0 else np.array([1.0, 0.0, 0.0])
        self.rotation = np.eye(4)  # labels face −y by default
        if axis == 1:
            self.rotation[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]  # −y → +x


def _label(
    slot: str, name: str, lo: np.ndarray, hi: np.ndarray, reach: float, view: _View
) -> list[Command]:
    height = 0.12 * reach
    command = scene.label(f"{slot}/label", name, height)
    centre = 0.5 * (lo + hi)
    depth = float(np.dot(hi - lo, np.abs(view.toward)))
    where = view.rotation.copy()
    where[:3, 3] = centre + (0.5 * depth + 0.05 * reach) * view.toward
    where[2, 3] = hi[2] + 0.2 * reach
    return [command, scene.set_transform(f"{slot}/label", where)]


def _camera(
    lo: np.ndarray, hi: np.ndarray, extra: float, reach: float, view: _View
) -> list[Command]:
    lo = lo.copy()
    hi = hi.copy()
    hi[view.axis] += extra
    hi[2] += 0.3 * reach  # the labels
    centre = 0.5 * (lo + hi)
    width = float(hi[view.axis] - lo[view.axis])
    depth = float(np.dot(hi - lo, np.abs(view.toward)))
    height = float(hi[2] - lo[2]) + 0.2 * reach
    # meshcat's camera: 75° vertical field of view; about 1.3 = tan(horizontal / 2) at 16:9.
    distance = 1.3 * max(0.5 * width / 1.3, 0.5 * height / 0.77, 0.8 * reach) + 0.5 * depth
    direction = 0.1 * view.side + view.toward + np.array([0.0, 0.0, 0.4])
    direction /= np.linalg.norm(direction)
    return scene.camera(centre, distance * direction)


def _encode(commands: list[Any]) -> tuple[str, list[list[str]]]:
    """Commands as JSON with numeric buffers deduplicated into base64 blobs."""
    blobs: list[list[str]] = []
    seen: dict[tuple[str, bytes], int] = {}

    def walk(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            kind = {"float32": "Float32Array", "uint32": "Uint32Array"}[value.dtype.name]
            data = np.ascontiguousarray(value).tobytes()
            key = (kind, hashlib.sha1(data).digest())
            if key not in seen:
                seen[key] = len(blobs)
                blobs.append([kind, base64.b64encode(data).decode("ascii")])
            return {"__blob__": seen[key]}
        if isinstance(value, dict):
            return {k: walk(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [walk(v) for v in value]
        if isinstance(value, (np.floating, np.integer)):
            return value.item()
        return value

    return json.dumps(walk(commands), separators=(",", ":")), blobs


def _script_safe(text: str) -> str:
    return text.replace("</", "<\\/")


_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#genfuzz-info {{ position: absolute; left: 8px; bottom: 8px; padding: 4px 8px;
  font: 13px sans-serif; color: #222; background: rgba(255,255,255,0.75); border-radius: 4px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="genfuzz-info">{info}</div>
<script>
{script}
</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  var blobs = {blobs};
  var arrays = blobs.map(function (b) {{
    var s = atob(b[1]), bytes = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) bytes[i] = s.charCodeAt(i);
    return b[0] === "Float32Array" ? new Float32Array(bytes.buffer) : new Uint32Array(bytes.buffer);
  }});
  function revive(x) {{
    if (Array.isArray(x)) return x.map(revive);
    if (x !== null && typeof x === "object") {{
      if ("__blob__" in x) return arrays[x.__blob__].slice();  // three.js scales some in place
      var out = {{}};
      for (var k in x) out[k] = revive(x[k]);
      return out;
    }}
    return x;
  }}
  var commands = revive({commands});
  var match = /[#&?]t=([0-9.]+)/.exec(window.location.hash + window.location.search);
  commands.forEach(function (c) {{
    if (c.type === "set_animation" && match) c.options.play = false;
    viewer.handle_command(c);
  }});
  window.genfuzzSeek = function (t) {{
    var a = viewer.animator;
    a.play(); a.seek(t); a.pause(); a.display_progress(t); viewer.set_dirty();
  }};
  if (match) window.genfuzzSeek(parseFloat(match[1]));
  window.addEventListener("hashchange", function () {{
    var m = /[#&]t=([0-9.]+)/.exec(window.location.hash);
    if (m) window.genfuzzSeek(parseFloat(m[1]));
  }});
  window.genfuzzReady = true;
}})();
</script>
</body>
</html>
"""
