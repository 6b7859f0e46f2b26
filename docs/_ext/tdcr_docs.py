"""Small Sphinx helpers of the tdcr_sys documentation.

* :func:`api_pages`: what each API reference page documents.
* :func:`figure_scraper`: gallery images of the matplotlib ``Figure`` objects
  the package returns (they live outside pyplot, which the stock scraper reads).
* :class:`ExampleOrder`: the order of the gallery (``within_subsection_order``).
* :func:`gallery_links`: links to the repository's ``examples/*.py`` become
  links to their gallery pages (the repository has no ``auto_examples/``).
* :func:`record_report`: the report figures of the recorded rod study
  (``docs/data/``), drawn by ``tdcr_sys.study.report`` into ``docs/gen/``.
* :func:`setup`: Mermaid blocks (docs/design.md) shown as text.
"""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
from pathlib import Path

from sphinx.util import logging
from sphinx_gallery.sorting import _SortKey

logger = logging.getLogger(__name__)


def _exports(module) -> list[str]:
    return list(getattr(module, "__all__", None) or [])


def api_pages(top_modules) -> tuple[dict, dict]:
    """What each API page documents: ``(shown, submodules)``.

    Parameters
    ----------
    top_modules : sequence of str
        The modules and sub-packages of the reference.

    Returns
    -------
    shown : dict
        Module name -> the names of its ``__all__`` its page documents.  A
        sub-package keeps the names it re-exports from its own modules; each
        of its modules keeps the names the package does not re-export (the
        same object under the same name); a module leaves out a function
        or class it imports from another module of the reference.
    submodules : dict
        Sub-package name -> its modules, in file-name order (``cli`` and
        ``__main__`` are not part of the library reference).
    """
    shown: dict = {}
    submodules: dict = {}
    for top in top_modules:
        mod = importlib.import_module(top)
        if not hasattr(mod, "__path__"):
            shown[top] = _exports(mod)
            continue
        own = []
        for name in _exports(mod):
            obj = getattr(mod, name)
            home = getattr(obj, "__module__", None) if not inspect.ismodule(obj) else None
            # constants have no __module__: they are the package's own
            if home is None or home == top or home.startswith(top + "."):
                own.append(name)
        shown[top] = own
        subs = []
        for info in sorted(pkgutil.iter_modules(mod.__path__), key=lambda i: i.name):
            if info.name.startswith("_"):
                continue
            sub_name = f"{top}.{info.name}"
            sub = importlib.import_module(sub_name)
            subs.append(sub_name)
            shown[sub_name] = [
                n
                for n in _exports(sub)
                if not (n in own and getattr(mod, n, None) is getattr(sub, n, None))
            ]
        submodules[top] = subs
    # A module's page leaves out a function or class it only imports from
    # another module of the reference that exports it (documented there).
    for name in list(shown):
        mod = importlib.import_module(name)
        if hasattr(mod, "__path__"):
            continue
        keep = []
        for item in shown[name]:
            obj = getattr(mod, item, None)
            home = getattr(obj, "__module__", None)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and home != name:
                home_mod = importlib.import_module(home)
                if home in shown or any(home.startswith(t + ".") for t in top_modules):
                    if item in _exports(home_mod):
                        continue
            keep.append(item)
        shown[name] = keep
    return shown, submodules


# Gallery order: from the first run to the larger tools.  Scripts not listed
# come after these, by file name.
EXAMPLE_ORDER = (
    "quickstart.py",
    "custom_trajectory.py",
    "figures_from_python.py",
    "figure_gallery.py",
    "stability_point.py",
    "fmu_cosimulation.py",
    "small_study.py",
)


class ExampleOrder(_SortKey):
    """Sort key of the gallery scripts: :data:`EXAMPLE_ORDER`, then by name.

    Parameters
    ----------
    src_dir : str or Path
        The gallery's source folder.
    """

    def __call__(self, filename) -> tuple:
        """Position of ``filename`` in the gallery."""
        name = Path(filename).name
        if name in EXAMPLE_ORDER:
            return (EXAMPLE_ORDER.index(name), name)
        return (len(EXAMPLE_ORDER), name)


# Figures already saved, per example script (objects, not ids: ids are reused).
_SCRAPED: dict = {}


