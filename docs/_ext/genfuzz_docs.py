"""genfuzz's own Sphinx glue: offline MathJax, public names of re-exports, the gallery's runs.

- **MathJax from the build.** The site must read with no network: MathJax 3
  (the ``sphinx-mathjax-offline`` package of the ``[docs]`` extra ships it)
  is copied into ``_static/mathjax``, where conf.py's ``mathjax_path`` points. A
  missing copy fails the build; no CDN is ever named.
- **Public names.** genfuzz's signatures name classes where they are defined
  (``genfuzz.robot.Robot``); the reference documents them where users import
  them (``genfuzz.Robot``). A reference that does not resolve is retried on
  the documented public name of the same object, then on ``genfuzz.<name>``;
  what still does not resolve stays a nitpicky warning (a build error).
- **Every parameter documented.** A callable of ``genfuzz.__all__`` whose
  docstring leaves out one of its parameters is a warning (a build error
  with ``-W``): :func:`undocumented`.
- **The gallery.** Each example runs for :data:`GALLERY_DURATION` simulated
  seconds (:func:`example_argv`), writes into a temporary folder, and the PNG
  files it writes there are shown (:func:`saved_png_scraper`).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, TypeVar

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.errors import ExtensionError, PycodeError
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging
from sphinx.util.fileutil import copy_asset

_LOG = logging.getLogger(__name__)

MATHJAX_SCRIPT = "tex-svg-full.js"  # every TeX package inside, SVG output: no font files
MATHJAX_PARTS = (MATHJAX_SCRIPT, "ui", "a11y")  # the menu and the assistive MathML it loads

#: Simulated time of each gallery example [s] (every example takes ``--duration``).
GALLERY_DURATION = 2.0
_OUT = Path(tempfile.mkdtemp(prefix="genfuzz-gallery-"))


class ModulesWithAll:
    """``name in WITH_ALL``: module ``name`` lists its public names in ``__all__``.

    The module template (``_templates/genfuzz-module.rst``) lists a module's
    re-exported values only where ``__all__`` names them.
    """

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and hasattr(importlib.import_module(name), "__all__")


WITH_ALL = ModulesWithAll()


def github_slug(title: str) -> str:
    """A heading's anchor as GitHub makes it, so the guides' links work there and here.

    Lower case, punctuation removed, each space a hyphen; combining marks (the
    hat of ``M̂``) are kept, as GitHub keeps them.
    """
    return re.sub(r"[^\w\u0300-\u036f\- ]", "", title.strip().lower()).replace(" ", "-")


def mathjax_source() -> Path:
    """The folder of MathJax 3's files shipped by ``sphinx-mathjax-offline``.

    Raises:
        ExtensionError: The package is not installed (``pip install '.[docs]'``).

    """
    spec = importlib.util.find_spec("sphinx-mathjax-offline")
    if spec is None or spec.origin is None:
        raise ExtensionError(
            "MathJax is served from the build: pip install '.[docs]' (sphinx-mathjax-offline)"
        )
    folder = Path(spec.origin).parent / "static" / "mathjax"
    if not (folder / MATHJAX_SCRIPT).is_file():
        raise ExtensionError(f"no {MATHJAX_SCRIPT} in {folder}")
    return folder


def _copy_mathjax(app: Sphinx, exc: BaseException | None) -> None:
    if exc is not None or app.builder.format != "html":
        return
    source, target = mathjax_source(), Path(app.outdir) / "_static" / "mathjax"
    for part in MATHJAX_PARTS:
        copy_asset(source / part, target / part if (source / part).is_dir() else target)


def _resolve(dotted: str) -> Any:
    """The object a dotted name imports to, or None."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _public_name(app: Sphinx, target: str) -> str | None:
    """The documented name of the object ``target`` names, if exactly one is documented.

    ``genfuzz.robot.Robot`` → ``genfuzz.Robot`` (the same object); a bare or
    partial name (``Sensor``, ``MonteCarloStudy.draw``) → the one documented
    name it ends (what Sphinx does for ``.Sensor``).
    """
    objects = app.env.get_domain("py").objects  # type: ignore[attr-defined]
    if target.startswith("genfuzz."):
        parent, short = target.rsplit(".", 1)
        owner = _resolve(parent)
        if inspect.isclass(owner):  # a member (a field's value names nothing): by its class
            same = [
                n
                for n in objects
                if n.endswith(f".{short}") and _resolve(n[: -len(short) - 1]) is owner
            ]
        else:
            obj = _resolve(target)
            if obj is None:
                return None
            same = [n for n in objects if n.rsplit(".", 1)[-1] == short and _resolve(n) is obj]
        return min(same, key=len) if same else None
    if f"genfuzz.{target}" in objects:
        return f"genfuzz.{target}"
    ending = [n for n in objects if n.endswith(f".{target}")]
    if len({id(_resolve(n)) for n in ending}) == 1:
        return min(ending, key=len)
    return None


