"""Sphinx configuration of the bionic-reflex documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (the ``[docs]`` extra).
The examples in ``docs/examples/`` run at build time (sphinx-gallery), and the findings' tables
are computed at build time (``_ext/generated_tables.py``), so no figure or number can go stale.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(DOCS / "_ext"))

import bionic_reflex

project = "bionic-reflex"
author = "bionic-reflex developers"
copyright = "bionic-reflex developers, MIT licence"
release = bionic_reflex.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "generated_tables",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "_templates",
    "examples",
    "figures",
    "sweeps",
    "tune",
    "**/_generated/*.md",  # included into pages, not pages themselves
    "auto_examples/*.ipynb",
    "auto_examples/*.py",
    "auto_examples/*.zip",
]
templates_path = ["_templates"]

# Markdown pages (the user guide and the findings).
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3

# API reference from the numpydoc docstrings.
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": False}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# Executed examples: their figures are made at every build.
sphinx_gallery_conf = {
    "examples_dirs": ["examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "reset_modules": ("matplotlib",),
    "matplotlib_animations": False,
    "show_memory": False,
    "plot_gallery": "True",
}

html_theme = "pydata_sphinx_theme"
html_title = "bionic-reflex"
html_static_path: list[str] = []
html_theme_options = {
    # An assumed address: the project's public repository is not yet published.
    "github_url": "https://github.com/bionic-reflex/bionic-reflex",
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "navbar_end": ["navbar-icon-links"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False
html_copy_source = False

# The build must not reach the network (CI has none): no intersphinx, no remote images.
os.environ.setdefault("MPLBACKEND", "Agg")
