"""Read and validate URDF text before anything else parses it.

What genfuzz accepts is exactly what Pinocchio's URDF parser (urdfdom) loads
as written. urdfdom never expands XML entities; it reads numbers with its own
strict parser (``strToDouble``: a C-locale ``istream >> double`` that must
consume the whole text) and, when one fails inside an ``<inertial>``, prints
a note on stderr and loads the link massless; it ignores namespaced and
mis-cased tags; it segfaults on a kinematic loop or on a chain of thousands
of joints. genfuzz therefore checks the text itself, once, with a parser that
resolves no entity and fetches nothing: the file, the numbers (urdfdom's
grammar), the names, the tree (one root, one parent per link, no cycle), the
joint counts (:mod:`genfuzz.limits`), the inertias and the joint limits; and
:func:`captured_stderr` keeps urdfdom's own notes from reaching the terminal
so the caller can turn them into one line.
"""

from __future__ import annotations

import math
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from lxml import etree

from . import limits
from ._files import decode_text, read_limited
from .exceptions import RobotError

#: A number as urdfdom's ``strToDouble`` reads it: optional leading white
#: space, sign, digits with an optional point, optional exponent, nothing
#: after (no ``nan``, ``inf``, hex, ``_`` or trailing space).
_NUMBER = re.compile(r"[ \t\n\r\f\v]*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.A)

#: Attributes urdfdom reads as one number, by element tag.
_SCALARS: dict[str, tuple[str, ...]] = {
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "safety_controller": ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"),
    "calibration": ("rising", "falling"),
    "mimic": ("multiplier", "offset"),
    "cylinder": ("radius", "length"),
    "capsule": ("radius", "length"),
    "sphere": ("radius",),
}

#: Attributes urdfdom reads as a vector (pieces split on spaces), with their length.
_VECTORS: dict[str, dict[str, int]] = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "box": {"size": 3},
    "mesh": {"scale": 3},
    "color": {"rgba": 4},
}

#: Every attribute urdfdom reads, by element tag (for namespaced or mis-cased variants).
_ATTRIBUTES: dict[str, tuple[str, ...]] = {
    **_SCALARS,
    **{tag: tuple(attrs) for tag, attrs in _VECTORS.items()},
    "robot": ("name", "version"),
    "link": ("name",),
    "joint": ("name", "type"),
    "parent": ("link",),
    "child": ("link",),
    "mimic": ("joint", "multiplier", "offset"),
    "mesh": ("filename", "scale"),
    "material": ("name",),
    "texture": ("filename",),
    "visual": ("name",),
    "collision": ("name",),
}

#: Every element urdfdom reads.
_TAGS = frozenset(_ATTRIBUTES) | {"inertial", "geometry"}

#: Joint types that move (everything but ``fixed``).
_MOVABLE = ("revolute", "continuous", "prismatic", "floating", "planar")


def read_urdf(path: str | Path) -> str:
    """Return the text of a URDF file after checking it.

    Checks: the file exists and is a regular, readable, non-empty text file
    no larger than :data:`genfuzz.limits.URDF_MB` (checked before reading);
    then :func:`check_urdf_text`.

    Args:
        path: URDF file.

    Returns:
        The file's text, as read.

    Raises:
        RobotError: Naming the file and what is wrong with it.

    """
    return read_checked_urdf(path)[0]


def read_checked_urdf(path: str | Path) -> tuple[str, etree._Element]:
    """Like :func:`read_urdf`; also returns the checked root element."""
    path = Path(path)
    data = read_limited(path, limits.URDF_MB, RobotError)
    if not data.strip():
        raise RobotError(path, "file is empty")
    if b"\x00" in data:
        raise RobotError(path, "binary file, not URDF (XML) text")
    text = decode_text(data, path, RobotError)
    return text, check_urdf_text(text, path)


def parse_number(raw: str) -> float | None:
    """``raw`` as urdfdom's ``strToDouble`` reads it; None where urdfdom fails.

    Overflow (``1e400``) is a failure in urdfdom; underflow reads as 0.
    """
    if not _NUMBER.fullmatch(raw):
        return None
    value = float(raw)
    return value if math.isfinite(value) else None


def _number_error(elem: etree._Element, attr: str, raw: str, what: str = "a number") -> str:
    return (
        f"<{elem.tag} {attr}={raw!r}> on line {elem.sourceline} is not {what} as "
        "urdfdom reads it (digits, '.', exponent; no spaces after, no nan/inf)"
    )


