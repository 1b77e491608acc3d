"""The documentation site: built with warnings as errors, complete, and readable offline.

The site is built once per session (``sphinx-build -W -n``, the command the
README documents) into a temporary folder, or taken from
``GENFUZZ_DOCS_HTML`` where CI has just built it the same way. Without Sphinx
(``pip install '.[docs]'``) these tests skip.
"""

from __future__ import annotations

import argparse
import html
import importlib.util
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import genfuzz
from tests.conftest import ROOT

BUILD = [sys.executable, "-m", "sphinx", "-W", "-n", "-b", "html", "docs"]


@pytest.fixture(scope="session")
def site(tmp_path_factory) -> Path:
    """The built site's folder (its ``index.html``)."""
    given = os.environ.get("GENFUZZ_DOCS_HTML")
    if given:
        out = Path(given)
        assert (out / "index.html").is_file(), f"GENFUZZ_DOCS_HTML={given} holds no built site"
        return out
    if importlib.util.find_spec("sphinx") is None:
        pytest.skip("Sphinx is not installed: pip install '.[docs]'")
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run(
        [*BUILD, str(out / "html"), "-d", str(out / "doctrees"), "-q"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=1200,
        env={**os.environ, "MPLBACKEND": "Agg"},
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return out / "html"


def test_docs_hold_no_generated_json() -> None:
    """Benchmark and comparison output lives in benchmarks/results/, not docs/."""
    built = ("_build", "examples", "generated")  # what a site build writes into docs/
    found = [
        p for p in (ROOT / "docs").rglob("*.json") if not set(p.parts) & set(built)
    ]
    assert found == []
    assert (ROOT / "benchmarks" / "results" / "bench-main.json").is_file()


def test_deviations_cite_tests_that_exist() -> None:
    """Each test docs/deviations.md names as holding a deviation is there."""
    text = (ROOT / "docs" / "deviations.md").read_text(encoding="utf-8")
    cited, module = [], None
    for path, name in re.findall(r"`(tests/test_\w+\.py)?(?:::(\w+))?`", text):
        module = path or module
        if name:
            cited.append((module, name))
    assert len(cited) > 30
    missing = [
        (m, n) for m, n in cited if f"def {n}(" not in (ROOT / m).read_text(encoding="utf-8")
    ]
    assert missing == []


def test_every_public_name_has_its_entry(site: Path) -> None:
    for name in genfuzz.__all__:
        page = site / "api" / "generated" / f"genfuzz.{name}.html"
        assert page.is_file(), name
        assert f'id="genfuzz.{name}"' in page.read_text(encoding="utf-8"), name


def test_afismc_entry_documents_each_parameter(site: Path) -> None:
    page = (site / "api" / "generated" / "genfuzz.AdaptiveFuzzyISMC.html").read_text()
    method = page[page.index('id="genfuzz.AdaptiveFuzzyISMC.for_robot"') :]
    method = method[: method.index('<dt class="sig', 1)]  # up to the next member
    params = re.findall(r"<strong>\**(\w+)</strong>", method)
    expected = list(inspect.signature(genfuzz.AdaptiveFuzzyISMC.for_robot).parameters)
    assert len(expected) > 10 and params[: len(expected)] == expected
    assert "Return type" in method


def _docs_ext():
    spec = importlib.util.spec_from_file_location(
        "genfuzz_docs", ROOT / "docs" / "_ext" / "genfuzz_docs.py"
    )
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_undocumented_parameter_is_a_build_warning() -> None:
    pytest.importorskip("sphinx")
    ext = _docs_ext()
    lines = [":param robot: The arm.", ":param reference: What to track."]
    missing = ext.undocumented("function", "genfuzz.simulate", genfuzz.simulate, lines)
    assert "controller" in missing and "duration" in missing and "robot" not in missing
    assert ext.undocumented("class", "genfuzz.Friction", genfuzz.Friction, []) == [
        "viscous",
        "coulomb",
    ]
    # documented as a dataclass's attributes
    assert ext.undocumented(
        "class", "genfuzz.Friction", genfuzz.Friction, [".. attribute:: viscous", ":ivar coulomb:"]
    ) == []
    # a method may take another's documentation, if the parameters are the same
    method = genfuzz.AdaptiveFuzzyISMC.compute_reference
    name = "genfuzz.AdaptiveFuzzyISMC.compute_reference"
    assert ext.undocumented("method", name, method, ["Its arguments are :meth:`compute`'s."]) == []
    assert "err" in ext.undocumented("method", name, method, ["Its arguments are :meth:`load`'s."])
    # only genfuzz.__all__'s names are held to it
    assert ext.undocumented("function", "genfuzz.bench.run", genfuzz.simulate, []) == []


def test_bars_are_absolute_values_not_substitutions() -> None:
    pytest.importorskip("sphinx")
    lines = ["max |e| over ``|x|``", ".. math::", "", "   |s| < Φ", "after |τ|"]
    _docs_ext().escape_bars(lines)
    assert lines == ["max \\|e\\| over ``|x|``", ".. math::", "", "   |s| < Φ", "after \\|τ\\|"]


def _options(parser: argparse.ArgumentParser, prog: str) -> list[tuple[str, str]]:
    """(command, option) of every option of ``parser`` and of its subcommands."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out += _options(sub, f"{prog} {name}")
        elif isinstance(action, argparse._HelpAction):
            continue  # -h, --help: every command has it; the page does not repeat it
        elif action.option_strings and action.help != argparse.SUPPRESS:
            out += [(prog, o) for o in action.option_strings]
        elif action.dest != argparse.SUPPRESS and action.help != argparse.SUPPRESS:
            out.append((prog, action.metavar or action.dest))
    return out


def test_cli_reference_lists_every_command_and_option(site: Path) -> None:
    from genfuzz.cli import build_parser

    page = (site / "cli.html").read_text(encoding="utf-8")
    options = _options(build_parser(), "genfuzz")
    assert len(options) > 50
    commands = sorted({c for c, _ in options}, key=lambda c: page.find(f'id="{_id(c)}"'))
    starts = [page.index(f'<section id="{_id(c)}"') for c in commands]
    sections = {
        c: html.unescape(re.sub(r"<[^>]+>", "", page[a:b]))
        for c, a, b in zip(commands, starts, [*starts[1:], len(page)])
    }
    assert sorted(sections) == sorted({c for c, _ in options})
    for command, option in options:
        assert option in sections[command], (command, option)


def _id(command: str) -> str:
    """The id of a command's section on the CLI page ("genfuzz run" → genfuzz-run)."""
    return "genfuzz-named-arguments" if command == "genfuzz" else command.replace(" ", "-")


def test_gallery_shows_every_example(site: Path) -> None:
    for script in sorted((ROOT / "examples").glob("*.py")):
        page = site / "examples" / f"{script.stem}.html"
        assert page.is_file(), script.name
        text = page.read_text(encoding="utf-8")
        assert "sphx-glr-script-out" in text, script.name  # its output, run at build time
    paper = (site / "examples" / "paper_section5.html").read_text(encoding="utf-8")
    assert re.search(r'<img [^>]*src="\.\./_images/sphx_glr_paper_section5_\d+\.png"', paper)


def test_site_serves_mathjax_itself(site: Path) -> None:
    page = (site / "index.html").read_text(encoding="utf-8")
    scripts = re.findall(r'<script[^>]* src="([^"]+)"', page)
    assert any(s.endswith("_static/mathjax/tex-svg-full.js") for s in scripts), scripts
    assert not [s for s in scripts if "//" in s], scripts  # nothing from another host
    assert (site / "_static" / "mathjax" / "tex-svg-full.js").stat().st_size > 1_000_000


@pytest.fixture(scope="module")
def browser():
    from tests.browser import Browser, chromium_path

    binary = chromium_path()
    if binary is None:
        pytest.skip("chromium is not installed")
    with Browser(binary, size=(1280, 900)) as b:
        yield b


def _open(browser, page: Path) -> None:
    browser.requests.clear()
    browser.navigate(page.as_uri())
    browser.wait_for("document.readyState === 'complete'")


@pytest.mark.browser
def test_index_renders_offline(browser, site: Path, tmp_path) -> None:
    from tests.browser import remote_requests

    _open(browser, site / "index.html")
    assert "genfuzz" in browser.evaluate("document.title")
    # MathJax typeset the page's equation: its SVG output is in the DOM
    assert browser.wait_for(
        "document.querySelectorAll('mjx-container[display=\"true\"] svg').length"
    )
    assert browser.evaluate("document.querySelectorAll('mjx-container svg').length") >= 3
    shot = browser.screenshot(tmp_path / "index.png")
    assert shot.std() > 10
    assert browser.requests and remote_requests(browser.requests) == []


@pytest.mark.browser
def test_afismc_page_renders(browser, site: Path, tmp_path) -> None:
    _open(browser, site / "api" / "generated" / "genfuzz.AdaptiveFuzzyISMC.html")
    assert browser.evaluate("document.title").startswith("genfuzz.AdaptiveFuzzyISMC")
    signature = browser.evaluate(
        "document.getElementById('genfuzz.AdaptiveFuzzyISMC.for_robot').textContent"
    )
    assert "for_robot(" in signature and "robot" in signature and "prior" in signature
    assert browser.wait_for("document.querySelectorAll('mjx-container svg').length")
    browser.screenshot(tmp_path / "afismc.png")


@pytest.mark.browser
def test_gallery_figure_loads(browser, site: Path) -> None:
    _open(browser, site / "examples" / "paper_section5.html")
    widths = browser.evaluate(
        "Array.from(document.querySelectorAll('img.sphx-glr-single-img')).map(i => i.naturalWidth)"
    )
    assert widths and min(widths) > 300
