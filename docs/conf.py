"""Sphinx configuration of genfuzz's documentation site.

Build (from the clone, after ``pip install '.[docs]'``)::

    sphinx-build -W -n -b html docs docs/_build/html

``-W`` turns every warning into an error and ``-n`` (nitpicky) reports every
cross-reference that does not resolve. The build needs no network: no
intersphinx, MathJax served from the build (``_ext/genfuzz_docs.py``), and the
gallery runs ``examples/*.py`` with short durations.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
if (ROOT / "genfuzz").is_dir():
    sys.path.insert(0, str(ROOT))  # the clone's genfuzz (CI's copy without sources: the wheel's)
os.environ.setdefault("MPLBACKEND", "Agg")

import genfuzz  # noqa: E402

project = "genfuzz"
author = "genfuzz developers"
copyright = "2026, genfuzz developers"  # noqa: A001
release = version = genfuzz.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
    "genfuzz_docs",  # docs/_ext: offline MathJax, public names, the parameter check, the gallery
]

root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]
nitpicky = True
# Third-party types in genfuzz's signatures: their projects' sites are not
# fetched (no intersphinx, no network), so their names stay unlinked. Never a
# genfuzz name here.
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|npt|numpy\.typing)\..*"),
    (r"py:.*", r"(pinocchio|pin)\..*"),
    (r"py:.*", r"(matplotlib|mpl|plt)\..*"),
    (r"py:.*", r"(mujoco|meshcat|dask|distributed|optuna|scipy|lxml|yourdfpy)\..*"),
    (r"py:.*", r"(pathlib|os|abc|argparse|collections\.abc|typing|concurrent\.futures)\..*"),
    (r"py:.*", r"(io|fnmatch)\..*"),
]
nitpick_ignore = [
    ("py:class", "ndarray"),
    ("py:class", "NDArray"),
    ("py:class", "optional"),
    ("py:class", "Path"),
]

# autodoc / autosummary / napoleon: Google-style docstrings, the names users import.
autosummary_generate = True
autosummary_ignore_module_all = False
autosummary_imported_members = False  # a module with __all__ lists its re-exports itself
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    "special-members": "__call__",  # a Reference is called: reference(t)
}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "all"  # the return type too, documented or not
autodoc_preserve_defaults = True
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True

# MathJax 3 from the build (genfuzz_docs copies it), never a CDN.
mathjax_path = "mathjax/tex-svg-full.js"

# MyST: the Markdown guides as they are on GitHub.
myst_enable_extensions = ["dollarmath", "amsmath", "deflist"]
myst_heading_anchors = 4
myst_heading_slug_func = "genfuzz_docs.github_slug"

# The gallery: every examples/*.py runs at build time (an example that raises
# fails the build), each for a short simulated time (genfuzz_docs.GALLERY_DURATION).
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "examples",
    "filename_pattern": r"\.py$",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "reset_argv": "genfuzz_docs.example_argv",
    "download_all_examples": False,
    "show_memory": False,
    "plot_gallery": "True",
    "within_subsection_order": "FileNameSortKey",
    "remove_config_comments": True,
    "capture_repr": (),
    "image_scrapers": ("matplotlib", "genfuzz_docs.saved_png_scraper"),
}

html_theme = "furo"
html_title = f"genfuzz {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
smartquotes = False  # a CLI's "--flag" stays two hyphens

# The module template documents a name where genfuzz's root exports it.
from genfuzz_docs import WITH_ALL  # noqa: E402

autosummary_context = {"toplevel": list(genfuzz.__all__), "with_all": WITH_ALL}
