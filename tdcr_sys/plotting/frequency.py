"""Figures of the frequency analysis: singular values, Bode and Nyquist plots per cut.

:class:`tdcr_sys.stability.frequency.FrequencyAnalysis` hands off to
:func:`plot_frequency` through its ``.plot(folder)`` method.  The curves are
drawn by python-control's own ``ct.singular_values_plot``, ``ct.bode_plot``
and ``ct.nyquist_plot`` into axes of a :func:`tdcr_sys.plotting.style.new_figure`
(never pyplot: every call gets ``ax=`` and ``title=False``, since
python-control's own titles call ``pyplot.tight_layout``).
"""

from __future__ import annotations

import math
import warnings
from contextlib import contextmanager
from pathlib import Path

import control as ct
import numpy as np

from tdcr_sys.plotting.style import PAGE_IN, new_figure, save_formats
from tdcr_sys.stability import mimo
from tdcr_sys.stability.linear import output_rows

__all__ = [
    "plot_frequency",
    "plot_singular_values",
    "plot_channels_bode",
    "plot_channels_nyquist",
    "plot_disturbance_response",
]

_SYSTEM_STYLE = {"L": "tab:blue", "S": "tab:red", "T": "tab:green"}
_CHANNEL_LIMIT = 9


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


def plot_singular_values(cm, stem, formats=("png",), dpi: int | None = None) -> list[Path]:
    """Singular values of L, S and T at one cut over frequency.

    Parameters
    ----------
    cm : tdcr_sys.stability.frequency.CutMargins
        Margins of one cut (holds L, S and T).
    stem : str or Path
        File name without suffix (its folder must exist).
    formats : sequence of str, optional
        Formats to write, of ``tdcr_sys.plotting.style.FORMATS``.
    dpi : int, optional
        Resolution of PNG files, dots per inch (None: the house default).

    Returns
    -------
    list of Path
        The files written, one per format.
    """
    fig = new_figure(width=PAGE_IN, height=3.6, layout="constrained")
    ax = fig.subplots(1, 1)
    lt = cm.transfer
    omega = cm.omega
    with _quiet():
        for key, sys in (("L", lt.L), ("S", lt.S), ("T", lt.T)):
            resp = ct.singular_values_response(sys, omega)
            ct.singular_values_plot(
                resp, ax=ax, title=False, color=_SYSTEM_STYLE[key], label=f"sigma({key})"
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
    hidden = _sigma_limits(ax, [lt.L, lt.S, lt.T], omega)
    ax.set_title(
        _title(cm)
        + "\nsingular values of L, S = (I + L)^-1 and T = L (I + L)^-1"
        + (f"\n{hidden}" if hidden else "")
    )
    _legend_once(ax)
    return save_formats(fig, stem, formats, dpi)


def _sigma_limits(ax, systems, omega) -> str:
    """Keep the exact zeros (central-difference noise, ~1e-12) off the axis; say so."""
    sv = np.concatenate(
        [np.linalg.svd(mimo.response(s, omega), compute_uv=False).ravel() for s in systems]
    )
    floor = 1e-8 * float(sv.max())
    shown = sv[sv > floor]
    ax.set_ylim(0.3 * float(shown.min()), 3.0 * float(shown.max()))
    mid = float(omega[len(omega) // 2])
    n_zero = int(np.sum(np.linalg.svd(mimo.evaluate(systems[0], mid), compute_uv=False) <= floor))
    if n_zero:
        return f"({n_zero} singular values of L and T are 0, the common mode: not drawn)"
    return ""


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


def _channel_systems(cm) -> tuple[list, list]:
    lt = cm.transfer
    n = min(lt.L.ninputs, _CHANNEL_LIMIT)
    systems = [mimo.minimal_siso(mimo.loop_at_a_time(lt.L, i)) for i in range(n)]
    return systems, lt.channels[:n]


def plot_channels_bode(cm, stem, formats=("png",), dpi: int | None = None) -> list[Path]:
    """Bode plot of each channel's loop transfer with the other channels closed.

    Parameters
    ----------
    cm : tdcr_sys.stability.frequency.CutMargins
        Margins of one cut.
    stem : str or Path
        File name without suffix (its folder must exist).
    formats : sequence of str, optional
        Formats to write, of ``tdcr_sys.plotting.style.FORMATS``.
    dpi : int, optional
        Resolution of PNG files, dots per inch (None: the house default).

    Returns
    -------
    list of Path
        The files written, one per format.
    """
    systems, names = _channel_systems(cm)
    fig = new_figure(width=PAGE_IN, height=5.0, layout="constrained")
    axes = fig.subplots(2, 1, sharex=True, squeeze=False)
    with _quiet():
        resp = [ct.frequency_response(s, cm.omega) for s in systems]
        ct.bode_plot(resp, ax=axes, title=False, dB=True, label=names, legend_loc="lower left")
    axes[0, 0].axhline(0.0, color="k", lw=0.6)
    axes[1, 0].axhline(-180.0, color="k", lw=0.6)
    axes[0, 0].set_ylabel("|l_i| [dB]")
    axes[1, 0].set_ylabel("phase of l_i [deg]")
    axes[1, 0].set_xlabel("frequency [rad/s]")
    pm = min(c["phase_margin_deg"] for c in cm.channels if c["phase_margin_deg"] is not None)
    axes[0, 0].set_title(
        _title(cm) + f"\nl_i: channel i broken, the others closed; smallest PM {pm:.2f} deg"
    )
    return save_formats(fig, stem, formats, dpi)


def plot_channels_nyquist(cm, stem, formats=("png",), dpi: int | None = None) -> list[Path]:
    """Nyquist plot of each channel's loop transfer with the others closed, and the disk.

    Parameters
    ----------
    cm : tdcr_sys.stability.frequency.CutMargins
        Margins of one cut.
    stem : str or Path
        File name without suffix (its folder must exist).
    formats : sequence of str, optional
        Formats to write, of ``tdcr_sys.plotting.style.FORMATS``.
    dpi : int, optional
        Resolution of PNG files, dots per inch (None: the house default).

    Returns
    -------
    list of Path
        The files written, one per format.
    """
    systems, names = _channel_systems(cm)
    fig = new_figure(width=PAGE_IN, height=3.4, layout="constrained")
    ax = fig.subplots(1, 1)
    with _quiet():
        ct.nyquist_plot(
            systems,
            omega=cm.omega,
            ax=ax,
            title=False,
            label=names,
            max_curve_magnitude=4,
            warn_encirclements=False,
            warn_nyquist=False,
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
    return save_formats(fig, stem, formats, dpi)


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


def plot_disturbance_response(dr, stem, formats=("png",), dpi: int | None = None) -> list[Path]:
    """Singular values of the disturbance maps to e and to q, with the paper's frequencies.

    Parameters
    ----------
    dr : tdcr_sys.stability.frequency.DisturbanceResponse
        The disturbance response.
    stem : str or Path
        File name without suffix (its folder must exist).
    formats : sequence of str, optional
        Formats to write, of ``tdcr_sys.plotting.style.FORMATS``.
    dpi : int, optional
        Resolution of PNG files, dots per inch (None: the house default).

    Returns
    -------
    list of Path
        The files written, one per format.
    """
    sys = dr.system
    e_rows, q_rows = output_rows(sys, "e", 3), output_rows(sys, "q", sys.ninputs)
    fig = new_figure(width=PAGE_IN, height=3.6, layout="constrained")
    ax = fig.subplots(1, 1)
    with _quiet():
        for rows, color, label in (
            (e_rows, "tab:blue", "sigma(delta -> e), mm per mm/s"),
            (q_rows, "tab:orange", "sigma(delta -> q), mm per mm/s"),
        ):
            part = ct.ss(sys.A, sys.B, sys.C[rows], sys.D[rows], sys.dt)
            resp = ct.singular_values_response(part, dr.omega)
            ct.singular_values_plot(resp, ax=ax, title=False, color=color, label=label)
    for g in dr.gains:
        ax.axvline(g["omega_rad_s"], color="k", ls=":", lw=0.8)
        ax.annotate(
            f"{g['omega_rad_s']:.3g} rad/s", (g["omega_rad_s"], 1.0), rotation=90, fontsize=7
        )
    ax.plot(
        dr.omega,
        (1 - dr.compensation) / dr.omega,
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
    return save_formats(fig, stem, formats, dpi)


def plot_frequency(fa, folder, formats=("png",), dpi: int | None = None) -> list[Path]:
    """All plots of a frequency analysis into ``folder``; return the files.

    Per loop cut ``frequency_<cut>_sigma``, ``_bode`` and ``_nyquist``; for
    the disturbance ``frequency_disturbance``; one file per format each.

    Parameters
    ----------
    fa : tdcr_sys.stability.frequency.FrequencyAnalysis
        The analysis.
    folder : str or Path
        An existing folder.
    formats : sequence of str, optional
        Formats to write, of ``tdcr_sys.plotting.style.FORMATS``.
    dpi : int, optional
        Resolution of PNG files, dots per inch (None: the house default).
    """
    folder = Path(folder)
    out = []
    for name, res in fa.cuts.items():
        if name == "disturbance":
            out += plot_disturbance_response(res, folder / "frequency_disturbance", formats, dpi)
            continue
        stem = folder / f"frequency_{name}"
        out += plot_singular_values(res, f"{stem}_sigma", formats, dpi)
        out += plot_channels_bode(res, f"{stem}_bode", formats, dpi)
        out += plot_channels_nyquist(res, f"{stem}_nyquist", formats, dpi)
    return out
