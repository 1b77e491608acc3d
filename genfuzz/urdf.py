"""Read and validate URDF text before anything else parses it.

Pinocchio's URDF parser (urdfdom) never expands XML entities, prints a warning
and loads a link as massless when its numbers are not finite, and yourdfpy
"recovers" broken XML into a partial robot. genfuzz therefore checks the text
itself, once, with a parser that resolves no entity and fetches nothing, and
hands the checked text on.
"""

from __future__ import annotations

import math
from pathlib import Path

from lxml import etree

from .exceptions import RobotError

#: Attributes holding space-separated numbers, by element tag.
_NUMERIC_ATTRIBUTES: dict[str, tuple[str, ...]] = {
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
    "mesh": ("scale",),
    "mimic": ("multiplier", "offset"),
}

#: Largest URDF file genfuzz reads [bytes].
MAX_URDF_BYTES = 64 * 1024 * 1024


def read_urdf(path: str | Path) -> str:
    """Return the text of a URDF file after checking it.

    Checks: the file exists and is a readable, non-empty text file; it is
    well-formed XML with a ``<robot>`` root; it declares no DTD or entity;
    every numeric attribute is a finite number; every joint names links that
    exist; link and joint names are unique.

    Args:
        path: URDF file.

    Returns:
        The file's text, as read.

    Raises:
        RobotError: Naming the file and what is wrong with it.

    """
    path = Path(path)
    if not path.exists():
        raise RobotError(path, "file not found")
    if not path.is_file():
        raise RobotError(path, "not a file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RobotError(path, f"cannot read file: {exc.strerror}") from None
    if not data.strip():
        raise RobotError(path, "file is empty")
    if len(data) > MAX_URDF_BYTES:
        raise RobotError(path, f"file is larger than {MAX_URDF_BYTES // 2**20} MiB")
    if b"\x00" in data:
        raise RobotError(path, "binary file, not URDF (XML) text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise RobotError(path, "not UTF-8 text") from None
    check_urdf_text(text, path)
    return text


def check_urdf_text(text: str, source: str | Path = "<string>") -> etree._Element:
    """Check URDF text as :func:`read_urdf` does; return the parsed root element."""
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

    links = [e.get("name") for e in root.findall("link")]
    if None in links:
        raise RobotError(source, "a <link> has no name")
    duplicates = sorted({n for n in links if links.count(n) > 1})
    if duplicates:
        raise RobotError(source, f"duplicate link name {duplicates[0]!r}")
    link_set = set(links)
    joint_names: list[str] = []
    for joint in root.findall("joint"):
        name = joint.get("name")
        if name is None:
            raise RobotError(source, "a <joint> has no name")
        joint_names.append(name)
        for tag in ("parent", "child"):
            elem = joint.find(tag)
            link = elem.get("link") if elem is not None else None
            if link is None:
                raise RobotError(source, f"joint {name!r} has no <{tag} link=...>")
            if link not in link_set:
                raise RobotError(source, f"joint {name!r} names missing {tag} link {link!r}")
    duplicates = sorted({n for n in joint_names if joint_names.count(n) > 1})
    if duplicates:
        raise RobotError(source, f"duplicate joint name {duplicates[0]!r}")

    for elem in root.iter():
        if not isinstance(elem.tag, str):
            continue
        for attr in _NUMERIC_ATTRIBUTES.get(elem.tag, ()):
            raw = elem.get(attr)
            if raw is None:
                continue
            for token in raw.split():
                try:
                    value = float(token)
                except ValueError:
                    raise RobotError(
                        source,
                        f"<{elem.tag} {attr}={raw!r}> on line {elem.sourceline} is not a number",
                    ) from None
                if not math.isfinite(value):
                    raise RobotError(
                        source,
                        f"<{elem.tag} {attr}={raw!r}> on line {elem.sourceline} is not finite",
                    )
    return root
