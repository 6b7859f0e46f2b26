"""The figure check: what makes a figure unfit for a journal, found by the renderer.

:func:`check_figure` draws a matplotlib Figure once (``fig.canvas.draw()``)
and reads every text's, legend's and line's window extent from the
renderer, so the rules hold at the figure's saved size: positions and
sizes are in display pixels of the figure's own dpi, and every length
below is given in points and converted with it (the layout, and so the
check, does not depend on the dpi).  Each problem is one line
``"<rule>: <what and where>"``; the rules (:data:`RULES`):

``width``       wider than :data:`MAX_WIDTH_IN` (a journal page's text width)
``font``        text smaller than :data:`MIN_FONT_PT`
``ticks``       two tick labels overlap
``overlap``     two other texts overlap (a label over a tick label, a title over a title)
``cut``         a text or legend reaches past the figure's edge
``legend``      a legend covers more than :data:`LEGEND_COVER` of an axes' data
``text-data``   a text inside the axes covers data (markers, lines)
``offset``      an axis offset text (the ``+1`` / ``1e-10`` corner notation)
``runs``        a title names runs other than those drawn under it, or a legend
                entry names a run its line is not of
``faint``       a data line too light to see on white (contrast below 2:1)
``hidden``      a line drawn over another of the same colour (or a solid one
                over a thinner one) for most of its length: the lower is invisible
``reference``   a dashed or dotted reference line no legend entry or text explains
``edge``        a marker cut by the edge of its axes
``flat-axis``   every data point at one value of an axis: its ticks say nothing
``no-label``    an axis with tick labels but no label (a shared axis counts once),
                or a label that is only a unit
``log-ticks``   a log axis with fewer than 3 labelled ticks
``empty``       a hidden panel that leaves an empty place in the grid
``band``        a spread band below zero around data that are all >= 0
``title``       a title of more than two lines
``box3d``       a 3-D box that fills less than :data:`MIN_BOX_FRACTION` of its panel's width
``wording``     plain-text math (``+-``, ``||S||inf``, ``^-1``, Greek letters spelled
                out), identifiers (``hole_angle``), ``30 1/s`` for s^-1, an index
                written like a unit (``[1]``), python-control's default labels, ``n/a``

A run is known by the ``gid`` ``"run:<label>"`` of its artists, or by a
legend entry that names it (:data:`RUN_NAMES`).  :func:`check_svg_diagram`
applies the size rules to the block diagrams (SVG, drawn by Graphviz).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np

__all__ = [
    "RULES",
    "MAX_WIDTH_IN",
    "MIN_FONT_PT",
    "LEGEND_COVER",
    "RUN_NAMES",
    "check_figure",
    "check_svg_diagram",
    "rules_of",
]

MAX_WIDTH_IN = 7.2
MIN_FONT_PT = 6.0
# Share of an axes' data points a legend may cover.
LEGEND_COVER = 0.03
# Share of any one line or scatter a legend may cover.
LEGEND_ARTIST_COVER = 0.10
# Share of its panel's width a 3-D box fills at least.
MIN_BOX_FRACTION = 0.6
# Spacing of the points sampled along a line, pt.
_STEP_PT = 1.0
RULES = (
    "width",
    "font",
    "ticks",
    "overlap",
    "cut",
    "legend",
    "text-data",
    "offset",
    "runs",
    "faint",
    "hidden",
    "reference",
    "edge",
    "flat-axis",
    "no-label",
    "log-ticks",
    "empty",
    "band",
    "title",
    "box3d",
    "wording",
)
# The runs a simulation figure may name.
RUN_NAMES = ("no disturbance", "paper disturbance", "differential disturbance")

# -- wording -----------------------------------------------------------------

_GREEK = "alpha|delta|sigma|omega|psi|theta|phi|tau|lambda|mu|epsilon|rho"
_WORDING = (
    (re.compile(r"\+-|-\+"), "'+-' for ±"),
    (re.compile(r"\|\|"), "'||' for a norm (write it in math)"),
    (re.compile(r"\binf\b"), "'inf' for ∞"),
    (re.compile(r"\^-?\d"), "a power written with '^' in plain text"),
    (re.compile(rf"\b({_GREEK})\b", re.I), "a Greek letter spelled out"),
    (re.compile(r"\b[A-Za-z]+_[A-Za-z0-9_]+\b"), "an identifier with '_' in plain text"),
    (re.compile(r"\d\s*1/s\b"), "'1/s' after a number (write s^-1)"),
    (re.compile(r"\[\d+\]"), "an index in brackets, read as a unit"),
    (re.compile(r"\bn/a\b"), "'n/a' (say what is missing)"),
    (
        re.compile(r"^(Singular Values|Magnitude|Phase \[deg\]|Frequency \[rad/sec\]|Real axis)"),
        "python-control's default label",
    ),
)
_UNIT_ONLY = re.compile(r"^\s*\[?\s*(mm|s|rad|rad/s|1/s|deg|dB|mm/s|%)\s*\]?\s*$")


def _plain(text: str) -> str:
    """A text without its mathtext parts (``$...$``), which are typeset already."""
    return re.sub(r"\$[^$]*\$", " ", text)


def wording_problems(text: str) -> list[str]:
    """What the wording rules find in one text.

    Parameters
    ----------
    text : str
        A text as drawn (mathtext between ``$``).

    Returns
    -------
    list of str
    """
    plain = _plain(text)
    return [why for rx, why in _WORDING if rx.search(plain)]


# -- collecting what is drawn ----------------------------------------------------


def _visible(artist) -> bool:
    if not artist.get_visible():
        return False
    ax = getattr(artist, "axes", None)
    return ax is None or ax.get_visible()


def _axes_of(fig) -> list:
    return [ax for ax in fig.get_axes() if ax.get_visible()]


def _axis_objects(ax) -> list:
    names = ("xaxis", "yaxis", "zaxis")
    return [(n[0], getattr(ax, n)) for n in names if hasattr(ax, n)]


def _drawn_tick_labels(ax) -> list:
    """The tick labels the renderer drew (within the view, label shown), per axis."""
    out = []
    if not ax.axison and ax.name != "3d":  # a 3-D axes draws its own axes, axison is off
        return out
    for name, axis in _axis_objects(ax):
        if not axis.get_visible():
            continue
        if ax.name == "3d":
            # a 3-D axis places its labels while it draws: read them, do not update them
            lo, hi = sorted(axis.get_view_interval())
            ticks = [t for t in axis.get_major_ticks() if lo <= t.get_loc() <= hi]
        else:
            ticks = axis._update_ticks()
        for tick in ticks:
            for lab in (tick.label1, tick.label2):
                if lab.get_visible() and lab.get_text().strip():
                    out.append((name, lab))
    return out


def _all_tick_texts(fig) -> set:
    ids = set()
    for ax in fig.get_axes():
        for _, axis in _axis_objects(ax):
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                ids.update((id(tick.label1), id(tick.label2)))
    return ids


def _texts(fig) -> list:
    """Every drawn text but the tick labels: (text, where)."""
    from matplotlib.text import Text

    ticks = _all_tick_texts(fig)
    out = []
    for t in fig.findobj(Text):
        if id(t) in ticks or not _visible(t) or not t.get_text().strip():
            continue
        out.append(t)
    return out


def _px_per_pt(fig) -> float:
    return fig.dpi / 72.0


def _clip(p0: np.ndarray, d: np.ndarray, box) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The part of each segment ``p0 + t d`` (t in [0, 1]) inside ``box`` (Liang-Barsky)."""
    lo_t, hi_t = np.zeros(len(d)), np.ones(len(d))
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, (lo, hi) in enumerate(((box.x0, box.x1), (box.y0, box.y1))):
            q, v = p0[:, axis], d[:, axis]
            t1, t2 = (lo - q) / v, (hi - q) / v
            enter = np.where(
                v != 0, np.minimum(t1, t2), np.where((q >= lo) & (q <= hi), -np.inf, np.inf)
            )
            leave = np.where(
                v != 0, np.maximum(t1, t2), np.where((q >= lo) & (q <= hi), np.inf, -np.inf)
            )
            lo_t, hi_t = np.maximum(lo_t, enter), np.minimum(hi_t, leave)
    keep = hi_t >= lo_t
    return p0[keep] + lo_t[keep, None] * d[keep], (hi_t - lo_t)[keep, None] * d[keep], keep


