"""Sphinx configuration of the tubular-dea documentation (``make docs``; issue 29).

Sphinx, the documentation tool of scientific Python (scipy, numpy, matplotlib and python-control build
theirs with it): MyST for the pages (markdown, the README's own format), numpydoc for the API reference
(the code's docstrings are numpy-style), sphinx-gallery for the examples (executed at every build, their
figures embedded, so that an example that no longer runs fails the build), and two directives of our own
(``_ext/fmu_reference.py``) that generate the FMU variable reference from the one variable table. Offline:
nothing is fetched at build time, nor when the pages are read (MathJax ships inside the site:
sphinx-mathjax-offline).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "fmu_src"))
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

from tubular_dea import __version__  # noqa: E402

project = "tubular-dea"
author = "the tubular-dea developers"
copyright = "2026, the tubular-dea developers"
version = release = __version__

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax copied into the site: the equations render without network
    "sphinx_gallery.gen_gallery",
    "fmu_reference",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "examples/README.txt", "examples/*.py", "**.ipynb_checkpoints"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# the API reference: one page per module from its docstrings (numpydoc), no link into files that import
# heavy optional dependencies at import time
autosummary_generate = True
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_validation_checks = set()  # the docstrings are checked by reading, not by a style gate
numpydoc_xref_param_type = False

sphinx_gallery_conf = {
    "examples_dirs": ["examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",  # every plot_*.py is executed
    "abort_on_example_error": True,  # an example that raises fails the build, with its file and line
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "plot_gallery": "True",
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "furo"
html_title = f"tubular-dea {release}"
html_static_path = []
# the figures the pages show that no example draws (written by the harness commands, kept in the repository)
html_extra_path = []

nitpicky = False
smartquotes = False  # a start value "surrogate" must copy into code as typed, not with curly quotes
suppress_warnings = ["myst.header"]
os.environ.setdefault("MPLBACKEND", "Agg")


def _plain_bars(app, what, name, obj, options, lines):
    """The docstrings write |x| for a magnitude (plain text, as numpy's); in reST that is a substitution."""
    for i, line in enumerate(lines):
        if "|" in line and not line.lstrip().startswith(("+", "|")):
            lines[i] = line.replace("|", "\\|")


def setup(app):
    app.connect("autodoc-process-docstring", _plain_bars, priority=400)
