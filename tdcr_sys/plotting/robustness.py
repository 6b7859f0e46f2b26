"""Figures of the robustness and linear-versus-nonlinear agreement analyses.

:class:`tdcr_sys.stability.robustness.RobustnessStudy` and
:class:`tdcr_sys.stability.agreement.AgreementStudy` hand their numbers to
these functions through their ``figures()`` methods.  Matplotlib's
``Figure`` API only (:func:`tdcr_sys.plotting.style.new_figure`).
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.style import new_figure

__all__ = [
    "robustness_ranges_figure",
    "robustness_runs_figure",
    "agreement_figure",
]

_LABELS = {
    "d": "model's d / robot's d",
    "length": "model's S_k / robot's S_k",
    "hole_angle": "hole-angle offset of the model [rad]",
    "tau": "motor lag time constant tau [s]",
}
_TITLES = {
    "d": "wrong hole radius d",
    "length": "wrong segment lengths",
    "hole_angle": "wrong hole angles",
    "tau": "unmodelled motor lag",
}
_STABLE, _UNSTABLE = "tab:green", "tab:red"


def _range_axes(ax, r) -> None:
    """Stability measure over one error, the limit, the stable interval, the runs."""
    values = np.array([v for v, _ in r.scan])
    measure = np.array([m for _, m in r.scan])
    limit = 1.0 if r.dt else 0.0
    ax.plot(values, measure, "o-", color="tab:blue", ms=3, label="linearization (scan, brentq)")
    ax.axhline(limit, color="k", lw=0.8, ls="--", label=f"stability limit ({limit:g})")
    ax.axvspan(r.lower, r.upper, color=_STABLE, alpha=0.12, label="stable range found")
    ax.axvline(r.nominal, color="0.4", lw=0.8, ls=":", label="no error")
    for run in r.runs:
        ax.plot(
            run.value,
            run.measure,
            "o" if run.stable_in_simulation else "X",
            color=_STABLE if run.stable_in_simulation else _UNSTABLE,
            ms=7,
            mfc="none" if run.stable_in_simulation else None,
        )
    ax.plot([], [], "o", color=_STABLE, mfc="none", label="simulated: decays")
    ax.plot([], [], "X", color=_UNSTABLE, label="simulated: grows")
    if r.kind in ("d", "length") or (r.kind == "tau" and np.all(values[values > 0] > 0)):
        ax.set_xscale("symlog" if r.kind == "tau" else "log", **_symlog(r.kind))
    ax.set_xlabel(_LABELS[r.kind])
    ax.set_ylabel("spectral radius |z|" if r.dt else "largest real part [1/s]")
    ax.set_title(_TITLES[r.kind])
    ax.grid(alpha=0.3)


def _symlog(kind: str) -> dict:
    return {"linthresh": 1e-3} if kind == "tau" else {}


def _grid(n: int):
    """A figure with one panel per range, two to a row; panels past ``n`` hidden."""
    cols = min(2, n)
    rows = math.ceil(n / cols)
    fig = new_figure(width=7.0, height=2.6 * rows + 0.6, layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes


def robustness_ranges_figure(study):
    """Stability measure over each model error, with the stable range and the runs.

    Parameters
    ----------
    study : tdcr_sys.stability.robustness.RobustnessStudy
        The result.
    """
    kinds = list(study.ranges)
    fig, axes = _grid(len(kinds))
    for ax, kind in zip(axes, kinds):
        _range_axes(ax, study.ranges[kind])
    axes[0].legend(loc="best", fontsize="small")
    where = f"discrete loop, dt = {study.dt:g} s" if study.dt else "continuous loop"
    fig.suptitle(
        f"Stable ranges of model errors in the controller\n({where}, Kp = {study.kp:g} 1/s, "
        f"k0 = {study.k0:g} 1/s)"
    )
    return fig


def robustness_runs_figure(study):
    """Configuration deviation of the confirmation runs, nonlinear and linearized.

    Parameters
    ----------
    study : tdcr_sys.stability.robustness.RobustnessStudy
        The result.
    """
    kinds = list(study.ranges)
    fig, axes = _grid(len(kinds))
    for ax, kind in zip(axes, kinds):
        r = study.ranges[kind]
        for i, run in enumerate(r.runs):
            color = f"C{i}"
            label = f"{kind} = {run.value:.4g}"
            ax.semilogy(run.time, run.deviation, "-", color=color, label=f"{label}: nonlinear")
            ax.semilogy(run.time, run.linear_deviation, "--", color=color, label="linearized")
        if r.runs:
            # An unstable linearized run grows without bound (to 1e150 and
            # more): the axis follows the nonlinear runs, which stay bounded.
            peak = max(float(np.max(run.deviation)) for run in r.runs)
            low = min(float(np.min(run.deviation[run.deviation > 0])) for run in r.runs)
            ax.set_ylim(max(0.5 * low, 1e-8 * peak), 10.0 * peak)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("|psi - psi_eq| [rad]")
        ax.set_title(_TITLES[kind])
        ax.grid(alpha=0.3, which="both")
        if r.runs:
            ax.legend(loc="best", fontsize="x-small")
    fig.suptitle(
        "Confirmation runs from a 0.01 mm tip offset\n(solid: nonlinear loop, dashed: "
        "linearized, clipped at 10x the nonlinear peak)"
    )
    return fig


def _response_axes(ax, r) -> None:
    """Norm of the compared signal at each limit offset, nonlinear and linearized."""
    unit = "mm" if r.kind == "tip" else "rad"
    name = "|e|" if r.kind == "tip" else "|psi - psi_eq|"
    for i, run in enumerate(r.runs):
        color = f"C{i}"
        ax.plot(
            run.time,
            np.linalg.norm(run.nonlinear, axis=0),
            "-",
            color=color,
            label=f"{run.offset:.3g} {unit} ({100 * run.disagreement:.2g} % off): nonlinear",
        )
        ax.plot(run.time, np.linalg.norm(run.linear, axis=0), "--", color=color, label="linearized")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{name} [{unit}]")
    what = "tip offset" if r.kind == "tip" else "null-space offset"
    ax.set_title(f"{what}: responses")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="x-small")


def _disagreement_axes(ax, r) -> None:
    """Disagreement over the offset, the levels and the offsets found."""
    offsets = np.array([a for a, _ in r.scan])
    dis = np.array([d for _, d in r.scan])
    ax.loglog(offsets, 100 * dis, "o-", ms=3, color="tab:blue", label="runs (scan and brentq)")
    for i, (lv, offset) in enumerate(r.limits.items()):
        ax.axhline(100 * lv, color=f"C{i + 1}", lw=0.8, ls="--", label=f"{100 * lv:g} % level")
        if not r.open[lv]:
            ax.axvline(offset, color=f"C{i + 1}", lw=0.8, label=f"{offset:.3g} {r.unit}")
    ax.set_xlabel(f"offset [{r.unit}]")
    ax.set_ylabel("max |y_nl - y_lin| / max |y_lin| [%]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize="x-small")


def agreement_figure(study):
    """Linear versus nonlinear responses and the disagreement over the offset.

    Parameters
    ----------
    study : tdcr_sys.stability.agreement.AgreementStudy
        The result.
    """
    kinds = list(study.ranges)
    fig = new_figure(width=7.0, height=5.4, layout="constrained")
    axes = fig.subplots(2, len(kinds), squeeze=False)
    for j, kind in enumerate(kinds):
        _response_axes(axes[0, j], study.ranges[kind])
        _disagreement_axes(axes[1, j], study.ranges[kind])
    where = f"discrete loop, dt = {study.dt:g} s" if study.dt else "continuous loop"
    fig.suptitle(f"Linearized versus nonlinear loop ({where}, Kp = {study.kp:g} 1/s)")
    return fig
