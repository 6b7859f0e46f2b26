"""The eigenvalues of the loop through each plant (:mod:`tdcr_sys.stability.plants`).

Draws given numbers only.
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.plotting.style import COLUMN_IN, PER_S, legend_below, new_figure

__all__ = ["eigenvalue_figure"]

_MARKERS = ("o", "x", "s", "^", "D", "v")
_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def eigenvalue_figure(labels, eigenvalues, dt: float = 0.0):
    """The eigenvalues of each loop in one complex plane.

    Parameters
    ----------
    labels : sequence of str
        The plants, in the order of ``eigenvalues``.
    eigenvalues : sequence of ndarray (complex)
        Per plant, 1/s (continuous) or multipliers z (discrete).
    dt : float, optional
        0 for the continuous loop, else the sample time, s.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(COLUMN_IN, 3.4, layout="constrained")
    ax = fig.add_subplot()
    handles = []
    for k, (label, ev) in enumerate(zip(labels, eigenvalues)):
        ev = np.asarray(ev, dtype=complex)
        (h,) = ax.plot(
            ev.real,
            ev.imag,
            _MARKERS[k % len(_MARKERS)],
            color=_COLORS[k % len(_COLORS)],
            mfc="none",
            ms=6 + 2 * (k == 0),
            label=label,
        )
        handles.append(h)
    if dt:
        theta = np.linspace(0.0, 2.0 * np.pi, 200)
        ax.plot(np.cos(theta), np.sin(theta), color="0.6", lw=0.6, zorder=0)
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
    else:
        ax.axvline(0.0, color="0.6", lw=0.6, zorder=0)
        ax.set_xlabel(f"Re s [{PER_S}]")
        ax.set_ylabel(f"Im s [{PER_S}]")
    ax.set_title("loop eigenvalues by plant")
    legend_below(fig, handles, ncol=1)
    return fig
