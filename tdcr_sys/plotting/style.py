"""The one figure style of tdcr_sys: sizes, fonts, colours, formats, file writer.

Figures use matplotlib's object-oriented API (:class:`matplotlib.figure.Figure`
with an Agg canvas) and never pyplot, so importing or plotting does not
select a backend or touch a user's pyplot state; a figure can still be shown
in a notebook (it renders itself) or added to a pyplot session by the user.

Every figure is drawn at its print size (:data:`COLUMN_IN` for one journal
column, :data:`PAGE_IN` for the full page width) so that its text is at
least :data:`MIN_FONT_PT` when printed at 100 %.  The settings of
:data:`RC` are applied while one figure is drawn (:func:`styled`, a
:func:`matplotlib.rc_context`), never to the user's global rcParams.

This module imports matplotlib only inside its functions: the command
line's ``--help`` reads :data:`FORMATS` and :data:`DPI` without it.
"""

from __future__ import annotations

import functools
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "SEGMENT_COLORS",
    "MODE_COLORS",
    "FORMATS",
    "DPI",
    "PNG_DPI",
    "COLUMN_IN",
    "PAGE_IN",
    "MIN_FONT_PT",
    "RC",
    "styled",
    "style_context",
    "new_figure",
    "save_figure",
    "save_formats",
    "check_formats",
    "check_dpi",
    "MAX_POINTS",
    "stride",
]

# Colour of segment k (tendons, backbones), cycled beyond five segments.
SEGMENT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
# Colour of each kind of linear mode (stability plots).
MODE_COLORS = {"task": "tab:blue", "null": "tab:orange", "common": "tab:gray"}
# File formats every figure writer accepts (raster PNG, vector PDF and SVG).
FORMATS = ("png", "pdf", "svg")
# Raster resolution, dots per inch: a journal's minimum for line art is 300.
DPI = 300
# Resolution of the block diagrams' PNG files (Graphviz), dots per inch: the
# committed pictures of docs/ are drawn at it, so it stays apart from DPI.
PNG_DPI = 110
# Range of --dpi: below 50 nothing is legible, above 1200 files grow for nothing.
MIN_DPI, MAX_DPI = 50, 1200
# Print widths, inches: one column and the full page of a two-column journal.
COLUMN_IN = 3.5
PAGE_IN = 7.0
# Smallest text size at print size, points (journals ask for 6-8 pt).
MIN_FONT_PT = 7.0

# Points drawn per line: beyond a few per printed pixel nothing is gained,
# and vector files stay small (a 1-hour run has 3.6 million samples).
MAX_POINTS = 4000

# rcParams of every figure: sizes at print size, thin lines, embedded
# TrueType fonts in PDF (type 3 fonts are refused by some publishers) and
# text kept as text in SVG (editable, searchable).
RC = {
    "font.size": 8.0,
    "axes.titlesize": 8.0,
    "axes.labelsize": 8.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "legend.fontsize": 7.0,
    "legend.title_fontsize": 7.0,
    "figure.titlesize": 9.0,
    "figure.labelsize": 8.0,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.0,
    "lines.markersize": 4.0,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 3.0,
    "ytick.major.size": 3.0,
    "grid.linewidth": 0.5,
    "grid.alpha": 0.3,
    "legend.framealpha": 0.9,
    "legend.borderpad": 0.3,
    "legend.handlelength": 2.2,
    "hatch.linewidth": 0.6,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "svg.fonttype": "none",
    "savefig.bbox": None,
    # Fixed ids in SVG files: the same figure gives the same bytes.
    "svg.hashsalt": "tdcr_sys",
}