def figure_scraper(block, block_vars, gallery_conf, **kwargs):
    """Save the new pyplot-free ``Figure`` objects of an example's namespace.

    ``tdcr_sys.plotting`` builds figures with matplotlib's ``Figure`` API on
    an Agg canvas, outside pyplot, so sphinx-gallery's matplotlib scraper
    does not see ``result.figures()``.  This scraper looks for ``Figure``
    objects among the example's variables, and in the dicts among them
    (what ``figures()`` returns), after each code block and saves those it
    has not seen before, in the house style they are written in
    (:func:`tdcr_sys.plotting.style.save_figure`).  It runs before the
    matplotlib scraper, which closes pyplot's figures: a figure seen while
    pyplot still manages it is left to that scraper, now and later.

    Parameters
    ----------
    block : tuple
        The code block (sphinx-gallery's scraper API).
    block_vars : dict
        The example's state: ``example_globals``, ``image_path_iterator``,
        ``src_file``.
    gallery_conf : dict
        sphinx-gallery's configuration.
    **kwargs
        Unused.

    Returns
    -------
    str
        The reStructuredText of the images.
    """
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    from tdcr_sys.plotting.style import save_figure

    seen = _SCRAPED.setdefault(block_vars["src_file"], [])
    paths = []
    found = []
    for value in list(block_vars["example_globals"].values()):
        found += list(value.values()) if isinstance(value, dict) else [value]
    for value in found:
        if not isinstance(value, Figure) or any(value is old for old in seen):
            continue
        seen.append(value)
        if value.canvas.manager is not None:
            continue  # one of pyplot's: the matplotlib scraper saves it
        path = next(block_vars["image_path_iterator"])
        save_figure(value, path, dpi=100)
        paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])


# A Markdown link's target: ](path) or ](path#anchor)
_LINK_TARGET = re.compile(r"\]\(([^)\s#]+)(#[^)\s]*)?\)")


def gallery_links(text: str, page: Path, examples: Path, gallery: Path) -> str:
    """``text`` with its links to ``examples/NAME.py`` (or ``examples/``) sent to the gallery.

    The pages link the scripts as the repository holds them, so that the
    links work in the repository browser; in the built docs the same link
    goes to the script's gallery page, with its output.

    Parameters
    ----------
    text : str
        A Markdown page.
    page : Path
        The page's file (links are relative to its folder).
    examples : Path
        The repository's ``examples/`` folder.
    gallery : Path
        The gallery's folder in the docs (``auto_examples/``).
    """

    def swap(match):
        target = (page.parent / match.group(1)).resolve()
        if target == examples.resolve():
            dest = gallery / "index.rst"
        elif target.parent == examples.resolve() and target.suffix == ".py":
            dest = gallery / f"{target.stem}.rst"
        else:
            return match.group(0)
        rel = os.path.relpath(dest, page.parent).replace(os.sep, "/")
        return f"]({rel}{match.group(2) or ''})"

    return _LINK_TARGET.sub(swap, text)


def record_report(dest: Path, dpi: int = 120) -> list[Path]:
    """Draw the recorded rod study's report into ``dest`` (replaced): its figures and report.md.

    Parameters
    ----------
    dest : Path
        The folder the page's images are read from (``docs/gen/<study>``).
    dpi : int, optional
        Resolution of the PNG figures, dots per inch.

    Returns
    -------
    list of Path
        The files written.
    """
    import shutil

    import measure_rod_study

    from tdcr_sys.study import report

    if dest.exists():
        shutil.rmtree(dest)
    return report(measure_rod_study.copy_record(dest), dpi=dpi).files


def _source_read(app, docname, source):
    page = Path(app.env.doc2path(docname))
    if page.suffix != ".md":
        return
    docs = Path(app.srcdir)
    gallery = docs / app.config.sphinx_gallery_conf["gallery_dirs"]
    source[0] = gallery_links(source[0], page, docs.parent / "examples", gallery)


def setup(app):
    """Show Mermaid sources as plain text; send links to examples/ to the gallery.

    :class:`ExampleOrder` and the scraper are named in ``conf.py``.

    Parameters
    ----------
    app : sphinx.application.Sphinx
        The Sphinx application.
    """
    from pygments.lexers.special import TextLexer

    app.add_lexer("mermaid", TextLexer)
    app.connect("source-read", _source_read)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
