"""Figures of the stability analysis: eigenvalue maps, the gain study, paths and saturation.

The result objects of :mod:`tdcr_sys.stability` hand off to these functions
through their ``.plot(path)`` methods.  Figures are built with
:func:`tdcr_sys.plotting.style.new_figure` (no pyplot) and written as PNG.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tdcr_sys.plotting.style import MODE_COLORS, new_figure, save_figure
from tdcr_sys.stability.report import fmt_vec

__all__ = ["plot_point", "plot_gains", "plot_boundary", "plot_path", "plot_saturation"]


def _unit_circle(ax):
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8)


def _mode_axes(ax, modes, title, disc, dt):
    """One eigenvalue map: the s-plane, the z-plane, or the zoom on the slow modes."""
    for kind in ("task", "null", "common"):
        z = np.array([m.eigenvalue for m in modes if m.kind == kind])
        if z.size:
            ax.plot(
                z.real,
                z.imag,
                "o" if kind != "common" else "s",
                color=MODE_COLORS[kind],
                ms=8,
                mfc="none" if kind == "common" else MODE_COLORS[kind],
                label=kind,
            )
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0 if not disc else 1, color="k", lw=0.5, ls=":")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    if disc:
        _unit_circle(ax)
        ax.set_title(f"discrete loop dt = {dt:g} s, z-plane")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        ax.set_aspect("equal", adjustable="datalim")
    elif title:
        ax.set_title(title)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [1/s]")
    else:
        ax.set_title("null-space and common modes (zoom)")
        lo = min([m.eigenvalue.real for m in modes if m.kind != "task"] + [-1.0])
        ax.set_xlim(1.2 * lo, -0.2 * lo)
        ax.set_ylim(-0.5 * abs(lo), 0.5 * abs(lo))
        ax.set_xlabel("Re s [1/s]")


def plot_point(an, path) -> Path:
    """Eigenvalue map of one analysis (PNG).

    Parameters
    ----------
    an : StabilityAnalysis
        From :func:`tdcr_sys.stability.analyze`.
    path : str or Path
        PNG file to write.
    """
    fig = new_figure(10, 4.2, layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, modes, title, disc in (
        (axes[0], an.modes_continuous, "continuous loop, s-plane", False),
        (axes[1], an.modes if an.dt else an.modes_continuous, "", bool(an.dt)),
    ):
        _mode_axes(ax, modes, title, disc, an.dt)
    eq = an.equilibrium
    fig.suptitle(
        f"target {fmt_vec(eq.target, 4)} mm, Kp = {eq.kp:g}, k0 = {eq.k0:g}: "
        + ("stable" if an.stable else "not stable")
    )
    return save_figure(fig, path)


def _kp_locus(fig, ax, g):
    from matplotlib import cm

    kpdt = np.array([r["kp_dt"] for r in g.kp_sweep])
    norm = cm.colors.Normalize(kpdt.min(), kpdt.max())
    for kind, marker in (("task", "o"), ("null", "^")):
        for r in g.kp_sweep:
            z = np.array([complex(*v) for v in r[kind]])
            ax.scatter(
                z.real, z.imag, c=[cm.viridis(norm(r["kp_dt"]))] * z.size, marker=marker, s=18
            )
    _unit_circle(ax)
    ax.set_title("eigenvalues over Kp (o task, ^ null space), colour = Kp dt")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cm.viridis), ax=ax, label="Kp dt")
    return kpdt


def _kp_radius(ax, g, kpdt):
    ax.plot(kpdt, [r["radius"] for r in g.kp_sweep], "b.-", label="spectral radius (task, null)")
    ax.axhline(1.0, color="k", lw=0.8)
    if g.kp_boundary_dt is not None:
        ax.axvline(
            g.kp_boundary_dt,
            color="r",
            ls="--",
            label=f"boundary Kp dt = {g.kp_boundary_dt:.5f}",
        )
    ax.set_xlabel("Kp dt")
    ax.set_ylabel("max |z|")
    ax.set_title("stability boundary over Kp")
    ax.grid(alpha=0.3)
    ax.legend()


def _k0_lines(ax, g):
    if g.k0_sweep:
        k0dt = np.array([r["k0_dt"] for r in g.k0_sweep])
        for j in range(len(g.k0_sweep[0]["null"])):
            ax.plot(
                k0dt,
                [sorted(v[0] for v in r["null"])[j] for r in g.k0_sweep],
                ".-",
                color=MODE_COLORS["null"],
            )
        ax.plot(
            k0dt,
            [r["task"][0][0] for r in g.k0_sweep],
            "-",
            color=MODE_COLORS["task"],
            label="task (Kp fixed)",
        )
        ax.axhline(-1.0, color="k", lw=0.8)
        if g.k0_boundary is not None:
            ax.axvline(
                g.k0_boundary * g.dt,
                color="r",
                ls="--",
                label=f"boundary k0 = {g.k0_boundary:.4g} 1/s",
            )
        ax.set_xlabel("k0 dt")
        ax.set_ylabel("Re z (null-space modes)")
        ax.legend()
    ax.set_title("null-space eigenvalues over k0 (real)")
    ax.grid(alpha=0.3)


def _boundary_runs(ax, conf):
    """|e| over the steps of the boundary check's runs (none: empty axes)."""
    runs = conf.runs if conf is not None else {}
    for name, r in runs.items():
        # The two outside runs coincide until the motors saturate: dash one.
        ax.semilogy(
            r.step,
            r.error_mm,
            "--" if name == "outside" else "-",
            lw=2.5 if name == "outside" else 1.5,
            label=f"{name}: Kp dt = {r.kp_dt:.3f}, omega_max = {r.omega_max:g}",
            zorder=3 if name == "outside" else 2,
        )
    ax.set_xlabel("step")
    ax.set_ylabel("|e| [mm]")
    ax.set_title("nonlinear simulation at the boundary")
    ax.grid(alpha=0.3, which="both")
    if runs:
        ax.legend(fontsize=8)


