"""Figures of the stability analysis: eigenvalue maps, the gain study, paths and saturation.

The result objects of :mod:`tdcr_sys.stability` hand off to these functions
through their ``figures()`` methods.  Each ``*_figure`` function draws the
numbers of a result into a matplotlib Figure in the house style
(:mod:`tdcr_sys.plotting.style`, no pyplot) and returns it; the result's
``save(folder, formats, dpi)`` writes it.

Eigenvalues that coincide (the null-space modes do not depend on
:math:`K_p`, a repeated mode sits on one point) are drawn with markers of
different shape and size and labelled with their multiplicity.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.labels import fmt_vec, label
from tdcr_sys.plotting.style import (
    COLUMN_IN,
    MODE_COLORS,
    PAGE_IN,
    PER_S,
    legend_below,
    log_ticks,
    new_figure,
    plain_ticks,
    styled,
    symlog_axis,
)

__all__ = [
    "point_figure",
    "gains_figure",
    "boundary_figure",
    "path_figure",
    "saturation_figure",
    "MODE_LABELS",
]

# Legend text of each kind of linear mode.
MODE_LABELS = {"task": "task space", "null": "null space", "common": "common mode"}
# Marker of each kind: shapes and sizes differ, so coinciding modes stay visible.
_MODE_MARKERS = {
    "task": {"marker": "o", "ms": 5, "mfc": MODE_COLORS["task"]},
    "null": {"marker": "^", "ms": 8, "mfc": "none", "mew": 1.2},
    "common": {"marker": "s", "ms": 10, "mfc": "none", "mew": 1.0},
}
_KPDT = "$K_p\\,\\Delta t$"
_K0DT = "$k_0\\,\\Delta t$"


def _unit_circle(ax, shift: float = 0.0):
    th = np.linspace(0, 2 * np.pi, 2000)
    ax.plot(np.cos(th) - shift, np.sin(th), "k-", lw=0.8, label="|z| = 1")


def _multiplicities(ax, z, color, scale: float | None = None) -> None:
    """Write ``x n`` beside an eigenvalue that n modes share (equal to 1e-6 of ``scale``)."""
    if z.size < 2:
        return
    scale = max(float(np.abs(z).max()) if scale is None else scale, 1e-12)
    keys = np.round(z / scale, 6)
    for k in dict.fromkeys(keys.tolist()):
        n = int(np.sum(keys == k))
        if n > 1:
            w = complex(k) * scale
            ax.annotate(
                f"\u00d7{n}",
                (w.real, w.imag),
                xytext=(4, 4),
                textcoords="offset points",
                fontsize=7,
                color=color,
            )


def _draw_modes(ax, modes, counts: bool = True, shift: float = 0.0) -> None:
    # One scale for all kinds: modes at 1e-16 and -1e-16 of a 30 1/s loop coincide.
    scale = max((abs(m.eigenvalue - shift) for m in modes), default=1.0)
    for kind in ("task", "null", "common"):
        z = np.array([m.eigenvalue for m in modes if m.kind == kind]) - shift
        if z.size:
            ax.plot(
                z.real,
                z.imag,
                ls="none",
                color=MODE_COLORS[kind],
                label=f"{MODE_LABELS[kind]} ({z.size})",
                **_MODE_MARKERS[kind],
            )
            if counts:
                _multiplicities(ax, z, MODE_COLORS[kind], scale)


def _real_axis_only(ax, modes, limits: bool = True) -> bool:
    """All eigenvalues real: an Im axis would show nothing but 0; say so instead."""
    if any(abs(m.eigenvalue.imag) > 1e-9 * max(1.0, abs(m.eigenvalue)) for m in modes):
        return False
    ax.set_yticks([])
    if limits:
        ax.set_ylim(-1.0, 1.0)
    ax.set_ylabel("all real (Im = 0)")
    return True


def _mode_axes(ax, modes, kind_of_plot, dt):
    """One eigenvalue map: ``"s"`` plane, ``"z"`` plane, ``"s-zoom"`` or ``"z-zoom"``."""
    from matplotlib.ticker import MaxNLocator

    zoom = kind_of_plot == "z-zoom"
    # The zoom near z = 1 shows z - 1: the slow modes sit within k0 dt of it.
    shift = 1.0 if zoom else 0.0
    # The z-plane overview crowds every slow mode at z = 1: counts go in its zoom.
    _draw_modes(ax, modes, counts=kind_of_plot != "z", shift=shift)
    disc = kind_of_plot.startswith("z")
    # thin solid axes lines: the real axis and the stability boundary's point
    # (in the zoom the unit circle itself runs through z - 1 = 0)
    ax.axhline(0, color="0.3", lw=0.5)
    if not zoom:
        ax.axvline(1 if disc else 0, color="0.3", lw=0.5)
    ax.grid(True)
    if disc:
        _unit_circle(ax, shift)
        ax.set_xlabel("Re z \u2212 1" if zoom else "Re z")
        ax.set_ylabel("Im z")
    else:
        ax.set_xlabel(f"Re s [{PER_S}]")
        ax.set_ylabel(f"Im s [{PER_S}]")
    # room around the outermost markers (the largest is 10 pt)
    ax.margins(0.1)
    if kind_of_plot == "z":
        ax.set_title(f"discrete loop, $\\Delta t$ = {dt:g} s: z-plane")
        ax.set_aspect("equal", adjustable="datalim")
    elif kind_of_plot == "s":
        ax.set_title("continuous loop: s-plane")
        _real_axis_only(ax, modes)
    elif zoom:
        near = [m.eigenvalue - 1.0 for m in modes if m.kind != "task"] or [0.0]
        span = max(max(abs(w.real) for w in near), max(abs(w.imag) for w in near), 1e-6)
        ax.set_xlim(-1.4 * span, 0.5 * span)
        ax.set_ylim(-0.7 * span, 0.7 * span)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_title("near z = 1: the slow modes")
        _real_axis_only(ax, [m for m in modes if m.kind != "task"], limits=False)
    else:
        lo = min([m.eigenvalue.real for m in modes if m.kind != "task"] + [-1.0])
        ax.set_xlim(1.2 * lo, -0.2 * lo)
        ax.set_ylim(-0.5 * abs(lo), 0.5 * abs(lo))
        ax.set_title("zoom: null-space and common modes")
        _real_axis_only(ax, [m for m in modes if m.kind != "task"])


@styled
def point_figure(an):
    """Eigenvalue maps of one analysis: a matplotlib Figure.

    Continuous loop: the s-plane and a zoom on the slow modes; discrete
    loop: the s-plane of the continuous loop, the z-plane and a zoom near
    z = 1 (as z - 1), where the slow modes of a 1 ms loop crowd.  A map
    whose eigenvalues are all real has no Im axis.

    Parameters
    ----------
    an : StabilityAnalysis
        From :func:`tdcr_sys.stability.analyze`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = [(an.modes_continuous, "s")]
    panels += (
        [(an.modes, "z"), (an.modes, "z-zoom")] if an.dt else [(an.modes_continuous, "s-zoom")]
    )
    fig = new_figure(PAGE_IN, 3.1 if len(panels) == 3 else 3.2, layout="constrained")
    axes = fig.subplots(1, len(panels))
    for ax, (modes, kind) in zip(axes, panels):
        _mode_axes(ax, modes, kind, an.dt)
    handles = [h for h in axes[0].get_lines() if not h.get_label().startswith(("_", "|"))]
    legend_below(fig, handles, ncol=3)
    eq = an.equilibrium
    fig.suptitle(
        f"target {fmt_vec(eq.target, 4)} mm, $K_p$ = {eq.kp:g} {PER_S}, "
        f"$k_0$ = {eq.k0:g} {PER_S}: " + ("stable" if an.stable else "not stable")
    )
    plain_ticks(fig)
    return fig


