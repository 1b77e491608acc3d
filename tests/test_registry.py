"""genfuzz.controllers.registry: the controllers by name, and the direction of imports."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import genfuzz
from genfuzz import ConfigError
from genfuzz.controllers.registry import (
    ADAPTIVE,
    CONTROLLERS,
    DEFAULT_CONTROLLERS,
    PAPER_CONTROLLERS,
    default_controllers,
    parse_controllers,
)
from genfuzz.robots import load_robot


def test_registered_and_all() -> None:
    assert parse_controllers("all") == list(CONTROLLERS)
    for name in ("pdg", "smc", "slotine-li", *ADAPTIVE, *DEFAULT_CONTROLLERS):
        assert name in CONTROLLERS


def test_defaults_for_the_paper_arm_and_any_other(twolink) -> None:
    assert default_controllers(twolink) == PAPER_CONTROLLERS
    assert default_controllers(load_robot("double_pendulum")) == DEFAULT_CONTROLLERS


@pytest.mark.parametrize(
    "spec, message",
    [
        ("pid", "unknown controller 'pid'; controllers: " + ", ".join(CONTROLLERS) + " (or all)"),
        (",", "--controller names no controller, got ','"),
        ("ctc,ctc", "--controller names a controller twice, got 'ctc,ctc'"),
    ],
)
def test_parse_errors(spec, message) -> None:
    with pytest.raises(ConfigError) as info:
        parse_controllers(spec)
    assert str(info.value) == message


#: What a controller must not know: the loop, its engines, its sensors and everything above
#: it (the design reads a LoopModel, genfuzz/loop.py, that genfuzz.sensing makes).
UPWARD = (
    "sim",
    "viz",
    "report",
    "runner",
    "plants",
    "sensing",
    "cli",
    "compare",
    "config",
    "studies",
)


def _imported(path: Path) -> set[str]:
    """The genfuzz modules ``path`` imports (relative imports resolved), at any depth."""
    package = ["genfuzz", *path.parent.relative_to(Path(genfuzz.__file__).parent).parts]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *(node.module.split(".") if node.module else [])])
            out.add(module)
            out.update(f"{module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
    return {m for m in out if m.startswith("genfuzz.")}


@pytest.mark.parametrize(
    "path",
    sorted((Path(genfuzz.__file__).parent / "controllers").glob("*.py")),
    ids=lambda p: p.name,
)
def test_controllers_import_nothing_above_them(path: Path) -> None:
    upward = {m for m in _imported(path) if m.split(".")[1] in UPWARD}
    assert not upward, f"{path.name} imports {sorted(upward)}"


#: What the report layer must not know: the loop and everything that runs it.
ABOVE_REPORT = ("sim", "runner", "compare", "cli", "studies", "viz", "plants", "controllers")

_ROOT = Path(genfuzz.__file__).parent


def _is_module(name: str) -> bool:
    """Whether ``genfuzz.<name>`` is a module or package (not a name of the package root)."""
    return (_ROOT / f"{name}.py").is_file() or (_ROOT / name / "__init__.py").is_file()


@pytest.mark.parametrize("path", sorted((_ROOT / "report").glob("*.py")), ids=lambda p: p.name)
def test_report_reaches_no_loop_nor_the_package_root(path: Path) -> None:
    imported = _imported(path)
    upward = {m for m in imported if m.split(".")[1] in ABOVE_REPORT}
    assert not upward, f"{path.name} imports {sorted(upward)}"
    from_root = {m for m in imported if m.count(".") == 1 and not _is_module(m.split(".")[1])}
    assert not from_root, f"{path.name} imports {sorted(from_root)} from the package root"


def test_the_version_has_a_module_of_its_own() -> None:
    from genfuzz import _version

    assert genfuzz.__version__ == _version.__version__
    assert _imported(Path(_version.__file__)) == set()
