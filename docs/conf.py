"""Sphinx configuration for the edsm_qp documentation.

Build (zero warnings is the bar; CI runs exactly this)::

    pip install -e ".[docs]"
    sphinx-build -W -b html docs docs/_build/html

The tutorial pages are generated from ``examples/`` on every build (``docs/_ext/tutorials.py``),
the CLI reference from the ``argparse`` parser (``docs/_ext/cli_reference.py``); nothing here
needs a network.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))  # document this checkout, not whatever edsm_qp is installed

import edsm_qp  # noqa: E402

project = "edsm_qp"
author = "edsm_qp developers"
copyright = "2026, edsm_qp developers"  # noqa: A001 - Sphinx's name
release = edsm_qp.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "myst_parser",
    "cli_reference",
    "tutorials",
]

exclude_patterns = ["_build", "generated", "Thumbs.db", ".DS_Store"]  # generated/: included pieces
source_suffix = {".rst": "restructuredtext"}  # Markdown only through explicit includes
templates_path: list[str] = []
html_theme = "alabaster"
html_static_path: list[str] = []
html_title = f"edsm_qp {release}"
html_theme_options = {
    "description": "EDSM, DSM and QP safety filters for real-time obstacle avoidance",
    "fixed_sidebar": True,
    "page_width": "1100px",
    "sidebar_width": "230px",
}

# autodoc + napoleon: the package's docstrings are numpy style, types live in the signatures.
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_mock_imports: list[str] = []
# show numpy's aliases by name, not expanded into a screenful of protocol types
autodoc_type_aliases = {"ArrayLike": "ArrayLike", "FloatArray": "FloatArray", "NDArray": "NDArray"}
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_preprocess_types = False

# MathJax 3 is loaded from its CDN by the *reader's* browser; the build itself needs no network.
mathjax3_config = {"tex": {"macros": {"R": r"\mathbb{R}"}}}

# Targeted suppressions (each one listed with its reason; keep this list short):
suppress_warnings: list[str] = []
nitpicky = False