def check_urdf_text(text: str, source: str | Path = "<string>") -> etree._Element:
    """Check URDF text as :func:`read_urdf` does; return the parsed root element.

    Raises:
        RobotError: The first problem found, naming ``source`` and the line,
            link or joint.

    """
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        # Refused before parsing: no entity is ever expanded or fetched.
        raise RobotError(
            source,
            "XML DTD or entity declarations are not allowed in a URDF "
            "(Pinocchio's parser would not expand them)",
        )
    parser = etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_comments=True,
    )
    try:
        root = etree.fromstring(text.encode("utf-8"), parser)
    except etree.XMLSyntaxError as exc:
        raise RobotError(source, f"malformed XML: {exc.msg}") from None
    for node in root.iter():
        if isinstance(node, etree._Entity):
            raise RobotError(source, "XML entity references are not allowed in a URDF")
    if root.tag != "robot":
        raise RobotError(source, f"not a URDF: root element is <{root.tag}>, expected <robot>")
    if not (root.get("name") or "").strip():
        raise RobotError(source, "<robot> has no name (urdfdom refuses it)")
    _check_counts(root, source)
    _check_spelling(root, source)
    _check_numbers(root, source)
    parent_of = _check_tree(root, source)
    _check_inertials(root, source, _moving_links(root, parent_of))
    _check_joints(root, source)
    return root


def _check_counts(root: etree._Element, source: str | Path) -> None:
    """Joint counts within :data:`limits.ALL_JOINTS` and :data:`limits.JOINTS`."""
    joints = root.findall("joint")
    if len(joints) > limits.ALL_JOINTS.value():
        raise RobotError(source, f"{len(joints)} joints exceed the {limits.ALL_JOINTS.hint()}")
    movable = sum(1 for j in joints if j.get("type") in _MOVABLE)
    if movable > limits.JOINTS.value():
        raise RobotError(source, f"{movable} movable joints exceed the {limits.JOINTS.hint()}")


def _check_spelling(root: etree._Element, source: str | Path) -> None:
    """Refuse namespaced or mis-cased URDF tags and attributes: urdfdom ignores them."""
    for elem in root.iter():
        if not isinstance(elem.tag, str):
            continue
        qname = etree.QName(elem)
        local = qname.localname
        if qname.namespace is not None and local in _TAGS:
            shown = f"{elem.prefix}:{local}" if elem.prefix else local
            raise RobotError(
                source,
                f"<{shown}> on line {elem.sourceline} is namespaced: urdfdom ignores it "
                f"(write <{local}>)",
            )
        if qname.namespace is None and local not in _TAGS and local.lower() in _TAGS:
            raise RobotError(
                source,
                f"<{local}> on line {elem.sourceline}: URDF tags are lower case, urdfdom "
                f"ignores it (write <{local.lower()}>)",
            )
        known = _ATTRIBUTES.get(local) if qname.namespace is None else None
        if not known:
            continue
        for attr in elem.attrib:
            aq = etree.QName(attr)
            if aq.namespace is not None and aq.localname in known:
                raise RobotError(
                    source,
                    f"<{local}> on line {elem.sourceline}: attribute {aq.localname!r} is "
                    f"namespaced, urdfdom ignores it (write {aq.localname}=...)",
                )
            if aq.namespace is None and attr not in known and attr.lower() in known:
                raise RobotError(
                    source,
                    f"<{local} {attr}=...> on line {elem.sourceline}: URDF attributes are "
                    f"lower case, urdfdom ignores it (write {attr.lower()}=...)",
                )