def _kp_locus(fig, ax, g):
    from matplotlib import cm
    from matplotlib.lines import Line2D

    kpdt = np.array([r["kp_dt"] for r in g.kp_sweep])
    norm = cm.colors.Normalize(kpdt.min(), kpdt.max())
    for r in g.kp_sweep:
        z = np.array([complex(*v) for v in r["task"]])
        ax.scatter(z.real, z.imag, color=cm.viridis(norm(r["kp_dt"])), marker="o", s=14, zorder=2)
    null = np.array([[complex(*v) for v in r["null"]] for r in g.kp_sweep])
    fixed = null.size and float(np.abs(null - null[:1]).max()) < 1e-9
    handles = [
        Line2D([], [], ls="none", marker="o", color="0.4", label=f"task space (colour: {_KPDT})")
    ]
    if fixed:
        # The null-space modes do not move with Kp: one hollow marker per mode.
        ax.plot(
            null[0].real,
            null[0].imag,
            ls="none",
            color=MODE_COLORS["null"],
            zorder=3,
            **_MODE_MARKERS["null"],
        )
        _multiplicities(ax, null[0], MODE_COLORS["null"])
        text = f"null space \u00d7{null.shape[1]} (any $K_p$)"
    else:
        for row, r in zip(null, g.kp_sweep):
            ax.scatter(
                row.real,
                row.imag,
                facecolors="none",
                marker="^",
                s=40,
                zorder=3,
                edgecolors=[cm.viridis(norm(r["kp_dt"]))] * row.size,
            )
        text = f"null space (colour: {_KPDT})"
    handles.append(
        Line2D([], [], ls="none", color=MODE_COLORS["null"], label=text, **_MODE_MARKERS["null"])
    )
    _unit_circle(ax)
    ax.set_title(f"eigenvalues over {_KPDT}")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.08)
    ax.grid(True)
    _legend_under(ax, handles)
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cm.viridis), ax=ax, label=_KPDT)
    return kpdt