def _sample_line(xy: np.ndarray, step: float, box=None) -> np.ndarray:
    """Points every ``step`` pixels along a polyline, within ``box`` when given (display)."""
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if len(xy) < 2:
        return xy
    p0, seg = xy[:-1], np.diff(xy, axis=0)
    if box is not None:
        # a curve running far outside its axes (a Nyquist curve near a pole)
        # is sampled only where it can be seen
        p0, seg, _ = _clip(p0, seg, box)
        if not len(p0):
            return np.zeros((0, 2))
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(int))
    idx = np.repeat(np.arange(len(seg)), n)
    start = np.cumsum(n) - n
    frac = (np.arange(idx.size) - start[idx] + 1) / n[idx]
    return np.vstack([p0[:1], p0[idx] + frac[:, None] * seg[idx]])


# Sampled points of each line during one check (lines are sampled once).
_SAMPLES: dict = {}


def _line_points(line, step: float) -> np.ndarray:
    """Display points of a Line2D: sampled along it when it has a line style."""
    key = (id(line), step)
    if key in _SAMPLES:
        return _SAMPLES[key]
    xy = np.asarray(line.get_xydata(), dtype=float)
    if xy.size == 0:
        pts = np.zeros((0, 2))
    else:
        pts = line.get_transform().transform(xy)
        if line.get_linestyle() in ("None", "none", "", " "):
            pts = pts[np.all(np.isfinite(pts), axis=1)]
        else:
            box = line.axes.get_window_extent() if line.axes is not None else None
            if box is not None:
                box = box.expanded(1.0, 1.0).padded(2.0)
            pts = _sample_line(pts, step, box)
    _SAMPLES[key] = pts
    return pts