def _check_numbers(root: etree._Element, source: str | Path) -> None:
    """Every number urdfdom reads is one it reads as written, and finite."""
    for elem in root.iter():
        if not isinstance(elem.tag, str):
            continue
        for attr in _SCALARS.get(elem.tag, ()):
            raw = elem.get(attr)
            if raw is None:
                continue
            if parse_number(raw) is None:
                if len(raw.split()) > 1:
                    raise RobotError(
                        source,
                        f"<{elem.tag} {attr}={raw!r}> on line {elem.sourceline} holds "
                        f"{len(raw.split())} values, expected one number",
                    )
                what = "finite" if _NUMBER.fullmatch(raw) or _is_nonfinite(raw) else None
                if what:
                    raise RobotError(
                        source,
                        f"<{elem.tag} {attr}={raw!r}> on line {elem.sourceline} is not finite",
                    )
                raise RobotError(source, _number_error(elem, attr, raw))
        for attr, count in _VECTORS.get(elem.tag, {}).items():
            raw = elem.get(attr)
            if raw is None:
                continue
            pieces = [p for p in raw.split(" ") if p]
            for piece in pieces:
                if parse_number(piece) is None:
                    if _NUMBER.fullmatch(piece) or _is_nonfinite(piece):
                        raise RobotError(
                            source,
                            f"<{elem.tag} {attr}={raw!r}> on line {elem.sourceline} is not finite",
                        )
                    raise RobotError(source, _number_error(elem, attr, raw, "numbers"))
            if len(pieces) != count:
                raise RobotError(
                    source,
                    f"<{elem.tag} {attr}={raw!r}> on line {elem.sourceline} holds "
                    f"{len(pieces)} numbers, expected {count}",
                )


def _is_nonfinite(raw: str) -> bool:
    try:
        return not math.isfinite(float(raw))
    except ValueError:
        return False


def _check_tree(root: etree._Element, source: str | Path) -> dict[str, str]:
    """Names unique and non-empty; one root; one parent per link; no cycle.

    Returns:
        Child link → the joint whose child it is.

    """
    links: list[str] = []
    for elem in root.findall("link"):
        name = elem.get("name")
        if name is None or not name.strip():
            raise RobotError(source, f"a <link> on line {elem.sourceline} has no name")
        links.append(name)
    seen: set[str] = set()
    for name in links:
        if name in seen:
            raise RobotError(source, f"duplicate link name {name!r}")
        seen.add(name)
    joint_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    joint_names: set[str] = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        if name is None or not name.strip():
            raise RobotError(source, f"a <joint> on line {joint.sourceline} has no name")
        if name in joint_names:
            raise RobotError(source, f"duplicate joint name {name!r}")
        joint_names.add(name)
        ends = {}
        for tag in ("parent", "child"):
            elem = joint.find(tag)
            link = elem.get("link") if elem is not None else None
            if link is None or not link.strip():
                raise RobotError(source, f"joint {name!r} has no <{tag} link=...>")
            if link not in seen:
                raise RobotError(source, f"joint {name!r} names missing {tag} link {link!r}")
            ends[tag] = link
        parent, child = ends["parent"], ends["child"]
        if parent == child:
            raise RobotError(source, f"joint {name!r} joins link {child!r} to itself")
        if child in joint_of:
            raise RobotError(
                source,
                f"link {child!r} is the child of two joints, {joint_of[child]!r} and {name!r}: "
                "a kinematic loop (a URDF describes a tree)",
            )
        joint_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = [name for name in links if name not in joint_of]
    if len(roots) > 1:
        raise RobotError(
            source,
            f"{len(roots)} root links ({', '.join(map(repr, roots[:3]))}"
            f"{', …' if len(roots) > 3 else ''}): every link but one must be a joint's child",
        )
    reached: set[str] = set()
    stack = list(roots)
    while stack:
        link = stack.pop()
        reached.add(link)
        stack.extend(children.get(link, ()))
    if len(reached) != len(links):
        cut = [name for name in links if name not in reached]
        raise RobotError(
            source,
            f"joints form a cycle through link {cut[0]!r} "
            f"({'no link is the root' if not roots else 'not reached from ' + repr(roots[0])})",
        )
    return joint_of


def _moving_links(root: etree._Element, joint_of: dict[str, str]) -> set[str]:
    """Links with a movable joint between them and the root (the ones dynamics sees)."""
    kind = {j.get("name"): j.get("type") for j in root.findall("joint")}
    parent = {
        j.find("child").get("link"): j.find("parent").get("link")  # type: ignore[union-attr]
        for j in root.findall("joint")
    }
    moving: dict[str, bool] = {}
    for start in joint_of:
        path = []
        link: str | None = start
        while link is not None and link not in moving:
            path.append(link)
            link = parent.get(link)
        above = moving.get(link, False) if link is not None else False
        for name in reversed(path):
            above = above or kind.get(joint_of.get(name)) in _MOVABLE
            moving[name] = above
    return {name for name, flag in moving.items() if flag}


