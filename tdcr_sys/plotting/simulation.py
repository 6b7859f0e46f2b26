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
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.plotting.style import (
    COLUMN_IN,
    PAGE_IN,
    SEGMENT_COLORS,
    check_dpi,
    check_formats,
    new_figure,
    save_formats,
    styled,
)

__all__ = [
    "plot_tracking",
    "plot_error",
    "plot_tendons",
    "plot_disturbance",
    "draw_panel",
    "paper_figure",
    "panel_figure",
    "write_figures",
    "figure_names",
    "run_name",
    "panel_title",
    "FIGURE_FILES",
    "PANELS",
    "TENDON_STYLES",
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
# Points drawn per line: beyond a few per printed pixel nothing is gained,
# and vector files stay small (a 1-hour run has 3.6 million samples).
_MAX_POINTS = 4000


def run_name(result) -> str:
    """The name a run is shown and saved under.

    Its ``name`` if it has one (other than the placeholder ``"run"``),
    else its scenario, but ``"custom"`` when the trajectory is not the
    scenario's own: a custom path is never shown as the scenario's.

    Parameters
    ----------
    result : SimulationResult
        The run.
    """
    params = result.params
    name = getattr(result, "name", None) or params.get("name")
    if name and name != "run":
        return str(name)
    scenario = params.get("scenario") or "run"
    try:
        from tdcr_sys.scenarios import get_scenario

        own = type(get_scenario(scenario).trajectory).__name__
    except (ParameterError, KeyError, TypeError):
        return str(scenario)
    traj = params.get("trajectory")
    return str(scenario) if traj in (None, own) else "custom"


def _disturbed(run) -> bool:
    return run.params.get("disturbance", "none") != "none"


def _dist_label(run) -> str:
    return f"{run.params.get('disturbance')} disturbance" if _disturbed(run) else "no disturbance"


def _runs(result, companion):
    """(clean, disturbed) runs of a result and its companion (either may be None)."""
    if companion is not None and _disturbed(companion) == _disturbed(result):
        raise ParameterError(
            "companion: give the run with the other disturbance setting; both runs have "
            f"{_dist_label(result)!r}",
            name="companion",
            value=companion.params.get("disturbance"),
        )
    runs = [result] + ([companion] if companion is not None else [])
    clean = next((r for r in runs if not _disturbed(r)), None)
    dist = next((r for r in runs if _disturbed(r)), None)
    return clean, dist


def _stride(n: int) -> slice:
    return slice(None, None, max(1, -(-n // _MAX_POINTS)))


def panel_title(panel: str, result, companion=None) -> str:
    """Title of one panel, the same in the 2x2 figure and in the panel's own file.

    Parameters
    ----------
    panel : {"a", "b", "c", "d"}
        The panel.
    result : SimulationResult
        The main run.
    companion : SimulationResult, optional
        The run with the other disturbance setting.
    """
    clean, dist = _runs(result, companion)
    head = f"({panel}) {_PANEL_NAMES[panel]}"
    if panel in ("a", "b"):
        return f"{head}, {_dist_label(result)}"
    if panel == "c":
        return f"{head}, {_dist_label(clean if clean is not None else dist)}"
    return f"({panel}) {dist.params.get('disturbance')} disturbance and its effect"


def _equal_box(ax, *clouds) -> None:
    """Equal scales on x, y and z: limits around the data and a box of their proportions."""
    pts = np.hstack([np.asarray(c, dtype=float).reshape(3, -1) for c in clouds])
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    pad = 0.04 * max(float((hi - lo).max()), 1.0)
    lo, hi = lo - pad, hi + pad
    ax.set_xlim3d(lo[0], hi[0])
    ax.set_ylim3d(lo[1], hi[1])
    ax.set_zlim3d(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))


@styled
def plot_tracking(ax, result, backbones: int = 4, legend: bool = True):
    """(a) Desired and actual tip paths in 3-D, mm, with robot shapes at a few times.

    The axes get equal scales (a circle is drawn as a circle); the desired
    path is drawn over the actual one; ``P_s`` (start tip position) and
    ``P_d(0)`` are marked.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        Target axes.
    result : SimulationResult
        The run.
    backbones : int, optional
        Number of robot shapes drawn along the run (>= 0).
    legend : bool, optional
        Put a legend into the axes (False: the caller places one).
    """
    from tdcr_sys.validation import check_integer

    backbones = check_integer("backbones", backbones, 0)
    ax.computed_zorder = False
    p, pd = result.outputs["p"], result.outputs["p_d"]
    s = _stride(p.shape[1])
    robot = result.system.robot
    psi, t = result.outputs["psi"], result.time
    shapes = []
    for i, k in enumerate(np.linspace(0, psi.shape[1] - 1, backbones).astype(int)):
        pts = robot.backbone(psi[:, k], 10)
        shade = str(round(0.75 - 0.55 * i / max(1, backbones - 1), 2))
        ax.plot(*pts.T, color=shade, lw=0.9, zorder=1, label=f"robot at {t[k]:.3g} s")
        shapes.append(pts.T)
    ax.plot(*p[:, s], "-", color="tab:blue", lw=1.6, zorder=2, label="actual $P$")
    ax.plot(*pd[:, s], "--", color="tab:red", lw=1.0, zorder=3, label="desired $P_d$")
    ax.plot(*p[:, :1], "o", color="k", ms=4, zorder=4, label="$P_s$ (start)")
    ax.plot(*pd[:, :1], "X", color="tab:red", mec="k", mew=0.4, ms=6, zorder=5, label="$P_d(0)$")
    _equal_box(ax, p, pd, *shapes)
    ax.set_xlabel("x [mm]", labelpad=-2)
    ax.set_ylabel("y [mm]", labelpad=-2)
    ax.set_zlabel("z [mm]", labelpad=-2)
    ax.tick_params(pad=0)
    if legend:
        ax.legend(loc="upper left", ncol=2)


def _settling_line(ax, result, color="0.4"):
    ts = result.metrics.get("settling_time_s")
    if ts is not None:
        ax.axvline(ts, color=color, lw=0.8, ls="-.", label=f"settled from {ts:.3g} s")


@styled
def plot_error(ax, result, companion=None, log_ax=None):
    """(b) Error components e_x, e_y, e_z and ``|e|`` vs time, mm.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes of the components (linear scale).
    result : SimulationResult
        The run whose components are drawn.
    companion : SimulationResult, optional
        The run with the other disturbance setting: its ``|e|`` is drawn too.
    log_ax : matplotlib.axes.Axes, optional
        Axes for ``|e|`` on a log scale with the 1 mm band and the settling
        time; without it, ``|e|`` and the settling time go into ``ax``.
    """
    t, e = result.time, result.outputs["e"]
    s = _stride(t.size)
    for i, lab in enumerate("xyz"):
        ax.plot(t[s], e[i, s], lw=1.0, label=f"$e_{lab}$")
    ax.set_ylabel("error [mm]")
    ax.grid(True)
    if log_ax is None:
        ax.plot(t[s], np.linalg.norm(e[:, s], axis=0), "k:", lw=1.0, label="|e|")
        _settling_line(ax, result)
        ax.set_xlabel("time [s]")
        ax.legend(ncol=2)
        return
    ax.legend(ncol=3, loc="upper right")
    ax.tick_params(labelbottom=False)
    runs = [result] + ([companion] if companion is not None else [])
    for run, style in zip(runs, ({"color": "k", "lw": 1.0}, {"color": "tab:purple", "ls": "--"})):
        norm = np.linalg.norm(run.outputs["e"], axis=0)
        ss = _stride(norm.size)
        log_ax.semilogy(run.time[ss], np.maximum(norm[ss], 1e-9), **style, label=_dist_label(run))
    log_ax.axhline(1.0, color="tab:red", lw=0.8, ls=":", label="1 mm band")
    _settling_line(log_ax, result)
    # Free decades above the start error (< the reach, 150 mm) hold the legend.
    log_ax.set_ylim(1e-6, 1e7)
    log_ax.set_yticks([1e-6, 1e-4, 1e-2, 1, 1e2])
    log_ax.set_ylabel("|e| [mm], log")
    log_ax.set_xlabel("time [s]")
    log_ax.grid(True, which="major")
    log_ax.legend(loc="upper right", ncol=2)


def _tendon_keys(m: int, n: int, limits=None) -> list:
    """Legend handles: one colour per segment (with its limits), one line style per tendon."""
    from matplotlib.lines import Line2D

    keys = []
    for k in range(n):
        c = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        if limits is None:
            keys.append(Line2D([], [], color=c, lw=2, label=f"segment {k + 1}"))
        else:
            lo, hi = limits[0][k * m], limits[1][k * m]
            label = f"segment {k + 1}, limits {lo:.1f} and {hi:.1f} mm"
            keys.append(Line2D([], [], color=c, lw=1.1, ls=LIMIT_STYLE, label=label))
    keys += [
        Line2D([], [], color="k", ls=TENDON_STYLES[j % 4], lw=1, label=f"tendon {j + 1}")
        for j in range(m)
    ]
    return keys


@styled
def plot_tendons(ax, result, title: str | None = None, legend: bool = True):
    """(c) Tendon lengths vs time with the limits of eq. 16, mm.

    Each segment has a colour and each tendon of a segment a line style;
    the limits are drawn in their segment's colour with a line style of
    their own, their values in the legend.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    result : SimulationResult
        The run.
    title : str, optional
        Axes title (None: none; panels carry their title on the figure).
    legend : bool, optional
        Put the legend beside the axes.
    """
    robot = result.system.robot
    m, n = robot.tendons_per_segment, robot.n_segments
    t, q = result.time, result.outputs["q"]
    s = _stride(t.size)
    lo, hi = robot.tendon_limits()
    keys = _tendon_keys(m, n, (lo, hi))
    for k in range(n):
        c = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        for j in range(m):
            ax.plot(t[s], q[k * m + j, s], color=c, lw=0.9, ls=TENDON_STYLES[j % 4])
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


def _disturbance_signal(run):
    """Times and delta(t) per tendon of a run (mm/s), from the motor block's own formula."""
    from tdcr_sys.blocks import disturbance_vector

    robot = run.system.robot
    t = run.time[_stride(run.time.size)]
    delta = np.array([disturbance_vector(robot, run.params, float(ti)) for ti in t]).T
    return t, delta


def _difference(disturbed, clean):
    """Times and tendon lengths of ``disturbed`` minus those of ``clean``, mm.

    Runs kept on different grids (another step or record stride) are
    compared at the disturbed run's samples within the clean run's span.
    """
    t, q = disturbed.time, disturbed.outputs["q"]
    tc, qc = clean.time, clean.outputs["q"]
    if t.shape == tc.shape and np.array_equal(t, tc):
        return t, q - qc
    keep = (t >= tc[0]) & (t <= tc[-1])
    if not keep.any():
        raise ParameterError(
            "companion: the two runs do not overlap in time; their tendon lengths cannot be "
            "compared",
            name="companion",
        )
    t = t[keep]
    return t, q[:, keep] - np.array([np.interp(t, tc, row) for row in qc])


@styled
def plot_disturbance(ax, disturbed, clean=None, diff_ax=None):
    """(d) The disturbance delta(t) on each tendon, mm/s, and its effect on the tendon lengths, mm.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes of delta(t).
    disturbed : SimulationResult
        The run with the disturbance.
    clean : SimulationResult, optional
        The same run without it; needed for the effect.
    diff_ax : matplotlib.axes.Axes, optional
        Axes of the tendon lengths of ``disturbed`` minus those of ``clean``.
    """
    robot = disturbed.system.robot
    m, n = robot.tendons_per_segment, robot.n_segments
    t, delta = _disturbance_signal(disturbed)
    for i in range(n * m):
        k, j = divmod(i, m)
        ax.plot(t, delta[i], color=SEGMENT_COLORS[k % 5], ls=TENDON_STYLES[j % 4], lw=0.9)
    c = disturbed.params.get("compensation", 1.0)
    how = "fully compensated" if c == 1 else ("not compensated" if c == 0 else f"c = {c:g}")
    ax.set_ylabel("$\\delta$ [mm/s]")
    ax.set_title(f"disturbance $\\delta$ on the tendons ({how})", loc="left")
    ax.grid(True)
    if diff_ax is None or clean is None:
        ax.set_xlabel("time [s]")
        return
    ax.tick_params(labelbottom=False)
    t, dq = _difference(disturbed, clean)
    s = _stride(t.size)
    for i in range(n * m):
        k, j = divmod(i, m)
        diff_ax.plot(t[s], dq[i, s], color=SEGMENT_COLORS[k % 5], ls=TENDON_STYLES[j % 4])
    peak = float(np.abs(dq).max())
    diff_ax.set_title(f"effect: $q - q_{{undisturbed}}$ (largest {peak:.2g} mm)", loc="left")
    diff_ax.set_ylabel("$\\Delta q$ [mm]")
    diff_ax.set_xlabel("time [s]")
    diff_ax.grid(True)
    if peak < 1e-6:
        # All but rounding noise cancels: a fixed scale says so instead of magnifying it.
        diff_ax.set_ylim(-1.0, 1.0)


def _present(result, companion) -> list[str]:
    """The panels the runs fill: (a)-(c), and (d) when one run is disturbed."""
    clean, dist = _runs(result, companion)
    return ["a", "b", "c"] + (["d"] if dist is not None else [])


@styled
def draw_panel(target, panel: str, result, companion=None) -> None:
    """Draw one panel with its title into a Figure or SubFigure.

    Parameters
    ----------
    target : matplotlib.figure.Figure or matplotlib.figure.SubFigure
        Where the panel's axes go.
    panel : {"a", "b", "c", "d"}
        The panel.
    result : SimulationResult
        The main run.
    companion : SimulationResult, optional
        The run with the other disturbance setting.
    """
    from tdcr_sys.validation import check_choice

    check_choice("panel", panel, _present(result, companion))
    clean, dist = _runs(result, companion)
    target.suptitle(panel_title(panel, result, companion), x=0.02, ha="left", fontsize=8)
    if panel == "a":
        # The legend gets a row of its own, anchored at its bottom: the layout
        # does not see the 3-D axis labels, which reach below the axes.
        grid = target.add_gridspec(2, 1, height_ratios=(1.0, 0.3))
        ax = target.add_subplot(grid[0], projection="3d")
        plot_tracking(ax, result, legend=False)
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
        plot_error(ax, result, companion, log_ax=log_ax)
    elif panel == "c":
        ax = target.subplots()
        keys = plot_tendons(ax, clean if clean is not None else dist, legend=False)
        target.legend(handles=keys, loc="outside lower center", ncol=2, frameon=False)
    else:
        if clean is not None:
            ax, diff_ax = target.subplots(2, 1, sharex=True)
        else:
            ax, diff_ax = target.subplots(), None
        plot_disturbance(ax, dist, clean, diff_ax)
        m, n = dist.system.robot.tendons_per_segment, dist.system.robot.n_segments
        keys = _tendon_keys(m, n)
        # Row by row: the segments' colours, then the tendons' line styles.
        order = [keys[i] for pair in zip(range(n), range(n, n + m)) for i in pair]
        order += keys[2 * min(n, m) :] if n != m else []
        target.legend(handles=order, loc="outside lower center", ncol=max(n, m), frameon=False)


# Size of one panel's own file, inches: one journal column wide.
_PANEL_SIZE = {
    "a": (COLUMN_IN, 3.4),
    "b": (COLUMN_IN, 3.0),
    "c": (PAGE_IN * 0.75, 3.0),
    "d": (PAGE_IN * 0.75, 3.0),
}


@styled
def panel_figure(panel: str, result, companion=None):
    """One panel as a figure of its own (same title as in :func:`paper_figure`).

    Parameters
    ----------
    panel : {"a", "b", "c", "d"}
        The panel.
    result : SimulationResult
        The main run.
    companion : SimulationResult, optional
        The run with the other disturbance setting.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(*_PANEL_SIZE.get(panel, (COLUMN_IN, 3.0)), layout="constrained")
    draw_panel(fig, panel, result, companion)
    return fig


@styled
def paper_figure(result, companion=None):
    """The 2x2 figure of Fig. 4/5 at the width of a journal page (7 in).

    Parameters
    ----------
    result : SimulationResult
        The main run (panels a, b and its own tendon panel).
    companion : SimulationResult, optional
        The run with the other disturbance setting, for the comparison in
        (b) and (d).  Without it a clean run fills (a)-(c), with (c) across
        the page, and a disturbed run fills (a)-(d) with delta(t) in (d).

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = _present(result, companion)
    fig = new_figure(PAGE_IN, 6.6, layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=(1.05, 1.0))
    cells = list(top.subfigures(1, 2, wspace=0.02))
    cells += list(bottom.subfigures(1, 2, wspace=0.02, width_ratios=(1.0, 1.0)))
    if len(panels) == 3:
        cells = cells[:2] + [bottom]
    for panel, cell in zip(panels, cells):
        draw_panel(cell, panel, result, companion)
    kp = result.params.get("kp")
    fig.suptitle(f"{run_name(result)} trajectory, $K_p$ = {kp:g} 1/s", fontsize=9)
    return fig


def figure_names(name: str, formats=("png",)) -> list[str]:
    """File names of every figure :func:`write_figures` may write for a run called ``name``.

    Parameters
    ----------
    name : str
        The run's name (see :func:`run_name`).
    formats : str or sequence of str, optional
        Formats of :data:`tdcr_sys.plotting.style.FORMATS`.
    """
    fmts = check_formats(formats)
    return [f"{p.format(name=name)}.{fmt}" for p in FIGURE_FILES.values() for fmt in fmts]


def write_figures(result, out_dir, companion=None, *, formats=("png",), dpi=None) -> list[Path]:
    """Write the paper-style figure and its panels into ``out_dir``, once per format.

    Files are ``{name}_figure``, ``{name}_a_tracking``, ``{name}_b_error``,
    ``{name}_c_tendons`` and, with a disturbed run, ``{name}_d_disturbance``,
    each with the format's suffix (``name`` from :func:`run_name`).

    Parameters
    ----------
    result : SimulationResult
        The main run.
    out_dir : str or Path
        Folder (must exist).
    companion : SimulationResult, optional
        Run with the other disturbance setting.
    formats : str or sequence of str, optional
        Any of ``"png"``, ``"pdf"``, ``"svg"`` (PDF and SVG are vector files).
    dpi : int, optional
        Resolution of PNG files, dots per inch (default 300).

    Returns
    -------
    list of Path
        Files written.
    """
    formats, dpi = check_formats(formats), check_dpi(dpi)
    out, name = Path(out_dir), run_name(result)
    stem = out / FIGURE_FILES["figure"].format(name=name)
    files = save_formats(paper_figure(result, companion), stem, formats, dpi)
    for panel in _present(result, companion):
        fig = panel_figure(panel, result, companion)
        files += save_formats(fig, out / FIGURE_FILES[panel].format(name=name), formats, dpi)
    return files
