"""The numbers of a study report's figures: axes, means and spreads, heat-map cells.

:meth:`tdcr_sys.study.report.Report.figures` hands these to
:mod:`tdcr_sys.plotting.study`, which only draws them:

* :func:`vs_data`: each metric against one varied parameter: the cases as
  points, the mean per value (or per bin of a sampled parameter) and the
  central 68 % of its cases (the 16th to the 84th percentile, +-1 std for
  a normal spread, but never beyond the cases themselves: an error metric's
  band does not reach below 0), one line per value of another swept
  parameter with few values;
* :func:`heatmap_data`: the mean of one metric over two parameters (a
  sampled parameter binned), what each cell holds and whether a case in
  it reached the tendon limits (:func:`tdcr_sys.study.storage.at_limit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdcr_sys.study.storage import at_limit, has_value

__all__ = ["Axis", "VsLine", "VsPanel", "VsData", "HeatCell", "HeatmapData", "vs_data"]
__all__ += ["heatmap_axes", "heatmap_data", "file_part"]

# A swept parameter with more values than this gets no line of its own.
MAX_GROUPS = 8


class Axis:
    """A plot axis for one parameter: categories (swept) or bins (sampled, continuous).

    Parameters
    ----------
    name : str
        The parameter.
    rows : list of dict
        The result rows.
    continuous : bool
        The parameter is sampled: bin it when it has many distinct values.
    bins : int or None
        Number of bins of a continuous axis (None: 8).

    Attributes
    ----------
    numeric : bool
        Every value is a number.
    continuous : bool
        Binned (a sampled number with more than 12 distinct values).
    values : list
        The categories (not continuous), sorted when numeric.
    labels : list of str
        One per category or bin.
    edges : ndarray
        Bin edges (continuous), else the category boundaries ``i - 0.5``.
    """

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
        """Bin or category of a value (None for a missing or unknown value).

        Parameters
        ----------
        v : object
            A value of the parameter.
        """
        if v is None:
            return None
        if self.continuous:
            i = int(np.searchsorted(self.edges, v, side="right")) - 1
            return min(max(i, 0), len(self) - 1)
        return self.values.index(v) if v in self.values else None

    def coord(self, v) -> float:
        """Plot coordinate of a value (real value on a continuous axis, else the index).

        Parameters
        ----------
        v : object
            A value of the parameter.
        """
        return float(v) if self.continuous else float(self.index(v))

    @property
    def log_scale(self) -> bool:
        """Numbers spanning a factor of 20 or more, all positive, at least 3 of them."""
        if self.continuous or not self.numeric or len(self.values) < 3:
            return False
        lo, hi = min(self.values), max(self.values)
        return lo > 0 and hi / lo >= 20


def file_part(name: str) -> str:
    """A parameter or metric name as part of a file name.

    Parameters
    ----------
    name : str
        The name.

    Returns
    -------
    str
    """
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _stats(vals):
    """Mean, 16th and 84th percentile and count of the finite values."""
    v = np.array([a for a in vals if has_value(a)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan, 0
    low, high = np.percentile(v, (16.0, 84.0))
    return float(v.mean()), float(low), float(high), int(v.size)


def _group(report, param: str) -> str | None:
    """Another swept parameter with few values: one line per value of it."""
    rows = report.rows
    sweep_multi = [p for p in report.study.sweep if p in report.varied]
    others = [q for q in sweep_multi if q != param and len({r.get(q) for r in rows}) <= MAX_GROUPS]
    return others[0] if others else None


@dataclass(frozen=True)
class VsLine:
    """One group of cases in a metric's axes: its points, mean and spread.

    Attributes
    ----------
    label : str or None
        The group's value as text (None: the only group).
    xs, ys : list of float
        The cases with a value (x: the parameter's value or category index).
    xc, mean : ndarray
        Per value or bin: its coordinate and the mean.
    low, high : ndarray
        Per value or bin: the 16th and the 84th percentile of its cases.
    repeated : bool
        Some value holds more than one case (the spread has width).
    """

    label: str | None
    xs: list
    ys: list
    xc: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    repeated: bool


@dataclass(frozen=True)
class VsPanel:
    """One metric against the parameter.

    Attributes
    ----------
    metric : str
        The metric.
    missing : int
        Cases that ran without a value of it (e.g. never settled).
    cases : int
        All cases.
    lines : list of VsLine
        One per group.
    failed : int
        Cases that failed (no value of any metric).
    """

    metric: str
    missing: int
    cases: int
    lines: list
    failed: int = 0


@dataclass(frozen=True)
class VsData:
    """Every plotted metric of a study against one varied parameter.

    Attributes
    ----------
    study : str
        The study's name.
    param : str
        The parameter on the x axes.
    axis : Axis
        Its axis.
    group : str or None
        The parameter whose values give one line each (None: one line).
    panels : list of VsPanel
        One per metric.
    banded : bool
        Some line has a spread of width (a value with several cases).
    group_labels : list of str
        The group parameter's values as text, in the order of the lines.
    """

    study: str
    param: str
    axis: Axis
    group: str | None
    panels: list
    banded: bool
    group_labels: list


def _group_line(axis: Axis, pts, text) -> VsLine:
    xs = [axis.coord(x) if not axis.numeric else float(x) for x, y in pts if has_value(y)]
    ys = [float(y) for x, y in pts if has_value(y)]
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
    mean, low, high = (np.array([s[i] for s in stats]) for i in range(3))
    return VsLine(text, xs, ys, xc, mean, low, high, any(s[3] > 1 for s in stats))


def vs_data(report, param: str) -> VsData:
    """Every plotted metric of a report against one varied parameter.

    Parameters
    ----------
    report : tdcr_sys.study.report.Report
        The report (study, rows, plotted metrics).
    param : str
        The varied parameter on the x axes.

    Returns
    -------
    VsData
    """
    study, rows, metrics = report.study, report.rows, report.plotted
    group = _group(report, param)
    gaxis = Axis(group, rows, False, None) if group else None
    # Bins of a sampled parameter: about 3 points per bin and line.
    per_line = len(rows) / (len(gaxis) if gaxis is not None else 1)
    bins = int(min(10, max(3, round(per_line / 3))))
    axis = Axis(param, rows, param in study.sampled, bins)
    groups = [None] if gaxis is None else gaxis.values
    ok = [r for r in rows if r.get("status") == "ok"]
    panels = []
    banded = False
    for metric in metrics:
        lines = []
        for g in groups:
            sel = [r for r in ok if g is None or r.get(group) == g]
            text = None if g is None else f"{gaxis.labels[gaxis.values.index(g)]}"
            pts = [(r[param], r.get(metric)) for r in sel if r.get(param) is not None]
            line = _group_line(axis, pts, text)
            banded |= line.repeated
            lines.append(line)
        missing = sum(1 for r in ok if not has_value(r.get(metric)))
        panels.append(VsPanel(metric, missing, len(rows), lines, len(rows) - len(ok)))
    labels = [] if gaxis is None else list(gaxis.labels)
    return VsData(study.name, param, axis, group, panels, banded, labels)


def heatmap_axes(report) -> tuple[Axis, Axis]:
    """The heat maps' x and y axes; sampled ones binned to about 4 cases per cell.

    Parameters
    ----------
    report : tdcr_sys.study.report.Report
        The report (study, rows, ``x``, ``y``, ``bins``).

    Returns
    -------
    tuple of Axis
    """
    study, rows, x, y = report.study, report.rows, report.x, report.y
    bins = report.bins
    binned = [p for p in (x, y) if p in study.sampled]
    if bins is None and binned:
        # About 4 cases per cell, 2..10 bins per binned axis.
        if len(binned) == 2:
            per = math.sqrt(len(rows) / 4.0)
        else:
            other = x if y in binned else y
            per = len(rows) / 4.0 / max(1, len(Axis(other, rows, False, None)))
        bins = int(min(10, max(2, round(per))))
    return Axis(x, rows, x in study.sampled, bins), Axis(y, rows, y in study.sampled, bins)


@dataclass(frozen=True)
class HeatCell:
    """What one heat-map cell holds.

    Attributes
    ----------
    cases : int
        Cases in the cell (0: an empty cell).
    failed : bool
        Every case in it failed.
    mean : float
        Mean of the metric over its cases with a value (NaN: none has one).
    ok : int
        Cases that ran.
    lacking : int
        Cases that ran but have no value of the metric.
    at_limit : bool
        A case in it reached the tendon limits.
    """

    cases: int
    failed: bool
    mean: float
    ok: int
    lacking: int
    at_limit: bool


@dataclass(frozen=True)
class HeatmapData:
    """The mean of one metric over two parameters.

    Attributes
    ----------
    study : str
        The study's name.
    metric : str
        The metric shown by colour.
    x, y : Axis
        The axes.
    z : ndarray
        Mean per cell, shape (len(y), len(x)) (NaN: no value).
    cells : list of list of HeatCell
        ``cells[j][i]``: the cell at y index ``j``, x index ``i``.
    samples : tuple of list or None
        The cases' coordinates when an axis is binned (None otherwise).
    margin_mm : float
        Tendon margin below which a case counts as at the limits, mm.
    limit_cells : int
        Cells holding a case at the limits.
    """

    study: str
    metric: str
    x: Axis
    y: Axis
    z: np.ndarray
    cells: list
    samples: tuple | None
    margin_mm: float
    limit_cells: int


def heatmap_data(report, metric: str, axes: tuple | None = None) -> HeatmapData:
    """The mean of one metric over the report's two heat-map parameters.

    Parameters
    ----------
    report : tdcr_sys.study.report.Report
        The report (study, rows, ``x``, ``y``, ``bins``, ``margin_mm``).
    metric : str
        The metric shown by colour.
    axes : tuple of Axis, optional
        The x and y axes, when several metrics share the cells (default:
        :func:`heatmap_axes`).

    Returns
    -------
    HeatmapData
    """
    rows, margin_mm = report.rows, report.margin_mm
    xa, ya = axes if axes is not None else heatmap_axes(report)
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
    cells = []
    for j in range(ny):
        line = []
        for i in range(nx):
            z[j, i] = _stats(cell_vals[j][i])[0]
            rs = cell_rows[j][i]
            vals = [r.get(metric) for r in rs if r.get("status") == "ok"]
            line.append(
                HeatCell(
                    cases=len(rs),
                    failed=bool(rs) and all(r.get("status") != "ok" for r in rs),
                    mean=float(z[j, i]),
                    ok=len(vals),
                    lacking=sum(1 for v in vals if not has_value(v)),
                    at_limit=any(at_limit(r, margin_mm) for r in rs),
                )
            )
        cells.append(line)
    samples = None
    if xa.continuous or ya.continuous:
        both = [r for r in rows if r.get(xa.name) is not None and r.get(ya.name) is not None]
        samples = ([xa.coord(r[xa.name]) for r in both], [ya.coord(r[ya.name]) for r in both])
    limit_cells = sum(c.at_limit for line in cells for c in line)
    return HeatmapData(report.study.name, metric, xa, ya, z, cells, samples, margin_mm, limit_cells)
