"""Figures of the robustness and linear-versus-nonlinear agreement analyses.

:class:`tdcr_sys.stability.robustness.RobustnessStudy` and
:class:`tdcr_sys.stability.agreement.AgreementStudy` hand their numbers to
these functions through their ``figures()`` methods.  Matplotlib's
``Figure`` API only (:func:`tdcr_sys.plotting.style.new_figure`).  Where the
linearized loop and the nonlinear one agree, their curves lie on each
other: the linearized one is drawn as hollow markers on the nonlinear line.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.style import (
    COLUMN_IN,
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
    "robustness_ranges_figure",
    "robustness_runs_figure",
    "agreement_figure",
]

_LABELS = {
    "d": "model's $d$ / robot's $d$",
    "length": "model's $S_k$ / robot's $S_k$",
    "hole_angle": "hole-angle offset of the model [rad]",
    "tau": "motor lag time constant $\\tau$ [s]",
}
_TITLES = {
    "d": "wrong hole radius $d$",
    "length": "wrong segment lengths",
    "hole_angle": "wrong hole angles",
    "tau": "unmodelled motor lag",
}
_STABLE, _UNSTABLE = "tab:green", "tab:red"


def _value(kind: str, v: float) -> str:
    """A model error's value with its unit (the run's name in a legend)."""
    if kind == "d":
        return f"$d$ \u00d7 {v:.3g}"
    if kind == "length":
        return f"$S_k$ \u00d7 {v:.3g}"
    if kind == "hole_angle":
        return f"hole angles {v:+.3g} rad".replace("-", "\u2212")
    return f"$\\tau$ = {v:.3g} s"


def _loop(dt: float, kp: float, k0: float | None = None) -> str:
    where = f"discrete loop, $\\Delta t$ = {dt:g} s" if dt else "continuous loop"
    gains = f"$K_p$ = {kp:g} {PER_S}" + ("" if k0 is None else f", $k_0$ = {k0:g} {PER_S}")
    return f"{where}, {gains}"


def _linear_marks(n: int) -> dict:
    """Hollow markers about a dozen times along a run: the linearized loop's curve."""
    return {"ls": "none", "marker": "o", "mfc": "none", "ms": 4, "markevery": max(1, n // 12)}


def _handles(*axes) -> list:
    seen = {}
    for ax in axes:
        for h in list(ax.get_lines()) + list(ax.patches):
            if not h.get_label().startswith("_"):
                seen.setdefault(h.get_label(), h)
    return list(seen.values())


def _range_axes(ax, r) -> None:
    """Stability measure over one error, the limit, the stable interval, the runs."""
    values = np.array([v for v, _ in r.scan])
    # |z| - 1 (or the real part) on a symlog axis: a margin of 5e-4 is seen
    limit = 1.0 if r.dt else 0.0
    measure = np.array([m for _, m in r.scan]) - limit
    ax.plot(values, measure, "o-", color="tab:blue", ms=3, label="linearization (scan, brentq)")
    ax.axhline(0.0, color="k", lw=0.8, ls="--", label="stability limit")
    ax.axvspan(r.lower, r.upper, color=_STABLE, alpha=0.12, label="stable range found")
    ax.axvline(r.nominal, color="0.4", lw=0.8, ls=":", label="no error")
    runs = [run.measure - limit for run in r.runs]
    for run, y in zip(r.runs, runs):
        ax.plot(
            run.value,
            y,
            "o" if run.stable_in_simulation else "X",
            color=_STABLE if run.stable_in_simulation else _UNSTABLE,
            ms=7,
            mfc="none" if run.stable_in_simulation else None,
        )
    ax.plot([], [], "o", color=_STABLE, mfc="none", ls="none", label="simulated: decays")
    ax.plot([], [], "X", color=_UNSTABLE, ls="none", label="simulated: grows")
    if r.kind in ("d", "length") or (r.kind == "tau" and np.all(values[values > 0] > 0)):
        ax.set_xscale("symlog" if r.kind == "tau" else "log", **_symlog(r.kind))
    symlog_axis(ax, np.concatenate([measure, runs]))
    ax.set_xlabel(_LABELS[r.kind])
    ax.set_ylabel("spectral radius \u2212 1" if r.dt else f"largest real part [{PER_S}]")
    ax.set_title(_TITLES[r.kind])
    ax.grid(alpha=0.3)


def _symlog(kind: str) -> dict:
    return {"linthresh": 1e-3} if kind == "tau" else {}


def _shape(n: int) -> tuple[int, int]:
    """Rows and columns for ``n`` panels without an empty place (up to three in a row)."""
    cols = n if n <= 3 else 2
    return math.ceil(n / cols), cols


@styled
def robustness_ranges_figure(study):
    """Stability measure over each model error, with the stable range and the runs.

    Parameters
    ----------
    study : tdcr_sys.stability.robustness.RobustnessStudy
        The result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    kinds = list(study.ranges)
    rows, cols = _shape(len(kinds))
    fig = new_figure(min(PAGE_IN, COLUMN_IN * cols), 2.6 * rows + 1.2, layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, kind in zip(axes, kinds):
        _range_axes(ax, study.ranges[kind])
    legend_below(fig, _handles(*axes), ncol=3 if cols > 1 else 1)
    fig.suptitle(
        f"stable ranges of model errors in the controller\n({_loop(study.dt, study.kp, study.k0)})"
    )
    plain_ticks(fig)
    return fig


@styled
def robustness_runs_figure(study):
    """Configuration deviation of the confirmation runs, nonlinear and linearized.

    Parameters
    ----------
    study : tdcr_sys.stability.robustness.RobustnessStudy
        The result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.lines import Line2D

    kinds = list(study.ranges)
    rows, cols = _shape(len(kinds))
    fig = new_figure(min(PAGE_IN, COLUMN_IN * cols), 3.0 * rows + 0.6, layout="constrained")
    cells = np.atleast_1d(fig.subfigures(rows, cols, squeeze=False)).ravel()
    for cell, kind in zip(cells, kinds):
        ax = cell.subplots()
        r = study.ranges[kind]
        # An unstable linearized run grows without bound (to 1e150 and more):
        # the axis follows the nonlinear runs, which stay bounded.
        peak = max((float(np.max(run.deviation)) for run in r.runs), default=1.0)
        low = min((float(np.min(run.deviation[run.deviation > 0])) for run in r.runs), default=1e-8)
        bottom = max(0.3 * low, 1e-8 * peak)
        for i, run in enumerate(r.runs):
            color = f"C{i}"
            ax.semilogy(run.time, run.deviation, "-", color=color, label=_value(kind, run.value))
            lin = run.linear_deviation
            # markers only where they are whole inside the axes
            shown = np.where((lin <= 10.0 * peak) & (lin >= 3.0 * bottom), lin, np.nan)
            ax.semilogy(run.time, shown, color=color, **_linear_marks(run.time.size))
        if r.runs:
            ax.set_ylim(bottom, 30.0 * peak)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("$|\\psi - \\psi_{eq}|$ [rad]")
        ax.set_title(_TITLES[kind])
        ax.grid(alpha=0.3, which="major")
        if r.runs:
            text = "linearized loop (up to 10 \u00d7 the nonlinear peak)"
            key = Line2D([], [], color="k", **_linear_marks(1), label=text)
            legend_below(cell, _handles(ax) + [key], ncol=1)
    fig.suptitle("confirmation runs from a 0.01 mm tip offset\n(lines: the nonlinear loop)")
    plain_ticks(fig)
    return fig


def _response_axes(ax, r) -> list:
    """Norm of the compared signal at each limit offset, nonlinear and linearized."""
    from matplotlib.lines import Line2D

    unit = "mm" if r.kind == "tip" else "rad"
    name = "$|e|$" if r.kind == "tip" else "$|\\psi - \\psi_{eq}|$"
    for i, run in enumerate(r.runs):
        color = f"C{i}"
        ax.plot(
            run.time,
            np.linalg.norm(run.nonlinear, axis=0),
            "-",
            color=color,
            label=f"offset {run.offset:.3g} {unit} ({100 * run.disagreement:.2g} % off)",
        )
        ax.plot(
            run.time,
            np.linalg.norm(run.linear, axis=0),
            color=color,
            **_linear_marks(run.time.size),
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{name} [{unit}]")
    what = "tip offset" if r.kind == "tip" else "null-space offset"
    ax.set_title(f"{what}: responses")
    ax.grid(alpha=0.3)
    key = Line2D([], [], color="k", **_linear_marks(1), label="linearized (markers)")
    return _handles(ax) + [key]


def _disagreement_axes(ax, r) -> list:
    """Disagreement over the offset, the levels and the offsets found."""
    offsets = np.array([a for a, _ in r.scan])
    dis = np.array([d for _, d in r.scan])
    ax.loglog(offsets, 100 * dis, "o-", ms=3, color="tab:blue", label="runs (scan and brentq)")
    for i, (lv, offset) in enumerate(r.limits.items()):
        color = f"C{i + 1}"
        ax.axhline(100 * lv, color=color, lw=0.8, ls="--", label=f"{100 * lv:g} % level")
        if not r.open[lv]:
            ax.axvline(offset, color=color, lw=0.8, label=f"reached at {offset:.3g} {r.unit}")
    log_ticks(ax.xaxis)
    log_ticks(ax.yaxis)
    ax.set_xlabel(f"offset [{r.unit}]")
    ax.set_ylabel("$\\max|y_{nl} - y_{lin}| \\,/\\, \\max|y_{lin}|$ [%]")
    ax.grid(alpha=0.3, which="major")
    return _handles(ax)


@styled
def agreement_figure(study):
    """Linear versus nonlinear responses and the disagreement over the offset.

    Parameters
    ----------
    study : tdcr_sys.stability.agreement.AgreementStudy
        The result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    kinds = list(study.ranges)
    fig = new_figure(min(PAGE_IN, COLUMN_IN * len(kinds)), 6.4, layout="constrained")
    cells = fig.subfigures(2, len(kinds), squeeze=False)
    for j, kind in enumerate(kinds):
        top, bottom = cells[0][j], cells[1][j]
        legend_below(top, _response_axes(top.subplots(), study.ranges[kind]), ncol=1)
        legend_below(bottom, _disagreement_axes(bottom.subplots(), study.ranges[kind]), ncol=2)
    fig.suptitle(f"linearized versus nonlinear loop ({_loop(study.dt, study.kp)})")
    plain_ticks(fig)
    return fig
