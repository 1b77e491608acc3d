"""Robots by name: the arms of example-robot-data, and genfuzz's own.

example-robot-data 6.0 ships its URDFs and meshes as data only (no Python
module): they are found from the installed distribution, never from a
hard-coded path, and ``package://`` URIs resolve against its ``share``
folder.
"""

from __future__ import annotations

import difflib
import importlib.metadata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..drive import Drive
from ..exceptions import RobotError, UnknownRobotError
from ..robot import Robot

#: Folder of genfuzz's own URDFs (package data, so a wheel has them; the
#: clone's ``robots/twolink.urdf`` is a link to the one here).
OWN_ROBOTS = Path(__file__).resolve().parent / "data"


@dataclass(frozen=True)
class CatalogueEntry:
    """A named robot.

    Attributes:
        name: Name on the command line.
        urdf: Path of the URDF relative to its source folder.
        source: ``"example-robot-data"`` or ``"genfuzz"``.
        lock: Joints that are not part of the arm, held at a value.
        home: Named home configuration, joint name → position [rad]; joints
            not named sit at 0 (or mid-range when 0 is outside the limits).
        description: One line for ``genfuzz robots``.

    """

    name: str
    urdf: str
    source: str = "example-robot-data"
    lock: Mapping[str, float] = field(default_factory=dict)
    home: Mapping[str, float] = field(default_factory=dict)
    description: str = ""


_UR_HOME = {
    "shoulder_pan_joint": 0.0,
    "shoulder_lift_joint": -1.2,
    "elbow_joint": 1.4,
    "wrist_1_joint": -1.8,
    "wrist_2_joint": -1.5708,
    "wrist_3_joint": 0.0,
}

#: TALOS's "half_sitting" pose (talos_data/srdf/talos.srdf) without its root.
_TALOS_HOME = {
    "leg_left_3_joint": -0.411354,
    "leg_left_4_joint": 0.859395,
    "leg_left_5_joint": -0.448041,
    "leg_left_6_joint": -0.001708,
    "leg_right_3_joint": -0.411354,
    "leg_right_4_joint": 0.859395,
    "leg_right_5_joint": -0.448041,
    "leg_right_6_joint": -0.001708,
    "torso_2_joint": 0.006761,
    "arm_left_1_joint": 0.25847,
    "arm_left_2_joint": 0.173046,
    "arm_left_3_joint": -0.0002,
    "arm_left_4_joint": -0.525366,
    "arm_left_7_joint": 0.1,
    "arm_right_1_joint": -0.25847,
    "arm_right_2_joint": -0.173046,
    "arm_right_3_joint": 0.0002,
    "arm_right_4_joint": -0.525366,
    "arm_right_7_joint": 0.1,
}

#: TIAGo: torso half up, the arm bent in front, mid-range where it can be.
_TIAGO_HOME = {
    "torso_lift_joint": 0.15,
    "arm_1_joint": 0.7,
    "arm_2_joint": -0.3,
    "arm_3_joint": -1.0,
    "arm_4_joint": 1.5,
}

#: The robots genfuzz knows by name.
CATALOGUE: dict[str, CatalogueEntry] = {
    spec.name: spec
    for spec in (
        CatalogueEntry(
            "twolink",
            "twolink.urdf",
            source="genfuzz",
            description="the paper's two-link arm (Section 5), point masses, 2 joints",
        ),
        CatalogueEntry(
            "ur3",
            "ur_description/urdf/ur3_robot.urdf",
            home=_UR_HOME,
            description="Universal Robots UR3, 6 joints",
        ),
        CatalogueEntry(
            "ur5",
            "ur_description/urdf/ur5_robot.urdf",
            home=_UR_HOME,
            description="Universal Robots UR5, 6 joints",
        ),
        CatalogueEntry(
            "ur10",
            "ur_description/urdf/ur10_robot.urdf",
            home=_UR_HOME,
            description="Universal Robots UR10, 6 joints",
        ),
        CatalogueEntry(
            "panda",
            "panda_description/urdf/panda.urdf",
            lock={"panda_finger_joint1": 0.0},  # panda_finger_joint2 mimics it
            home={
                "panda_joint1": 0.0,
                "panda_joint2": -0.785398,
                "panda_joint3": 0.0,
                "panda_joint4": -2.35619,
                "panda_joint5": 0.0,
                "panda_joint6": 1.5707,
                "panda_joint7": 0.785398,
            },
            description="Franka Emika Panda, 7 joints (fingers locked)",
        ),
        CatalogueEntry(
            "z1",
            "z1_description/urdf/z1.urdf",
            lock={"jointGripper": 0.0},
            home={"joint2": 1.0, "joint3": -1.0},
            description="Unitree Z1, 6 joints (gripper locked)",
        ),
        CatalogueEntry(
            "kinova",
            "kinova_description/robots/kinova.urdf",
            home={
                "j2s6s200_joint_2": 2.9,
                "j2s6s200_joint_3": 1.3,
                "j2s6s200_joint_5": 1.5,
            },
            description="Kinova Jaco2 j2s6s200, 6 joints (three continuous)",
        ),
        CatalogueEntry(
            "xarm7",
            "xarm_description/urdf/xarm7.urdf",
            home={"joint4": 1.0},
            description="UFACTORY xArm7, 7 joints",
        ),
        CatalogueEntry(
            "double_pendulum",
            "double_pendulum_description/urdf/double_pendulum.urdf",
            description="a double pendulum, 2 joints, no limits",
        ),
        CatalogueEntry(
            "so100",
            "so_arm_description/urdf/so100.urdf",
            home={"shoulder_lift": 1.5, "elbow_flex": -1.5},
            # Its link "gripper" shares the joint's name: Pinocchio 4.1's
            # buildReducedModel cannot lock that joint.
            description="SO-ARM100, 6 joints (gripper included)",
        ),
        CatalogueEntry(
            "so101",
            "so_arm_description/urdf/so101.urdf",
            lock={"gripper": 0.0},
            description="SO-ARM101, 5 joints (gripper locked)",
        ),
        CatalogueEntry(
            "finger_edu",
            "finger_edu_description/robots/finger_edu.urdf",
            home={"finger_upper_to_middle_joint": 0.5, "finger_middle_to_lower_joint": -1.0},
            description="Open Dynamic Robot Initiative finger (educational), 3 joints",
        ),
        CatalogueEntry(
            "twodof",
            "asr_twodof_description/urdf/TwoDofs.urdf",
            description="ASR two-DOF arm, 2 joints",
        ),
        CatalogueEntry(
            "baxter",
            "baxter_description/urdf/baxter.urdf",
            # Arms lowered, elbows folded: gravity within 70 % of the effort
            # limits over ±0.5 rad around it (straight out it is 103 %).
            home={
                f"{side}_{joint}": value
                for side in ("left", "right")
                for joint, value in (("s1", 0.5), ("e1", 2.1), ("w1", 1.25))
            },
            description="Rethink Baxter, 17 joints (two arms, head, grippers; finger mimics "
            "follow): one arm with --joints 'left_[sew]*'",
        ),
        CatalogueEntry(
            "talos",
            "talos_data/robots/talos_reduced.urdf",
            home=_TALOS_HOME,
            description="PAL TALOS humanoid on a fixed base, 32 joints: one arm with "
            "--joints 'arm_left_*'",
        ),
        CatalogueEntry(
            "tiago",
            "tiago_description/robots/tiago.urdf",
            home=_TIAGO_HOME,
            description="PAL TIAGo with its hand on a fixed base, 48 joints (wheels "
            "continuous): the arm with --joints 'arm_*'",
        ),
    )
}


