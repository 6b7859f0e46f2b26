"""A Mermaid flowchart of a wiring, for the README (feedback dotted and red)."""

from __future__ import annotations

import re

from tdcr_sys.diagram.style import COLORS, block_rows, terminals
from tdcr_sys.diagram.walk import Wiring
from tdcr_sys.files import to_json

__all__ = ["to_mermaid"]

# Mermaid node ids must be word characters, and not a word of its flowchart
# grammar (checked with Mermaid 11's parser).
_MERMAID_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_MERMAID_KEYWORDS = frozenset(
    "end graph flowchart subgraph style linkStyle classDef class click call href "
    "interpolate".split()
)


def _mq(text: str) -> str:
    """Text inside a Mermaid double-quoted label."""
    return '"' + text.replace('"', "#quot;") + '"'


def _mtext(text: str) -> str:
    """Plain text for a Mermaid label, which is HTML: ``<x`` would be taken as a tag."""
    return text.replace("<", "#lt;")


def _mermaid_ids(w: Wiring) -> dict[str, str]:
    """Mermaid node id of every block: its name where Mermaid can take it.

    Other names (python-control's default ``sys[3]``, names with spaces,
    Mermaid keywords) get ``n<k>_<name with _ for other characters>``, made
    unique against every block name.
    """
    names = [b.name for b in w.blocks]
    ids: dict[str, str] = {}
    taken = set(names)
    for k, name in enumerate(names):
        if _MERMAID_ID.fullmatch(name) and name not in _MERMAID_KEYWORDS:
            ids[name] = name
            continue
        node = f"n{k}_" + re.sub(r"[^A-Za-z0-9_]", "_", name)
        while node in taken:
            node += "_"
        taken.add(node)
        ids[name] = node
    return ids


def _nodes(w: Wiring, ids: dict[str, str]) -> tuple[list[str], list[str]]:
    """Block nodes, then the grey signal-list nodes; and the ids of the latter."""
    lines = []
    for b in w.blocks:
        rows = [f"<b>{_mtext(b.name)}</b>"]
        rows += [f"<small>{_mtext(r)}</small>" for r in block_rows(b)]
        lines.append(f"    {ids[b.name]}[{_mq('<br/>'.join(rows))}]")
    outs, ins, free = terminals(w)
    ports = []
    for kind, table in (("in", ins), ("free", free), ("out", outs)):
        for b in w.blocks:
            if b.name in table:
                node = f"{kind}_{ids[b.name]}"
                ports.append(node)
                text = "<br/>".join(_mtext(t) for t in table[b.name])
                lines.append(f"    {node}([{_mq(text)}])")
    return lines, ports


def _links(w: Wiring, ids: dict[str, str]) -> tuple[list[str], list[int]]:
    """Connections, then the grey links; and the link indices of the feedback."""
    outs, ins, free = terminals(w)
    links, feedback = [], []
    for e in w.connections:
        arrow = "-.->" if e.feedback else "-->"
        if e.feedback:
            feedback.append(len(links))
        links.append(f"    {ids[e.source]} {arrow}|{_mq(_mtext(e.signal))}| {ids[e.dest]}")
    for b in w.blocks:
        node = ids[b.name]
        if b.name in ins:
            links.append(f"    in_{node} --> {node}")
        if b.name in free:
            links.append(f"    free_{node} -.-> {node}")
    for b in w.blocks:
        if b.name in outs:
            links.append(f"    {ids[b.name]} --> out_{ids[b.name]}")
    return links, feedback


def to_mermaid(w: Wiring, title: str, highlight=()) -> str:
    """A Mermaid flowchart of a wiring (feedback dotted and red).

    Node ids are the block names where Mermaid can take them (other names
    get ``n<k>_<name>`` with ``_`` for characters Mermaid refuses) and
    ``out_<id>``, ``in_<id>``, ``free_<id>`` for the grey signal lists, as
    in :func:`tdcr_sys.diagram.dot.to_dot`.

    Parameters
    ----------
    w : Wiring
        From :func:`tdcr_sys.diagram.walk.wiring`.
    title : str
        Diagram title (front matter).
    highlight : iterable of str, optional
        Blocks in the second colour.

    Returns
    -------
    str
        Mermaid source, without the Markdown fence.
    """
    highlight = set(highlight)
    c = COLORS
    lines = [
        "---",
        # JSON strings are YAML strings: the title may hold a colon.
        f"title: {to_json(title, indent=None)}",
        "---",
        "%% Generated from the model by `tdcr-sys diagram`; do not edit.",
        "flowchart LR",
    ]
    ids = _mermaid_ids(w)
    nodes, ports = _nodes(w, ids)
    links, feedback = _links(w, ids)
    lines += nodes + links
    lines.append(f"    classDef block fill:{c['block']},stroke:{c['line']}")
    lines.append(f"    classDef fmu fill:{c['highlight']},stroke:{c['line']}")
    lines.append(f"    classDef port fill:none,stroke:none,color:{c['port']}")
    plain = [ids[b.name] for b in w.blocks if b.name not in highlight]
    hl = [ids[b.name] for b in w.blocks if b.name in highlight]
    if plain:
        lines.append(f"    class {','.join(plain)} block")
    if hl:
        lines.append(f"    class {','.join(hl)} fmu")
    if ports:
        lines.append(f"    class {','.join(ports)} port")
    if feedback:
        idx = ",".join(str(k) for k in feedback)
        lines.append(f"    linkStyle {idx} stroke:{c['feedback']},color:{c['feedback']}")
    lines.append("")
    return "\n".join(lines)
