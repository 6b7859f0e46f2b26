"""Figures of a simulation like the paper's Fig. 4/5 (PNG, PDF, SVG).

Panels, each drawn by one function into a (sub)figure, so that a panel's
own file and the 2x2 figure show the same title and layout:

(a) ``tracking``: 3-D desired and actual tip paths with equal axis scales,
    the start tip position ``P_s``, the first desired point ``P_d(0)`` and
    robot shapes labelled by their time;
(b) ``error``: the error components (linear) and ``|e|`` on a log scale
    with the 1 mm band and the settling time, of both runs when there are two;
(c) ``tendons``: tendon lengths with the limits of eq. 16 (values in the
    legend, one line style per tendon of a segment);
(d) ``disturbance``: the disturbance delta(t) that acts on the tendons and
    what it changes, the tendon lengths minus those of the undisturbed run.

Without a second run (``companion``) there is no empty place: the figure
holds (a), (b), (c) and, for a disturbed run, (d) with delta(t) only.

Every function draws given numbers: a :class:`tdcr_sys.traces.RunTraces`
(one run) or a :class:`tdcr_sys.traces.FigureRuns` (a run and its
companion), made by :meth:`tdcr_sys.simulate.SimulationResult.figure_data`.
``draw_*`` functions draw into given axes, ``*_figure`` functions return a
Figure; nothing here writes a file.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.style import (
    COLUMN_IN,
    PAGE_IN,
    PER_S,
    SEGMENT_COLORS,
    check_formats,
    legend_below,
    new_figure,
    plain_ticks,
    styled,
)
from tdcr_sys.plotting.style import (
    stride as _stride,
)

__all__ = [
    "draw_tracking",
    "draw_error",
    "draw_tendons",
    "draw_disturbance",
    "draw_panel",
    "paper_figure",
    "panel_figure",
    "simulation_figures",
    "figure_names",
    "panel_title",
    "FIGURE_FILES",
    "PANELS",
    "TENDON_STYLES",
    "plot_tracking",
    "plot_error",
    "plot_tendons",
    "plot_disturbance",
    "write_figures",
]

# Line style of tendon j of a segment (cycled beyond four tendons).
TENDON_STYLES = ("-", "--", ":", "-.")
# Tendon limits: a long dash with dots, unlike any tendon's style.
LIMIT_STYLE = (0, (7, 2, 1, 2, 1, 2))
# The panels of a run, in the order of the 2x2 figure.
PANELS = ("a", "b", "c", "d")
_PANEL_NAMES = {"a": "tip path", "b": "position error", "c": "tendon lengths", "d": "disturbance"}
# File of each figure, without format suffix (``{name}`` is the run's name).
FIGURE_FILES = {
    "figure": "{name}_figure",
    "a": "{name}_a_tracking",
    "b": "{name}_b_error",
    "c": "{name}_c_tendons",
    "d": "{name}_d_disturbance",
}


def _dist_label(run) -> str:
    return f"{run.disturbance} disturbance" if run.disturbed else "no disturbance"


def _gid(run) -> str:
    """The ``gid`` of a run's artists: the figure check reads which run a line is of."""
    return f"run:{_dist_label(run)}"


def panel_title(panel: str, data) -> str:
    """Title of one panel, the same in the 2x2 figure and in the panel's own file.

    Every run a panel draws is named in its title: (a) and (c) draw the
    main run, (b) its error and, with a companion, the companion's ``|e|``,
    (d) the disturbed run's delta(t) and its effect.

    Parameters
    ----------
    panel : {"a", "b", "c", "d"}
        The panel.
    data : tdcr_sys.traces.FigureRuns
        The run and its companion.

    Returns
    -------
    str
    """
    head = f"({panel}) {_PANEL_NAMES[panel]}"
    if panel in ("a", "c"):
        return f"{head}, {_dist_label(data.main)}"
    if panel == "b":
        if data.companion is None:
            return f"{head}, {_dist_label(data.main)}"
        return f"{head}, {_dist_label(data.main)}\n|e| also with {_dist_label(data.companion)}"
    return f"({panel}) {data.disturbed.disturbance} disturbance and its effect"


