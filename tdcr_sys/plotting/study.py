"""Figures of a study report (PNG, PDF, SVG): metrics vs one parameter, heat maps over two.

:func:`vs_figure` shows each metric against one varied parameter: the
cases as points, the mean as a line and, where several cases share a
value, a band over the central 68 % of them (16th to 84th percentile, over
the other parameters and samples; the title says whether there is one),
one line per value of another swept parameter (if it has few values).
Parameters and metrics are shown by their labels with units
(:mod:`tdcr_sys.plotting.labels`).  :func:`heatmap_figure` shows the mean
of a metric over two parameters; a sampled (continuous) parameter is
binned, its cases marked along the binned axis; cells holding a case at
the tendon limits are hatched.  The numbers come from
:mod:`tdcr_sys.study.aggregate`; :meth:`tdcr_sys.study.report.Report.figures`
hands them over.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.labels import label, unit_of
from tdcr_sys.plotting.style import (
    PAGE_IN,
    legend_below,
    log_ticks,
    new_figure,
    plain_ticks,
    styled,
)

__all__ = ["vs_figure", "heatmap_figure"]

# Cells of a heat map up to which each cell is labelled with its value.
_MAX_LABELLED_CELLS = 150
# Metrics without a value when the run never settled.
_SETTLING = ("settling_time_s", "max_error_after_settling_mm", "rms_error_after_settling_mm")


# A cell's cases without a value, short: the legend says it in full.
_LACKING = {True: "never", False: "none"}


def _why_missing(metric: str) -> str:
    return "never settled" if metric in _SETTLING else "no value"


# A panel's title longer than this breaks into two lines (the narrow panels'
# edge), characters.
_TITLE_CHARS = 28


def _missing_parts(panel) -> str:
    """Which of a panel's cases lack its metric, and why: ``never settled: 84, failed: 32``."""
    parts = []
    if panel.missing:
        parts.append(f"{_why_missing(panel.metric)}: {panel.missing}")
    if panel.failed:
        parts.append(f"failed: {panel.failed}")
    return ", ".join(parts)


def _missing_title(panel) -> str:
    """The parts of :func:`_missing_parts` of all the cases, on two lines if long."""
    one = f"{_missing_parts(panel)} of {panel.cases} cases"
    return one if len(one) <= _TITLE_CHARS else f"{_missing_parts(panel)}\nof {panel.cases} cases"


def _draw_line(ax, line, color) -> None:
    """Points, mean line and the central 68 % band of one group of cases."""
    ax.scatter(line.xs, line.ys, s=10, color=color, alpha=0.35, lw=0)
    ax.plot(line.xc, line.mean, "-o", color=color, ms=3, lw=1.3, label=line.label)
    if line.repeated:
        ax.fill_between(line.xc, line.low, line.high, color=color, alpha=0.15, lw=0)


def _grid(n: int):
    """Rows, columns and the free cell (or None) for ``n`` panels, at most 3 in a row."""
    cols = min(3, n) if n != 4 else 2
    rows = math.ceil(n / cols)
    free = rows * cols - n
    return rows, cols, free