def _legend_under(ax, handles=None, ncol: int = 1) -> None:
    """A legend under the axes' (sub)figure, outside the data (the layout makes room)."""
    if handles is None:
        handles = [h for h in ax.get_lines() + ax.collections if not h.get_label().startswith("_")]
    legend_below(ax.get_figure(root=False), handles, ncol=ncol)


def _largest_abs(pairs) -> float:
    return max(float(np.hypot(*v)) for v in pairs)


def _kp_radius(ax, g, kpdt):
    # |z| - 1 on a symlog axis: the slow null-space modes at |z| = 0.9995 sit
    # visibly below the boundary instead of on the |z| = 1 line.
    task = np.array([_largest_abs(r["task"]) for r in g.kp_sweep]) - 1.0
    shown = [task]
    ax.plot(kpdt, task, "o-", color=MODE_COLORS["task"], ms=3, label="task space")
    if g.kp_sweep and g.kp_sweep[0]["null"]:
        null = np.array([_largest_abs(r["null"]) for r in g.kp_sweep]) - 1.0
        ax.plot(kpdt, null, "^-", color=MODE_COLORS["null"], mfc="none", ms=4, label="null space")
        shown.append(null)
    ax.axhline(0.0, color="k", lw=0.8, label="|z| = 1, the stability boundary")
    if g.kp_boundary_dt is not None:
        ax.axvline(
            g.kp_boundary_dt,
            color="r",
            ls="--",
            label=f"boundary {_KPDT} = {g.kp_boundary_dt:.5f}",
        )
    symlog_axis(ax, np.concatenate(shown))
    ax.set_xlabel(_KPDT)
    ax.set_ylabel("largest |z| \u2212 1, symlog (< 0: stable)")
    ax.set_title(f"stability boundary over {_KPDT}")
    ax.grid(True, which="major")
    _legend_under(ax, ncol=2)


def _k0_lines(ax, g):
    if g.k0_sweep:
        k0dt = np.array([r["k0_dt"] for r in g.k0_sweep])
        for j in range(len(g.k0_sweep[0]["null"])):
            ax.plot(
                k0dt,
                [sorted(v[0] for v in r["null"])[j] for r in g.k0_sweep],
                ".-",
                color=MODE_COLORS["null"],
                label="null-space modes" if j == 0 else None,
            )
        ax.plot(
            k0dt,
            [r["task"][0][0] for r in g.k0_sweep],
            "-",
            color=MODE_COLORS["task"],
            label="task space ($K_p$ fixed)",
        )
        ax.axhline(-1.0, color="k", lw=0.8, label="z = -1")
        if g.k0_boundary is not None:
            ax.axvline(
                g.k0_boundary * g.dt,
                color="r",
                ls="--",
                label=f"boundary $k_0$ = {g.k0_boundary:.4g} {PER_S}",
            )
        ax.set_xlabel(_K0DT)
        ax.set_ylabel("Re z")
        _legend_under(ax, ncol=2)
    ax.set_title(f"null-space eigenvalues over {_K0DT} (real)")
    ax.grid(True)


