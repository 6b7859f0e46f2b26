"""Figures of the disturbance analysis: gains over frequency, drift and tendon margins over time.

:meth:`tdcr_sys.stability.disturbance.DisturbanceAnalysis.figures` hands
its numbers to :func:`disturbance_gains_figure` and
:func:`disturbance_runs_figure`.  Figures are built with
:func:`tdcr_sys.plotting.style.new_figure` (no pyplot).
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.plotting.style import (
    COLUMN_IN,
    PAGE_IN,
    SEGMENT_COLORS,
    legend_below,
    marked_line,
    new_figure,
    plain_ticks,
    styled,
)

__all__ = ["disturbance_gains_figure", "disturbance_runs_figure"]


def _handles(*axes) -> list:
    seen = {}
    for ax in axes:
        for h in ax.get_lines():
            if not h.get_label().startswith("_"):
                seen.setdefault(h.get_label(), h)
    return list(seen.values())


@styled
def disturbance_gains_figure(da):
    """Disturbance amplitude in the tendons and the tip error over frequency.

    Parameters
    ----------
    da : DisturbanceAnalysis
        From :func:`tdcr_sys.stability.disturbance.disturbance_analysis`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.lines import Line2D

    fig = new_figure(width=PAGE_IN, height=4.4, layout="constrained")
    ax = fig.subplots()
    omega = da.bode["omega"]
    notes = []
    for i, c in enumerate(da.compensations):
        col = SEGMENT_COLORS[i % len(SEGMENT_COLORS)]
        b = da.bode[c]
        ax.loglog(omega, b["q_mm"], "-", color=col, lw=2, label=f"largest tendon, $c$ = {c:g}")
        if c < 1:
            ax.loglog(
                omega,
                b["integrator_mm"],
                ":",
                color="k",
                lw=1,
                label="integrator $(1 - c)\\,a/\\omega$" if i == 0 else None,
            )
        if not b["e_is_noise"]:
            ax.loglog(omega, b["e_mm"], "--", color=col, label=f"tip error $|e|$, $c$ = {c:g}")
        else:
            notes.append(f"$c$ = {c:g}: $|e| < 10^{{-6}}\\,|q|$ (numerically 0) at every frequency")
    # the frequencies the analysis reports its gains at (the paper's two)
    analysed = sorted({g.omega_rad_s for g in da.gains})
    for w, name in zip(analysed, ("circle $2\\pi/30$", "spiral 1")):
        marked_line(ax, w, f"{name} rad/s", color="0.4", lw=0.8, ls="-.")
    ax.set_xlabel("disturbance frequency $\\omega$ [rad/s]")
    ax.set_ylabel("steady-state amplitude [mm]")
    ax.set_title("linear loop: response to $\\delta = a \\sin(\\omega t)$ (continuous model)")
    ax.grid(alpha=0.3, which="major")
    handles = _handles(ax) + [Line2D([], [], ls="none", label=n) for n in notes]
    legend_below(fig, handles, ncol=2)
    plain_ticks(fig)
    return fig


def _every(n: int, marks: int = 12) -> int:
    return max(1, n // marks)


def _run_panel(ax, mx, r):
    """A run's common-mode drift (``ax``) and smallest tendon margin (``mx``), sim and linear."""
    # the linear model as hollow markers: it lies on the simulation
    every = _every(r.time.size)
    for k in range(r.drift_sim_mm.shape[0]):
        col = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        ax.plot(r.time, r.drift_sim_mm[k], "-", color=col, lw=1.5, label=f"segment {k + 1}, sim")
        ax.plot(
            r.time,
            r.drift_lin_mm[k],
            ls="none",
            marker="o",
            mfc="none",
            ms=4,
            color=col,
            markevery=every,
            label=f"segment {k + 1}, linear",
        )
    mx.plot(r.time, r.margin_sim_mm, "-", color="k", lw=1.2, label="smallest tendon margin, sim")
    mx.plot(
        r.time,
        r.margin_lin_mm,
        ls="none",
        marker="s",
        mfc="none",
        ms=4,
        color="k",
        markevery=every,
        label="smallest tendon margin, linear",
    )
    mx.axhline(0.0, color="r", lw=0.8, label="length limit (margin 0)")
    if r.time_to_limit_sim_s is not None:
        for a in (ax, mx):
            a.axvline(r.time_to_limit_sim_s, color="r", ls=":", lw=1, label="a tendon at its limit")
    for a in (ax, mx):
        a.margins(y=0.15)
    what = f"$\\omega$ = {r.omega_rad_s:.3g} rad/s" if r.omega_rad_s else "constant $\\delta$"
    ax.set_title(f"{r.case} ({what}), $c$ = {r.compensation:g}")
    ax.set_ylabel("drift [mm]")
    mx.set_ylabel("margin [mm]")
    mx.set_xlabel("time [s]")
    for a in (ax, mx):
        a.grid(alpha=0.3)


@styled
def disturbance_runs_figure(da):
    """Common-mode drift and smallest tendon margin of each run, simulated and linear.

    Per case and compensation: the change of each segment's mean tendon
    length (the common mode the disturbance drives) and, below it, the
    smallest distance of a tendon to its length limits.

    Parameters
    ----------
    da : DisturbanceAnalysis
        From :func:`tdcr_sys.stability.disturbance.disturbance_analysis` (with runs).

    Returns
    -------
    matplotlib.figure.Figure
    """
    cases = list(dict.fromkeys(r.case for r in da.runs))
    comps = list(dict.fromkeys(r.compensation for r in da.runs))
    width = min(PAGE_IN, COLUMN_IN * len(comps))
    fig = new_figure(width=width, height=2.7 * len(cases) + 1.2, layout="constrained")
    axes = np.atleast_2d(fig.subplots(2 * len(cases), len(comps), squeeze=False, sharex="col"))
    for r in da.runs:
        i, j = cases.index(r.case), comps.index(r.compensation)
        _run_panel(axes[2 * i, j], axes[2 * i + 1, j], r)
    for i in range(len(cases) - 1):
        # a case's time axis ends at its margin panel; the next case starts anew
        for ax in axes[2 * i + 1]:
            ax.tick_params(labelbottom=True)
    legend_below(fig, _handles(*axes.ravel()), ncol=2 if len(comps) < 2 else 3)
    fig.suptitle("fixed target, from the equilibrium: drift of each segment's mean tendon length")
    plain_ticks(fig)
    return fig
