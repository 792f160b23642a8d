"""Sphinx configuration of the leadscrew documentation (``make docs``)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

from leadscrew_docs import inventory_context  # noqa: E402

import leadscrew  # noqa: E402

project = "leadscrew"
author = "the leadscrew developers"
copyright = "2025, the leadscrew developers"
release = version = leadscrew.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax shipped with the pages: the docs read offline too
    "numpydoc",
    "leadscrew_docs",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store"]
root_doc = "index"

# API reference: autosummary stubs from the docstrings, one page per object, for the
# modules and names that _ext/leadscrew_api.py discovers.
autosummary_generate = ["api/index.rst"]  # written by _ext/leadscrew_docs.py first
autosummary_generate_overwrite = True
autosummary_context = inventory_context()
autodoc_typehints = "none"  # types and units are in the numpydoc fields
autodoc_member_order = "bysource"
autoclass_content = "class"

numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "pydata_sphinx_theme"
html_title = f"leadscrew {release}"
html_static_path = ["_static"]
html_css_files = ["leadscrew.css"]
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
# Pages without sub-pages have nothing to show in the left sidebar: give them its width.
html_sidebars = {"**": ["sidebar-nav-bs"], **{page: [] for page in ("index", "getting_started", "physics",
                                                                       "cli", "studies")}}
html_show_sourcelink = False
