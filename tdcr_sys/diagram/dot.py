"""Graphviz DOT of a wiring: blocks top to bottom, feedback routed on their right.

Top to bottom, a loop of six blocks is a little taller than wide, so its
text keeps its size on a page; left to right it was 4.5 times as wide as
high and its text shrank to 3 pt at a page's width.

The DOT is plain text in signal-flow order, one statement a line, so a
regeneration gives the same bytes; :mod:`tdcr_sys.diagram.renderer` lays
it out.
"""

from __future__ import annotations

import textwrap

from tdcr_sys.diagram.style import COLORS, REGENERATE_COMMAND, block_rows, terminals
from tdcr_sys.diagram.walk import Connection, Wiring

__all__ = ["to_dot"]


def _q(text: str) -> str:
    """A DOT double-quoted string (newlines become DOT's centred ``\\n``)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _html(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _dt_text(dt: float) -> str:
    return "continuous time" if dt == 0 else f"discrete time, dt = {dt:g} s"


# Characters per line of a block's caption: narrow boxes keep the loop about
# twice as wide as high, so its text stays legible at a page's width.
CAPTION_WIDTH = 20


def _signal_label(signal: str) -> str:
    """A long signal list on two lines, its name over its elements (``q_dot_cmd`` / ``[0..8]``)."""
    name, bracket, rest = signal.partition("[")
    if not bracket or len(signal) <= 10:
        return signal
    return f"{name}\n[{rest}"


def _attrs(**kw) -> str:
    return "[" + ", ".join(f"{k}={v}" for k, v in kw.items()) + "]"


def _ranks(w: Wiring) -> dict[str, int]:
    """Graphviz's rank of every block: longest path over the forward edges."""
    rank = {b.name: 0 for b in w.blocks}
    for b in w.blocks:  # flow order is a topological order of the forward edges
        for e in w.connections:
            if e.dest == b.name and not e.feedback:
                rank[b.name] = max(rank[b.name], rank[e.source] + 1)
    return rank


def _header(w: Wiring, title: str) -> list[str]:
    """The comments, the graph's label (title, interconnect, legend) and the defaults."""
    c = COLORS
    legend = ", ".join(
        text
        for text, shown in (
            ("red: feedback", any(e.feedback for e in w.connections)),
            ("grey: signals in and out of the interconnect", w.inputs or w.outputs),
        )
        if shown
    )
    subtitle = f"{w.name}: python-control interconnect, {_dt_text(w.dt)}"
    graph = _attrs(
        rankdir="TB",
        label=_q("\n".join(filter(None, (title, subtitle, legend)))),
        labelloc="t",
        fontname=_q("Helvetica"),
        fontsize="14",
        nodesep="0.2",
        ranksep="0.3",
    )
    node = _attrs(
        shape="box",
        style=_q("rounded,filled"),
        fillcolor=_q(c["block"]),
        color=_q(c["line"]),
        fontname=_q("Helvetica"),
        fontsize="12",
        margin=_q("0.15,0.08"),
    )
    edge = _attrs(color=_q(c["line"]), fontname=_q("Courier"), fontsize="11", arrowsize="0.8")
    return [
        "// Generated from the model by `tdcr-sys diagram`; do not edit.",
        f"// Regenerate: {REGENERATE_COMMAND}",
        f"digraph {_q(w.name)} {{",
        f"  graph {graph};",
        f"  node {node};",
        f"  edge {edge};",
    ]


def _block_nodes(w: Wiring, highlight: set) -> list[str]:
    lines = ["", "  // blocks, in signal-flow order"]
    for b in w.blocks:
        rows = [f"<b>{_html(b.name)}</b>"]
        rows += [
            f'<font point-size="10">{_html(part)}</font>'
            for r in block_rows(b)
            for part in textwrap.wrap(r, CAPTION_WIDTH)
        ]
        fill = COLORS["highlight"] if b.name in highlight else COLORS["block"]
        # group: dot keeps edges between blocks of one group straight.
        label = "<" + "<br/>".join(rows) + ">"
        lines.append(f"  {_q(b.name)} {_attrs(label=label, fillcolor=_q(fill), group='main')};")
    return lines


def _forward_edges(w: Wiring) -> list[str]:
    lines = ["", "  // forward connections (connect_map), in signal-flow order"]
    for e in w.connections:
        if not e.feedback:
            label = _q(_signal_label(e.signal))
            lines.append(f"  {_q(e.source)} -> {_q(e.dest)} {_attrs(label=label)};")
    return lines


def _feedback_route(k: int, e: Connection, rank: dict, names: set):
    """The nodes and edges of feedback edge ``k``: source, one point a rank, label node.

    Returns the DOT lines, the label node and the points (one a rank from
    the source's rank - 1 down to the destination's rank + 1).
    """
    red = _q(COLORS["feedback"])
    # A block may be called fb<k>; "." is in no python-control name.
    label_node = _q(f"fb{k}" if f"fb{k}" not in names else f"fb{k}.label")
    # One group a route: dot keeps the route's edges straight (horizontal).
    route = _q(f"fb{k}")
    points = [_q(f"fb{k}.{r}") for r in range(rank[e.source] - 1, rank[e.dest], -1)]
    label_attrs = _attrs(
        shape="plaintext",
        style=_q(""),
        label=_q(e.signal),
        fontname=_q("Courier"),
        fontsize="11",
        fontcolor=red,
        margin="0.03",
        width="0",
        height="0",
        group=route,
    )
    lines = [f"  {label_node} {label_attrs};"]
    for p in points:
        lines.append(f"  {p} {_attrs(shape='point', width='0.01', color=red, group=route)};")
    path = [_q(e.source), *points, label_node]
    for a, b in zip(path, path[1:]):
        extra = {"tailport": "e"} if a == path[0] else {}
        lines.append(f"  {a} -> {b} {_attrs(arrowhead='none', color=red, **extra)};")
    lines.append(f"  {_q(e.dest)} -> {label_node} {_attrs(dir='back', tailport='e', color=red)};")
    return lines, label_node, points