def _collection_points(coll) -> np.ndarray:
    """Display points of a scatter (its offsets); none for meshes and bands."""
    from matplotlib.collections import PathCollection

    if not isinstance(coll, PathCollection):
        return np.zeros((0, 2))
    off = np.asarray(coll.get_offsets(), dtype=float)
    if off.size == 0:
        return np.zeros((0, 2))
    pts = coll.get_offset_transform().transform(off)
    return pts[np.all(np.isfinite(pts), axis=1)]


def _inside(pts: np.ndarray, bb, pad: float = 0.0) -> np.ndarray:
    return (
        (pts[:, 0] >= bb.x0 - pad)
        & (pts[:, 0] <= bb.x1 + pad)
        & (pts[:, 1] >= bb.y0 - pad)
        & (pts[:, 1] <= bb.y1 + pad)
    )


def _data_points(ax, step: float) -> np.ndarray:
    """Every data point of an axes in display pixels, clipped to the axes."""
    parts = [_line_points(ln, step) for ln in ax.lines if _visible(ln)]
    parts += [_collection_points(c) for c in ax.collections if _visible(c)]
    parts = [p for p in parts if len(p)]
    if not parts:
        return np.zeros((0, 2))
    pts = np.vstack(parts)
    return pts[_inside(pts, ax.get_window_extent())]


def _overlap(a, b, tol: float) -> bool:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return w > tol and h > tol


def _name(t) -> str:
    text = t.get_text().replace("\n", " / ")
    return repr(text if len(text) <= 60 else text[:57] + "...")


def _legends(fig) -> list:
    from matplotlib.legend import Legend

    return [lg for lg in fig.findobj(Legend) if _visible(lg)]


def _rgb(color) -> tuple:
    from matplotlib.colors import to_rgba

    r, g, b, a = to_rgba(color)
    # blended with the white page
    return tuple(a * c + (1 - a) for c in (r, g, b))


def _contrast_on_white(color) -> float:
    def lin(c):
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (lin(c) for c in _rgb(color))
    lum = 0.2126 * r + 0.7152 * g + 0.0722 * b
    return 1.05 / (lum + 0.05)


# -- the rules -----------------------------------------------------------------------


def _check_sizes(fig, texts, ticks, out):
    if fig.get_figwidth() > MAX_WIDTH_IN + 1e-9:
        out.append(f"width: {fig.get_figwidth():.2f} in wide (at most {MAX_WIDTH_IN} in)")
    small = {}
    for t in texts + [lab for _, lab in ticks]:
        if t.get_fontsize() < MIN_FONT_PT - 1e-9:
            small.setdefault(round(t.get_fontsize(), 1), []).append(_name(t))
    for size, names in small.items():
        out.append(f"font: {len(names)} texts at {size:g} pt, e.g. {names[0]}")


