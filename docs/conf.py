"""Sphinx configuration: ``pip install '.[docs]'`` then ``sphinx-build -W docs docs/_build``.

The API reference is rendered from the numpydoc docstrings (autodoc +
numpydoc), the tutorials are the Markdown files of this folder (myst-parser).
"""

import os
import sys

sys.path.insert(0, os.path.abspath(".."))

from femnet import __version__  # noqa: E402

project = "femnet"
author = "the femnet developers"
copyright = "femnet developers, BSD-3-Clause"
version = release = __version__

extensions = ["sphinx.ext.autodoc", "sphinx.ext.mathjax", "sphinx.ext.viewcode",
              "numpydoc", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]

# autodoc: members in source order, nothing imported at build time that needs a display
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False,
                           # a compiled scipy class that autodoc takes for a member
                           "exclude-members": "cKDTree"}
autodoc_mock_imports = ["cvxopt", "cholespy", "distributed", "dask"]
# numpydoc: no auto-generated member tables (autodoc lists the members), no
# cross-reference guessing of the prose types in "Parameters" sections
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

# Markdown: $...$ and $$...$$ math as in the tutorials; headings get anchors for links
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3
# the tutorials link to example scripts and the README outside docs/: plain links
suppress_warnings = ["myst.xref_missing"]

html_theme = "alabaster"
html_title = f"femnet {__version__}"
