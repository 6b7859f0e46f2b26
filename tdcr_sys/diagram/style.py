"""What the DOT and the Mermaid writer draw alike: colours, box texts, signal lists.

Both writers show a block as its name over the rows of :func:`block_rows`
and list the interconnect's inputs, outputs and unconnected block inputs in
grey nodes beside the blocks (:func:`terminals`), so the two pictures of one
wiring say the same.
"""

from __future__ import annotations

from tdcr_sys.diagram.walk import Block, Wiring

__all__ = ["COLORS", "REGENERATE_COMMAND", "block_rows", "terminals"]

# The command that rewrites the committed diagrams/ (named in the DOT files
# and in the freshness check's message).
REGENERATE_COMMAND = "tdcr-sys diagram --out diagrams/ --force"

COLORS = {
    "block": "#eef3fb",
    "highlight": "#fdebd0",
    "line": "#2c3e50",
    "feedback": "#b03a2e",
    "port": "#5d6d7e",
}


def block_rows(b: Block) -> list[str]:
    """The rows under a block's name: its caption, then its states.

    Parameters
    ----------
    b : Block
        A block of a :class:`~tdcr_sys.diagram.walk.Wiring`.
    """
    rows = [b.caption] if b.caption else []
    if b.states:
        rows.append(
            f"state {', '.join(b.states)}" + ("" if b.feedthrough else ", no direct feedthrough")
        )
    return rows


def terminals(w: Wiring):
    """Per block: exported signals, external inputs, unconnected inputs (grouped labels).

    Parameters
    ----------
    w : Wiring
        From :func:`~tdcr_sys.diagram.walk.wiring`.

    Returns
    -------
    tuple of three dict of str to list of str
        ``(outs, ins, free)``, each by block name.
    """
    outs: dict[str, list[str]] = {}
    ins: dict[str, list[str]] = {}
    free: dict[str, list[str]] = {}
    for e in w.outputs:
        outs.setdefault(e.source, []).append(e.signal)
    for e in w.inputs:
        ins.setdefault(e.dest, []).append(e.signal)
    for blk, sig in w.unconnected:
        free.setdefault(blk, []).append(f"{sig} = 0 (unconnected)")
    return outs, ins, free