def _check_overlaps(fig, renderer, texts, ticks, out):
    tol = 0.5 * _px_per_pt(fig)
    per_axes = {}
    for ax in _axes_of(fig):
        labs = [lab for _, lab in _drawn_tick_labels(ax)]
        boxes = [(lab, lab.get_window_extent(renderer)) for lab in labs]
        per_axes[ax] = boxes
        seen = set()
        for i, (a, ba) in enumerate(boxes):
            for b, bb in boxes[i + 1 :]:
                # closer than 1 pt reads as one label ("−40−20")
                if _overlap(ba, bb, -tol) and (a.get_text(), b.get_text()) not in seen:
                    seen.add((a.get_text(), b.get_text()))
                    out.append(f"ticks: {_name(a)} and {_name(b)} overlap or touch")
    # other texts against each other and against tick labels
    legends = _legends(fig)
    in_legend = {id(t) for lg in legends for t in lg.get_texts() + [lg.get_title()]}
    others = [(t, t.get_window_extent(renderer)) for t in texts if id(t) not in in_legend]
    tick_boxes = [x for boxes in per_axes.values() for x in boxes]
    for i, (a, ba) in enumerate(others):
        for b, bb in others[i + 1 :] + tick_boxes:
            if _overlap(ba, bb, tol):
                out.append(f"overlap: {_name(a)} and {_name(b)}")
    # a legend over a text that is not its own
    for lg in legends:
        box = lg.get_window_extent(renderer)
        for t, bt in others + tick_boxes:
            if _overlap(box, bt, tol):
                out.append(f"overlap: a legend covers {_name(t)}")


def _check_cut(fig, renderer, texts, ticks, out):
    tol = 0.0  # a glyph that reaches the edge is cut when printed
    page = fig.bbox
    items = [(t, t.get_window_extent(renderer)) for t in texts]
    items += [(lab, lab.get_window_extent(renderer)) for _, lab in ticks]
    for t, bb in items:
        if bb.x0 < page.x0 - tol or bb.x1 > page.x1 + tol:
            out.append(f"cut: {_name(t)} reaches past the left or right edge")
        elif bb.y0 < page.y0 - tol or bb.y1 > page.y1 + tol:
            out.append(f"cut: {_name(t)} reaches past the top or bottom edge")


def _artist_points(ax, step: float) -> list:
    """Per data artist of an axes: (label, display points inside the axes)."""
    box = ax.get_window_extent()
    items = [(ln.get_label(), _line_points(ln, step)) for ln in ax.lines if _visible(ln)]
    items += [(c.get_label(), _collection_points(c)) for c in ax.collections if _visible(c)]
    return [(lab, p[_inside(p, box)]) for lab, p in items if len(p)]


def _check_legends(fig, renderer, out):
    step = _STEP_PT * _px_per_pt(fig)
    # a 3-D line holds its projected points once drawn
    data = {ax: _artist_points(ax, step) for ax in _axes_of(fig)}
    for lg in _legends(fig):
        box = lg.get_window_extent(renderer)
        for ax, items in data.items():
            items = [(lab, p) for lab, p in items if len(p)]
            if not items or not box.overlaps(ax.get_window_extent()):
                continue
            where = ax.get_title() or ax.get_ylabel() or "an axes"
            pts = np.vstack([p for _, p in items])
            share = float(np.mean(_inside(pts, box)))
            if share > LEGEND_COVER:
                out.append(f"legend: covers {100 * share:.0f} % of the data of {where!r}")
                continue
            for lab, p in items:
                part = float(np.mean(_inside(p, box)))
                if part > LEGEND_ARTIST_COVER:
                    name = lab if not lab.startswith("_") else "a line"
                    out.append(f"legend: covers {100 * part:.0f} % of {name!r} in {where!r}")
                    break


def _check_text_on_data(fig, renderer, out):
    step = _STEP_PT * _px_per_pt(fig)
    for ax in _axes_of(fig):
        if ax.name == "3d" or not ax.texts:
            continue
        pts = _data_points(ax, step)
        marks = [_collection_points(c) for c in ax.collections if _visible(c)]
        marks += [
            ln.get_transform().transform(np.asarray(ln.get_xydata(), dtype=float))
            for ln in ax.lines
            if _visible(ln) and ln.get_marker() not in (None, "", "None", "none", " ")
        ]
        marks = np.vstack([m for m in marks if len(m)]) if any(len(m) for m in marks) else pts[:0]
        if not len(pts) and not len(marks):
            continue
        for t in ax.texts:
            if not _visible(t) or not t.get_text().strip():
                continue
            bb = t.get_window_extent(renderer)
            n = int(np.sum(_inside(pts, bb, pad=-1.0)))
            m = int(np.sum(_inside(marks, bb, pad=-1.0))) if len(marks) else 0
            if n > 2 or m:
                out.append(f"text-data: {_name(t)} lies over {max(n, m)} data points")


