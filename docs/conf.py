"""Sphinx configuration of the momtsp documentation (furo theme, MyST Markdown pages, autodoc).

Build: ``sphinx-build -W --keep-going docs docs/_build/html`` (``pip install -e ".[docs]"``).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

from momtsp_env import __version__  # noqa: E402

project = "momtsp"
author = "the momtsp developers"
copyright = "2026, the momtsp developers"
release = __version__
version = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx_autodoc_typehints",
    "sphinx.ext.viewcode",
    "momtsp_docs",
]
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build"]
html_theme = "furo"
html_title = f"momtsp {__version__}"
autodoc_member_order = "bysource"
autodoc_typehints = "description"
typehints_fully_qualified = False
always_document_param_types = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
# the docstrings cross-reference with :func: / :class: to names outside the API pages too (private
# helpers, pymoo's and PettingZoo's classes): unresolved references stay plain text, not warnings
nitpicky = False
suppress_warnings = ["myst.header"]

# sphinx-autodoc-typehints 3.6 calls an API that Sphinx 9 deprecates, once per docstring: not ours to mend
import warnings  # noqa: E402

warnings.filterwarnings("ignore", message=".*set_application.*is deprecated")