def _check_inertials(root: etree._Element, source: str | Path, moving: set[str]) -> None:
    """The inertial urdfdom reads (a link's first) is complete; physical on moving links.

    A link fixed to the root takes no part in the dynamics, so its inertia is
    not judged (several published URDFs carry rounding noise there).
    """
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name")
        mass_elem = inertial.find("mass")
        if mass_elem is None or mass_elem.get("value") is None:
            raise RobotError(
                source, f"link {name!r}: <inertial> has no <mass value=...> (urdfdom drops it)"
            )
        mass = float(mass_elem.get("value", "0"))
        if mass < 0:
            raise RobotError(source, f"link {name!r}: mass {mass:g} kg is negative")
        inertia_elem = inertial.find("inertia")
        if inertia_elem is None:
            raise RobotError(
                source, f"link {name!r}: <inertial> has no <inertia> (urdfdom drops it)"
            )
        values = {}
        for attr in _SCALARS["inertia"]:
            raw = inertia_elem.get(attr)
            if raw is None:
                raise RobotError(
                    source, f"link {name!r}: <inertia> has no {attr} (urdfdom drops the inertial)"
                )
            values[attr] = float(raw)
        if name not in moving:
            continue
        ixx, ixy, ixz = values["ixx"], values["ixy"], values["ixz"]
        iyy, iyz, izz = values["iyy"], values["iyz"], values["izz"]
        matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        with np.errstate(all="ignore"):
            moments = np.linalg.eigvalsh(matrix) if np.all(np.isfinite(matrix)) else None
        if moments is None or not np.all(np.isfinite(moments)):
            raise RobotError(source, f"link {name!r}: inertia overflows (values near 1e308)")
        tol = 1e-12 + 1e-9 * float(np.max(np.abs(moments)))  # [kg·m²]
        shown = ", ".join(f"{m:.4g}" for m in moments)
        if moments[0] < -tol:
            raise RobotError(
                source,
                f"link {name!r}: inertia is not positive semi-definite "
                f"(principal moments {shown} kg·m²)",
            )
        if moments[0] + moments[1] < moments[2] - tol:
            raise RobotError(
                source,
                f"link {name!r}: inertia breaks the triangle inequality (principal moments "
                f"{shown} kg·m²: each must be at most the sum of the other two)",
            )


def _check_joints(root: etree._Element, source: str | Path) -> None:
    """Axes that are not zero, limits that are not inverted, efforts and speeds >= 0."""
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind not in ("revolute", "continuous", "prismatic"):
            continue
        axis = joint.find("axis")
        if axis is not None and axis.get("xyz") is not None:
            x, y, z = (float(p) for p in axis.get("xyz", "").split(" ") if p)
            norm2 = x * x + y * y + z * z
            if not (0.0 < norm2 < math.inf):
                raise RobotError(
                    source,
                    f"joint {name!r}: axis {axis.get('xyz')!r} has "
                    f"{'zero' if norm2 == 0 else 'overflowing'} length",
                )
        limit = joint.find("limit")
        if limit is None:
            continue
        for attr in ("effort", "velocity"):
            raw = limit.get(attr)
            if raw is not None and float(raw) < 0:
                raise RobotError(source, f"joint {name!r}: {attr} limit {raw.strip()} is negative")
        if kind == "continuous":
            continue
        lower = float(limit.get("lower", "0"))
        upper = float(limit.get("upper", "0"))
        if lower > upper:
            raise RobotError(
                source,
                f"joint {name!r}: lower limit {lower:g} is above upper limit {upper:g}",
            )


@contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom's notes).

    Yields a list that holds the captured text once the block ends; nothing
    reaches the terminal.
    """
    out: list[str] = []
    try:
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    try:
        saved = os.dup(2)
    except OSError:  # no fd 2: nothing to capture
        yield out
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read(1 << 16).decode("utf-8", errors="replace"))


def urdfdom_error(captured: str) -> str | None:
    """The first ``Error:`` note of urdfdom in captured stderr, as one line (None if none).

    A note is ``Error:   TEXT`` then ``at line N in FILE`` on the next line;
    TEXT may itself hold new lines (it quotes the attribute), which become spaces.
    """
    match = re.search(r"Error:\s*(.*?)\s*(?:\n\s*at line \d+ in [^\n]*|$)", captured, re.S)
    if match is None:
        return None
    return " ".join(match.group(1).split()) or "unknown error"