def _equal_box(ax, *clouds) -> None:
    """Equal scales on x, y and z: limits around the data and a box of their proportions."""
    pts = np.hstack([np.asarray(c, dtype=float).reshape(3, -1) for c in clouds])
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    pad = 0.04 * max(float((hi - lo).max()), 1.0)
    lo, hi = lo - pad, hi + pad
    ax.set_xlim3d(lo[0], hi[0])
    ax.set_ylim3d(lo[1], hi[1])
    ax.set_zlim3d(lo[2], hi[2])
    # a tall, thin path would leave most of the panel empty: enlarge its box
    ratio = float((hi - lo)[2] / max((hi - lo)[:2].max(), 1e-9))
    ax.set_box_aspect(tuple(hi - lo), zoom=float(np.clip(0.8 + 0.15 * ratio, 1.0, 1.1)))


@styled
def draw_tracking(ax, run, legend: bool = True) -> None:
    """(a) Desired and actual tip paths in 3-D, mm, with robot shapes at a few times.

    The axes get equal scales (a circle is drawn as a circle); the desired
    path is drawn over the actual one; ``P_s`` (start tip position) and
    ``P_d(0)`` are marked; the robot's shapes go from grey (start) to
    black (end).

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        Target axes.
    run : tdcr_sys.traces.RunTraces
        The run (its ``shapes`` are the robot shapes drawn).
    legend : bool, optional
        Put a legend into the axes (False: the caller places one).
    """
    from matplotlib.ticker import MaxNLocator

    ax.computed_zorder = False
    p, pd = run.p, run.p_d
    s = _stride(p.shape[1])
    backbones = len(run.shapes)
    gid = _gid(run)
    shapes = []
    for i, (tk, pts) in enumerate(run.shapes):
        # from mid grey (still 3:1 against white) to black
        shade = str(round(0.55 - 0.5 * i / max(1, backbones - 1), 2))
        ax.plot(*pts, color=shade, lw=0.9, zorder=1, label=f"robot at {tk:.3g} s", gid=gid)
        shapes.append(pts)
    ax.plot(*p[:, s], "-", color="tab:blue", lw=1.6, zorder=2, label="actual $P$", gid=gid)
    ax.plot(*pd[:, s], "--", color="tab:red", lw=1.0, zorder=3, label="desired $P_d$")
    ax.plot(*p[:, :1], "o", color="k", ms=4, zorder=4, label="$P_s$ (start)", gid=gid)
    ax.plot(*pd[:, :1], "X", color="tab:red", mec="k", mew=0.4, ms=6, zorder=5, label="$P_d(0)$")
    _equal_box(ax, p, pd, *shapes)
    # three or four ticks per axis: the projected axes are short
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=3, steps=[1, 2, 2.5, 5, 10]))
    ax.set_xlabel("x [mm]", labelpad=3)
    ax.set_ylabel("y [mm]", labelpad=3)
    ax.set_zlabel("z [mm]", labelpad=3)
    ax.tick_params(pad=0)
    if legend:
        ax.legend(loc="upper left", ncol=2)


def _settling_line(ax, run, color="0.4"):
    ts = run.settling_time_s
    if ts is not None:
        ax.axvline(ts, color=color, lw=0.8, ls="-.", label=f"settled from {ts:.3g} s")


