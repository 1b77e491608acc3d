"""The one exception hierarchy of genfuzz.

Every error genfuzz raises on purpose derives from :class:`GenfuzzError`, so a
caller (and the CLI) can catch them all in one place. Each subclass keeps the
data that explains it as attributes, and its message says what is wrong and,
where it helps, what would be right.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .result import SimResult


class GenfuzzError(Exception):
    """Base class of every error genfuzz raises on purpose."""


class ConfigError(GenfuzzError, ValueError):
    """A gain, partition, scenario or option value is invalid.

    Attributes:
        name: Name of the offending parameter.
        value: The value that was given.

    """

    def __init__(self, name: str, value: Any, reason: str, *, message: str | None = None) -> None:
        self.name = name
        self.value = value
        super().__init__(message or f"{name} {reason}, got {_short(value)}")


class InfeasibleReferenceError(ConfigError):
    """The reference needs more torque than the effort limits give: refused before the run.

    The message names the joint, the torque it needs and its limit
    (:func:`genfuzz.scenarios.check_feasible`).
    """


class DimensionError(GenfuzzError, ValueError):
    """An array does not have the shape the call needs.

    Attributes:
        name: Name of the array.
        expected: Expected shape.
        actual: Shape that was given.

    """

    def __init__(self, name: str, expected: tuple[int, ...], actual: tuple[int, ...]) -> None:
        self.name = name
        self.expected = expected
        self.actual = actual
        super().__init__(f"{name} must have shape {expected}, got {actual}")


class MemoryBudgetError(GenfuzzError, MemoryError):
    """What was asked would need more memory than its budget; nothing was allocated.

    The message names the size, the budget and how to fit (a smaller
    structure, a larger budget, fewer joints).
    """


class StateFileError(GenfuzzError):
    """A saved controller state cannot be loaded (corrupt, other robot, other structure)."""


class FileProblem(GenfuzzError):
    """A file (or named resource) cannot be used; the message is ``"PATH: REASON"``.

    Attributes:
        path: The file, folder or name concerned.
        reason: What is wrong with it.

    """

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class RobotError(FileProblem):
    """A robot description (URDF file or robot name) cannot be used."""


class UnknownRobotError(RobotError):
    """A robot name is neither a file nor a known robot.

    Attributes:
        name: The name that was asked for.
        available: The known names.
        close: Close matches among the known names.

    """

    def __init__(self, name: str, available: list[str], close: list[str]) -> None:
        self.name = name
        self.available = available
        self.close = close
        hint = f"did you mean {', '.join(close)}? " if close else ""
        super().__init__(
            name,
            f"no such file or robot name; {hint}available robots: {', '.join(available)}",
        )


class ReferenceFileError(FileProblem):
    """A reference trajectory file (CSV) cannot be used."""


class OutputError(FileProblem):
    """An output location cannot be used."""


class RunFolderError(FileProblem):
    """A run folder's files (``summary.json``, a CSV) cannot be read back."""


class SimulationError(GenfuzzError):
    """A simulation could not be completed.

    Attributes:
        result: The samples computed before the failure (may be empty).

    """

    def __init__(self, message: str, result: SimResult | None = None) -> None:
        self.result = result
        super().__init__(message)


class DivergenceError(SimulationError):
    """The closed loop diverged: a non-finite or runaway state.

    Attributes:
        time: Simulated time of detection [s].
        joint: Name of the first joint found diverging.
        result: The samples up to (excluding) the diverging step.

    """

    def __init__(self, time: float, joint: str, what: str, result: SimResult | None) -> None:
        self.time = time
        self.joint = joint
        super().__init__(f"diverged at t = {time:.3f} s on joint {joint!r}: {what}", result)


class ControllerError(SimulationError):
    """A controller returned something that is not a torque vector.

    Attributes:
        controller: The controller's name.
        time: Simulated time of the step [s].
        result: The samples before that step.

    """

    def __init__(self, controller: str, time: float, what: str, result: SimResult | None) -> None:
        self.controller = controller
        self.time = time
        super().__init__(f"controller {controller!r} at t = {time:.3f} s: {what}", result)


class InterruptedRun(SimulationError):
    """The user interrupted a simulation (Ctrl-C or SIGTERM); ``result`` holds what was done."""

    def __init__(self, time: float, result: SimResult | None) -> None:
        self.time = time
        super().__init__(f"interrupted at t = {time:.3f} s", result)


class PlantError(GenfuzzError):
    """A plant (simulation engine) cannot be built for a robot.

    Attributes:
        name: The robot or engine concerned.
        reason: What is wrong.

    """

    def __init__(self, name: str, reason: str) -> None:
        self.name = name
        self.reason = reason
        super().__init__(f"{name}: {reason}")


class MuJoCoNotFound(PlantError):
    """mujoco, the optional second engine, is not installed."""

    def __init__(self) -> None:
        super().__init__("mujoco", "not found, try: pip install 'genfuzz[mujoco]'")


class PlantStop(PlantError):
    """A plant stopped the run: a guard tripped, the link was lost, the robot is in error.

    Raised by a plant's ``advance``; the loop keeps every sample before it, as
    for a divergence, and the run exits with code 1.

    Attributes:
        name: The plant or joint concerned.
        reason: Why it stopped.
        result: The samples before the stop (set by the loop; None before).

    """

    def __init__(self, name: str, reason: str, result: SimResult | None = None) -> None:
        self.result = result
        super().__init__(name, reason)


class FrankaNotFound(PlantError):
    """pylibfranka, the optional Franka interface, is not installed."""

    def __init__(self) -> None:
        super().__init__("pylibfranka", "not found, try: pip install 'genfuzz[franka]'")


class ClusterError(GenfuzzError):
    """The cluster that runs a study cannot be reached, or was lost during it."""


class VizError(GenfuzzError):
    """The robot cannot be drawn, or the viewer cannot be started."""


class MeshcatNotFound(VizError):
    """meshcat, the optional viewer, is not installed."""

    def __init__(self) -> None:
        super().__init__("meshcat not found, try: pip install 'genfuzz[viz]'")


class PlantWarning(UserWarning):
    """A plant's engine noted something (MuJoCo's ``WARNING:`` lines), shown as one line."""


class VizWarning(UserWarning):
    """Something of the robot could not be drawn as described (e.g. a missing mesh)."""


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