def plot_gains(g, path) -> Path:
    """Root-locus style plot of a gain study (PNG).

    Parameters
    ----------
    g : GainStudy
        From :func:`tdcr_sys.stability.gain_study`.
    path : str or Path
        PNG file to write.
    """
    fig = new_figure(12, 9, layout="constrained")
    axes = fig.subplots(2, 2)
    kpdt = _kp_locus(fig, axes[0, 0], g)
    _kp_radius(axes[0, 1], g, kpdt)
    _k0_lines(axes[1, 0], g)
    _boundary_runs(axes[1, 1], g.confirmation)
    fig.suptitle(f"gain study, discrete loop dt = {g.dt:g} s")
    return save_figure(fig, path)


def plot_boundary(conf, path) -> Path:
    """``|e|`` of the nonlinear runs at the Kp boundary (PNG).

    Parameters
    ----------
    conf : BoundaryConfirmation
        From :func:`tdcr_sys.stability.confirm_boundary`.
    path : str or Path
        PNG file to write.
    """
    fig = new_figure(6, 4.5, layout="constrained")
    _boundary_runs(fig.subplots(), conf)
    return save_figure(fig, path)


def _path_column(axes, j, ps):
    ax = axes[0, j]
    pts = ps.points
    t_all = np.array([p["t"] for p in pts])
    ok = np.array([p["equilibrium"] for p in pts])

    def column(fn, pts=pts):
        # NaN where there is no equilibrium, so the lines break at gaps.
        return np.array([fn(p) if p["equilibrium"] else np.nan for p in pts])

    if ok.any():
        n_null = len(next(p for p in pts if p["equilibrium"])["null_continuous"])
        for i in range(n_null):
            ax.plot(
                t_all,
                column(lambda p, i=i: sorted(z[0] for z in p["null_continuous"])[i]),
                "^-",
                color=MODE_COLORS["null"],
                label="null space" if i == 0 else None,
            )
        if ps.dt:
            task = column(lambda p, h=ps.dt: math.log(abs(p["task"][0][0])) / h)
        else:
            task = column(lambda p: p["task"][0][0])
        ax.plot(t_all, task, "o-", color=MODE_COLORS["task"], label="task space")
    if (~ok).any():
        ax.plot(t_all[~ok], np.zeros(int((~ok).sum())), "rx", ms=9, label="no clean equilibrium")
    ax.set_title(f"{ps.scenario}: eigenvalues at frozen targets")
    ax.set_ylabel("Re s [1/s] (symlog)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1, j]
    if ok.any():
        ax.plot(t_all, column(lambda p: p["min_theta"]), "k.-", label="min theta_k [rad]")
        ax.plot(
            t_all,
            column(lambda p: p["sigma_min_J"] / 50.0),
            "g.-",
            label="sigma_min(J) / 50 mm",
        )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_xlabel("t on the path [s]")


def plot_path(studies: list, path) -> Path:
    """Eigenvalues along the paths of path studies, one column each (PNG).

    Parameters
    ----------
    studies : list of PathStudy
        From :func:`tdcr_sys.stability.path_study`.
    path : str or Path
        PNG file to write.
    """
    fig = new_figure(6 * len(studies), 7, layout="constrained")
    axes = np.array(fig.subplots(2, len(studies), squeeze=False))
    for j, ps in enumerate(studies):
        _path_column(axes, j, ps)
    return save_figure(fig, path)


def plot_saturation(ss, path) -> Path:
    """Error decay against the linear prediction for growing initial errors (PNG).

    Parameters
    ----------
    ss : SaturationStudy
        From :func:`tdcr_sys.stability.saturation_study`.
    path : str or Path
        PNG file to write.
    """
    fig = new_figure(12, 4.5, layout="constrained")
    ax0, ax1 = fig.subplots(1, 2)
    for r in ss.runs:
        ax0.semilogy(
            r.time,
            r.error_mm / r.error_mm[0],
            label=f"e0 = {r.e0_mm:.3g} mm" + (" (sat.)" if r.saturated else ""),
        )
    t, lin = ss.runs[0].time, ss.runs[0].linear_mm
    ax0.semilogy(t, lin / lin[0], "k--", lw=2, label="linear: (1 - Kp dt)^k")
    ax0.set_ylim(1e-6, 2)
    ax0.set_xlim(0, min(t[-1], 1.0))
    ax0.set_xlabel("t [s]")
    ax0.set_ylabel("|e| / e0")
    ax0.set_title("tip error after an initial offset")
    ax0.grid(alpha=0.3, which="both")
    ax0.legend(fontsize=7)
    e0 = [r.e0_mm for r in ss.runs]
    ax1.loglog(e0, [max(r.max_deviation, 1e-9) for r in ss.runs], "bo-")
    ax1.axvline(ss.e_sat_mm, color="r", ls="--", label=f"predicted saturation {ss.e_sat_mm:.3g} mm")
    ax1.axhline(0.01, color="k", lw=0.6)
    ax1.set_xlabel("initial error e0 [mm]")
    ax1.set_ylabel("max |e - e_lin| / e0")
    ax1.set_title("where the linear prediction stops holding")
    ax1.grid(alpha=0.3, which="both")
    ax1.legend()
    return save_figure(fig, path)
