"""Joint selection: the model of the joints kept (shell-style globs), the rest locked.

``joints=`` keeps the joints matching shell-style patterns and locks every
other one (Pinocchio ``buildReducedModel``) at its home or neutral value; a
``<mimic>`` joint follows its leader (docs/design.md, "One arm out of a bigger
robot").
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from lxml import etree

from .. import _checks
from ..exceptions import ConfigError, RobotError
from ..urdf import captured_stderr, check_urdf_text, urdfdom_error
from .joints import _joint_kind, _joint_limits, neutral_position
from .mimic import Mimic, mimic_relations


class Selection(NamedTuple):
    """What :func:`select_joints` builds."""

    model: pin.Model
    """The model of the kept joints (mimic joints following their leader)."""
    locked: dict[str, float]
    """Locked joints and their values [rad or m]."""
    mimic: dict[str, Mimic]
    """Mimic joints that follow a kept leader, by name."""
    unmimicked: pin.Model | None
    """With such joints: the same model with them as joints of their own."""


def select_joints(
    text: str,
    source: str | Path,
    *,
    lock: Mapping[str, float] | None = None,
    joints: Sequence[str] | None = None,
    home: Mapping[str, float] | None = None,
    root: etree._Element | None = None,
) -> Selection:
    """The model of checked URDF ``text`` keeping ``joints`` and locking the rest.

    A joint is locked when ``lock`` names it, or when ``joints`` is given and
    no pattern matches it; its value is ``lock``'s, else ``home``'s, else its
    neutral value (0 within the limits, else mid-range; a continuous joint at
    angle θ is (cos θ, sin θ); a floating or planar joint at its neutral pose).
    A ``<mimic>`` joint follows its leader: with the leader kept, Pinocchio
    moves it (``JointModelMimic``); with the leader locked, it is locked at
    multiplier · value + offset.

    Args:
        text: URDF text, already checked (``genfuzz.urdf.read_urdf``).
        source: The file, for messages.
        lock: Joint name → position [rad or m].
        joints: Shell-style patterns of the joints to keep (a string is split
            at commas); all if None.
        home: Joint name → position [rad or m] for locked joints ``lock``
            does not give a value.
        root: ``text`` parsed (``genfuzz.urdf.read_checked_urdf``); parsed
            and checked here if None.

    Returns:
        The reduced model, the locked joints with their values, the mimic
        joints that follow a kept leader, and (with such joints) the same
        model with them as joints of their own.

    Raises:
        RobotError: A pattern matches no joint; a lock names an unknown or a
            mimic joint, a value outside the joint's limits, or a value for a
            floating or planar joint; nothing is left to move; Pinocchio
            cannot model a mimic joint whose leader is kept.

    """
    if isinstance(joints, str):  # "arm_*,head_*", as on the command line
        joints = [pattern.strip() for pattern in joints.split(",")]
    relations = mimic_relations(text, source)
    full = _build_model(text, check_urdf_text(text, source) if root is None else root, source)
    names = list(full.names)[1:]
    orphans = {f: r for f, r in relations.items() if r.leader not in names}
    for follower, rel in relations.items():
        if follower in orphans:
            if joints is None:  # a selection holds it at its neutral value
                raise RobotError(
                    source,
                    f"joint {follower!r} mimics {rel.leader!r}, which is not a joint; "
                    "select the joints to control with --joints",
                )
            continue
        if rel.leader in relations:
            raise RobotError(
                source,
                f"joint {follower!r} mimics {rel.leader!r}, itself a mimic joint (not supported)",
            )
    independent = [j for j in names if j not in relations]
    lock = dict(lock or {})
    for joint, value in lock.items():
        _check_lock(full, joint, value, names, relations, source)
    kept = _kept(independent, joints, source) if joints is not None else set(independent)
    kept -= set(lock)
    if not independent:
        return Selection(full, {}, {}, None)  # Robot says: no movable joint
    if not kept:
        raise RobotError(source, "no movable joint left after locking")
    values: dict[str, float | None] = {}
    for joint in independent:
        if joint in kept:
            continue
        jid = full.getJointId(joint)
        if full.joints[jid].nv != 1:
            values[joint] = None  # floating, planar, spherical: neutral pose
        elif joint in lock:
            values[joint] = float(lock[joint])
        else:
            lower, upper = _joint_limits(full, jid)
            if home and joint in home:
                values[joint] = float(np.clip(home[joint], lower, upper))
            else:
                values[joint] = float(neutral_position(np.array([lower]), np.array([upper]))[0])
    followers = {f: r for f, r in relations.items() if r.leader in kept}
    for follower, rel in relations.items():
        if follower in orphans:
            lower, upper = _joint_limits(full, full.getJointId(follower))
            values[follower] = float(neutral_position(np.array([lower]), np.array([upper]))[0])
        elif follower not in followers:
            leader = values[rel.leader]
            values[follower] = None if leader is None else rel.multiplier * leader + rel.offset
    model = full
    if followers:
        try:
            model = pin.buildModelFromXML(
                _without_mimic(text, source, set(relations) - set(followers)), mimic=True
            )
        except (RuntimeError, ValueError) as exc:
            leaders = sorted({r.leader for r in followers.values()})
            them = "them" if len(leaders) > 1 else "it"
            raise RobotError(
                source,
                f"Pinocchio cannot model the mimic joints of {', '.join(map(repr, leaders))} "
                f"({str(exc).strip()}); lock {them} or leave {them} out of the joints",
            ) from None
    locked = {j: float(v) for j, v in values.items() if v is not None}
    reduced = _reduce(model, values, source)
    unmimicked = _reduce(full, values, source) if followers else None
    return Selection(reduced, locked, followers, unmimicked)


def _reduce(model: pin.Model, values: Mapping[str, float | None], source: str | Path) -> pin.Model:
    """``model`` with the joints of ``values`` locked there (None: the neutral pose)."""
    if not values:
        return model
    q_ref = pin.neutral(model)
    ids = []
    for joint, held in values.items():
        jid = model.getJointId(joint)
        ids.append(jid)
        if held is None:
            continue
        iq = model.joints[jid].idx_q
        if model.joints[jid].nq == 2:  # continuous: (cos θ, sin θ)
            q_ref[iq : iq + 2] = np.cos(held), np.sin(held)
        else:
            q_ref[iq] = held
    try:
        return pin.buildReducedModel(model, sorted(ids), q_ref)
    except (RuntimeError, ValueError) as exc:
        raise RobotError(source, f"Pinocchio cannot lock the joints: {str(exc).strip()}") from None


def _check_lock(
    model: pin.Model,
    joint: str,
    value: float,
    names: list[str],
    relations: Mapping[str, Mimic],
    source: str | Path,
) -> None:
    """Refuse a lock of an unknown or mimic joint, or at a value it cannot take."""
    if joint not in names:
        raise RobotError(source, f"cannot lock unknown joint {joint!r}; joints: {', '.join(names)}")
    if joint in relations:
        leader = relations[joint].leader
        raise RobotError(
            source, f"cannot lock joint {joint!r}: it mimics {leader!r}; lock {leader!r} instead"
        )
    try:
        value = _checks.finite(f"lock value of {joint}", value)
    except ConfigError as exc:
        raise RobotError(source, str(exc)) from None
    jid = model.getJointId(joint)
    if model.joints[jid].nv != 1:
        raise RobotError(
            source,
            f"cannot lock joint {joint!r} at a value: it is {_joint_kind(model, jid)} "
            "(left out of the joints, it is held at its neutral pose)",
        )
    lower, upper = _joint_limits(model, jid)
    if not lower <= value <= upper:
        raise RobotError(
            source,
            f"cannot lock joint {joint!r} at {value:g}: outside its limits [{lower:g}, {upper:g}]",
        )


def _kept(independent: list[str], patterns: Sequence[str], source: str | Path) -> set[str]:
    """The joints of ``independent`` matching any of ``patterns`` (fnmatch, case-sensitive)."""
    kept: set[str] = set()
    for pattern in patterns:
        matched = [j for j in independent if fnmatch.fnmatchcase(j, pattern)]
        if not matched:
            raise RobotError(
                source,
                f"joint pattern {pattern!r} matches no joint; joints: {', '.join(independent)}",
            )
        kept.update(matched)
    return kept


def _build_model(text: str, root: etree._Element, source: str | Path) -> pin.Model:
    """Pinocchio's model of checked URDF text; any note of urdfdom's is a refusal.

    urdfdom writes its notes to stderr and goes on with part of the robot
    (a link without its ``<inertial>``); they are captured, never shown, and
    the first becomes the one line of the error. The loaded mass is then
    compared with the URDF's.
    """
    failure: Exception | None = None
    with captured_stderr() as captured:
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as exc:
            failure = exc
    note = urdfdom_error("".join(captured))
    if note is not None:
        raise RobotError(source, f"Pinocchio's URDF parser (urdfdom) refused part of it: {note}")
    if failure is not None:
        reason = str(failure).strip().splitlines()[0] if str(failure).strip() else "unknown"
        raise RobotError(source, f"Pinocchio cannot load it: {reason}")
    expected = 0.0
    for link in root.findall("link"):
        mass = link.find("inertial/mass")
        if mass is not None:
            expected += float(mass.get("value", "0"))
    loaded = float(sum(model.inertias[j].mass for j in range(model.njoints)))
    if abs(loaded - expected) > 1e-9 * max(abs(expected), 1.0):
        raise RobotError(
            source,
            f"Pinocchio loaded {loaded:g} kg of the URDF's {expected:g} kg (a link's "
            "<inertial> was dropped)",
        )
    return model


def _without_mimic(text: str, source: str | Path, followers: set[str]) -> str:
    """URDF ``text`` with the ``<mimic>`` of ``followers`` removed (they load as joints)."""
    if not followers:
        return text
    root = check_urdf_text(text, source)
    for joint in root.findall("joint"):
        if joint.get("name") in followers:
            for elem in joint.findall("mimic"):
                joint.remove(elem)
    return etree.tostring(root, encoding="unicode")
