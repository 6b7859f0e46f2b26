"""Figures of a study report (PNG, PDF, SVG): metrics vs one parameter, heat maps over two.

:func:`vs_figure` shows each metric against one varied parameter: the
cases as points, the mean as a line and, where several cases share a
value, a +-1 std band over the other parameters and samples (the title
says whether there is one), one line per value of another swept
parameter (if it has few values).  Parameters and metrics are shown by
their labels with units (:mod:`tdcr_sys.plotting.labels`).
:func:`heatmap_figure` shows the mean of a metric over two parameters; a
sampled (continuous) parameter is binned, its cases drawn as dots; cells
holding a case at the tendon limits are hatched.  The numbers come from
:mod:`tdcr_sys.study.aggregate`; :meth:`tdcr_sys.study.report.Report.figures`
hands them over.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.labels import label
from tdcr_sys.plotting.style import PAGE_IN, new_figure, styled

__all__ = ["vs_figure", "heatmap_figure"]

# Cells of a heat map up to which each cell is labelled with its value.
_MAX_LABELLED_CELLS = 150


def _draw_line(ax, line, color) -> None:
    """Points, mean line and +-1 std band of one group of cases."""
    ax.scatter(line.xs, line.ys, s=10, color=color, alpha=0.35, lw=0)
    ax.plot(line.xc, line.mean, "-o", color=color, ms=3, lw=1.3, label=line.label)
    if line.repeated:
        ax.fill_between(
            line.xc, line.mean - line.std, line.mean + line.std, color=color, alpha=0.15, lw=0
        )


@styled
def vs_figure(data):
    """Every plotted metric of a study against one varied parameter: a matplotlib Figure.

    Parameters
    ----------
    data : tdcr_sys.study.aggregate.VsData
        The lines of each metric (:func:`tdcr_sys.study.aggregate.vs_data`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    axis, panels = data.axis, data.panels
    ncols = min(3, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig = new_figure(min(PAGE_IN, 2.45 * ncols), 0.4 + 2.0 * nrows, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, panel in zip(axes, panels):
        for i, line in enumerate(panel.lines):
            _draw_line(ax, line, f"C{i % 10}")
        missing = panel.missing
        ax.set_title(label(panel.metric) + (f" ({missing} n/a)" if missing else ""))
        if missing == panel.cases:
            # Nothing to draw: say why instead of showing an empty frame.
            why = (
                "never settled within the run" if panel.metric == "settling_time_s" else "no values"
            )
            ax.text(
                0.5,
                0.5,
                f"no case has a value:\n{why}",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
            ax.set_yticks([])
        ax.set_xlabel(label(data.param))
        if not axis.numeric:
            ax.set_xticks(range(len(axis)), axis.labels)
        elif axis.log_scale and missing < panel.cases:
            # a log axis needs data: a metric without values keeps the linear axis
            ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    if data.group is not None:
        axes[0].legend(title=label(data.group))
    spread = "line: mean, band: \u00b1 1 std" if data.banded else "one case per value: no spread"
    fig.suptitle(
        f"{data.study}: metrics vs {label(data.param, unit=False)} (dots: cases; {spread})"
    )
    return fig


def _cell_text(cell, metric: str) -> str:
    if cell.failed:
        return "failed"
    if math.isnan(cell.mean):
        return "never" if metric == "settling_time_s" else "n/a"
    text = f"{cell.mean:.3g}"
    # The mean is over the cases with a value: say how many lack one.
    if cell.lacking:
        text += f"\n({cell.lacking}/{cell.ok} n/a)"
    return text


def _mark_cells(ax, mesh, data) -> None:
    """Hatch the cells at the tendon limits and label each cell with its value."""
    from matplotlib.patches import Rectangle

    xa, ya, z = data.x, data.y, data.z
    nx, ny = len(xa), len(ya)
    for j in range(ny):
        for i in range(nx):
            cell = data.cells[j][i]
            x0, x1 = xa.edges[i], xa.edges[i + 1]
            y0, y1 = ya.edges[j], ya.edges[j + 1]
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            if cell.at_limit:
                ax.add_patch(
                    Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, hatch="///", ec="red", lw=0)
                )
            if not cell.cases:
                continue
            text = _cell_text(cell, data.metric)
            if nx * ny <= _MAX_LABELLED_CELLS:
                # Light text on the dark end of viridis, dark text elsewhere.
                shade = mesh.norm(z[j, i]) if not math.isnan(z[j, i]) else 1.0
                color = "white" if shade < 0.5 else "black"
                ax.text(cx, cy, text, ha="center", va="center", color=color)


@styled
def heatmap_figure(data):
    """Mean of one metric over two parameters: a matplotlib Figure.

    Parameters
    ----------
    data : tdcr_sys.study.aggregate.HeatmapData
        The cells (:func:`tdcr_sys.study.aggregate.heatmap_data`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib
    from matplotlib.patches import Patch

    xa, ya, margin_mm = data.x, data.y, data.margin_mm
    nx, ny = len(xa), len(ya)
    fig = new_figure(
        min(PAGE_IN, 1.6 + 0.55 * max(nx, 4)), 1.3 + 0.38 * max(ny, 4), layout="constrained"
    )
    ax = fig.subplots()
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    mesh = ax.pcolormesh(
        xa.edges, ya.edges, np.ma.masked_invalid(data.z), cmap=cmap, shading="flat"
    )
    fig.colorbar(mesh, ax=ax, label=label(data.metric) + ", mean")
    _mark_cells(ax, mesh, data)
    for a, setter, lim in ((xa, ax.set_xticks, ax.set_xlim), (ya, ax.set_yticks, ax.set_ylim)):
        if not a.continuous:
            setter(range(len(a)), a.labels)
        lim(a.edges[0], a.edges[-1])
    if data.samples is not None:
        xs, ys = data.samples
        ax.scatter(xs, ys, s=6, color="white", edgecolors="black", linewidths=0.3, alpha=0.8)
    ax.set_xlabel(label(xa.name) + (", binned" if xa.continuous else ""))
    ax.set_ylabel(label(ya.name) + (", binned" if ya.continuous else ""))
    ax.set_title(f"{data.study}: {label(data.metric, unit=False)}")
    handles = [
        Patch(
            fill=False,
            hatch="///",
            ec="red",
            label=f"tendon at a limit (hold, violation or margin < {margin_mm:g} mm): "
            f"{data.limit_cells} cell(s)",
        )
    ]
    fig.legend(handles=handles, loc="outside lower center", frameon=False)
    return fig
