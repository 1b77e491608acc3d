"""What the commands share: argument types and options, exit codes, the command line.

Also the robot (``ROBOT``, ``--lock``, ``--joints``) and the study
(``--config``, ``--duration``, ``--dt``, ``--scenario``) the arguments name.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._checks import parse_integer, parse_number
from ..exceptions import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from ..config import ConfigRobot, Study
    from ..robot import Robot

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def positive_float(text: str) -> float:
    try:
        value = parse_number(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def memory_mib(text: str) -> float:
    """A memory size [MiB]: a finite number > 0, at least a byte, at most this machine's memory."""
    value = positive_float(text)
    if value * 2**20 < 1:
        raise argparse.ArgumentTypeError(f"{text!r} MiB is less than a byte")
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        total = 0.0
    if total > 0 and value > total:
        raise argparse.ArgumentTypeError(
            f"{text!r} MiB is more than this machine's memory ({total:.0f} MiB)"
        )
    return value


def integer(text: str) -> int:
    """An integer argument (ASCII digits and a sign: not ``1_0``, not ``٣``)."""
    try:
        return parse_integer(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def positive_int(text: str) -> int:
    try:
        value = parse_integer(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 1")
    return value


def float_list(text: str) -> list[float]:
    values = []
    for part in text.split(","):
        try:
            values.append(parse_number(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{part!r} is not a number") from None
    return values


def parse_lock(text: str) -> dict[str, float]:
    """``JOINT[=VALUE],...`` → {joint: value}; a joint without value is locked at 0.

    Raises:
        ConfigError: Malformed entry or non-numeric value.

    """
    lock: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.strip().partition("=")
        name = name.strip()
        if not name or (sep and not value.strip()):
            raise ConfigError(
                "--lock",
                text,
                "is malformed",
                message=f"--lock: malformed entry {part!r}, expected JOINT or JOINT=VALUE",
            )
        try:
            number = parse_number(value) if sep else 0.0
        except ValueError:
            raise ConfigError(
                "--lock",
                text,
                "is malformed",
                message=f"--lock: value of {name!r} is not a number: {value!r}",
            ) from None
        if number != number or abs(number) == float("inf"):
            raise ConfigError(
                "--lock", text, "is malformed", message=f"--lock: value of {name!r} is not finite"
            )
        if name in lock:
            raise ConfigError(
                "--lock", text, "is malformed", message=f"--lock: joint {name!r} is given twice"
            )
        lock[name] = number
    return lock


def parse_joints(text: str) -> list[str]:
    """``PATTERN[,PATTERN...]`` → patterns (shell-style globs) of the joints to keep.

    Raises:
        ConfigError: An empty pattern.

    """
    patterns = [part.strip() for part in text.split(",")]
    if not all(patterns):
        raise ConfigError(
            "--joints",
            text,
            "is malformed",
            message=f"--joints: empty pattern in {text!r}, expected PATTERN[,PATTERN...]",
        )
    return patterns


def add_lock(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--lock",
        default=None,
        metavar="JOINT[=VALUE],...",
        help="hold joints fixed (value in rad or m, default 0); adds to a named robot's locks",
    )
    parser.add_argument(
        "--joints",
        default=None,
        metavar="PATTERN[,PATTERN...]",
        help="keep only these joints (shell-style patterns, e.g. 'arm_left_*'); "
        "the others are locked at home",
    )


def plant_name(text: str) -> str:
    """``--plant``'s value: a plant :func:`genfuzz.plants.make_plant` builds (options checked)."""
    from ..plants import PLANTS, check_plant, franka_options, mujoco_options

    if text in PLANTS:
        return text
    try:
        if franka_options(text) is not None or mujoco_options(text) is not None:
            return check_plant(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    raise argparse.ArgumentTypeError(
        f"invalid choice: {text!r} (choose from {', '.join(map(repr, PLANTS))}, "
        "'mujoco:KEY=VALUE,…', 'mujoco:franka', 'franka:HOST')"
    )


def add_plant(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plant",
        type=plant_name,
        default="pinocchio",
        metavar="{pinocchio,mujoco,mujoco:franka,franka:HOST}",
        help="the engine of the true arm (default pinocchio; mujoco needs genfuzz[mujoco], "
        "options after a colon: integrator=rk4|euler|implicitfast, substeps=N; mujoco:franka "
        "simulates a --plant franka run: the robot's conventions, franky-sim's integrator), or "
        "a Franka at HOST through libfranka (genfuzz[franka]; options after commas: "
        "rate_limit=N·m/s, max_missed=TICKS, budget=S, position_margin=RAD, "
        "velocity_fraction=F, move_speed=RAD/S, realtime=1; docs/robots.md)",
    )
    parser.add_argument(
        "--yes",
        action="store_true",
        help="--plant franka: move the robot to the reference's start without asking",
    )


def add_structure(parser: argparse.ArgumentParser) -> None:
    from ..fuzzy import STRUCTURES

    parser.add_argument(
        "--structure",
        choices=STRUCTURES,
        default=None,
        help="fuzzy structure of afismc and afismc-prior (default auto: the paper's full "
        "system where it fits the memory budget, else one per joint neighbourhood)",
    )
    parser.add_argument(
        "--memory-budget",
        type=memory_mib,
        default=None,
        metavar="MIB",
        help="largest consequent memory of one fuzzy controller [MiB] (default 1024)",
    )


def structure_gains(args: argparse.Namespace, study: Study) -> Study:
    """``study`` with --structure and --memory-budget given to its fuzzy controllers."""
    from ..controllers.registry import ADAPTIVE

    extra: dict[str, Any] = {}
    if getattr(args, "structure", None):
        extra["structure"] = args.structure
    if getattr(args, "memory_budget", None):
        extra["memory_budget"] = int(args.memory_budget * 2**20)
    if not extra:
        return study
    controllers = {name: dict(gains) for name, gains in study.controllers.items()}
    for name in ADAPTIVE:
        controllers.setdefault(name, {}).update(extra)
    return replace(study, controllers=controllers)


def load_robot_arg(args: argparse.Namespace) -> Robot:
    """The robot ``ROBOT`` names, with ``--lock`` and ``--joints`` applied."""
    from ..robots import load_robot

    lock = parse_lock(args.lock) if args.lock else None
    joints = parse_joints(args.joints) if args.joints is not None else None
    return load_robot(args.robot, lock=lock, joints=joints)


def with_selection(args: argparse.Namespace, spec: ConfigRobot) -> ConfigRobot:
    """``spec`` with ``--joints`` replacing its joints and ``--lock`` added to its locks."""
    changes: dict[str, Any] = {}
    if args.joints is not None:
        changes["joints"] = tuple(parse_joints(args.joints))
    if args.lock:
        changes["lock"] = tuple({**dict(spec.lock), **parse_lock(args.lock)}.items())
    return replace(spec, **changes) if changes else spec


def load_study_arg(args: argparse.Namespace) -> Study:
    """The study of ``--config`` (or an empty one) with ``--duration``/``--dt`` applied."""
    from ..config import Study, load_study

    study = load_study(args.config) if args.config else Study()
    changes = {k: getattr(args, k) for k in ("duration", "dt") if getattr(args, k) is not None}
    if changes:
        study = replace(study, settings={**study.settings, **changes})
    return study


def scenario_names(args: argparse.Namespace, study: Study) -> list[str | None]:
    """``--scenario``'s names, else the study's, else [None] (the default scenario)."""
    from ..scenarios import parse_scenarios

    if not args.scenario:
        return list(study.scenarios or [None])
    if "uncertainty" in study.settings:
        raise ConfigError(
            "--scenario",
            args.scenario,
            "",
            message="--scenario cannot be combined with [uncertainty] in --config",
        )
    return list(parse_scenarios(args.scenario))


def copy_config(args: argparse.Namespace, out: Path) -> None:
    """The study file into ``out`` (never over a user's file of that name)."""
    from ..report.folder import copy_into

    if args.config and copy_into(args.config, out) is None and not _same(args.config, out):
        print(f"note: {out / args.config.name} is not genfuzz's, left as it is", file=sys.stderr)


def _same(config: Path, out: Path) -> bool:
    try:
        return (out / config.name).samefile(config)
    except OSError:
        return False


def command_line(args: argparse.Namespace) -> str:
    """The command as typed (``genfuzz …``, shell-quoted), for the reports that quote it."""
    return "genfuzz " + " ".join(shlex.quote(a) for a in (getattr(args, "argv", None) or []))
