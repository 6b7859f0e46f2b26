"""Figures of the frequency analysis: singular values, Bode and Nyquist plots per cut.

:meth:`tdcr_sys.stability.frequency.FrequencyAnalysis.figures` hands each
cut's numbers (``curves``, computed by the result) to these functions.  The
responses come from python-control and are drawn by their own ``plot``
methods into axes of a :func:`tdcr_sys.plotting.style.new_figure` (never
pyplot: every call gets ``ax=`` and ``title=False``, since python-control's
own titles call ``pyplot.tight_layout``).
"""

from __future__ import annotations

import math
import warnings
from contextlib import contextmanager

import numpy as np

from tdcr_sys.plotting.style import PAGE_IN, new_figure

__all__ = [
    "sigma_figure",
    "bode_figure",
    "nyquist_figure",
    "frequency_disturbance_figure",
]

_SYSTEM_STYLE = {"L": "tab:blue", "S": "tab:red", "T": "tab:green"}


@contextmanager
def _quiet():
    """Silence python-control's warnings while it draws.

    It warns about frequencies it extends on its own and about the
    encirclement count of integrators at s = 0; neither changes the curves.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _title(cm) -> str:
    where = f"discrete loop, dt = {cm.dt:g} s" if cm.dt else "continuous loop"
    return f"loop cut at {cm.cut} ({where})"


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
    fig = new_figure(width=PAGE_IN, height=3.6, layout="constrained")
    ax = fig.subplots(1, 1)
    curves = cm.curves
    with _quiet():
        for key in "LST":
            curves["sigma"][key].plot(
                ax=ax, title=False, color=_SYSTEM_STYLE[key], label=f"sigma({key})"
            )
    sim = cm.mimo
    ax.axhline(
        sim["S_inf"],
        color="tab:red",
        ls=":",
        lw=0.8,
        label=f"||S||inf = {sim['S_inf']:.4g} at {sim['S_peak_rad_s']:.4g} rad/s",
    )
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("singular value [factor]")
    ax.set_ylim(*curves["sigma_ylim"])
    n_zero = curves["zero_singular_values"]
    hidden = (
        f"({n_zero} singular values of L and T are 0, the common mode: not drawn)" if n_zero else ""
    )
    ax.set_title(
        _title(cm)
        + "\nsingular values of L, S = (I + L)^-1 and T = L (I + L)^-1"
        + (f"\n{hidden}" if hidden else "")
    )
    _legend_once(ax)
    return fig


def _legend_once(ax, outside: bool = False):
    """One legend entry per label (python-control draws one line per singular value)."""
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels):
        if not lab.startswith("_") and lab not in seen:
            seen[lab] = h
    if not seen:
        return
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    if outside:
        ax.legend(
            list(seen.values()),
            list(seen.keys()),
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            fontsize="small",
        )
    else:
        ax.legend(list(seen.values()), list(seen.keys()), loc="best")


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
    fig = new_figure(width=PAGE_IN, height=5.0, layout="constrained")
    axes = fig.subplots(2, 1, sharex=True, squeeze=False)
    with _quiet():
        curves["bode"].plot(
            ax=axes, title=False, dB=True, label=curves["channel_names"], legend_loc="lower left"
        )
    axes[0, 0].axhline(0.0, color="k", lw=0.6)
    axes[1, 0].axhline(-180.0, color="k", lw=0.6)
    axes[0, 0].set_ylabel("|l_i| [dB]")
    axes[1, 0].set_ylabel("phase of l_i [deg]")
    axes[1, 0].set_xlabel("frequency [rad/s]")
    pm = min(c["phase_margin_deg"] for c in cm.channels if c["phase_margin_deg"] is not None)
    axes[0, 0].set_title(
        _title(cm) + f"\nl_i: channel i broken, the others closed; smallest PM {pm:.2f} deg"
    )
    return fig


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
    fig = new_figure(width=PAGE_IN, height=3.4, layout="constrained")
    ax = fig.subplots(1, 1)
    with _quiet():
        curves["nyquist"].plot(
            ax=ax, title=False, label=curves["channel_names"], max_curve_magnitude=4
        )
    alpha = cm.mimo["min_sigma_I_plus_L"]
    th = np.linspace(0, 2 * math.pi, 300)
    ax.plot(
        -1 + alpha * np.cos(th),
        alpha * np.sin(th),
        color="tab:red",
        ls="--",
        lw=0.8,
        label=f"|1 + l| = min sigma(I + L) = {alpha:.3g}",
    )
    ax.set_xlabel("Re l_i(j omega)")
    ax.set_ylabel("Im l_i(j omega)")
    _nyquist_limits(ax)
    ax.set_aspect("equal", adjustable="box")
    ax.set_title(_title(cm) + "\nl_i: channel i broken, the others closed (dashed: omega < 0)")
    _legend_once(ax, outside=True)
    return fig


def _nyquist_limits(ax):
    """Frame the curves and the critical point -1 with its circle."""
    xs, ys = [-2.0], [-1.0, 1.0]
    for line in ax.get_lines():
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        if x.size:
            xs += [float(np.nanmin(x)), float(np.nanmax(x))]
            ys += [float(np.nanmin(y)), float(np.nanmax(y))]
    pad = 0.1 * max(max(xs) - min(xs), max(ys) - min(ys))
    ax.set_xlim(max(min(xs), -5.0) - pad, min(max(xs), 5.0) + pad)
    ax.set_ylim(max(min(ys), -5.0) - pad, min(max(ys), 5.0) + pad)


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
    fig = new_figure(width=PAGE_IN, height=3.6, layout="constrained")
    ax = fig.subplots(1, 1)
    with _quiet():
        for key, color, label in (
            ("e", "tab:blue", "sigma(delta -> e), mm per mm/s"),
            ("q", "tab:orange", "sigma(delta -> q), mm per mm/s"),
        ):
            curves[key].plot(ax=ax, title=False, color=color, label=label)
    for g in dr.gains:
        ax.axvline(g["omega_rad_s"], color="k", ls=":", lw=0.8)
        ax.annotate(
            f"{g['omega_rad_s']:.3g} rad/s", (g["omega_rad_s"], 1.0), rotation=90, fontsize=7
        )
    ax.plot(
        dr.omega,
        curves["integrator"],
        color="k",
        lw=0.6,
        ls="--",
        label="(1 - c)/omega: the common-mode integrator",
    )
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("gain [mm per mm/s]")
    where = f"dt = {dr.dt:g} s" if dr.dt else "continuous"
    ax.set_title(
        f"disturbance delta to tip error e and tendon lengths q ({where}, c = "
        f"{dr.compensation:g})\ndotted: the paper's disturbance frequencies"
    )
    _legend_once(ax)
    return fig