@styled
def draw_error(ax, run, companion=None, log_ax=None, legend: bool = True) -> list:
    """(b) Error components e_x, e_y, e_z and ``|e|`` vs time, mm.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes of the components (linear scale).
    run : tdcr_sys.traces.RunTraces
        The run whose components are drawn.
    companion : tdcr_sys.traces.RunTraces, optional
        The run with the other disturbance setting: its ``|e|`` is drawn too.
    log_ax : matplotlib.axes.Axes, optional
        Axes for ``|e|`` on a log scale with the 1 mm band and the settling
        time; without it, ``|e|`` and the settling time go into ``ax``.
    legend : bool, optional
        Put the legends into the axes (False: the caller places them; the
        handles of the ``|e|`` axes are returned).

    Returns
    -------
    list of matplotlib.artist.Artist
        The lines of the ``|e|`` axes, for a legend.
    """
    t, e = run.time, run.e
    s = _stride(t.size)
    gid = _gid(run)
    for i, lab in enumerate("xyz"):
        ax.plot(t[s], e[i, s], lw=1.0, label=f"$e_{lab}$", gid=gid)
    ax.set_ylabel("error [mm]")
    ax.grid(True)
    if log_ax is None:
        ax.plot(t[s], np.linalg.norm(e[:, s], axis=0), "k:", lw=1.0, label="|e|", gid=gid)
        _settling_line(ax, run)
        ax.set_xlabel("time [s]")
        if legend:
            ax.legend(ncol=2)
        return ax.get_lines()
    ax.legend(ncol=3, loc="upper right")
    ax.tick_params(labelbottom=False)
    runs = [run] + ([companion] if companion is not None else [])
    low, high = math.inf, 0.0
    for r, style in zip(runs, ({"color": "k", "lw": 1.0}, {"color": "tab:purple", "ls": "--"})):
        norm = np.maximum(np.linalg.norm(r.e, axis=0), 1e-9)
        ss = _stride(norm.size)
        log_ax.semilogy(r.time[ss], norm[ss], **style, label=_dist_label(r), gid=_gid(r))
        low, high = min(low, float(norm[ss].min())), max(high, float(norm[ss].max()))
    log_ax.axhline(1.0, color="tab:red", lw=0.8, ls=":", label="1 mm band")
    _settling_line(log_ax, run)
    lo, hi = max(1e-8, 0.3 * min(low, 1.0)), 3.0 * max(high, 1.0)
    log_ax.set_ylim(lo, hi)
    # a labelled decade every second one at most: at least three labels
    decades = np.arange(math.ceil(math.log10(lo)), math.floor(math.log10(hi)) + 1)
    log_ax.set_yticks(10.0 ** decades[:: max(1, math.ceil(len(decades) / 4))])
    log_ax.set_ylabel("|e| [mm], log")
    log_ax.set_xlabel("time [s]")
    log_ax.grid(True, which="major")
    if legend:
        log_ax.legend(loc="upper right", ncol=2)
    return log_ax.get_lines()


def _tendon_keys(m: int, n: int, limits=None, styles=None) -> list:
    """Legend handles: one colour per segment (with its limits), one line style per tendon.

    ``styles`` are the tendons whose line style is drawn (default: all);
    none: every segment is one line, said in its key.
    """
    from matplotlib.lines import Line2D

    styles = range(m) if styles is None else sorted(styles)
    keys = []
    for k in range(n):
        c = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        if limits is None:
            text = f"segment {k + 1}" + ("" if styles else ", all its tendons")
            keys.append(Line2D([], [], color=c, lw=2, label=text))
        else:
            lo, hi = limits[0][k * m], limits[1][k * m]
            label = f"segment {k + 1}, limits {lo:.1f} and {hi:.1f} mm"
            keys.append(Line2D([], [], color=c, lw=1.1, ls=LIMIT_STYLE, label=label))
    keys += [
        Line2D([], [], color="k", ls=TENDON_STYLES[j % 4], lw=1, label=f"tendon {j + 1}")
        for j in styles
    ]
    return keys


@styled
def draw_tendons(ax, run, title: str | None = None, legend: bool = True) -> list:
    """(c) Tendon lengths vs time with the limits of eq. 16, mm.

    Each segment has a colour and each tendon of a segment a line style;
    the limits are drawn in their segment's colour with a line style of
    their own, their values in the legend.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    run : tdcr_sys.traces.RunTraces
        The run.
    title : str, optional
        Axes title (None: none; panels carry their title on the figure).
    legend : bool, optional
        Put the legend beside the axes.

    Returns
    -------
    list of matplotlib.lines.Line2D
        The legend's keys (segment colours with their limits, tendon styles).
    """
    m, n = run.tendons_per_segment, run.n_segments
    t, q = run.time, run.q
    s = _stride(t.size)
    lo, hi = run.limits
    keys = _tendon_keys(m, n, (lo, hi))
    gid = _gid(run)
    for k in range(n):
        c = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        for j in range(m):
            ax.plot(t[s], q[k * m + j, s], color=c, lw=0.9, ls=TENDON_STYLES[j % 4], gid=gid)
        for lim in (lo[k * m], hi[k * m]):
            ax.axhline(lim, color=c, lw=1.1, ls=LIMIT_STYLE)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tendon length [mm]")
    ax.grid(True, axis="x")
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(handles=keys, loc="upper left", bbox_to_anchor=(0.0, -0.2), ncol=2)
    return keys