def _check_offsets(fig, out):
    for ax in _axes_of(fig):
        for name, axis in _axis_objects(ax):
            off = axis.get_offset_text()
            if axis.get_visible() and off.get_visible() and off.get_text().strip():
                where = ax.get_title()
                out.append(f"offset: the {name} axis of {where!r} shows {off.get_text()!r}")


def _runs_drawn(artists, legends) -> set:
    runs = set()
    for a in artists:
        gid = a.get_gid() or ""
        if gid.startswith("run:"):
            runs.add(gid[4:])
    for lg in legends:
        for t in lg.get_texts():
            if t.get_text() in RUN_NAMES:
                runs.add(t.get_text())
    return runs


def _ax_artists(ax) -> list:
    return [a for a in list(ax.lines) + list(ax.collections) if _visible(a)]


def _check_runs(fig, out, names):
    def scope_axes(f):
        return [ax for ax in f.get_axes() if ax.get_visible()]

    def named(text):
        return {r for r in names if r in text}

    figs = [fig] + list(fig.subfigs) + [s for f in fig.subfigs for s in f.subfigs]
    for f in figs:
        title = f._suptitle.get_text() if f._suptitle is not None else ""
        want = named(title)
        axes = scope_axes(f)
        legends = [lg for lg in _legends(f) if lg.axes in axes or lg.axes is None]
        drawn = _runs_drawn([a for ax in axes for a in _ax_artists(ax)], legends)
        if want and drawn and want != drawn:
            out.append(f"runs: {title!r} names {sorted(want)}, the panel draws {sorted(drawn)}")
    for ax in _axes_of(fig):
        want = named(ax.get_title())
        lg = [ax.get_legend()] if ax.get_legend() is not None else []
        drawn = _runs_drawn(_ax_artists(ax), lg)
        if want and drawn and want != drawn:
            out.append(
                f"runs: {ax.get_title()!r} names {sorted(want)}, its axes draw {sorted(drawn)}"
            )
    for lg in _legends(fig):
        for handle, t in zip(lg.legend_handles, lg.get_texts()):
            gid = (getattr(handle, "get_gid", lambda: None)() or "")[4:]
            if t.get_text() in names and gid and gid != t.get_text():
                out.append(f"runs: legend entry {t.get_text()!r} is the line of {gid!r}")


def _data_lines(ax) -> list:
    return [
        ln
        for ln in ax.lines
        if _visible(ln) and ln.get_linestyle() not in ("None", "none", "", " ")
    ]


def _is_reference(ln) -> bool:
    """A horizontal or vertical line across the axes (axhline, axvline)."""
    xy = np.asarray(ln.get_xydata(), dtype=float)
    if len(xy) != 2:
        return False
    return bool(xy[0, 0] == xy[1, 0] or xy[0, 1] == xy[1, 1])


def _check_lines(fig, renderer, out):
    step = _STEP_PT * _px_per_pt(fig)
    for ax in _axes_of(fig):
        lines = _data_lines(ax)
        for ln in lines:
            if _contrast_on_white(ln.get_color()) < 2.0:
                out.append(f"faint: line {ln.get_label()!r} in {ax.get_title()!r} is too light")
        if ax.name == "3d":
            continue
        pts = {ln: _line_points(ln, step) for ln in lines}
        where = ax.get_title() or ax.get_ylabel()
        for i, a_ln in enumerate(lines):
            a = pts[a_ln]
            if len(a) < 5:
                continue
            for b_ln in lines[i + 1 :] + lines[:i]:
                b = pts[b_ln]
                if len(b) < 2:
                    continue
                same_colour = np.allclose(_rgb(a_ln.get_color()), _rgb(b_ln.get_color()), atol=0.02)
                styled_apart = same_colour and a_ln.get_linestyle() != b_ln.get_linestyle()
                on_reference = _is_reference(b_ln) and not _is_reference(a_ln)
                if not (styled_apart or on_reference):
                    continue
                near = max(step, 0.5 * (a_ln.get_linewidth() + b_ln.get_linewidth()) * step)
                share = float(np.mean(_nearest(a, b) <= near))
                if styled_apart and share >= 0.9 and b_ln in lines[i + 1 :]:
                    out.append(
                        f"hidden: lines {a_ln.get_label()!r} and {b_ln.get_label()!r} of one "
                        f"colour, told apart by their style, coincide in {where!r}"
                    )
                    break
                if on_reference and share >= 0.3:
                    out.append(
                        f"hidden: line {a_ln.get_label()!r} runs on the reference line "
                        f"{b_ln.get_label()!r} in {where!r}"
                    )
                    break
        _check_reference_lines(ax, lines, renderer, out)