def example_robot_data_share() -> Path:
    """The ``share`` folder of the installed example-robot-data.

    Raises:
        RobotError: example-robot-data is not installed.

    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise RobotError(
            "example-robot-data", "not installed, try: pip install example-robot-data"
        ) from None
    return Path(str(dist.locate_file("cmeel.prefix/share")))


def available_robots() -> list[str]:
    """Names :func:`load_robot` accepts, sorted."""
    return sorted(CATALOGUE)


def catalogue_entry(name: str) -> CatalogueEntry:
    """The :class:`CatalogueEntry` of ``name``.

    Raises:
        UnknownRobotError: Not a known name (close matches listed).

    """
    try:
        return CATALOGUE[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(CATALOGUE), n=3, cutoff=0.5)
        raise UnknownRobotError(name, available_robots(), close) from None


def urdf_path(spec: CatalogueEntry) -> tuple[Path, list[str]]:
    """The URDF file of ``spec`` and the folders its ``package://`` URIs resolve in."""
    if spec.source == "genfuzz":
        return OWN_ROBOTS / spec.urdf, [str(OWN_ROBOTS)]
    share = example_robot_data_share()
    return share / "example-robot-data" / "robots" / spec.urdf, [str(share)]


def load_robot(
    name_or_path: str | Path,
    *,
    lock: Mapping[str, float] | None = None,
    joints: Sequence[str] | None = None,
    gravity: float | None = None,
    drive: Drive | None = None,
) -> Robot:
    """Load a robot by name (``"ur5"``, ``"panda"``, …) or from a URDF path.

    A string that names an existing file, or ends in ``.urdf``, is a path;
    anything else is looked up in :data:`CATALOGUE` (so a folder named like a
    robot, e.g. an earlier run's output ``ur5/``, does not hide the robot).

    Args:
        name_or_path: Robot name or URDF file.
        lock: Joints to hold fixed, name → position [rad or m]; for a named
            robot this is added to (and overrides) its default locks, e.g.
            Panda's fingers.
        joints: Joints to keep, shell-style patterns (``["arm_left_*"]``);
            every other joint is locked at the named robot's home (or default
            lock value), else at its neutral value (:meth:`Robot.from_urdf`).
            With a selection, a named robot's default locks apply only to the
            joints it leaves out.
        gravity: |g| [m/s²] along −z; Pinocchio's 9.81 if None.
        drive: The drive of each kept joint (rotor inertia, friction) that
            the user knows (:meth:`Robot.with_drive`): the plant and the
            controllers' nominal model have it. None: none stated.

    Returns:
        The robot; ``robot.home`` holds its named home configuration (the
        neutral one for a path).

    Raises:
        UnknownRobotError: Neither a file nor a known name.
        RobotError: The URDF cannot be used, or the selection or a lock is
            invalid.

    """
    robot = _load(name_or_path, lock, joints, gravity)
    return robot if drive is None else robot.with_drive(drive)


def _load(
    name_or_path: str | Path,
    lock: Mapping[str, float] | None,
    joints: Sequence[str] | None,
    gravity: float | None,
) -> Robot:
    text = str(name_or_path)
    path = Path(text)
    if isinstance(name_or_path, Path) or path.suffix.lower() == ".urdf" or path.is_file():
        return Robot.from_urdf(
            path, lock=lock, joints=joints, gravity=gravity, package_dirs=[str(path.parent)]
        )
    spec = catalogue_entry(text)
    urdf, package_dirs = urdf_path(spec)
    if joints is None:
        locks, home = {**spec.lock, **(lock or {})}, dict(spec.home)
    else:  # the selection decides; the default locks only give values
        locks, home = dict(lock or {}), {**spec.home, **spec.lock}
    return Robot.from_urdf(
        urdf,
        lock=locks,
        joints=joints,
        home=home,
        gravity=gravity,
        name=spec.name,
        package_dirs=package_dirs,
    )