def _coincide(a: np.ndarray, b: np.ndarray, scale: float) -> bool:
    """Two curves draw as one: 90 % of their samples within 2 % of the panel's range.

    On a panel an inch tall, 2 % is about a line's width: closer curves
    hide each other wherever they run together.
    """
    return bool(np.percentile(np.abs(a - b), 90) <= 0.02 * max(scale, 1e-12))


def _per_tendon(ax, t, values, m: int, n: int, gid=None, lw=1.0) -> tuple[set, bool]:
    """A line per tendon, but one for the tendons of a segment that coincide.

    Returns the tendons whose line style tells them apart somewhere, and
    whether tendons were merged into another's line in such a segment.
    """
    scale = float(np.ptp(values)) if values.size else 0.0
    styles, merged = set(), False
    for k in range(n):
        rows = values[k * m : (k + 1) * m]
        c = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        drawn: list[int] = []
        for j in range(m):
            if not any(_coincide(rows[j], rows[i], scale) for i in drawn):
                drawn.append(j)
        if len(drawn) == 1:
            ax.plot(t, rows[0], color=c, ls="-", lw=lw, gid=gid)
            continue
        styles.update(drawn)
        merged |= len(drawn) < m
        for j in drawn:
            ax.plot(t, rows[j], color=c, ls=TENDON_STYLES[j % 4], lw=lw, gid=gid)
    return styles, merged


@styled
def draw_disturbance(ax, disturbed, difference=None, diff_ax=None) -> bool:
    """(d) The disturbance delta(t) on each tendon, mm/s, and its effect on the tendon lengths, mm.

    A segment whose tendons all carry the same curve (the paper's uniform
    disturbance) gets one solid line, not three lines on top of each other.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes of delta(t).
    disturbed : tdcr_sys.traces.RunTraces
        The run with the disturbance.
    difference : tuple of ndarray, optional
        Times (s) and the tendon lengths of ``disturbed`` minus those of the
        undisturbed run (mm), :attr:`tdcr_sys.traces.FigureRuns.difference`.
    diff_ax : matplotlib.axes.Axes, optional
        Axes of the difference.

    Returns
    -------
    styles : set of int
        The tendons whose line style is drawn (told apart in some segment).
    merged : bool
        Some tendons coincide with another of their segment: one line.
    """
    m, n = disturbed.tendons_per_segment, disturbed.n_segments
    t, delta = disturbed.delta_time, disturbed.delta
    styles, merged = _per_tendon(ax, t, delta, m, n, gid=_gid(disturbed), lw=0.9)
    c = disturbed.compensation
    ax.set_ylabel("$\\delta$ [mm/s]")
    ax.set_title(f"$\\delta$ on the tendons, compensation $c$ = {c:g}", loc="left")
    ax.grid(True)
    if diff_ax is None or difference is None:
        ax.set_xlabel("time [s]")
        return styles, merged
    ax.tick_params(labelbottom=False)
    t, dq = difference
    s = _stride(t.size)
    more, merged_dq = _per_tendon(diff_ax, t[s], dq[:, s], m, n)
    styles |= more
    merged |= merged_dq
    peak = float(np.abs(dq).max())
    diff_ax.set_title(f"effect: $q - q_{{undisturbed}}$ (largest {peak:.2g} mm)", loc="left")
    diff_ax.set_ylabel("$\\Delta q$ [mm]")
    diff_ax.set_xlabel("time [s]")
    diff_ax.grid(True)
    if peak < 1e-6:
        # All but rounding noise cancels: a fixed scale says so instead of magnifying it.
        diff_ax.set_ylim(-1.0, 1.0)
    return styles, merged


