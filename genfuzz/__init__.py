"""genfuzz: robust adaptive fuzzy tracking control for any robot arm.

The controller of Ho, Wong and Rad (2007), "Robust fuzzy tracking control for
robotic manipulators", for an arm of any joint count described by a URDF,
with Pinocchio's rigid-body dynamics as the plant.
"""

from ._process import numba_cache_dir as _numba_cache_dir
from ._version import __version__

_numba_cache_dir()  # before anything imports numba

from .controllers import (  # noqa: E402
    AdaptiveFuzzyISMC,
    AFISMCGains,
    ComputedTorque,
    Controller,
    PDGravity,
    SlidingMode,
    SlotineLi,
    StepController,
    TrackingError,
    Universes,
)
from .drive import Drive  # noqa: E402
from .exceptions import (  # noqa: E402
    ClusterError,
    ConfigError,
    ControllerError,
    DimensionError,
    DivergenceError,
    FileProblem,
    FrankaNotFound,
    GenfuzzError,
    InfeasibleReferenceError,
    InterruptedRun,
    MemoryBudgetError,
    MeshcatNotFound,
    MuJoCoNotFound,
    OutputError,
    PlantError,
    PlantStop,
    PlantWarning,
    ReferenceFileError,
    RobotError,
    RunFolderError,
    SimulationError,
    StateFileError,
    UnknownRobotError,
    VizError,
    VizWarning,
)
from .loop import LoopModel  # noqa: E402
from .metrics import Metrics, compute_metrics  # noqa: E402
from .paper import (  # noqa: E402
    PAPER_GAINS,
    PAPER_UNIVERSES,
    paper_computed_torque,
    paper_controller,
)
from .plants import MuJoCoPlant, PinocchioPlant, Plant  # noqa: E402
from .reference import CsvReference, Reference, ReferenceSample, Sinusoid  # noqa: E402
from .result import SimResult  # noqa: E402
from .robot import JointInfo, Robot  # noqa: E402
from .robots import available_robots, load_robot  # noqa: E402
from .scenarios import Scenario, paper_reference, paper_scenario  # noqa: E402
from .sensing import Actuation, Sensing, loop_model  # noqa: E402
from .sim import simulate, simulate_scenario  # noqa: E402
from .uncertainty import Disturbance, Friction, Payload, Uncertainty, pick_and_place  # noqa: E402

__all__ = [
    "AFISMCGains",
    "Actuation",
    "AdaptiveFuzzyISMC",
    "ClusterError",
    "ComputedTorque",
    "ConfigError",
    "Controller",
    "ControllerError",
    "CsvReference",
    "DimensionError",
    "Disturbance",
    "DivergenceError",
    "Drive",
    "FileProblem",
    "FrankaNotFound",
    "Friction",
    "GenfuzzError",
    "InfeasibleReferenceError",
    "InterruptedRun",
    "JointInfo",
    "LoopModel",
    "MemoryBudgetError",
    "MeshcatNotFound",
    "Metrics",
    "MuJoCoNotFound",
    "MuJoCoPlant",
    "OutputError",
    "PAPER_GAINS",
    "PAPER_UNIVERSES",
    "PDGravity",
    "Payload",
    "PinocchioPlant",
    "Plant",
    "PlantError",
    "PlantStop",
    "PlantWarning",
    "Reference",
    "ReferenceFileError",
    "ReferenceSample",
    "Robot",
    "RobotError",
    "RunFolderError",
    "Scenario",
    "Sensing",
    "SimResult",
    "SimulationError",
    "Sinusoid",
    "SlidingMode",
    "SlotineLi",
    "StateFileError",
    "StepController",
    "TrackingError",
    "Uncertainty",
    "Universes",
    "UnknownRobotError",
    "VizError",
    "VizWarning",
    "__version__",
    "available_robots",
    "compute_metrics",
    "load_robot",
    "loop_model",
    "paper_computed_torque",
    "paper_controller",
    "paper_reference",
    "paper_scenario",
    "pick_and_place",
    "simulate",
    "simulate_scenario",
]