def _boundary_runs(ax, conf):
    """|e| over the steps of the boundary check's runs (none: empty axes)."""
    runs = conf.runs if conf is not None else {}
    for name, r in runs.items():
        # The two outside runs coincide until the motors saturate: dash one.
        ax.semilogy(
            r.step,
            r.error_mm,
            "--" if name == "outside" else "-",
            lw=2.0 if name == "outside" else 1.2,
            label=f"{label(name)}: {_KPDT} = {r.kp_dt:.3f},\n"
            f"$\\omega_{{max}}$ = {r.omega_max:g} rad/s",
            zorder=3 if name == "outside" else 2,
        )
    ax.set_xlabel("step")
    ax.set_ylabel("|e| [mm]")
    ax.set_title("nonlinear simulation at the boundary")
    ax.grid(True, which="major")
    if runs:
        _legend_under(ax)
    else:
        ax.text(
            0.5,
            0.5,
            "no nonlinear check in this study",
            ha="center",
            va="center",
            transform=ax.transAxes,
        )


@styled
def gains_figure(g):
    """Root-locus style figure of a gain study: a matplotlib Figure.

    Parameters
    ----------
    g : GainStudy
        From :func:`tdcr_sys.stability.gain_study`.
    """
    fig = new_figure(PAGE_IN, 6.8, layout="constrained")
    # one subfigure per panel: each legend goes under its own panel
    cells = fig.subfigures(2, 2, wspace=0.03, hspace=0.03)
    axes = [[cell.subplots() for cell in row] for row in cells]
    kpdt = _kp_locus(cells[0][0], axes[0][0], g)
    _kp_radius(axes[0][1], g, kpdt)
    _k0_lines(axes[1][0], g)
    _boundary_runs(axes[1][1], g.confirmation)
    fig.suptitle(f"gain study, discrete loop $\\Delta t$ = {g.dt:g} s")
    plain_ticks(fig)
    return fig


@styled
def boundary_figure(conf):
    """``|e|`` of the nonlinear runs at the Kp boundary: a matplotlib Figure.

    Parameters
    ----------
    conf : BoundaryConfirmation
        From :func:`tdcr_sys.stability.confirm_boundary`.
    """
    fig = new_figure(COLUMN_IN, 2.8, layout="constrained")
    _boundary_runs(fig.subplots(), conf)
    plain_ticks(fig)
    return fig


def _path_column(axes, j, ps):
    from matplotlib.transforms import blended_transform_factory

    ax = axes[0, j]
    pts = ps.points
    t_all = np.array([p["t"] for p in pts])
    ok = np.array([p["equilibrium"] for p in pts])

    def column(fn, pts=pts):
        # NaN where there is no equilibrium, so the lines break at gaps.
        return np.array([fn(p) if p["equilibrium"] else np.nan for p in pts])

    shown = []
    if ok.any():
        n_null = len(next(p for p in pts if p["equilibrium"])["null_continuous"])
        for i in range(n_null):
            y = column(lambda p, i=i: sorted(z[0] for z in p["null_continuous"])[i])
            ax.plot(
                t_all,
                y,
                "^-",
                color=MODE_COLORS["null"],
                mfc="none",
                label="null-space modes" if i == 0 else None,
            )
            shown.append(y)
        if ps.dt:
            task = column(lambda p, h=ps.dt: math.log(abs(p["task"][0][0])) / h)
        else:
            task = column(lambda p: p["task"][0][0])
        ax.plot(t_all, task, "o-", color=MODE_COLORS["task"], label="task-space modes")
        shown.append(task)
    if (~ok).any():
        # Along the top edge: a point without an equilibrium has no eigenvalue.
        top = blended_transform_factory(ax.transData, ax.transAxes)
        ax.plot(
            t_all[~ok],
            np.full(int((~ok).sum()), 0.96),
            "x",
            color="tab:red",
            ms=7,
            transform=top,
            clip_on=False,
            label="no clean equilibrium (no eigenvalues)",
        )
    name = {"circle": "circle", "spiral": "spiral"}.get(ps.scenario, ps.scenario)
    ax.set_title(f"{name}: eigenvalues at frozen targets")
    ax.set_ylabel(f"Re s [{PER_S}], symlog")
    symlog_axis(ax, np.concatenate(shown) if shown else [])
    ax.grid(True, which="major")
    if ok.any():
        axes[1, j].plot(t_all, column(lambda p: p["min_theta"]), "k.-")
        axes[2, j].plot(t_all, column(lambda p: p["sigma_min_J"]), "g.-")
    axes[1, j].set_title("distance from singular configurations")
    axes[1, j].set_ylabel("smallest $\\theta_k$ [rad]")
    axes[2, j].set_ylabel("$\\sigma_{min}(J)$ [mm/rad]")
    axes[2, j].set_xlabel("time on the path [s]")
    for a in axes[1:, j]:
        a.grid(True)
        a.margins(x=0.05, y=0.15)


