"""A finished run read back from its folder: the robot and one result per controller."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import limits
from ..exceptions import RunFolderError, VizError
from ..report.files import read_result_csv
from ..report.summary import Summary
from ..result import SimResult
from ..robot import Robot


def load_run(run_dir: str | Path) -> tuple[Robot, list[SimResult]]:
    """The robot and results of a run written by ``genfuzz run``.

    Reads ``summary.json`` (the robot's URDF and the controllers) and each
    controller's ``<name>.csv`` (q and q_d per joint).

    Args:
        run_dir: The run's output folder.

    Returns:
        The robot, and one result per controller in run order (positions and
        desired positions; the other series as recorded where present).

    Raises:
        VizError: The folder is not a run folder, or the robot cannot be found.
        RunFolderError: Its summary (wrong shape, not JSON) or a CSV is
            missing, too large or unreadable.

    """
    run_dir = Path(run_dir)
    summary_path = run_dir / "summary.json"
    if not summary_path.is_file():
        raise VizError(f"{run_dir}: not a run folder (no summary.json)")
    summary = Summary.read(summary_path)
    info = summary.to_json()["robot"]
    names = list(summary.controllers)
    dt, duration = summary.dt_s, summary.duration_s
    robot = _robot(info, run_dir)
    joints = list(summary.robot.joint_names)
    unknown = [j for j in joints if j not in robot.joint_names]
    if unknown:
        raise RunFolderError(
            summary_path,
            f"robot.joint_names holds {unknown[0]!r}, not a joint of {robot.name} "
            f"({', '.join(robot.joint_names)})",
        )
    results = []
    for name in names:
        path = run_dir / f"{name}.csv"
        if not path.is_file():
            raise RunFolderError(path, "file not found")
        if path.stat().st_size > limits.file_size_limit(limits.RUN_FILE_MB):
            raise RunFolderError(path, f"file is larger than the {limits.RUN_FILE_MB.hint()}")
        try:
            cols = read_result_csv(path)
        except (OSError, ValueError, StopIteration, UnicodeDecodeError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise RunFolderError(path, f"unreadable time series ({reason})") from None
        results.append(_result(name, joints, cols, dt, duration, path))
    return robot, results


def _robot(info: dict[str, Any], run_dir: Path) -> Robot:
    """The run's robot: by name when the catalogue's is the same file, else its URDF."""
    from ..robots import CATALOGUE, load_robot

    name, urdf = info.get("name"), info.get("urdf")
    if name in CATALOGUE and not Path(name).exists():  # load_robot takes an existing path as one
        robot = load_robot(name)
        if not urdf or robot.urdf is None or _same_file(urdf, robot.urdf):
            return robot
    if urdf:
        for candidate in (Path(urdf), run_dir / urdf, run_dir / Path(urdf).name):
            if candidate.is_file():
                return load_robot(candidate)
    raise VizError(f"{run_dir}: robot {name!r} not found (URDF {urdf!r})")


def _check_times(t: np.ndarray, path: Path) -> None:
    """Refuse a time column a replay cannot play: not finite, negative, or going back.

    Raises:
        RunFolderError: Naming the first bad row (the header is row 1).

    """
    for bad, what in (
        (~np.isfinite(t), "is not finite"),
        (t < 0, "is negative"),
    ):
        if np.any(bad):
            row = int(np.flatnonzero(bad)[0]) + 2
            raise RunFolderError(path, f"time {what} on row {row}")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        raise RunFolderError(path, f"time does not increase on row {int(back[0]) + 3}")


def _same_file(a: str | Path, b: str | Path) -> bool:
    try:
        return Path(a).resolve() == Path(b).resolve()
    except OSError:
        return False


def _result(
    name: str,
    joints: list[str],
    cols: dict[str, np.ndarray],
    dt: float,
    duration: float,
    path: Path,
) -> SimResult:
    if "t" not in cols:
        raise VizError(f"{path}: no column 't'")
    t = cols["t"]
    _check_times(t, path)

    def series(prefix: str) -> np.ndarray:
        keys = [f"{prefix}[{j}]" for j in joints]
        if not all(k in cols for k in keys):
            return np.zeros((t.size, len(joints)))
        return np.column_stack([cols[k] for k in keys]) if keys else np.zeros((t.size, 0))

    for key in (f"q[{j}]" for j in joints):
        if key not in cols:
            raise VizError(f"{path}: no column {key!r}")
    for key in (f"{kind}[{j}]" for kind in ("q", "q_des") for j in joints):
        if key in cols and not np.all(np.isfinite(cols[key])):
            row = int(np.flatnonzero(~np.isfinite(cols[key]))[0]) + 2  # the header is row 1
            raise RunFolderError(path, f"{key} is not finite on row {row}")
    return SimResult(
        controller=name,
        joint_names=joints,
        dt=dt,
        t=t,
        q=series("q"),
        dq=series("dq"),
        q_des=series("q_des"),
        dq_des=series("dq_des"),
        tau=series("tau"),
        tau_cmd=series("tau_cmd"),
        duration=duration,
    )