def _constant(panel):
    """The one value every case of ``panel`` with a value has (two or more), or None."""
    ys = [float(y) for line in panel.lines for y in line.ys if math.isfinite(y)]
    return ys[0] if len(ys) >= 2 and max(ys) == min(ys) else None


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
    rows, cols, free = _grid(len(panels))
    titles = [_missing_title(p) for p in panels if 0 < p.missing + p.failed < p.cases]
    # a two-line title takes its line from the axes, whose y label must still fit
    row_in = 2.1 + (0.25 if any("\n" in t for t in titles) else 0.0)
    fig = new_figure(min(PAGE_IN, 2.45 * cols), 0.5 + row_in * rows, layout="constrained")
    grid = fig.add_gridspec(rows, cols)
    axes = [fig.add_subplot(grid[i // cols, i % cols]) for i in range(len(panels))]
    for ax, panel in zip(axes, panels):
        for i, line in enumerate(panel.lines):
            _draw_line(ax, line, f"C{i % 10}")
        missing = panel.missing + panel.failed
        ax.set_ylabel(label(panel.metric))
        if 0 < missing < panel.cases:
            ax.set_title(_missing_title(panel))
        if missing == panel.cases:
            # Nothing to draw: say why instead of showing an empty frame.
            ax.text(
                0.5,
                0.5,
                "every case failed"
                if panel.failed == panel.cases
                else "no case has a value:\n" + _missing_parts(panel),
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
            ax.set_yticks([])
            ax.set_xticks([])
            ax.set_ylabel("")
            ax.set_title(label(panel.metric))
        value = _constant(panel)
        if value is not None:
            # a level every case shares: ticks would claim a spread; say it instead
            ax.set_yticks([])
            shared = f"every case: {value:.4g}"
            ax.set_title(shared if missing == 0 else f"{ax.get_title()};\nthe others: {value:.4g}")
        ax.set_xlabel(label(data.param))
        if not axis.numeric:
            ax.set_xticks(range(len(axis)), axis.labels)
        elif axis.log_scale and missing < panel.cases:
            # a log axis needs data: a metric without values keeps the linear axis
            ax.set_xscale("log")
            log_ticks(ax.xaxis)
        ax.grid(True, alpha=0.3)
    if data.group is not None:
        handles = [ln for ln in axes[0].get_lines() if not ln.get_label().startswith("_")]
        if free:
            # the free cell of the grid holds the legend
            holder = fig.add_subplot(grid[rows - 1, cols - free :])
            holder.axis("off")
            holder.legend(handles=handles, title=label(data.group), loc="center", frameon=False)
        else:
            legend_below(fig, handles, ncol=min(4, len(handles)), title=label(data.group))
    spread = (
        "line: mean, band: 16\u201384 % of the cases"
        if data.banded
        else "one case per value: no spread"
    )
    what = label(data.param, unit=False)
    fig.suptitle(f"{data.study}: metrics vs {what}\n(dots: cases; {spread})")
    plain_ticks(fig)
    return fig


def _cell_text(cell, metric: str) -> str:
    if cell.failed:
        return "failed"
    if math.isnan(cell.mean):
        return "never\nsettled" if metric in _SETTLING else "no value"
    text = f"{cell.mean:.3g}"
    # The mean is over the cases with a value: say how many lack one.
    if cell.lacking:
        text += f"\n({cell.lacking}/{cell.ok} {_LACKING[metric in _SETTLING]})"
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
    z = np.ma.masked_invalid(data.z)
    mesh = ax.pcolormesh(xa.edges, ya.edges, z, cmap=cmap, shading="flat")
    unit = unit_of(data.metric)
    fig.colorbar(mesh, ax=ax, label=f"mean [{unit}]" if unit else "mean")
    _mark_cells(ax, mesh, data)
    for a, setter, lim in ((xa, ax.set_xticks, ax.set_xlim), (ya, ax.set_yticks, ax.set_ylim)):
        if not a.continuous:
            setter(range(len(a)), a.labels)
        lim(a.edges[0], a.edges[-1])
    if data.samples is not None:
        # the cases of a binned axis as a rug along it, clear of the cells' text
        xs, ys = data.samples
        if xa.continuous:
            h = 0.04 * (ya.edges[-1] - ya.edges[0])
            ax.vlines(xs, ya.edges[0], ya.edges[0] + h, color="k", lw=0.6)
        if ya.continuous:
            w = 0.04 * (xa.edges[-1] - xa.edges[0])
            ax.hlines(ys, xa.edges[0], xa.edges[0] + w, color="k", lw=0.6)
    ax.set_xlabel(label(xa.name) + (", binned" if xa.continuous else ""))
    ax.set_ylabel(label(ya.name) + (", binned" if ya.continuous else ""))
    ax.set_title(f"{data.study}:\n{label(data.metric)}")
    from matplotlib.lines import Line2D

    handles = [
        Patch(
            fill=False,
            hatch="///",
            ec="red",
            label=f"tendon at a limit (hold, violation or margin < {margin_mm:g} mm): "
            f"{data.limit_cells} cell(s)",
        )
    ]
    if any(c.lacking and not math.isnan(c.mean) for row in data.cells for c in row):
        why = "never settled" if data.metric in _SETTLING else "have no value"
        text = f"(k/n {_LACKING[data.metric in _SETTLING]}): k of the cell's n cases {why}"
        handles.append(Line2D([], [], ls="none", label=text))
    fig.legend(handles=handles, loc="outside lower center", frameon=False)
    plain_ticks(fig)
    return fig
