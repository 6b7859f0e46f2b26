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
    "PER_S",
    "plain_ticks",
    "legend_below",
    "symlog_axis",
    "log_ticks",
    "marked_line",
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
# The unit 1/s after a number ("30 s^-1"), as mathtext.
PER_S = "s$^{-1}$"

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
    # Ticks in full: no "+1" or "1e-10" in the axes' corner (see plain_ticks).
    "axes.formatter.useoffset": False,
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
        if layout == "constrained":
            fig.set_layout_engine(_rounded_constrained_layout())
    FigureCanvasAgg(fig)
    return fig


# Grid the constrained layout's axes positions are rounded to, figure fraction.
_POSITION_GRID = 1e-9


def _rounded_constrained_layout():
    """Matplotlib's constrained layout, its axes positions rounded to :data:`_POSITION_GRID`.

    The layout's solution varies in its last bits from run to run (1e-15 of
    the figure: the order its constraints are built in follows memory
    addresses), and a path's pixel snapping turns such a difference into
    other bytes of the same figure. Rounded to 1e-9 of the figure (a
    millionth of a pixel) the same figure gives the same file.
    """
    import numpy as np
    from matplotlib.layout_engine import ConstrainedLayoutEngine
    from matplotlib.transforms import Bbox

    def rounded(bounds):
        return np.round(np.asarray(bounds) / _POSITION_GRID) * _POSITION_GRID

    def subfigures(fig):
        for sf in fig.subfigs:
            yield sf
            yield from subfigures(sf)

    class RoundedConstrainedLayout(ConstrainedLayoutEngine):
        def execute(self, fig):
            out = super().execute(fig)
            # subfigures first: an axes' place is a fraction of its subfigure's
            for sf in subfigures(fig):
                sf._redo_transform_rel_fig(bbox=Bbox.from_bounds(*rounded(sf.bbox_relative.bounds)))
            for ax in fig.get_axes():
                for which in ("original", "active"):
                    pos = ax.get_position(original=which == "original").bounds
                    ax._set_position(rounded(pos), which)
            return out

    return RoundedConstrainedLayout()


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


def _tick_text(x: float, locs) -> str:
    """A tick value with the digits its neighbours need, never an offset or a multiplier."""
    import math

    locs = sorted({float(v) for v in locs if math.isfinite(v)})
    if x == 0:
        return "0"
    span = max(abs(v) for v in locs) if locs else abs(x)
    steps = [b - a for a, b in zip(locs, locs[1:]) if b > a]
    step = min(steps) if steps else abs(x)
    if 1e-4 <= span < 1e6:
        for d in range(0, 13):
            if all(abs(round(v, d) - v) <= 1e-6 * step for v in locs + [x]):
                break
        text = f"{x:.{d}f}"
    else:
        for d in range(1, 9):
            if all(abs(float(f"{v:.{d}g}") - v) <= 1e-6 * step for v in locs + [x]):
                break
        text = f"{x:.{d}g}".replace("e-0", "e-").replace("e+0", "e").replace("e+", "e")
    return text.replace("-", "\N{MINUS SIGN}")


def plain_ticks(fig) -> None:
    """Write every tick of the linear axes of ``fig`` in full (no offset, no corner multiplier).

    Matplotlib's default formatter moves a shared offset or power of ten
    into the axes' corner (``+1``, ``1e-10``), which a reader misses; this
    one writes each value with the digits that tell it from its neighbours.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, once drawn into (scales set).
    """
    from matplotlib.ticker import Formatter, ScalarFormatter

    class _Plain(Formatter):
        def set_locs(self, locs):
            self._ticks = list(locs)

        def __call__(self, x, pos=None):
            return _tick_text(x, getattr(self, "_ticks", [x]))

    for ax in fig.get_axes():
        for name in ("xaxis", "yaxis", "zaxis"):
            axis = getattr(ax, name, None)
            if axis is None or axis.get_scale() != "linear":
                continue
            if type(axis.get_major_formatter()) is ScalarFormatter:
                axis.set_major_formatter(_Plain())


def legend_below(target, handles, ncol: int = 3, **kwargs):
    """A frameless legend under a figure's (or subfigure's) axes, outside the data.

    Parameters
    ----------
    target : matplotlib.figure.Figure or matplotlib.figure.SubFigure
        Where the legend goes (the layout engine makes room for it).
    handles : list of matplotlib.artist.Artist
        Its entries (their labels).
    ncol : int, optional
        Columns.
    **kwargs
        Passed to :meth:`matplotlib.figure.Figure.legend`.

    Returns
    -------
    matplotlib.legend.Legend
    """
    opts = {"loc": "outside lower center", "ncol": ncol, "frameon": False}
    opts.update(kwargs)
    return target.legend(handles=handles, **opts)


def symlog_axis(ax, values) -> None:
    """A symlog y axis: linear below the smallest value's decade, log beyond, plain numbers.

    Ticks at 1, 2 and 5 per decade over up to 3 decades, at each decade up
    to 6, at every other decade beyond: the labels never crowd.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (its y axis).
    values : array_like
        The values drawn on it.
    """
    import math

    import numpy as np
    from matplotlib.ticker import FixedLocator, FuncFormatter

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    mags = np.abs(v[v != 0])
    # Linear below the slowest mode's decade, so every mode is on the log part.
    lin = 10.0 ** math.floor(math.log10(mags.min())) if mags.size else 1.0
    ax.set_yscale("symlog", linthresh=lin, linscale=0.8)
    sides = [s for s in (1.0, -1.0) if np.any(v * s > 0)]
    top = math.ceil(math.log10(mags.max() / lin)) if mags.size else 1
    spread = top * len(sides)
    subs = (1.0, 2.0, 5.0) if spread <= 3 else (1.0,)
    every = 1 if spread <= 6 else 2
    # 0 and the decades from 10 lin: a tick at +-lin would crowd the 0
    first = 0 if spread <= 3 else 1
    ticks = [0.0] + [
        side * lin * f * 10.0**k
        for side in sides
        for k in range(first, top + 1, every)
        for f in subs
    ]
    ax.yaxis.set_major_locator(FixedLocator(sorted(ticks)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}".replace("-", "\u2212")))
    ax.yaxis.set_minor_locator(FixedLocator([]))
    # Room at both ends (in the scaled space): no mode runs along an edge.
    ax.margins(y=0.1)
    ax.autoscale_view()


def log_ticks(axis) -> None:
    """Ticks at 1, 2 and 5 per decade on a log axis, in plain numbers.

    Parameters
    ----------
    axis : matplotlib.axis.Axis
        A log-scaled axis.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}".replace("-", "\u2212")))
    axis.set_minor_locator(NullLocator())


def marked_line(ax, x: float, text: str, **line) -> None:
    """A vertical line at ``x`` with its name written along it, inside the top edge.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    x : float
        Where the line is, in data coordinates.
    text : str
        Its name, written upwards left of it (clear of the line itself).
    **line
        Passed to :meth:`matplotlib.axes.Axes.axvline` (colour, style).
    """
    ax.axvline(x, **line)
    ax.annotate(
        text,
        (x, 1.0),
        xycoords=("data", "axes fraction"),
        xytext=(-2, -3),
        textcoords="offset points",
        rotation=90,
        ha="right",
        va="top",
        fontsize=7,
    )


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