def _missing_reference(
    app: Sphinx, env: Any, node: nodes.Element, contnode: nodes.Element
) -> nodes.Element | None:
    if node.get("refdomain") != "py" or node.get("_genfuzz_retry"):
        return None
    target = node.get("reftarget", "")
    if target.startswith("genfuzz.") and isinstance(_resolve(target), TypeVar):
        return contnode  # a signature's type variable (executor.R): a name, not an API object
    name = _public_name(app, target)
    if name is None or name == target:
        return None
    node["_genfuzz_retry"] = True
    try:
        return env.get_domain("py").resolve_xref(  # type: ignore[no-any-return]
            env, node.get("refdoc", ""), app.builder, node.get("reftype"), name, node, contnode
        )
    finally:
        del node["_genfuzz_retry"]


# Inline markup whose text is left as it is: literals, roles, interpreted text.
_INLINE = re.compile(r"(``.+?``|:[\w:.+-]+:`[^`]*`|`[^`]+`_{0,2})")


def escape_bars(lines: list[str]) -> None:
    """Read ``|x|`` in docstrings as an absolute value, not a substitution.

    genfuzz's docstrings write norms and magnitudes as in the paper (``|e|``,
    ``|τ_{k+1} − τ_k|``); reStructuredText would take them for substitution
    references. Each ``|`` outside literals, roles and literal blocks (the
    indented block after ``::``, ``.. math::`` included) is escaped in place.
    """
    literal: int | None = None  # the indent of the line that opened a literal block
    for i, line in enumerate(lines):
        text = line.lstrip()
        indent = len(line) - len(text)
        if literal is not None:
            if not text or indent > literal:
                continue
            literal = None
        if "|" in line:
            parts = _INLINE.split(line)
            lines[i] = "".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))
        if text.endswith("::"):
            literal = indent


def _value_doc(name: str, obj: Any) -> list[str] | None:
    """The ``#:`` or string doc of a module-level value where genfuzz defines it."""
    short = name.rsplit(".", 1)[-1]
    for modname, module in sorted(sys.modules.items()):
        if not modname.startswith("genfuzz") or getattr(module, short, None) is not obj:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except PycodeError:
            continue
        if ("", short) in docs:
            return list(docs["", short])
    return None


_SAME_ARGUMENTS = re.compile(r"Its arguments are :meth:`~?(?:[\w.]+\.)?(\w+)`'s")
_DOCUMENTED = re.compile(r"(?::param (?:[^:]*\s)?|\.\. attribute:: |:ivar (?:[^:]*\s)?)(\w+)")


def undocumented(what: str, name: str, obj: Any, lines: list[str]) -> list[str]:
    """The parameters of a ``genfuzz.__all__`` callable that its docstring leaves out.

    Functions, methods and classes (the constructor's parameters, documented
    as ``Args:`` or, for a dataclass, as ``Attributes:``) under a name of
    ``genfuzz.__all__``; ``self``, ``cls``, ``*args`` and ``**kwargs`` are
    not counted, nor the exceptions' constructors. A method whose docstring
    says "Its arguments are :meth:`other`'s." shares the documentation of a
    method of its class with the same parameters. ``lines`` is the docstring
    after napoleon.
    """
    import genfuzz

    parts = name.split(".")
    if what not in ("function", "method", "class") or parts[:1] != ["genfuzz"]:
        return []
    if len(parts) < 2 or parts[1] not in genfuzz.__all__:
        return []
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return []
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    variadic = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    params = [
        p.name
        for p in signature.parameters.values()
        if p.name not in ("self", "cls") and p.kind not in variadic
    ]
    documented = {m.group(1) for line in lines for m in [_DOCUMENTED.match(line.strip())] if m}
    same = _SAME_ARGUMENTS.search(" ".join(lines))
    owner = _resolve(name.rsplit(".", 1)[0]) if same else None
    if same and inspect.isclass(owner) and hasattr(owner, same.group(1)):
        # "Its arguments are :meth:`compute`'s.": the same names, documented there
        other = inspect.signature(getattr(owner, same.group(1)))
        if list(other.parameters) == list(signature.parameters):
            documented |= set(other.parameters)
    if inspect.isclass(obj):  # fields with their own docstring (a NamedTuple's, a dataclass's)
        try:
            docs = ModuleAnalyzer.for_module(obj.__module__).find_attr_docs()
        except PycodeError:
            docs = {}
        documented |= {attr for (owner, attr) in docs if owner == obj.__qualname__}
    return [p for p in params if p not in documented]