def _nearest(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point of ``a`` to the nearest point of ``b``, pixels."""
    from scipy.spatial import cKDTree

    return cKDTree(b).query(a)[0]


def _legend_styles(ax) -> list:
    styles = []
    fig = ax.get_figure(root=True)
    for lg in _legends(fig):
        for h in lg.legend_handles:
            if hasattr(h, "get_linestyle") and hasattr(h, "get_color"):
                styles.append((h.get_linestyle(), _rgb(h.get_color())))
    return styles


def _check_reference_lines(ax, lines, renderer, out):
    styles = _legend_styles(ax)
    for ln in lines:
        if not _is_reference(ln) or ln.get_linestyle() in ("-", "solid"):
            continue
        key = (ln.get_linestyle(), _rgb(ln.get_color()))
        explained = any(s == key[0] and np.allclose(c, key[1], atol=0.02) for s, c in styles)
        if explained or any(_visible(t) for t in ax.texts if _near_line(t, ln, renderer)):
            continue
        xy = ln.get_xydata()
        where = f"x = {xy[0, 0]:.4g}" if xy[0, 0] == xy[1, 0] else f"y = {xy[0, 1]:.4g}"
        style = ln.get_linestyle()
        out.append(f"reference: an unexplained {style} line at {where} in {ax.get_title()!r}")


def _near_line(t, ln, renderer) -> bool:
    bb = t.get_window_extent(renderer)
    pts = ln.get_transform().transform(np.asarray(ln.get_xydata(), dtype=float))
    pad = 20.0
    x0, x1 = sorted(pts[:, 0])
    y0, y1 = sorted(pts[:, 1])
    return bb.x1 >= x0 - pad and bb.x0 <= x1 + pad and bb.y1 >= y0 - pad and bb.y0 <= y1 + pad


def _check_markers(fig, out):
    ppt = _px_per_pt(fig)
    for ax in _axes_of(fig):
        if ax.name == "3d":
            continue
        box = ax.get_window_extent()
        hits = 0
        for ln in ax.lines:
            if not _visible(ln) or ln.get_marker() in (None, "", "None", "none", " "):
                continue
            if not ln.get_clip_on() or _is_reference(ln):
                continue
            pts = ln.get_transform().transform(np.asarray(ln.get_xydata(), dtype=float))
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            # the marker and 1.5 pt of air inside the frame
            r = (0.5 * ln.get_markersize() + 1.5) * ppt
            inner = _inside(pts, box, pad=-r)
            hits += int(np.sum(_inside(pts, box, pad=r) & ~inner))
        if hits:
            out.append(f"edge: {hits} markers cut by the edge of {ax.get_title()!r}")


def _check_flat(fig, out):
    for ax in _axes_of(fig):
        if ax.name == "3d":
            continue
        vals = {"x": [], "y": []}
        for ln in ax.lines:
            if not _visible(ln) or _is_reference(ln):
                continue
            xy = np.asarray(ln.get_xydata(), dtype=float)
            vals["x"].append(xy[:, 0])
            vals["y"].append(xy[:, 1])
        for c in ax.collections:
            pts = _collection_points(c)
            if len(pts):
                xy = ax.transData.inverted().transform(pts)
                vals["x"].append(xy[:, 0])
                vals["y"].append(xy[:, 1])
        ticked = {n for n, _ in _drawn_tick_labels(ax)}
        for name, lim in (("x", ax.get_xlim()), ("y", ax.get_ylim())):
            if name not in ticked:
                continue  # an axis without tick labels claims no values
            v = np.concatenate(vals[name]) if vals[name] else np.zeros(0)
            v = v[np.isfinite(v)]
            if v.size >= 2 and np.ptp(v) <= 1e-9 * abs(lim[1] - lim[0]):
                out.append(
                    f"flat-axis: every point of {ax.get_title()!r} at {name} = {v[0]:.3g}; its "
                    f"{name} axis ({lim[0]:.3g} to {lim[1]:.3g}) says nothing"
                )


def _check_labels(fig, out):
    for ax in _axes_of(fig):
        if not ax.axison and ax.name != "3d":
            continue
        drawn = {name for name, _ in _drawn_tick_labels(ax)}
        for name, axis in _axis_objects(ax):
            text = axis.label.get_text() if axis.label.get_visible() else ""
            if text.strip() and _UNIT_ONLY.match(text.replace("$", "")):
                out.append(f"no-label: the {name} label of {ax.get_title()!r} is only {text!r}")
            if name not in drawn or text.strip():
                continue
            if name == "y" and re.search(r"\[[^\]]+\]", ax.get_title()):
                continue  # the title names the quantity and its unit
            shared = getattr(ax, f"get_shared_{name}_axes", None)
            siblings = shared().get_siblings(ax) if shared is not None else [ax]
            if any(getattr(s, f"{name}axis").label.get_text().strip() for s in siblings):
                continue
            out.append(f"no-label: the {name} axis of {ax.get_title()!r} has ticks and no label")
        for name, axis in _axis_objects(ax):
            if name in drawn and axis.get_scale() == "log":
                n = sum(1 for n_, _ in _drawn_tick_labels(ax) if n_ == name)
                if n < 3:
                    out.append(f"log-ticks: the {name} axis of {ax.get_title()!r} has {n} labels")


def _check_empty(fig, out):
    hidden = [ax for ax in fig.get_axes() if not ax.get_visible()]
    if hidden:
        out.append(f"empty: {len(hidden)} hidden panel(s) leave an empty place")


def _check_bands(fig, out):
    from matplotlib.collections import FillBetweenPolyCollection, PolyCollection

    kinds = (FillBetweenPolyCollection, PolyCollection)
    for ax in _axes_of(fig):
        bands = [c for c in ax.collections if isinstance(c, kinds) and _visible(c)]
        if not bands:
            continue
        ys = [np.asarray(ln.get_ydata(), dtype=float) for ln in ax.lines if _visible(ln)]
        ys += [
            ax.transData.inverted().transform(_collection_points(c))[:, 1]
            for c in ax.collections
            if len(_collection_points(c))
        ]
        ys = np.concatenate(ys) if ys else np.zeros(0)
        ys = ys[np.isfinite(ys)]
        if not ys.size or ys.min() < 0:
            continue
        low = min(float(np.nanmin(p.vertices[:, 1])) for c in bands for p in c.get_paths())
        if low < 0:
            where = ax.get_title()
            out.append(f"band: a spread band reaches {low:.3g} below the >= 0 data of {where!r}")


def _check_titles(fig, out):
    titles = [ax.title for ax in _axes_of(fig)]
    titles += [f._suptitle for f in [fig] + list(fig.subfigs) if f._suptitle is not None]
    for t in titles:
        if _visible(t) and t.get_text().count("\n") >= 2:
            out.append(f"title: {_name(t)} has {t.get_text().count(chr(10)) + 1} lines")


def _check_3d(fig, renderer, out):
    from matplotlib.transforms import Bbox
    from mpl_toolkits.mplot3d import proj3d

    for ax in _axes_of(fig):
        if ax.name != "3d":
            continue
        corners = np.array(
            [(x, y, z) for x in ax.get_xlim3d() for y in ax.get_ylim3d() for z in ax.get_zlim3d()]
        )
        xs, ys, _ = proj3d.proj_transform(*corners.T, ax.get_proj())
        pts = ax.transData.transform(np.c_[xs, ys])
        share = np.ptp(pts[:, 0]) / ax.get_window_extent().width
        if share < MIN_BOX_FRACTION:
            out.append(f"box3d: the 3-D box fills {100 * share:.0f} % of its panel's width")
        box = Bbox([pts.min(axis=0), pts.max(axis=0)])
        for lg in _legends(fig):
            lb = lg.get_window_extent(renderer)
            w = min(lb.x1, box.x1) - max(lb.x0, box.x0)
            h = min(lb.y1, box.y1) - max(lb.y0, box.y0)
            if w > 0 and h > 0 and w * h > 0.1 * lb.width * lb.height:
                out.append("box3d: a legend lies over a 3-D box")


def _check_wording(fig, texts, out, names=()):
    seen = set()
    for t in texts:
        text = t.get_text()
        for name in names:
            text = text.replace(name, "")
        for why in wording_problems(text):
            if (t.get_text(), why) not in seen:
                seen.add((t.get_text(), why))
                out.append(f"wording: {_name(t)}: {why}")


def check_figure(fig, runs=RUN_NAMES, names=(), context=None) -> list[str]:
    """The problems of one figure at its saved size, one line each (none: fit for print).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (drawn here, at its own dpi).
    runs : sequence of str, optional
        Run names the titles and legends may name.
    names : sequence of str, optional
        Names the figure may show as they are (a study's name), exempt from
        the wording rules.
    context : callable, optional
        A context manager factory the figure is drawn in, as its writer
        draws it (the package's ``plotting.style.style_context``: some
        rcParams, the tick labels' size among them, are read at draw time).

    Returns
    -------
    list of str
        ``"<rule>: <what>"`` per problem, rules of :data:`RULES`.
    """
    import contextlib

    # the whole check inside the context: reading the ticks asks the locators again
    with context() if context is not None else contextlib.nullcontext():
        return _check(fig, runs, names)


def _check(fig, runs, names) -> list[str]:
    fig.canvas.draw()
    _SAMPLES.clear()
    renderer = fig.canvas.get_renderer()
    texts = _texts(fig)
    ticks = [x for ax in _axes_of(fig) for x in _drawn_tick_labels(ax)]
    out: list[str] = []
    _check_sizes(fig, texts, ticks, out)
    _check_overlaps(fig, renderer, texts, ticks, out)
    _check_cut(fig, renderer, texts, ticks, out)
    _check_legends(fig, renderer, out)
    _check_text_on_data(fig, renderer, out)
    _check_offsets(fig, out)
    _check_runs(fig, out, runs)
    _check_lines(fig, renderer, out)
    _check_markers(fig, out)
    _check_flat(fig, out)
    _check_labels(fig, out)
    _check_empty(fig, out)
    _check_bands(fig, out)
    _check_titles(fig, out)
    _check_3d(fig, renderer, out)
    _check_wording(fig, texts, out, names)
    _SAMPLES.clear()
    return list(dict.fromkeys(out))


def rules_of(problems) -> set:
    """The rules a list of problems breaks.

    Parameters
    ----------
    problems : list of str
        From :func:`check_figure`.

    Returns
    -------
    set of str
    """
    return {p.split(":", 1)[0] for p in problems}


def _length_pt(value: str) -> float:
    m = re.fullmatch(r"\s*([0-9.]+)\s*(pt|px|in)?\s*", value or "")
    if not m:
        return math.nan
    v = float(m.group(1))
    return v * {"pt": 1.0, "px": 0.75, "in": 72.0, None: 1.0}[m.group(2)]


def check_svg_diagram(svg: bytes | str, page_in: float = MAX_WIDTH_IN) -> list[str]:
    """The size rules for a diagram drawn by Graphviz: its text at a page's width.

    A diagram is shown at most ``page_in`` wide (scaled down when wider);
    its smallest text at that width must be at least :data:`MIN_FONT_PT`.

    Parameters
    ----------
    svg : bytes or str
        The SVG file's content.
    page_in : float, optional
        Width the diagram is shown at, at most, inches.

    Returns
    -------
    list of str
    """
    root = ET.fromstring(svg)
    width_pt = _length_pt(root.get("width"))
    scale = min(1.0, page_in * 72.0 / width_pt)
    sizes = [
        float(el.get("font-size"))
        for el in root.iter()
        if el.tag.endswith("text") and el.get("font-size")
    ]
    out = []
    if sizes and min(sizes) * scale < MIN_FONT_PT:
        out.append(
            f"font: {min(sizes):g} pt text at {scale:.2f} x ({width_pt / 72:.1f} in shown "
            f"{min(page_in, width_pt / 72):.1f} in wide) is {min(sizes) * scale:.1f} pt"
        )
    return out