@styled
def path_figure(studies: list):
    """Eigenvalues along the paths of path studies, one column each: a matplotlib Figure.

    Per path: the modes' real parts (symlog), and below them the smallest
    bending angle and the smallest singular value of the task Jacobian,
    each on its own axis.

    Parameters
    ----------
    studies : list of PathStudy
        From :func:`tdcr_sys.stability.path_study`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    width = min(PAGE_IN, COLUMN_IN * len(studies))
    fig = new_figure(width, 6.2, layout="constrained")
    axes = np.array(
        fig.subplots(3, len(studies), squeeze=False, sharex="col", height_ratios=(1.7, 1, 1))
    )
    for j, ps in enumerate(studies):
        _path_column(axes, j, ps)
    seen = {}
    for ax in axes[0]:
        for h in ax.get_lines():
            if not h.get_label().startswith("_"):
                seen.setdefault(h.get_label(), h)
    legend_below(fig, list(seen.values()), ncol=3)
    plain_ticks(fig)
    return fig


@styled
def saturation_figure(ss):
    """Error decay against the linear prediction for growing initial errors: a matplotlib Figure.

    Left: ``|e| / e0`` of each run beside the linear decay; right: the
    largest deviation from the linear prediction over ``e0``, with every
    level the study bisected (1 % and 5 %) and the ``e0`` found for it.

    Parameters
    ----------
    ss : SaturationStudy
        From :func:`tdcr_sys.stability.saturation_study`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(PAGE_IN, 3.6, layout="constrained")
    left, right = fig.subfigures(1, 2, wspace=0.03)
    ax0, ax1 = left.subplots(), right.subplots()
    for r in ss.runs:
        ax0.semilogy(
            r.time,
            r.error_mm / r.error_mm[0],
            label=f"$e_0$ = {r.e0_mm:.3g} mm" + (" (saturated)" if r.saturated else ""),
        )
    t, lin = ss.runs[0].time, ss.runs[0].linear_mm
    ax0.semilogy(t, lin / lin[0], "k--", lw=1.5, label="linear $(1 - K_p\\,\\Delta t)^k$")
    ax0.set_ylim(1e-6, 2)
    ax0.set_xlim(0, min(t[-1], 1.0))
    ax0.set_xlabel("time [s]")
    ax0.set_ylabel("$|e| / e_0$")
    ax0.set_title("tip error after an initial offset")
    ax0.grid(True, which="major")
    # Beside the axes: the decays fill the axes from corner to corner.
    legend_below(left, ax0.get_lines(), ncol=2)
    e0 = [r.e0_mm for r in ss.runs]
    ax1.loglog(
        e0,
        [max(r.max_deviation, 1e-9) for r in ss.runs],
        "bo-",
        label="largest deviation from linear",
    )
    ax1.axvline(ss.e_sat_mm, color="r", ls="--", label=f"predicted saturation {ss.e_sat_mm:.3g} mm")
    for c, style in zip(ss.crossings, ("-", "-.", ":")):
        level = c["level"]
        found = c["e0_mm"]
        text = f"{100 * level:g} % level" + (
            f", crossed at $e_0$ = {found:.3g} mm" if found is not None else " (not crossed)"
        )
        ax1.axhline(level, color="k", lw=0.7, ls=style, label=text)
        if found is not None:
            ax1.plot([found], [level], "D", color="k", ms=4)
    log_ticks(ax1.xaxis)
    ax1.set_xlabel("initial error $e_0$ [mm]")
    ax1.set_ylabel("$\\max\\,|e - e_{lin}|\\,/\\,e_0$")
    ax1.set_title("where the linear prediction fails")
    ax1.grid(True, which="major")
    legend_below(right, [h for h in ax1.get_lines() if not h.get_label().startswith("_")], ncol=1)
    plain_ticks(fig)
    return fig
