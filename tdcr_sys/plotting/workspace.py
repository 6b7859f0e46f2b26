"""The figure of the reachable tip directions at a point (:mod:`tdcr_sys.workspace`).

A polar map of the sphere of directions: the angle around is the azimuth
(from +x towards +y), the radius the polar angle from the base's +z axis
(0 deg at the centre: straight up; 90 deg: horizontal; 180 deg at the rim:
straight down).  Draws given numbers only.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.plotting.style import COLUMN_IN, new_figure

__all__ = ["direction_figure"]

_REACHED, _MISSED = "tab:blue", "0.9"
_MARK_COLORS = ("tab:red", "tab:orange", "tab:green", "tab:purple")


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges of evenly spaced centres."""
    step = float(centres[1] - centres[0]) if centres.size > 1 else 1.0
    return np.concatenate([centres - step / 2.0, centres[-1:] + step / 2.0])


def direction_figure(polar_deg, azimuth_deg, reachable, point, marks=()):
    """The reachable directions at ``point`` as a polar map.

    Parameters
    ----------
    polar_deg : array_like, shape (P,)
        Polar angles of the cells' centres, deg from +z (evenly spaced).
    azimuth_deg : array_like, shape (A,)
        Azimuths of the cells' centres, deg (evenly spaced).
    reachable : array_like of bool, shape (P, A)
        Whether each cell's direction is reachable.
    point : sequence of 3 float
        The tip position, mm (for the title).
    marks : sequence of (str, float, float), optional
        ``(label, azimuth_deg, polar_deg)`` of directions to mark.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    polar = np.asarray(polar_deg, dtype=float)
    azimuth = np.asarray(azimuth_deg, dtype=float)
    cells = np.asarray(reachable, dtype=float)
    fig = new_figure(COLUMN_IN, COLUMN_IN + 0.9, layout="constrained")
    ax = fig.add_subplot(projection="polar")
    ax.pcolormesh(
        np.radians(_edges(azimuth)),
        _edges(polar),
        cells,
        cmap=ListedColormap([_MISSED, _REACHED]),
        vmin=0.0,
        vmax=1.0,
        shading="flat",
    )
    ax.set_ylim(0.0, 180.0)
    ax.set_yticks([45.0, 90.0, 135.0])
    ax.set_yticklabels(["45°", "90°", "135°"])
    # the radial labels along a near-vertical ray: stacked, they cannot overlap
    ax.set_rlabel_position(100.0)
    ax.set_xticks(np.radians(np.arange(0.0, 360.0, 45.0)))
    ax.set_xticklabels(["+x", "", "+y", "", "-x", "", "-y", ""])
    ax.grid(color="0.5", lw=0.4, alpha=0.6)
    ax.set_xlabel("azimuth (from +x towards +y)")
    ax.set_ylabel("angle from +z", labelpad=22.0)
    handles = [
        Patch(facecolor=_REACHED, label="reachable"),
        Patch(facecolor=_MISSED, edgecolor="0.6", label="not reached"),
    ]
    for k, (label, az, pol) in enumerate(marks):
        color = _MARK_COLORS[k % len(_MARK_COLORS)]
        (h,) = ax.plot([math.radians(az)], [pol], "*", color=color, ms=8, mec="k", mew=0.4)
        h.set_label(label)
        handles.append(h)
    where = ", ".join(f"{x:g}" for x in point)
    fig.suptitle(f"tip directions at ({where}) mm")
    # room for the "+y" label above the circle, which the layout does not see
    fig.get_layout_engine().set(h_pad=0.1)
    fig.legend(handles=handles, loc="outside lower center", ncols=1, frameon=False)
    return fig