@styled
def draw_panel(target, panel: str, data) -> None:
    """Draw one panel with its title into a Figure or SubFigure.

    Parameters
    ----------
    target : matplotlib.figure.Figure or matplotlib.figure.SubFigure
        Where the panel's axes go.
    panel : {"a", "b", "c", "d"}
        The panel.
    data : tdcr_sys.traces.FigureRuns
        The run and its companion.
    """
    from tdcr_sys.validation import check_choice

    check_choice("panel", panel, data.panels)
    dist = data.disturbed
    target.suptitle(panel_title(panel, data), x=0.02, ha="left", fontsize=8)
    if panel == "a":
        # The legend gets a row of its own, anchored at its bottom: the layout
        # does not see the 3-D axis labels, which reach below the axes.
        grid = target.add_gridspec(2, 1, height_ratios=(1.0, 0.45))
        ax = target.add_subplot(grid[0], projection="3d")
        draw_tracking(ax, data.main, legend=False)
        lax = target.add_subplot(grid[1])
        lax.axis("off")
        handles, labels = ax.get_legend_handles_labels()
        lax.legend(
            handles,
            labels,
            loc="lower center",
            ncol=3,
            frameon=False,
            borderaxespad=0,
            handlelength=1.6,
            columnspacing=1.2,
        )
    elif panel == "b":
        ax, log_ax = target.subplots(2, 1, sharex=True)
        lines = draw_error(ax, data.main, data.companion, log_ax=log_ax, legend=False)
        # below the axes: the settling line crosses the |e| axes from top to bottom
        legend_below(target, lines, ncol=2)
    elif panel == "c":
        ax = target.subplots()
        keys = draw_tendons(ax, data.main, legend=False)
        legend_below(target, keys, ncol=2)
    else:
        if data.difference is not None:
            ax, diff_ax = target.subplots(2, 1, sharex=True)
        else:
            ax, diff_ax = target.subplots(), None
        styles, merged = draw_disturbance(ax, dist, data.difference, diff_ax)
        m, n = dist.tendons_per_segment, dist.n_segments
        keys = _tendon_keys(m, n, styles=styles)
        n_styles = len(styles)
        if n_styles:
            # Row by row: the segments' colours, then the tendons' line styles.
            order = [keys[i] for pair in zip(range(n), range(n, n + n_styles)) for i in pair]
            order += keys[2 * min(n, n_styles) :] if n != n_styles else []
        else:
            order = keys
        title = "a segment's tendons that coincide: one line" if merged else None
        legend_below(target, order, ncol=max(n, n_styles) if n_styles else n, title=title)
    plain_ticks(target)


# Size of one panel's own file, inches: one journal column wide.
_PANEL_SIZE = {
    "a": (COLUMN_IN, 3.4),
    "b": (COLUMN_IN, 3.0),
    "c": (PAGE_IN * 0.75, 3.0),
    "d": (PAGE_IN * 0.75, 3.0),
}


@styled
def panel_figure(panel: str, data):
    """One panel as a figure of its own (same title as in :func:`paper_figure`).

    Parameters
    ----------
    panel : {"a", "b", "c", "d"}
        The panel.
    data : tdcr_sys.traces.FigureRuns
        The run and its companion.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(*_PANEL_SIZE.get(panel, (COLUMN_IN, 3.0)), layout="constrained")
    draw_panel(fig, panel, data)
    return fig


@styled
def paper_figure(data):
    """The 2x2 figure of Fig. 4/5 at the width of a journal page (7 in).

    Parameters
    ----------
    data : tdcr_sys.traces.FigureRuns
        The main run (panels a, b and its own tendon panel) and its
        companion, the run with the other disturbance setting, for the
        comparison in (b) and (d).  Without a companion a clean run fills
        (a)-(c), with (c) across the page, and a disturbed run fills
        (a)-(d) with delta(t) in (d).

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = data.panels
    fig = new_figure(PAGE_IN, 6.6, layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=(1.05, 1.0))
    cells = list(top.subfigures(1, 2, wspace=0.02))
    cells += list(bottom.subfigures(1, 2, wspace=0.02, width_ratios=(1.0, 1.0)))
    if len(panels) == 3:
        cells = cells[:2] + [bottom]
    for panel, cell in zip(panels, cells):
        draw_panel(cell, panel, data)
    kp = data.main.kp
    fig.suptitle(f"{data.main.name} trajectory, $K_p$ = {kp:g} {PER_S}", fontsize=9)
    return fig


