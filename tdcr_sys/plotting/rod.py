"""Figure of a rod statics solution: the backbone beside the constant-curvature shape.

:meth:`tdcr_sys.rod.StaticsResult.figures` hands its numbers to
:func:`statics_figure`; nothing here computes the mechanics.  Three views
of the same two shapes: a 3-D view and the two side views (x-z, y-z),
with the rod's discs and both tips marked.  Matplotlib's ``Figure`` API
only (:func:`tdcr_sys.plotting.style.new_figure`).
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.plotting.style import PAGE_IN, SEGMENT_COLORS, new_figure, styled

__all__ = ["statics_figure"]

_CC_STYLE = {"color": "0.35", "ls": "--", "lw": 1.0}


def _segments(points: np.ndarray, per: int):
    """Slices of ``points`` (base first, ``per`` points per segment) per segment."""
    n = (len(points) - 1) // per
    return [points[k * per : (k + 1) * per + 1] for k in range(n)]


def _disc_outline(center, rot, radius, n=24):
    """Points on a disc's rim (circle of ``radius`` in the disc frame's x-y plane)."""
    a = np.linspace(0.0, 2.0 * np.pi, n)
    local = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros_like(a)])
    return center[:, None] + rot @ local


def _box(pts):
    """Centre and half width of a cube around ``pts`` (equal scales on every axis), mm."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.08 + 1.0


def _draw(ax, backbone_mm, cc_backbone_mm, discs_mm, tip_mm, cc_tip_mm, per, axes):
    """Both shapes in the coordinates ``axes`` (indices into x, y, z)."""

    def sel(p):
        return [p[:, i] for i in axes]

    ax.plot(*sel(cc_backbone_mm), **_CC_STYLE, zorder=1, label="constant curvature, same lengths")
    for k, seg in enumerate(_segments(backbone_mm, per)):
        ax.plot(
            *sel(seg),
            color=SEGMENT_COLORS[k % len(SEGMENT_COLORS)],
            lw=1.6,
            zorder=2,
            label=f"rod, segment {k + 1}",
        )
    ax.plot(*sel(discs_mm), "o", color="k", ms=1.8, zorder=3, label="rod discs")
    ax.plot(
        *sel(tip_mm[None]), "*", color="tab:red", ms=7, mec="k", mew=0.4, zorder=4, label="rod tip"
    )
    ax.plot(
        *sel(cc_tip_mm[None]),
        "D",
        mfc="none",
        color="0.2",
        ms=4.5,
        zorder=4,
        label="constant-curvature tip",
    )


@styled
def statics_figure(
    backbone_mm,
    discs_mm,
    cc_backbone_mm,
    tip_mm,
    cc_tip_mm,
    segment_points: int,
    disc_radius: float,
    disc_rotations=None,
):
    """The rod's backbone beside the constant-curvature shape of the same tendon lengths.

    Parameters
    ----------
    backbone_mm : array_like, shape (n * segment_points + 1, 3)
        Rod backbone samples from the base, mm.
    discs_mm : array_like, shape (D, 3)
        Rod disc centres, mm.
    cc_backbone_mm : array_like, shape (N, 3)
        Constant-curvature backbone, mm.
    tip_mm, cc_tip_mm : array_like, shape (3,)
        Rod tip and constant-curvature tip, mm.
    segment_points : int
        Backbone samples per segment.
    disc_radius : float
        Disc radius, mm (the rims drawn in the 3-D view).
    disc_rotations : array_like, shape (D, 3, 3), optional
        Disc frames; without them no rims are drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    backbone_mm, cc_backbone_mm, discs_mm = (
        np.asarray(a, dtype=float) for a in (backbone_mm, cc_backbone_mm, discs_mm)
    )
    tip_mm, cc_tip_mm = np.asarray(tip_mm, float), np.asarray(cc_tip_mm, float)
    fig = new_figure(PAGE_IN, 3.2, layout="constrained")
    fig.get_layout_engine().set(w_pad=0.06, wspace=0.08)
    grid = fig.add_gridspec(1, 3, width_ratios=(1.3, 1.0, 1.0))
    ax3 = fig.add_subplot(grid[0], projection="3d")
    every = np.concatenate([backbone_mm, cc_backbone_mm, discs_mm])
    if disc_rotations is not None:
        for c, rot in zip(discs_mm, np.asarray(disc_rotations, float)):
            ax3.plot(*_disc_outline(c, rot, disc_radius), color="0.6", lw=0.5, zorder=0)
    _draw(ax3, backbone_mm, cc_backbone_mm, discs_mm, tip_mm, cc_tip_mm, segment_points, (0, 1, 2))
    centre, span = _box(every)
    for setter, m in zip((ax3.set_xlim, ax3.set_ylim, ax3.set_zlim), centre):
        setter(m - span, m + span)
    ax3.set_box_aspect((1.0, 1.0, 1.0))
    ax3.set_xlabel("x [mm]", labelpad=-3)
    ax3.set_ylabel("y [mm]", labelpad=-3)
    ax3.set_zlabel("z [mm]", labelpad=-4)
    ax3.tick_params(pad=-1)
    ax3.set_title("3-D view")
    for pos, (i, name) in zip((1, 2), ((0, "x"), (1, "y"))):
        ax = fig.add_subplot(grid[pos])
        _draw(ax, backbone_mm, cc_backbone_mm, discs_mm, tip_mm, cc_tip_mm, segment_points, (i, 2))
        ax.set_xlim(centre[i] - span, centre[i] + span)
        ax.set_ylim(centre[2] - span, centre[2] + span)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{name} [mm]")
        ax.set_ylabel("z [mm]")
        ax.set_title(f"side view ({name}-z)")
        ax.grid(True)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, frameon=False)
    distance = float(np.linalg.norm(tip_mm - cc_tip_mm))
    fig.suptitle(f"Rod statics: tip {distance:.3g} mm from the constant-curvature tip")
    return fig
