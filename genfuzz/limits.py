"""Resource guards: every size genfuzz checks before it allocates or reads.

Each guard has a default and an environment variable that changes it
(docs/limits.md lists them). A refusal is one line that gives the limit and
the variable, e.g. ``… exceeds the limit of 128 joints (set GENFUZZ_MAX_JOINTS
to raise it)``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from .exceptions import ConfigError


@dataclass(frozen=True)
class Limit:
    """One resource guard.

    Attributes:
        env: Environment variable that sets it.
        default: Value when the variable is not set.
        unit: Unit of the value, as the messages print it.
        what: What it bounds (one line, for docs/limits.md).

    """

    env: str
    default: float
    unit: str
    what: str

    def value(self) -> float:
        """The limit in force: the environment variable's value, else the default.

        Raises:
            ConfigError: The variable is set to something that is not a number > 0.

        """
        raw = os.environ.get(self.env)
        if raw is None or not raw.strip():
            return self.default
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not (value > 0 and math.isfinite(value)):
            raise ConfigError(
                self.env, raw, "", message=f"{self.env}={raw!r} must be a finite number > 0"
            )
        return value

    def hint(self) -> str:
        """``limit of N UNIT (set ENV to raise it)``."""
        return f"limit of {self.value():g} {self.unit} (set {self.env} to raise it)"


#: URDF file size.
URDF_MB = Limit("GENFUZZ_MAX_URDF_MB", 64, "MB", "size of a URDF file, checked before reading")
#: Movable joints of a URDF (Pinocchio's data grows as nv³: 128 joints ≈ 0.2 GB).
JOINTS = Limit(
    "GENFUZZ_MAX_JOINTS",
    128,
    "joints",
    "movable joints of a URDF (checked before Pinocchio) and of `make-arm N`",
)
#: Joints of every kind; Pinocchio's recursive parser overflows its stack near 10 000.
ALL_JOINTS = Limit(
    "GENFUZZ_MAX_URDF_JOINTS",
    2000,
    "joints",
    "joints of any kind (fixed included) in a URDF; above ~5000 Pinocchio's "
    "recursive parser crashes, so raise with care",
)
#: Reference CSV file size.
CSV_MB = Limit("GENFUZZ_MAX_CSV_MB", 256, "MB", "size of a reference CSV, checked before reading")
#: Reference CSV rows.
CSV_ROWS = Limit("GENFUZZ_MAX_CSV_ROWS", 1_000_000, "rows", "sample rows of a reference CSV")
#: Memory for the samples a run records.
RUN_MB = Limit(
    "GENFUZZ_MAX_RUN_MB",
    1024,
    "MB",
    "memory of the time series one run records, and of a reference CSV's spline, "
    "estimated before simulating or while reading (see the notes)",
)
#: Controller steps of one run.
STEPS = Limit(
    "GENFUZZ_MAX_STEPS", 100_000_000, "steps", "controller steps of one run (duration / dt)"
)
#: Robots of a study file.
STUDY_ROBOTS = Limit("GENFUZZ_MAX_STUDY_ROBOTS", 1000, "robots", "robots of a study file")
#: Study file (TOML) size.
STUDY_MB = Limit("GENFUZZ_MAX_STUDY_MB", 4, "MB", "size of a study file (TOML)")
#: Runs of one comparison.
COMPARE_JOBS = Limit(
    "GENFUZZ_MAX_JOBS", 10_000, "runs", "runs of one comparison (robots × scenarios × controllers)"
)
#: Mesh file size (the viewer and the HTML replay embed meshes).
MESH_MB = Limit(
    "GENFUZZ_MAX_MESH_MB", 32, "MB", "size of one mesh file the viewer or an HTML replay loads"
)
#: Run-folder files read back by ``replay`` (summary.json, CSV).
RUN_FILE_MB = Limit(
    "GENFUZZ_MAX_RUN_FILE_MB", 1024, "MB", "size of a run's summary.json or CSV read by replay"
)
#: Gains files (TOML) and other small text files genfuzz reads.
GAINS_MB = Limit(
    "GENFUZZ_MAX_GAINS_MB", 4, "MB", "size of a gains file (TOML) and a run's manifest"
)
#: A study's rows.jsonl and a tuning's optuna.journal.
ROWS_MB = Limit(
    "GENFUZZ_MAX_ROWS_MB",
    1024,
    "MB",
    "size of a study's rows.jsonl or a tuning's optuna.journal read on resuming",
)
#: A learned-state file: its size and the declared size of its content.
STATE_MB = Limit(
    "GENFUZZ_MAX_STATE_MB",
    1024,
    "MB",
    "size of a controller state file (.npz) and of the content its archive declares, "
    "checked before anything is decompressed",
)
#: Nesting of a TOML or JSON document genfuzz reads.
DEPTH = Limit(
    "GENFUZZ_MAX_DEPTH",
    64,
    "levels",
    "nesting of tables, arrays and objects in a TOML or JSON file genfuzz reads",
)
#: Every network wait (a connection, a peer's answer, a scheduler's silence).
NETWORK_TIMEOUT_S = Limit(
    "GENFUZZ_NETWORK_TIMEOUT_S",
    30,
    "s",
    "any network wait: connecting to a --scheduler, its handshake, its silence during a study",
)
#: Samples of one study.
STUDY_SAMPLES = Limit(
    "GENFUZZ_MAX_STUDY_SAMPLES",
    1_000_000,
    "samples",
    "samples of one study (`samples`, `--samples`)",
)
#: Worker processes a study or tuning starts on this machine.
WORKERS = Limit(
    "GENFUZZ_MAX_WORKERS", 256, "workers", "worker processes of a local cluster (`--workers`)"
)

#: Every guard, in the order of docs/limits.md.
LIMITS: tuple[Limit, ...] = (
    URDF_MB,
    JOINTS,
    ALL_JOINTS,
    CSV_MB,
    CSV_ROWS,
    RUN_MB,
    STEPS,
    STUDY_ROBOTS,
    STUDY_MB,
    COMPARE_JOBS,
    MESH_MB,
    RUN_FILE_MB,
    GAINS_MB,
    ROWS_MB,
    STATE_MB,
    DEPTH,
    NETWORK_TIMEOUT_S,
    STUDY_SAMPLES,
    WORKERS,
)


#: Values a run records per sample and joint (q, q̇, q_d, q̇_d, τ, τ_cmd and
#: telemetry), times two for the CSV's stacked copy.
RUN_FLOATS_PER_JOINT = 2 * 12


def check_run(steps: float, n: int, what: str) -> None:
    """Refuse, before anything is allocated, a run of ``steps`` samples of ``n`` joints.

    Args:
        steps: Samples the run records (``duration / dt``).
        n: Joints.
        what: How the count came about, for the message (``duration 5 s / dt 0.001 s``).

    Raises:
        ConfigError: Over :data:`STEPS`, or the samples would take more than
            :data:`RUN_MB`; one line with the size, the limit and its variable.

    """
    if steps > STEPS.value():
        raise ConfigError(
            "duration",
            what,
            "",
            message=f"a run of {steps:.3g} steps ({what}) exceeds the {STEPS.hint()}",
        )
    check_memory(
        f"a run of {steps:.3g} steps × {n} joints ({what})",
        steps * (1 + n * RUN_FLOATS_PER_JOINT) * 8,
        "duration",
    )


def check_memory(what: str, nbytes: float, name: str = "size", verb: str = "record") -> None:
    """Refuse, before allocating, ``what`` if its ``nbytes`` exceed :data:`RUN_MB`.

    Raises:
        ConfigError: ``WHAT would VERB N MB, over the limit of … (set … to raise it)``.

    """
    megabytes = nbytes / 1e6
    if not megabytes <= RUN_MB.value():
        raise ConfigError(
            name,
            what,
            "",
            message=f"{what} would {verb} {megabytes:.4g} MB, over the {RUN_MB.hint()}",
        )


def check_count(limit: Limit, count: float, name: str, what: str) -> None:
    """Refuse ``count`` over ``limit``: ``WHAT exceed(s) the limit of … (set ENV to raise it)``.

    Raises:
        ConfigError: ``count`` is over the limit (``name`` is the parameter).

    """
    if count > limit.value():
        raise ConfigError(name, count, "", message=f"{what} the {limit.hint()}")


def file_size_limit(limit: Limit) -> int:
    """A ``…_MB`` limit in bytes."""
    return int(limit.value() * 1e6)
