"""Sphinx configuration of the tdcr_sys documentation.

Build (warnings are errors)::

    python -m sphinx -W -b html docs docs/_build/html

Everything the build generates (``_build/``, the autosummary pages in
``api/generated/``, the gallery in ``auto_examples/`` and its sources in
``_examples/``, the recorded study's figures in ``gen/``,
``sg_execution_times.rst``) is listed in ``docs/.gitignore``.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# Document the package of this checkout, and find the small local extensions.
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))

import tdcr_sys  # noqa: E402

# -- Project -----------------------------------------------------------------

project = "tdcr_sys"
author = "the tdcr_sys developers"
copyright = "2026, the tdcr_sys developers"
release = tdcr_sys.__version__
version = ".".join(release.split(".")[:2])

# -- General -----------------------------------------------------------------

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
    "tdcr_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
# data/: the recorded study's folder (its README is for the repository's
# readers); gen/: the figures drawn from it, which pages embed as images
exclude_patterns = [
    "_build",
    "_examples",
    "data",
    "gen",
    "Thumbs.db",
    ".DS_Store",
    ".gitignore",
]
default_role = "code"
add_module_names = False
pygments_style = "sphinx"
smartquotes = False  # keep "--option" as typed (the CLI help is full of them)

# -- MyST (the Markdown pages) -----------------------------------------------

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist", "substitution"]
# Heading anchors as GitHub makes them, so that `model.md#tendon-map` works
# both on the rendered site and in the repository browser.
myst_heading_anchors = 3

# -- Measured numbers ----------------------------------------------------------
#
# Every measured number of the pages is a substitution, {{ name }}, computed
# here by running the package (docs/_ext/measure.py: the groups in two
# processes, cached in _build/.measured/ by a hash of the sources, so a
# rebuild of unchanged code reads them; the timings run last and are never
# cached) and formatted by docs/_ext/substitutions.py.  docs/design.md
# ("Numbers in the docs") has the rule.
from measure import measure  # noqa: E402
from sphinx.util import logging as _logging  # noqa: E402
from substitutions import substitutions  # noqa: E402

myst_substitutions = substitutions(
    measure(cache=DOCS / "_build" / ".measured", log=_logging.getLogger("tdcr_docs").info)
)
# The figures of the recorded rod study (guide/rod_sensitivity.md), drawn from
# the record by the package's study report at every build (a few seconds).
from tdcr_docs import record_report  # noqa: E402

record_report(DOCS / "gen" / "rod_sensitivity_montecarlo")

# -- API reference: autosummary + numpydoc (the python-control set-up) --------

autosummary_generate = True
autosummary_ignore_module_all = False  # a module's __all__ is its public API
autodoc_typehints = "none"  # the numpydoc Parameters sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = False

# What each API page documents (read by _templates/autosummary/module.rst):
# a sub-package's page documents the names its __all__ re-exports from its
# own modules and links its modules; a module's page documents the rest of
# its __all__, so that every object is documented exactly once, under the
# name users import it by.
from tdcr_docs import api_pages  # noqa: E402

API_MODULES = (
    "tdcr_sys.robot",
    "tdcr_sys.scenarios",
    "tdcr_sys.parameters",
    "tdcr_sys.so3",
    "tdcr_sys.orientation",
    "tdcr_sys.orientation_paths",
    "tdcr_sys.task_blocks",
    "tdcr_sys.workspace",
    "tdcr_sys.blocks",
    "tdcr_sys.loop",
    "tdcr_sys.simulate",
    "tdcr_sys.traces",
    "tdcr_sys.run_report",
    "tdcr_sys.protocol",
    "tdcr_sys.stability",
    "tdcr_sys.study",
    "tdcr_sys.fmi",
    "tdcr_sys.diagram",
    "tdcr_sys.plotting",
    "tdcr_sys.errors",
    "tdcr_sys.validation",
    "tdcr_sys.files",
    "tdcr_sys.progress",
)
_shown, _submodules = api_pages(API_MODULES)
autosummary_context = {"tdcr_shown": _shown, "tdcr_submodules": _submodules}

# -- Gallery (sphinx-gallery) --------------------------------------------------
#
# The example scripts live in the repository's examples/ (beside the study
# files, which are not scripts).  sphinx-gallery wants a header file in the
# folder it reads, so the build copies the scripts into docs/_examples/
# (generated, ignored by git) together with the header below.

GALLERY_HEADER = """\
Examples
========

Runnable scripts, each a few seconds long.  They are executed every time
the documentation is built, so the figures and printed numbers below are
the ones this version of ``tdcr_sys`` produces.  The scripts are in the
repository's ``examples/`` folder; run one with ``python examples/NAME.py``.
"""


def _gallery_sources() -> Path:
    src = DOCS / "_examples"
    if src.exists():
        shutil.rmtree(src)
    src.mkdir()
    for script in sorted((ROOT / "examples").glob("*.py")):
        shutil.copy2(script, src / script.name)
    (src / "GALLERY_HEADER.rst").write_text(GALLERY_HEADER, encoding="utf-8")
    return src


_gallery_sources()

sphinx_gallery_conf = {
    "examples_dirs": "_examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"\.py$",  # execute every script
    "within_subsection_order": "tdcr_docs.ExampleOrder",
    # the Figure objects tdcr_sys.plotting returns, then pyplot's figures
    "image_scrapers": ("tdcr_docs.figure_scraper", "matplotlib"),
    "abort_on_example_error": True,
    "remove_config_comments": True,
    "download_all_examples": False,
    "show_memory": False,
    "min_reported_time": 1,
    "matplotlib_animations": False,
}
os.environ.setdefault("MPLBACKEND", "agg")

# -- HTML --------------------------------------------------------------------

html_theme = "pydata_sphinx_theme"
html_title = f"tdcr_sys {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
}
html_static_path: list[str] = []
html_show_sourcelink = False
