"""Figures of the frequency analysis: singular values, Bode and Nyquist plots per cut.

:meth:`tdcr_sys.stability.frequency.FrequencyAnalysis.figures` hands each
cut's numbers (``curves``, computed by the result: singular values, each
channel's magnitude and phase, its Nyquist curve) to these functions,
which draw them with matplotlib's ``Figure`` API
(:func:`tdcr_sys.plotting.style.new_figure`, no pyplot).  Channels whose
curves coincide (the three task axes of the ``v_cmd`` cut) are drawn once
and named together.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.labels import channel_label
from tdcr_sys.plotting.style import (
    PAGE_IN,
    legend_below,
    marked_line,
    new_figure,
    plain_ticks,
    styled,
)

__all__ = [
    "sigma_figure",
    "bode_figure",
    "nyquist_figure",
    "frequency_disturbance_figure",
]

_SYSTEM_STYLE = {"L": "tab:blue", "S": "tab:red", "T": "tab:green"}
_SYSTEM_TEXT = {
    "L": "$\\sigma(L)$",
    "S": "$\\sigma(S)$, $S = (I + L)^{-1}$",
    "T": "$\\sigma(T)$, $T = L\\,(I + L)^{-1}$",
}
_CUT_TEXT = {"v_cmd": "$v_{cmd}$", "motor": "the motors"}


def _where(dt: float) -> str:
    return f"discrete loop, $\\Delta t$ = {dt:g} s" if dt else "continuous loop"


def _title(cm) -> str:
    return f"loop cut at {_CUT_TEXT.get(cm.cut, cm.cut)} ({_where(cm.dt)})"


def _nyquist_line(ax, w_nyquist) -> None:
    """The Nyquist frequency pi/dt of a discrete loop, where its response ends."""
    if w_nyquist is not None:
        ax.axvline(
            w_nyquist, color="0.4", ls=":", lw=0.8, label="Nyquist frequency $\\pi/\\Delta t$"
        )


def _handles(ax) -> list:
    """The labelled lines of an axes, one per label."""
    seen = {}
    for h in ax.get_lines():
        lab = h.get_label()
        if not lab.startswith("_"):
            seen.setdefault(lab, h)
    return list(seen.values())


def _groups(curves) -> list[tuple[list[int], str]]:
    """Channels whose Bode curves coincide, with their joint label."""
    groups: list[list[int]] = []
    for i, b in enumerate(curves["bode"]):
        for g in groups:
            ref = curves["bode"][g[0]]
            if np.allclose(b["magnitude_db"], ref["magnitude_db"], atol=1e-6) and np.allclose(
                b["phase_deg"], ref["phase_deg"], atol=1e-6
            ):
                g.append(i)
                break
        else:
            groups.append([i])
    names = curves["channel_names"]
    out = []
    for g in groups:
        text = ", ".join(channel_label(names[i]) for i in g)
        out.append((g, text + (" (equal)" if len(g) > 1 else "")))
    return out


@styled
def sigma_figure(cm):
    """Singular values of L, S and T at one cut over frequency.

    Parameters
    ----------
    cm : tdcr_sys.stability.frequency.CutMargins
        Margins of one cut (its ``curves`` and ``mimo`` are drawn).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.lines import Line2D

    curves = cm.curves
    omega = curves["omega"]
    fig = new_figure(PAGE_IN, 3.6, layout="constrained")
    ax = fig.subplots()
    for key in "LST":
        for i, row in enumerate(curves["sigma"][key]):
            ax.loglog(
                omega, row, color=_SYSTEM_STYLE[key], label=_SYSTEM_TEXT[key] if i == 0 else None
            )
    sim = cm.mimo
    # a marker at the peak, not a line across: S runs near 1 over decades
    ax.plot(
        [sim["S_peak_rad_s"]],
        [sim["S_inf"]],
        "o",
        color="tab:red",
        mfc="none",
        ms=7,
        label=f"$\\|S\\|_\\infty$ = {sim['S_inf']:.4g} at {sim['S_peak_rad_s']:.4g} rad/s",
    )
    _nyquist_line(ax, curves["nyquist_frequency"])
    ax.set_ylim(*curves["sigma_ylim"])
    ax.set_xlabel("frequency $\\omega$ [rad/s]")
    ax.set_ylabel("singular value [factor]")
    ax.set_title(_title(cm) + "\nsingular values of $L$, $S$ and $T$")
    ax.grid(True, which="major")
    handles = _handles(ax)
    n_zero = curves["zero_singular_values"]
    if n_zero:
        note = f"{n_zero} singular values of $L$ and $T$ are 0 (the common mode): not drawn"
        handles.append(Line2D([], [], ls="none", label=note))
    legend_below(fig, handles, ncol=2)
    plain_ticks(fig)
    return fig


