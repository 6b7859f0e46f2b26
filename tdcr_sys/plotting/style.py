"""The one figure style of tdcr_sys: figure factory, colours, file writer.

Figures use matplotlib's object-oriented API (:class:`matplotlib.figure.Figure`
with an Agg canvas) and never pyplot, so importing or plotting does not
select a backend or touch a user's pyplot state; a figure can still be shown
in a notebook (it renders itself) or added to a pyplot session by the user.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SEGMENT_COLORS", "MODE_COLORS", "PNG_DPI", "new_figure", "save_figure"]

# Colour of segment k (tendons, backbones), cycled beyond five segments.
SEGMENT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
# Colour of each kind of linear mode (stability plots).
MODE_COLORS = {"task": "tab:blue", "null": "tab:orange", "common": "tab:gray"}
PNG_DPI = 110


def new_figure(width: float, height: float, layout: str | None = None):
    """A new matplotlib Figure (inches) on an Agg canvas, outside pyplot.

    Parameters
    ----------
    width, height : float
        Size, inches.
    layout : str, optional
        Matplotlib layout engine (``"constrained"``, ``"tight"``) or None.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path, dpi: int = PNG_DPI, **kwargs) -> Path:
    """Save ``fig`` to ``path`` (format from the suffix) and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        File name; its folder must exist.
    dpi : int, optional
        Resolution of raster formats, dots per inch.
    **kwargs
        Passed to :meth:`matplotlib.figure.Figure.savefig`.
    """
    path = Path(path)
    fig.savefig(path, dpi=dpi, **kwargs)
    return path