def _feedback_routes(w: Wiring, rank: dict) -> list[str]:
    """Every feedback route, then one ``rank=same`` stack a rank that orders the routes.

    Invisible same-rank edges stack the routes beside the blocks of a rank
    so that the nearest destination is innermost and no two routes cross.
    """
    feedback = [e for e in w.connections if e.feedback]
    lines = []
    if feedback:
        lines += ["", "  // feedback connections (connect_map), routed beside the blocks"]
    stack: dict[int, list[tuple[tuple, str]]] = {}
    flat = set()
    names = {b.name for b in w.blocks}
    for k, e in enumerate(feedback, start=1):
        route, label_node, points = _feedback_route(k, e, rank, names)
        lines += route
        r_src, r_dst = rank[e.source], rank[e.dest]
        flat.add((_q(e.dest), label_node))
        order = (-r_dst, r_src, k)
        stack.setdefault(r_dst, []).append((order, label_node))
        for r, p in zip(range(r_src - 1, r_dst, -1), points):
            stack.setdefault(r, []).append((order, p))
    for r in sorted(stack):
        below = [n for _, n in sorted(stack[r])]
        above = [_q(b.name) for b in w.blocks if rank[b.name] == r]
        lines.append(f"  {{ rank=same; {'; '.join(above + below)}; }}")
        for a, b in zip([above[-1], *below], below):
            # A second edge beside a visible one between the same two
            # neighbours trips Graphviz's flat-edge router; one is enough.
            if (a, b) not in flat:
                lines.append(f"  {a} -> {b} [style=invis];")
    return lines


def _terminal_nodes(w: Wiring) -> list[str]:
    """The grey signal lists: inputs and unconnected inputs above, outputs beside or below."""
    outs, ins, free = terminals(w)
    port = dict(
        shape="plaintext",
        style=_q(""),
        fontname=_q("Courier"),
        fontsize="11",
        fontcolor=_q(COLORS["port"]),
    )
    grey = _q(COLORS["port"])
    lines = []
    if ins or free:
        lines += ["", "  // inputs of the interconnect (input_map) and unconnected block inputs"]
    for b in w.blocks:
        if b.name in ins:
            node = _q(f"in.{b.name}")
            lines.append(f"  {node} {_attrs(label=_q(chr(10).join(ins[b.name])), **port)};")
            lines.append(f"  {node} -> {_q(b.name)} {_attrs(color=grey)};")
        if b.name in free:
            node = _q(f"free.{b.name}")
            lines.append(f"  {node} {_attrs(label=_q(chr(10).join(free[b.name])), **port)};")
            lines.append(f"  {node} -> {_q(b.name)} {_attrs(color=grey, style='dashed')};")
    if outs:
        lines += ["", "  // outputs of the interconnect (output_map)"]
    has_succ = {e.source for e in w.connections if not e.feedback}
    for b in w.blocks:
        if b.name not in outs:
            continue
        node = _q(f"out.{b.name}")
        lines.append(f"  {node} {_attrs(label=_q(chr(10).join(outs[b.name])), **port)};")
        if b.name in has_succ:
            # Beside the block, clear of the forward path and of the feedback.
            lines.append(f"  {{ rank=same; {node}; {_q(b.name)}; }}")
            lines.append(f"  {node} -> {_q(b.name)} {_attrs(dir='back', color=grey)};")
        else:
            lines.append(f"  {_q(b.name)} -> {node} {_attrs(color=grey)};")
    return lines


def to_dot(w: Wiring, title: str, highlight=()) -> str:
    """Graphviz DOT of a wiring: blocks top to bottom, feedback on their right.

    Forward connections are labelled edges between blocks.  A feedback
    connection is routed explicitly beside the blocks it passes: from the
    source's east side through one point per rank (``"fb<k>.<rank>"``) to
    a red label node (``"fb<k>"``) beside the destination, which an arrow
    leaves into the destination; invisible same-rank edges stack these
    routes so that the nearest destination is innermost and no two routes
    cross.  Signals the interconnect exports are listed in one grey node
    per block (``"out.<block>"``, beside the block, below a block with no
    successor); its external inputs (``"in.<block>"``) and unconnected
    inputs (``"free.<block>"``) enter from above.  An edge drawn
    ``dir=back`` points from its head to its tail.

    Parameters
    ----------
    w : Wiring
        From :func:`tdcr_sys.diagram.walk.wiring`.
    title : str
        First line of the graph label.
    highlight : iterable of str, optional
        Blocks filled in a second colour (the FMU plant).

    Returns
    -------
    str
        The DOT source, one statement a line, in signal-flow order.
    """
    lines = _header(w, title)
    lines += _block_nodes(w, set(highlight))
    lines += _forward_edges(w)
    lines += _feedback_routes(w, _ranks(w))
    lines += _terminal_nodes(w)
    lines += ["}", ""]
    return "\n".join(lines)