def simulation_figures(data) -> dict:
    """Every figure of a run: the 2x2 figure, then each panel on its own.

    Parameters
    ----------
    data : tdcr_sys.traces.FigureRuns
        The run and its companion.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        File stem -> figure: ``{name}_figure``, ``{name}_a_tracking``,
        ``{name}_b_error``, ``{name}_c_tendons`` and, with a disturbed run,
        ``{name}_d_disturbance`` (``name`` is the run's).
    """
    name = data.main.name
    out = {FIGURE_FILES["figure"].format(name=name): paper_figure(data)}
    for panel in data.panels:
        out[FIGURE_FILES[panel].format(name=name)] = panel_figure(panel, data)
    return out


def figure_names(name: str, formats=("png",)) -> list[str]:
    """File names of every figure a run called ``name`` may write.

    Parameters
    ----------
    name : str
        The run's name (see :func:`tdcr_sys.traces.run_name`).
    formats : str or sequence of str, optional
        Formats of :data:`tdcr_sys.plotting.style.FORMATS`.

    Returns
    -------
    list of str
    """
    fmts = check_formats(formats)
    return [f"{p.format(name=name)}.{fmt}" for p in FIGURE_FILES.values() for fmt in fmts]


# -- deprecated: the names of version 0.1, for one release ----------------------


def plot_tracking(ax, result, backbones: int = 4, legend: bool = True) -> None:
    """Deprecated: use ``draw_tracking(ax, result.traces(backbones))``.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        Target axes.
    result : SimulationResult
        The run.
    backbones : int, optional
        Number of robot shapes drawn along the run (>= 0).
    legend : bool, optional
        Put a legend into the axes.
    """
    draw_tracking(ax, result.traces(backbones), legend=legend)


def plot_error(ax, result, companion=None, log_ax=None) -> None:
    """Deprecated: use :func:`draw_error` with ``result.traces()``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes of the components.
    result : SimulationResult
        The run.
    companion : SimulationResult, optional
        The run with the other disturbance setting.
    log_ax : matplotlib.axes.Axes, optional
        Axes for ``|e|`` on a log scale.
    """
    other = companion.traces() if companion is not None else None
    draw_error(ax, result.traces(), other, log_ax=log_ax)


def plot_tendons(ax, result, title: str | None = None, legend: bool = True) -> list:
    """Deprecated: use :func:`draw_tendons` with ``result.traces()``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    result : SimulationResult
        The run.
    title : str, optional
        Axes title.
    legend : bool, optional
        Put the legend beside the axes.

    Returns
    -------
    list of matplotlib.lines.Line2D
    """
    return draw_tendons(ax, result.traces(), title=title, legend=legend)


def plot_disturbance(ax, disturbed, clean=None, diff_ax=None) -> None:
    """Deprecated: use :func:`draw_disturbance` with ``result.figure_data()``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes of delta(t).
    disturbed : SimulationResult
        The run with the disturbance.
    clean : SimulationResult, optional
        The same run without it.
    diff_ax : matplotlib.axes.Axes, optional
        Axes of the difference.
    """
    data = disturbed.figure_data(clean)
    draw_disturbance(ax, data.disturbed, data.difference, diff_ax)


def write_figures(result, out_dir, companion=None, *, formats=("png",), dpi=None) -> list:
    """Deprecated: use :meth:`tdcr_sys.simulate.SimulationResult.save`.

    Parameters
    ----------
    result : SimulationResult
        The main run.
    out_dir : str or Path
        Folder.
    companion : SimulationResult, optional
        Run with the other disturbance setting (else ``result.companion``).
    formats : str or sequence of str, optional
        Any of ``"png"``, ``"pdf"``, ``"svg"``.
    dpi : int, optional
        Resolution of PNG files, dots per inch (default 300).

    Returns
    -------
    list of Path
        Files written.
    """
    if companion is not None:
        import dataclasses

        result = dataclasses.replace(result, companion=companion)
    return result.save(out_dir, formats, dpi)
