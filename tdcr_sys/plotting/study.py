"""Figures of a study report (PNG, PDF, SVG): metrics vs one parameter, heat maps over two.

``vs_<param>.png`` shows each metric against one varied parameter: the
cases as points, the mean as a line and, where several cases share a
value, a +-1 std band over the other parameters and samples (the title
says whether there is one), one line per value of another swept
parameter (if it has few values).  Parameters and metrics are shown by
their labels with units (:mod:`tdcr_sys.plotting.labels`).
``heatmap_<metric>__<x>__<y>.png`` shows the mean of a metric over two
parameters; a sampled (continuous) parameter is
binned, its cases drawn as dots; cells holding a case at the tendon
limits (:func:`tdcr_sys.study.storage.at_limit`) are hatched.
:meth:`tdcr_sys.study.report.Report.plot` hands off to this module.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from tdcr_sys.plotting.labels import label
from tdcr_sys.plotting.style import (
    PAGE_IN,
    check_dpi,
    check_formats,
    new_figure,
    save_formats,
    styled,
)
from tdcr_sys.study.storage import at_limit, has_value

__all__ = ["plot_vs", "plot_heatmap", "report_figures", "write_figures"]

# A swept parameter with more values than this gets no line of its own.
_MAX_GROUPS = 8
# Cells of a heat map up to which each cell is labelled with its value.
_MAX_LABELLED_CELLS = 150


class _Axis:
    """A plot axis for one parameter: categories (swept) or bins (sampled, continuous)."""

    def __init__(self, name: str, rows: list[dict], continuous: bool, bins: int | None):
        self.name = name
        vals = [r.get(name) for r in rows]
        distinct = list(dict.fromkeys(v for v in vals if v is not None))
        numeric = bool(distinct) and all(has_value(v) for v in distinct)
        self.numeric = numeric
        self.continuous = continuous and numeric and len(distinct) > 12
        if self.continuous:
            nb = bins or 8
            lo, hi = min(distinct), max(distinct)
            if hi <= lo:
                hi = lo + 1.0
            self.edges = np.linspace(lo, hi, nb + 1)
            self.labels = [f"{a:.3g}-{b:.3g}" for a, b in zip(self.edges[:-1], self.edges[1:])]
        else:
            self.values = sorted(distinct) if numeric else distinct
            self.labels = [f"{v:.4g}" if numeric else str(v) for v in self.values]
            self.edges = np.arange(len(self.values) + 1) - 0.5

    def __len__(self):
        return len(self.labels)

    def index(self, v) -> int | None:
        """Bin or category of a value (None for a missing or unknown value)."""
        if v is None:
            return None
        if self.continuous:
            i = int(np.searchsorted(self.edges, v, side="right")) - 1
            return min(max(i, 0), len(self) - 1)
        return self.values.index(v) if v in self.values else None

    def coord(self, v) -> float:
        """Plot coordinate of a value (real value on a continuous axis, else the index)."""
        return float(v) if self.continuous else float(self.index(v))


def _safe(name: str) -> str:
    """A parameter or metric name as part of a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _stats(vals):
    """Mean, std and count of the finite values."""
    v = np.array([a for a in vals if has_value(a)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, 0
    return float(v.mean()), float(v.std()), int(v.size)


def _log_scale(axis: _Axis) -> bool:
    if axis.continuous or not axis.numeric or len(axis.values) < 3:
        return False
    lo, hi = min(axis.values), max(axis.values)
    return lo > 0 and hi / lo >= 20


def _group(report, param: str) -> str | None:
    """Another swept parameter with few values: one line per value of it."""
    rows = report.rows
    sweep_multi = [p for p in report.study.sweep if p in report.varied]
    others = [q for q in sweep_multi if q != param and len({r.get(q) for r in rows}) <= _MAX_GROUPS]
    return others[0] if others else None


def _draw_group(ax, axis: _Axis, pts, color, text) -> bool:
    """Points, mean line and +-1 std band of one group of cases; True if a band has width."""
    xs = [axis.coord(x) if not axis.numeric else float(x) for x, y in pts if has_value(y)]
    ys = [float(y) for x, y in pts if has_value(y)]
    ax.scatter(xs, ys, s=10, color=color, alpha=0.35, lw=0)
    if axis.continuous:
        centers = 0.5 * (axis.edges[:-1] + axis.edges[1:])
        bucket = [[] for _ in range(len(axis))]
        for x, y in pts:
            bucket[axis.index(x)].append(y)
        stats = [_stats(b) for b in bucket]
        xc = centers
    else:
        xc = np.array([float(v) if axis.numeric else i for i, v in enumerate(axis.values)])
        stats = [_stats([y for x, y in pts if x == v]) for v in axis.values]
    mean = np.array([s[0] for s in stats])
    std = np.array([s[1] for s in stats])
    ax.plot(xc, mean, "-o", color=color, ms=3, lw=1.3, label=text)
    repeated = any(s[2] > 1 for s in stats)
    if repeated:
        ax.fill_between(xc, mean - std, mean + std, color=color, alpha=0.15, lw=0)
    return repeated


@styled
def plot_vs(report, param: str):
    """Every plotted metric of a study against one varied parameter: a matplotlib Figure.

    Parameters
    ----------
    report : tdcr_sys.study.report.Report
        The report (study, rows, plotted metrics).
    param : str
        The varied parameter on the x axes.
    """
    study, rows, metrics = report.study, report.rows, report.plotted
    group = _group(report, param)
    gaxis = _Axis(group, rows, False, None) if group else None
    # Bins of a sampled parameter: about 3 points per bin and line.
    per_line = len(rows) / (len(gaxis) if gaxis is not None else 1)
    bins = int(min(10, max(3, round(per_line / 3))))
    axis = _Axis(param, rows, param in study.sampled, bins)
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = new_figure(min(PAGE_IN, 2.45 * ncols), 0.4 + 2.0 * nrows, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    groups = [None] if gaxis is None else gaxis.values
    colors = [f"C{i % 10}" for i in range(len(groups))]
    ok = [r for r in rows if r.get("status") == "ok"]
    banded = False
    for ax, metric in zip(axes, metrics):
        for g, color in zip(groups, colors):
            sel = [r for r in ok if g is None or r.get(group) == g]
            text = None if g is None else f"{gaxis.labels[gaxis.values.index(g)]}"
            pts = [(r[param], r.get(metric)) for r in sel if r.get(param) is not None]
            banded |= _draw_group(ax, axis, pts, color, text)
        missing = sum(1 for r in rows if not has_value(r.get(metric)))
        ax.set_title(label(metric) + (f" ({missing} n/a)" if missing else ""))
        if missing == len(rows):
            # Nothing to draw: say why instead of showing an empty frame.
            why = "never settled within the run" if metric == "settling_time_s" else "no values"
            ax.text(
                0.5,
                0.5,
                f"no case has a value:\n{why}",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
            ax.set_yticks([])
        ax.set_xlabel(label(param))
        if not axis.numeric:
            ax.set_xticks(range(len(axis)), axis.labels)
        elif _log_scale(axis) and missing < len(rows):
            # a log axis needs data: a metric without values keeps the linear axis
            ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    if gaxis is not None:
        axes[0].legend(title=label(group))
    spread = "line: mean, band: \u00b1 1 std" if banded else "one case per value: no spread"
    fig.suptitle(f"{study.name}: metrics vs {label(param, unit=False)} (dots: cases; {spread})")
    return fig


def _heatmap_axes(report) -> tuple[_Axis, _Axis]:
    """The heat maps' x and y axes; sampled ones binned to about 4 cases per cell."""
    study, rows, x, y = report.study, report.rows, report.x, report.y
    bins = report.bins
    binned = [p for p in (x, y) if p in study.sampled]
    if bins is None and binned:
        # About 4 cases per cell, 2..10 bins per binned axis.
        if len(binned) == 2:
            per = math.sqrt(len(rows) / 4.0)
        else:
            other = x if y in binned else y
            per = len(rows) / 4.0 / max(1, len(_Axis(other, rows, False, None)))
        bins = int(min(10, max(2, round(per))))
    return _Axis(x, rows, x in study.sampled, bins), _Axis(y, rows, y in study.sampled, bins)


def _cells(rows, xa: _Axis, ya: _Axis, metric: str):
    """Rows per cell and the mean of ``metric`` over each cell's ok rows."""
    nx, ny = len(xa), len(ya)
    cell_vals = [[[] for _ in range(nx)] for _ in range(ny)]
    cell_rows = [[[] for _ in range(nx)] for _ in range(ny)]
    for r in rows:
        i, j = xa.index(r.get(xa.name)), ya.index(r.get(ya.name))
        if i is None or j is None:
            continue
        cell_rows[j][i].append(r)
        if r.get("status") == "ok":
            cell_vals[j][i].append(r.get(metric))
    z = np.full((ny, nx), np.nan)
    for j in range(ny):
        for i in range(nx):
            z[j, i] = _stats(cell_vals[j][i])[0]
    return cell_rows, z


def _cell_text(rs, value: float, metric: str) -> str:
    if all(r.get("status") != "ok" for r in rs):
        return "failed"
    if math.isnan(value):
        return "never" if metric == "settling_time_s" else "n/a"
    text = f"{value:.3g}"
    # The mean is over the cases with a value: say how many lack one.
    vals = [r.get(metric) for r in rs if r.get("status") == "ok"]
    lacking = sum(1 for v in vals if not has_value(v))
    if lacking:
        text += f"\n({lacking}/{len(vals)} n/a)"
    return text


def _mark_cells(ax, mesh, cell_rows, z, xa: _Axis, ya: _Axis, metric, margin_mm) -> int:
    """Hatch the cells at the tendon limits and label each cell; return the hatched count."""
    from matplotlib.patches import Rectangle

    nx, ny = len(xa), len(ya)
    limit_cells = 0
    for j in range(ny):
        for i in range(nx):
            rs = cell_rows[j][i]
            x0, x1 = xa.edges[i], xa.edges[i + 1]
            y0, y1 = ya.edges[j], ya.edges[j + 1]
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            if any(at_limit(r, margin_mm) for r in rs):
                limit_cells += 1
                ax.add_patch(
                    Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, hatch="///", ec="red", lw=0)
                )
            if not rs:
                continue
            text = _cell_text(rs, z[j, i], metric)
            if nx * ny <= _MAX_LABELLED_CELLS:
                # Light text on the dark end of viridis, dark text elsewhere.
                shade = mesh.norm(z[j, i]) if not math.isnan(z[j, i]) else 1.0
                color = "white" if shade < 0.5 else "black"
                ax.text(cx, cy, text, ha="center", va="center", color=color)
    return limit_cells


def _draw_samples(ax, rows, xa: _Axis, ya: _Axis) -> None:
    """Samples of continuous axes as dots: the cells are bins of them."""
    both = [r for r in rows if r.get(xa.name) is not None and r.get(ya.name) is not None]
    xs = [xa.coord(r[xa.name]) for r in both]
    ys = [ya.coord(r[ya.name]) for r in both]
    ax.scatter(xs, ys, s=6, color="white", edgecolors="black", linewidths=0.3, alpha=0.8)


@styled
def plot_heatmap(report, metric: str, axes: tuple | None = None):
    """Mean of one metric over the report's two heat-map parameters: a matplotlib Figure.

    Parameters
    ----------
    report : tdcr_sys.study.report.Report
        The report (study, rows, ``x``, ``y``, ``bins``, ``margin_mm``).
    metric : str
        The metric shown by colour.
    axes : tuple, optional
        The x and y axes, when drawing several metrics over the same cells
        (default: built from the report).
    """
    import matplotlib
    from matplotlib.patches import Patch

    study, rows, margin_mm = report.study, report.rows, report.margin_mm
    xa, ya = axes if axes is not None else _heatmap_axes(report)
    nx, ny = len(xa), len(ya)
    cell_rows, z = _cells(rows, xa, ya, metric)
    fig = new_figure(
        min(PAGE_IN, 1.6 + 0.55 * max(nx, 4)), 1.3 + 0.38 * max(ny, 4), layout="constrained"
    )
    ax = fig.subplots()
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    mesh = ax.pcolormesh(xa.edges, ya.edges, np.ma.masked_invalid(z), cmap=cmap, shading="flat")
    fig.colorbar(mesh, ax=ax, label=label(metric) + ", mean")
    limit_cells = _mark_cells(ax, mesh, cell_rows, z, xa, ya, metric, margin_mm)
    for a, setter, lim in ((xa, ax.set_xticks, ax.set_xlim), (ya, ax.set_yticks, ax.set_ylim)):
        if not a.continuous:
            setter(range(len(a)), a.labels)
        lim(a.edges[0], a.edges[-1])
    if xa.continuous or ya.continuous:
        _draw_samples(ax, rows, xa, ya)
    ax.set_xlabel(label(xa.name) + (", binned" if xa.continuous else ""))
    ax.set_ylabel(label(ya.name) + (", binned" if ya.continuous else ""))
    ax.set_title(f"{study.name}: {label(metric, unit=False)}")
    handles = [
        Patch(
            fill=False,
            hatch="///",
            ec="red",
            label=f"tendon at a limit (hold, violation or margin < {margin_mm:g} mm): "
            f"{limit_cells} cell(s)",
        )
    ]
    fig.legend(handles=handles, loc="outside lower center", frameon=False)
    return fig


def report_figures(report) -> Iterator[tuple[str, object]]:
    """The report's figures, one at a time: (file name, matplotlib Figure).

    First ``vs_<param>.png`` for each varied parameter, then
    ``heatmap_<metric>__<x>__<y>.png`` for each plotted metric (when the
    report has two heat-map parameters).

    Parameters
    ----------
    report : tdcr_sys.study.report.Report
        The report.
    """
    for p in report.varied:
        yield f"vs_{_safe(p)}.png", plot_vs(report, p)
    x, y = report.x, report.y
    if x is None or y is None or x == y:
        return
    axes = _heatmap_axes(report)
    for m in report.plotted:
        name = f"heatmap_{_safe(m)}__{_safe(x)}__{_safe(y)}.png"
        yield name, plot_heatmap(report, m, axes)


def write_figures(report, out_dir, formats=("png",), dpi: int | None = None) -> list[Path]:
    """Write the report's figures into ``out_dir``, once per format.

    Parameters
    ----------
    report : tdcr_sys.study.report.Report
        The report.
    out_dir : str or Path
        Folder (must exist).
    formats : str or sequence of str, optional
        Any of ``"png"``, ``"pdf"``, ``"svg"``.
    dpi : int, optional
        Resolution of PNG files, dots per inch (default 300).

    Returns
    -------
    list of Path
        Files written, in the order of :func:`report_figures`, each
        figure's formats in the order given.
    """
    formats, dpi = check_formats(formats), check_dpi(dpi)
    out = Path(out_dir)
    files = []
    for name, fig in report_figures(report):
        files += save_formats(fig, out / Path(name).stem, formats, dpi)
    return files
