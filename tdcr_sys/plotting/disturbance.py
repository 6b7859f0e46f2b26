"""Figures of the disturbance analysis: gains over frequency, drift and tendon margins over time.

:meth:`tdcr_sys.stability.disturbance.DisturbanceAnalysis.figures` hands
its numbers to :func:`disturbance_gains_figure` and
:func:`disturbance_runs_figure`.  Figures are built with
:func:`tdcr_sys.plotting.style.new_figure` (no pyplot).
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.plotting.style import SEGMENT_COLORS, new_figure

__all__ = ["disturbance_gains_figure", "disturbance_runs_figure"]

# Below this ratio |e| / |q| the tip-error response (to a uniform
# disturbance) is differencing noise of the linearization, not a gain worth
# a line on a log axis.
_E_FLOOR = 1e-6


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
    fig = new_figure(width=7.0, height=4.2, layout="constrained")
    ax = fig.subplots()
    omega = da.bode["omega"]
    notes = []
    for i, c in enumerate(da.compensations):
        col = SEGMENT_COLORS[i % len(SEGMENT_COLORS)]
        b = da.bode[c]
        ax.loglog(omega, b["q_mm"], "-", color=col, lw=2, label=f"largest tendon, c = {c:g}")
        if c < 1:
            ax.loglog(
                omega,
                b["integrator_mm"],
                ":",
                color="k",
                lw=1,
                label="integrator (1 - c) a / omega" if i == 0 else None,
            )
        if np.max(b["e_mm"] / np.maximum(b["q_mm"], 1e-300)) > _E_FLOOR:
            ax.loglog(omega, b["e_mm"], "--", color=col, label=f"tip error |e|, c = {c:g}")
        else:
            notes.append(f"c = {c:g}: |e| < {_E_FLOOR:g} |q| (numerically 0) at every frequency")
    # the frequencies the analysis reports its gains at (the paper's two)
    analysed = sorted({g.omega_rad_s for g in da.gains})
    for w, name in zip(analysed, ("circle 2 pi/30", "spiral 1")):
        ax.axvline(w, color="0.5", lw=0.8, ls="-.")
        ax.text(w, ax.get_ylim()[0], f" {name} rad/s", rotation=90, va="bottom", fontsize=7)
    if notes:
        ax.text(0.99, 0.98, "\n".join(notes), transform=ax.transAxes, ha="right", va="top")
    ax.set_xlabel("disturbance frequency omega [rad/s]")
    ax.set_ylabel("steady-state amplitude [mm]")
    ax.set_title("linear loop: response to delta = a sin(omega t) (continuous model)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower left")
    return fig


def _run_panel(ax, r, legend: bool):
    for k in range(r.drift_sim_mm.shape[0]):
        col = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        ax.plot(
            r.time, r.drift_sim_mm[k], "-", color=col, lw=2, label=f"segment {k + 1} drift, sim"
        )
        ax.plot(r.time, r.drift_lin_mm[k], "--", color=col, lw=1, label=f"segment {k + 1}, linear")
    ax.plot(r.time, r.margin_sim_mm, "-", color="k", lw=1.5, label="smallest tendon margin, sim")
    ax.plot(r.time, r.margin_lin_mm, "--", color="k", lw=1, label="margin, linear model")
    ax.axhline(0.0, color="r", lw=0.8, label="length limit (margin 0)")
    if r.time_to_limit_sim_s is not None:
        ax.axvline(r.time_to_limit_sim_s, color="r", ls=":", lw=1)
    what = f"omega = {r.omega_rad_s:.3g} rad/s" if r.omega_rad_s else "constant delta"
    ax.set_title(f"{r.case} ({what}), c = {r.compensation:g}", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("mm")
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=6, loc="lower left")


def disturbance_runs_figure(da):
    """Common-mode drift and smallest tendon margin of each run, simulated and linear.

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
    fig = new_figure(width=4.2 * len(comps), height=2.8 * len(cases) + 0.6, layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(cases), len(comps), squeeze=False))
    for r in da.runs:
        i, j = cases.index(r.case), comps.index(r.compensation)
        _run_panel(axes[i, j], r, legend=(i == 0 and j == 0))
    fig.suptitle(
        "fixed target, from the equilibrium: drift of each segment's mean tendon length "
        "(red dotted: a tendon reaches its limit)",
        fontsize=9,
    )
    return fig
