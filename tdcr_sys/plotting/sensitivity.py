"""The sensitivity figure of a study report: first-order Sobol indices and rank correlations.

:func:`sensitivity_figure` draws, for each metric with indices, one panel
of horizontal bars: each parameter's first-order index S1 (the share of
the metric's variance it explains alone) with its 95 % interval as an
error bar, the bar's colour giving the sign of Spearman's rank
correlation (whether the metric rises or falls with the parameter).  The
numbers come from :func:`tdcr_sys.study.sensitivity.sensitivity`.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.plotting.labels import label
from tdcr_sys.plotting.style import PAGE_IN, new_figure, styled

__all__ = ["sensitivity_figure"]

# Bar colours by the sign of the rank correlation.
_RISES, _FALLS = "C0", "C3"


def _panel(ax, entry, names, show_names: bool) -> None:
    """One metric's bars: S1 with its interval, coloured by the sign of rho."""
    y = np.arange(len(names))[::-1]
    s1 = np.asarray(entry.S1, dtype=float)
    conf = np.asarray(entry.S1_conf, dtype=float)
    colors = [_RISES if r >= 0 else _FALLS for r in entry.rho]
    ax.barh(y, s1, xerr=conf, color=colors, height=0.6, capsize=2, error_kw={"lw": 0.8})
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set_yticks(y, names if show_names else [""] * len(names))
    ax.set_ylim(-0.6, len(names) - 0.4)
    # S1 lies in [0, 1]; an estimate's interval may reach past it: the
    # limits hold every bar and cap with a margin.
    hi = max(1.0, float(np.nanmax(s1 + conf))) + 0.05
    lo = min(0.0, float(np.nanmin(s1 - conf))) - 0.05
    ax.set_xlim(lo, hi)
    if show_names:
        ax.set_ylabel("parameter")
    ax.set_xlabel("first-order index $S_1$")
    ax.set_title(f"{label(entry.metric, unit=False)}\n({entry.cases} cases)")
    ax.grid(True, axis="x", alpha=0.3)


@styled
def sensitivity_figure(data):
    """First-order indices of each metric on each parameter: a matplotlib Figure.

    Parameters
    ----------
    data : tdcr_sys.study.sensitivity.Sensitivity
        The indices (:func:`tdcr_sys.study.sensitivity.sensitivity`); only
        the metrics with indices are drawn.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ParameterError
        If no metric has indices.
    """
    from matplotlib.patches import Patch

    done = data.computed()
    if not done:
        raise ParameterError(
            "no metric has sensitivity indices to draw (each needs enough cases with a "
            "value and a spread; see each metric's note)",
            name="data",
        )
    names = [label(p) for p in data.params]
    cols = min(3, len(done))
    rows = math.ceil(len(done) / cols)
    # Room for the parameters' labels left of the first column.
    width = min(PAGE_IN, 2.4 + 1.75 * cols)
    fig = new_figure(width, 0.9 + (0.45 + 0.3 * len(names)) * rows, layout="constrained")
    grid = fig.add_gridspec(rows, cols)
    for i, entry in enumerate(done):
        ax = fig.add_subplot(grid[i // cols, i % cols])
        _panel(ax, entry, names, show_names=i % cols == 0)
    handles = [
        Patch(color=_RISES, label="metric rises with the parameter (rank correlation > 0)"),
        Patch(color=_FALLS, label="metric falls with the parameter"),
    ]
    fig.legend(handles=handles, loc="outside lower center", frameon=False, ncol=1)
    # two lines: a study's name may be long, the figure one panel wide
    fig.suptitle(f"{data.study}:\nshare of each metric's variance (bars: 95 % interval)")
    return fig