@styled
def bode_figure(cm):
    """Bode plot of each channel's loop transfer with the other channels closed.

    Parameters
    ----------
    cm : tdcr_sys.stability.frequency.CutMargins
        Margins of one cut (its ``curves`` and ``channels`` are drawn).

    Returns
    -------
    matplotlib.figure.Figure
    """
    curves = cm.curves
    omega = curves["omega"]
    fig = new_figure(PAGE_IN, 5.0, layout="constrained")
    mag, phase = fig.subplots(2, 1, sharex=True)
    for n, (group, text) in enumerate(_groups(curves)):
        b = curves["bode"][group[0]]
        color = f"C{n % 10}"
        mag.semilogx(omega, b["magnitude_db"], color=color, label=text)
        phase.semilogx(omega, b["phase_deg"], color=color, label=text)
    mag.axhline(0.0, color="k", lw=0.6)
    phase.axhline(-180.0, color="k", lw=0.6)
    for ax in (mag, phase):
        _nyquist_line(ax, curves["nyquist_frequency"])
        ax.grid(True, which="major")
    mag.set_ylabel("$|l_i|$ [dB]")
    phase.set_ylabel("phase of $l_i$ [deg]")
    phase.set_xlabel("frequency $\\omega$ [rad/s]")
    margins = [c["phase_margin_deg"] for c in cm.channels if c["phase_margin_deg"] is not None]
    pm = f"; smallest phase margin {min(margins):.2f} deg" if margins else ""
    mag.set_title(_title(cm) + f"\n$l_i$: channel $i$ broken, the others closed{pm}")
    legend_below(fig, _handles(mag), ncol=4)
    plain_ticks(fig)
    return fig


def _nyquist_limits(ax):
    """Frame the curves and the critical point -1 with its circle, at most +-5."""
    xs, ys = [-2.0], [-1.0, 1.0]
    for line in ax.get_lines():
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        keep = np.isfinite(x) & np.isfinite(y)
        if keep.any():
            xs += [float(np.min(x[keep])), float(np.max(x[keep]))]
            ys += [float(np.min(y[keep])), float(np.max(y[keep]))]
    lo_x, hi_x = max(min(xs), -5.0), min(max(xs), 5.0)
    lo_y, hi_y = max(min(ys), -5.0), min(max(ys), 5.0)
    pad = 0.1 * max(hi_x - lo_x, hi_y - lo_y)
    ax.set_xlim(lo_x - pad, hi_x + pad)
    ax.set_ylim(lo_y - pad, hi_y + pad)


@styled
def nyquist_figure(cm):
    """Nyquist plot of each channel's loop transfer with the others closed, and the disk.

    Parameters
    ----------
    cm : tdcr_sys.stability.frequency.CutMargins
        Margins of one cut (its ``curves`` and ``mimo`` are drawn).

    Returns
    -------
    matplotlib.figure.Figure
    """
    curves = cm.curves
    # the plane has equal scales: a page-wide figure would be mostly margin
    fig = new_figure(5.0, 4.4, layout="constrained")
    ax = fig.subplots()
    for n, (group, text) in enumerate(_groups(curves)):
        h = curves["nyquist"][group[0]]
        color = f"C{n % 10}"
        ax.plot(h.real, h.imag, color=color, label=text)
        # the negative frequencies: the mirror image, thinner
        ax.plot(h.real, -h.imag, color=color, lw=0.6, ls="--")
    alpha = cm.mimo["min_sigma_I_plus_L"]
    th = np.linspace(0, 2 * math.pi, 300)
    ax.plot(
        -1 + alpha * np.cos(th),
        alpha * np.sin(th),
        color="tab:red",
        ls="-.",
        lw=0.8,
        label=f"$|1 + l|$ = min $\\sigma(I + L)$ = {alpha:.3g}",
    )
    ax.plot([-1.0], [0.0], "+", color="tab:red", ms=8, mew=1.2, label="critical point $-1$")
    arg = "e^{j\\omega\\Delta t}" if cm.dt else "j\\omega"
    ax.set_xlabel(f"Re $l_i({arg})$")
    ax.set_ylabel(f"Im $l_i({arg})$")
    _nyquist_limits(ax)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True)
    ax.set_title(
        _title(cm) + "\n$l_i$: channel $i$ broken, the others closed (dashed: $\\omega < 0$)"
    )
    legend_below(fig, _handles(ax), ncol=3)
    plain_ticks(fig)
    return fig


@styled
def frequency_disturbance_figure(dr):
    """Singular values of the disturbance maps to e and to q, with the paper's frequencies.

    Parameters
    ----------
    dr : tdcr_sys.stability.frequency.DisturbanceResponse
        The disturbance response (its ``curves`` and ``gains`` are drawn).

    Returns
    -------
    matplotlib.figure.Figure
    """
    curves = dr.curves
    omega = curves["omega"]
    fig = new_figure(PAGE_IN, 3.8, layout="constrained")
    ax = fig.subplots()
    for key, color, text in (
        ("e", "tab:blue", "$\\sigma(\\delta \\to e)$"),
        ("q", "tab:orange", "$\\sigma(\\delta \\to q)$"),
    ):
        for i, row in enumerate(curves[key]):
            ax.loglog(omega, row, color=color, label=text if i == 0 else None)
    ax.loglog(
        omega,
        curves["integrator"],
        color="k",
        lw=0.6,
        ls="--",
        label="$(1 - c)/\\omega$: the common-mode integrator",
    )
    for g in dr.gains:
        w = g["omega_rad_s"]
        marked_line(ax, w, f"{w:.3g} rad/s", color="k", ls=":", lw=0.8)
    _nyquist_line(ax, curves["nyquist_frequency"])
    ax.set_xlabel("frequency $\\omega$ [rad/s]")
    ax.set_ylabel("gain [mm per mm/s]")
    where = f"$\\Delta t$ = {dr.dt:g} s" if dr.dt else "continuous"
    ax.set_title(
        f"disturbance $\\delta$ to tip error $e$ and tendon lengths $q$ ({where}, "
        f"$c$ = {dr.compensation:g})\ndotted: the paper's disturbance frequencies"
    )
    ax.grid(True, which="major")
    legend_below(fig, _handles(ax), ncol=2)
    plain_ticks(fig)
    return fig