def stride(n: int) -> slice:
    """Every k-th of ``n`` samples, so that at most :data:`MAX_POINTS` are drawn.

    Parameters
    ----------
    n : int
        Number of samples.

    Returns
    -------
    slice
    """
    return slice(None, None, max(1, -(-n // MAX_POINTS)))


@contextmanager
def style_context():
    """Apply :data:`RC` while the block runs; the caller's rcParams come back after it.

    Yields
    ------
    None
    """
    import matplotlib

    with matplotlib.rc_context(RC):
        yield


def styled(draw):
    """Decorator: run a drawing function inside :func:`style_context`.

    Parameters
    ----------
    draw : callable
        A function that creates or draws into figures.

    Returns
    -------
    callable
        The same function, drawing in the house style.
    """

    @functools.wraps(draw)
    def wrapper(*args, **kwargs):
        with style_context():
            return draw(*args, **kwargs)

    return wrapper


def new_figure(width: float, height: float, layout: str | None = None):
    """A new matplotlib Figure (inches) on an Agg canvas, outside pyplot.

    Parameters
    ----------
    width, height : float
        Size at print size, inches (see :data:`COLUMN_IN`, :data:`PAGE_IN`).
    layout : str, optional
        Matplotlib layout engine (``"constrained"``, ``"tight"``) or None.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    with style_context():
        fig = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(fig)
    return fig


def check_formats(formats, name: str = "figure format") -> tuple[str, ...]:
    """The figure formats asked for, checked against :data:`FORMATS`.

    Parameters
    ----------
    formats : str or sequence of str
        ``"png"``, ``"png,pdf"`` or ``("png", "svg")``; case is ignored,
        repeats are dropped.
    name : str, optional
        Name of the option in error messages.

    Returns
    -------
    tuple of str
        The formats in the order given.

    Raises
    ------
    ParameterError
        For an empty list or a format not in :data:`FORMATS`.
    """
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.validation import check_choice

    items = formats.split(",") if isinstance(formats, str) else list(formats)
    out = []
    for item in items:
        fmt = check_choice(name, str(item).strip().lower().lstrip("."), FORMATS)
        if fmt not in out:
            out.append(fmt)
    if not out:
        raise ParameterError(
            f"{name}: give at least one of {', '.join(FORMATS)}",
            name=name,
            value=formats,
            allowed=FORMATS,
        )
    return tuple(out)


def check_dpi(dpi, name: str = "dpi") -> int:
    """The raster resolution asked for (None: :data:`DPI`), dots per inch.

    Parameters
    ----------
    dpi : int or None
        Dots per inch of PNG files, 50 to 1200.
    name : str, optional
        Name of the option in error messages.

    Raises
    ------
    ParameterError
        For a value that is not a whole number in range.
    """
    from tdcr_sys.validation import check_integer

    return DPI if dpi is None else check_integer(name, dpi, MIN_DPI, MAX_DPI)


def save_figure(fig, path, dpi: int = DPI, **kwargs) -> Path:
    """Save ``fig`` to ``path`` (format from the suffix) atomically and return the path.

    The figure is written to a temporary file beside ``path``, synced and
    renamed over it (:func:`tdcr_sys.files.atomic_write`): an interrupted
    or killed write never leaves a truncated file under the final name, and
    an old file stays whole until the new one replaces it.  SIGINT and
    SIGTERM are held while Matplotlib writes (:func:`tdcr_sys.files.signals_held`):
    its PDF writer does not survive an exception raised inside it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        File name (``.png``, ``.pdf`` or ``.svg``); its folder must exist.
    dpi : int, optional
        Resolution of raster formats, dots per inch (None: :data:`DPI`).
    **kwargs
        Passed to :meth:`matplotlib.figure.Figure.savefig`.
    """
    from tdcr_sys.files import atomic_write, signals_held

    path = Path(path)
    fmt = path.suffix.lower()[1:]
    # Vector files carry no creation date, so the same figure gives the same bytes.
    meta = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt)
    if meta is not None and "metadata" not in kwargs:
        kwargs["metadata"] = meta
    # the temporary file's name ends in .tmp: the format comes from the final name
    kwargs.setdefault("format", fmt or "png")

    def write(tmp):
        with signals_held(), style_context():
            fig.savefig(tmp, dpi=DPI if dpi is None else dpi, **kwargs)

    return atomic_write(path, write)


def save_formats(fig, stem, formats=("png",), dpi: int | None = None) -> list[Path]:
    """Save ``fig`` once per format as ``stem.<format>``; return the files.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : str or Path
        File name without suffix; its folder must exist.
    formats : str or sequence of str, optional
        Formats of :data:`FORMATS` (see :func:`check_formats`).
    dpi : int, optional
        Resolution of PNG files, dots per inch (None: :data:`DPI`).
    """
    stem = Path(stem)
    dpi = check_dpi(dpi)
    formats = check_formats(formats)
    engine = fig.get_layout_engine()
    files = [save_figure(fig, stem.with_name(f"{stem.name}.{formats[0]}"), dpi=dpi)]
    if len(formats) > 1 and engine is not None:
        # The layout found for the first file serves the others: every
        # format shows the same layout, and it is not searched again.
        fig.set_layout_engine("none")
    try:
        for fmt in formats[1:]:
            files.append(save_figure(fig, stem.with_name(f"{stem.name}.{fmt}"), dpi=dpi))
    finally:
        if engine is not None:
            fig.set_layout_engine(engine)
    return files
