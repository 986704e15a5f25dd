"""Sphinx configuration of crosscheck's documentation site.

Build (README): ``python -m sphinx -W --keep-going -b html docs out/docs``.  Sphinx with
MyST (Markdown pages, so that docs/model.md is the one model document, rendered as it is
read on GitHub), autodoc + numpydoc (the API reference from the docstrings), sphinx-argparse
(the CLI reference from :func:`crosscheck.cli.build_parser`, not written twice) and
sphinx-gallery (examples/ executed, with their figures and output).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

# the checkout (its package, as the tests import it, and its examples/); a build of a copy of
# docs/ elsewhere (the test suite's) names it in CROSSCHECK_DOCS_ROOT
ROOT = Path(os.environ.get("CROSSCHECK_DOCS_ROOT") or Path(__file__).resolve().parents[1])
sys.path.insert(0, str(ROOT))

import crosscheck  # noqa: E402

project = "crosscheck"
author = "crosscheck contributors"
copyright = "2026, crosscheck contributors"
release = crosscheck.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinxarg.ext",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
nitpicky = True  # a reference to a name that does not exist fails the build
# ... except the docstrings' references into the package's internals, which the reference
# does not document (the physics, the backends' machinery, the tolerance tables, the
# trajectory's column lists): they stay names, not links
nitpick_ignore_regex = [
    (r"py:.*", r"crosscheck\.(physics|backends|tolerances|processes|compare\.)[\w.]*"),
    (r"py:.*", r"(base_columns|time_strings|spatial_columns|COLUMNS|SPATIAL_COLUMNS)"),
    (r"py:.*", r"(BackendSettings|ChannelCheck)"),
    (r"py:.*", r"crosscheck\.regression\.(references|tolerance_file|check\.check_reference)"),
    (r"py:mod", r"crosscheck"),  # the package: its names are documented one by one
]
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py.md5"]
myst_enable_extensions = ["dollarmath", "deflist", "colon_fence"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]  # docs/model.md's § headings skip a level on purpose

# the API reference: numpydoc's sections; every public function states its parameters,
# what it returns and what it raises, checked at build time (warnings are errors)
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks = {"PR01", "PR02", "RT01"}
numpydoc_validation_exclude = {r"\._", r"\.__", r"\.Capability$"}  # an Enum: no parameters
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the signatures stay short; numpydoc's sections give the types

# the examples: executed at build time with the quick setting, so that the site builds in
# about a minute; each example says what the setting shortens
os.environ.setdefault("CROSSCHECK_EXAMPLES_QUICK", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_|/example_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "furo"
html_title = f"crosscheck {release}"
html_static_path: list[str] = []
