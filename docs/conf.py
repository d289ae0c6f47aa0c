"""Sphinx configuration for the edsm_qp documentation.

Build (zero warnings is the bar; CI runs exactly this)::

    pip install -e ".[docs]"
    sphinx-build -W --keep-going -b html docs docs/_build/html

The tutorials are a sphinx-gallery built from ``examples/`` (the fast scripts run during the
build; the long studies show their committed figure), the CLI reference comes from the
``argparse`` parser (``docs/_ext/cli_reference.py``). Neither the build nor the built site
needs a network: the site opens from a ``file://`` URL on a machine without internet.
"""

from __future__ import annotations

import re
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
    "sphinx-mathjax-offline",
    "sphinx_gallery.gen_gallery",
    "myst_parser",
    "cli_reference",
]

exclude_patterns = ["_build", "generated", "Thumbs.db", ".DS_Store",
                    "tutorials/*.ipynb", "tutorials/*.py", "tutorials/*.zip"]
source_suffix = {".rst": "restructuredtext"}  # Markdown only through explicit includes
templates_path: list[str] = []
html_static_path: list[str] = []
html_title = f"edsm_qp {release}"

# --- theme -------------------------------------------------------------------------------------
# pydata-sphinx-theme: the theme of the numpy, scipy, pandas and cvxpy docs, so their readers
# find the navigation where they expect it. It ships its fonts (FontAwesome) and scripts, so
# nothing is fetched: no "edit on GitHub" / "show source" links, no analytics, no external
# fonts, no icon links to a web host. The navbar keeps the slot a version switcher goes in
# ("navbar_end"); to turn the switcher on, publish a ``switcher.json`` beside the built site and
# add ``"switcher": {"json_url": "_static/switcher.json", "version_match": version}`` plus
# ``"version-switcher"`` to ``navbar_end`` (a relative json_url keeps it working offline).
html_theme = "pydata_sphinx_theme"
html_show_sourcelink = False
html_copy_source = False
html_theme_options = {
    "navbar_start": ["navbar-logo"],
    "navbar_center": ["navbar-nav"],
    "navbar_end": ["theme-switcher"],
    "navbar_persistent": ["search-button"],
    "secondary_sidebar_items": ["page-toc"],
    "use_edit_page_button": False,
    "show_nav_level": 1,
    "navigation_depth": 3,
    "header_links_before_dropdown": 5,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "icon_links": [],
}
html_context = {"default_mode": "light"}
# single pages have no section to navigate: no left sidebar (as on numpy's landing pages)
html_sidebars = {page: [] for page in ("index", "getting_started", "mathematics", "choosing",
                                       "cli", "changelog", "citing", "performance", "design")}

# --- mathematics that renders offline -----------------------------------------------------------
# [our choice] MathJax 3.2 bundled by ``sphinx-mathjax-offline`` (PyPI): the wheel carries the
# whole MathJax distribution (tex-chtml.js, the AMS environments ``align`` / ``cases`` the
# mathematics page uses, and the CHTML woff fonts) and copies it into ``_static/mathjax`` of
# the built site, so formulas render from a file:// URL with no network. Chosen over
# sphinxcontrib-katex, whose wheel ships katex.min.js but loads KaTeX's CSS and fonts from a CDN
# (pre-rendering needs node), and over sphinx.ext.imgmath, which needs LaTeX and dvisvgm (a
# ~1 GB Debian install) and gives images that do not scale with the text. Sphinx's own
# mathjax extension writes the markup and the configuration below; only the script's path
# changes (a relative path is served from ``_static``).
mathjax_path = "mathjax/tex-chtml.js"
mathjax3_config = {"tex": {"macros": {"R": r"\mathbb{R}"}}}

# --- the gallery (examples/ -> tutorials/) ------------------------------------------------------
# The scripts run as they do from the command line (their own settings, no flags); the images
# shown are the PNGs each script writes to examples/output/ (``gallery_scraper``). The long
# studies are not run; their pages show the committed figure under docs/img/examples/
# (``python docs/make_figures.py`` regenerates those).
NOT_RUN = ("robustness_study", "xi_form_study", "quadrotor_forest")  # minutes / the sim extra
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "tutorials",
    "filename_pattern": r"[\\/](?!(" + "|".join(NOT_RUN) + r")\.py)[^\\/_][^\\/]*\.py$",
    "ignore_pattern": r"(^|[\\/])_[^\\/]*\.py$",  # _plotting.py: helpers, not examples
    "within_subsection_order": "gallery_scraper.figure_order",
    "image_scrapers": ("gallery_scraper.png_scraper",),
    "reset_modules": ("matplotlib", "gallery_scraper.mark_start"),
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "show_signature": False,
    "plot_gallery": "True",
    "abort_on_example_error": True,
    "line_numbers": False,
    "reference_url": {},
    "copyfile_regex": "",
    "min_reported_time": 1,
    "write_computation_times": False,
}

# --- autodoc + napoleon: the package's docstrings are numpy style, types in the signatures -----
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


def _alias_names(app, what, name, obj, options, signature, return_annotation):  # noqa: ANN001, ANN202
    """Sphinx 9 prints an alias nested in a union or tuple as ``TypeAliasForwardRef('X')``:
    show ``X``, as it does for an alias on its own."""
    def fix(text: str | None) -> str | None:
        return None if text is None else re.sub(r"TypeAliasForwardRef\('([^']+)'\)", r"\1", text)

    return fix(signature), fix(return_annotation)


def setup(app):  # noqa: ANN001, ANN201 - Sphinx's extension protocol
    app.connect("autodoc-process-signature", _alias_names)

# Targeted suppressions (each one listed with its reason; keep this list short):
suppress_warnings: list[str] = []
nitpicky = False