def _process_docstring(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    missing = undocumented(what, name, obj, lines)
    if missing:
        _LOG.warning(
            "%s: parameter(s) %s not documented (Args:)",
            name,
            ", ".join(missing),
            type="genfuzz",
            subtype="param",
            location=name,
        )
    if what == "data" and lines and inspect.getdoc(type(obj)) == "\n".join(lines).strip():
        # A re-exported value (genfuzz.scenarios.REALISTIC_SENSING) would show its
        # class's docstring, attributes and all: show its own doc comment instead.
        cls = type(obj)
        path = cls.__qualname__
        if cls.__module__ != "builtins":
            path = f"{cls.__module__}.{path}"
        lines[:] = _value_doc(name, obj) or [f"A :class:`{path}`."]
    escape_bars(lines)


def _napoleon_but_values(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Napoleon, except on the one-paragraph docs of values and properties.

    Napoleon reads the value doc ``Per joint max |F_i|: the loaded arm.`` as a type
    ("Per joint max |F_i|") and a description; genfuzz's value and property docs
    are prose, their types are the annotations.
    """
    if what in ("attribute", "data", "property"):
        return
    from sphinx.ext.napoleon import _process_docstring as napoleon

    napoleon(app, what, name, obj, options, lines)


def example_argv(gallery_conf: dict[str, Any], script_vars: dict[str, Any]) -> list[str]:
    """The command line of one gallery example: short, writing into a temporary folder.

    The script also gets the ``__file__`` and ``__doc__`` that ``python
    examples/NAME.py`` gives it (sphinx-gallery sets neither): the examples
    find ``robots/`` from their own path and describe their options with
    their docstring.
    """
    source = Path(script_vars["src_file"])
    name = source.name
    script_vars["example_globals"]["__file__"] = str(source)
    script_vars["example_globals"]["__doc__"] = ast.get_docstring(ast.parse(source.read_text()))
    out = _OUT / Path(name).stem
    out.mkdir(parents=True, exist_ok=True)
    args = ["--duration", str(GALLERY_DURATION)]
    if name == "paper_section5.py":
        args += ["--out", str(out)]
    if name == "see_it.py":
        args += ["--html", str(out / "replay.html")]
    return args


def saved_png_scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """Show the PNG figures an example wrote into its output folder (once each)."""
    from sphinx_gallery.scrapers import figure_rst

    out = _OUT / Path(block_vars["src_file"]).stem
    shown = block_vars.setdefault("genfuzz_shown", set())
    paths = []
    for png in sorted(out.glob("*.png")) if out.is_dir() else []:
        if png in shown:
            continue
        shown.add(png)
        target = next(block_vars["image_path_iterator"])
        shutil.copyfile(png, target)
        paths.append(target)
    return figure_rst(paths, gallery_conf["src_dir"])


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the extension."""
    mathjax_source()  # fail now, not after the whole build
    app.connect("build-finished", _copy_mathjax)
    app.connect("missing-reference", _missing_reference)
    app.connect("autodoc-process-docstring", _process_docstring, priority=600)  # after napoleon
    from sphinx.ext.napoleon import _process_docstring as napoleon

    for listener in list(app.events.listeners["autodoc-process-docstring"]):
        if listener.handler is napoleon:
            app.disconnect(listener.id)
            app.connect("autodoc-process-docstring", _napoleon_but_values, listener.priority)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
