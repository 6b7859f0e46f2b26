"""The connection table of a wiring: signal, source block, destinations, in signal-flow order."""

from __future__ import annotations

from tdcr_sys.diagram.walk import Wiring, group_labels, split_label

__all__ = ["connection_table"]


def _rows(w: Wiring) -> dict[tuple[str, str], tuple[list[str], list[tuple[str, list[str]]]]]:
    """(source, signal base) -> (element labels seen, [(destination, labels it gets)])."""
    edges = [("(input)", e.dest, e) for e in w.inputs]
    edges += [(e.source, e.dest, e) for e in w.connections]
    edges += [(e.source, "(output)", e) for e in w.outputs]
    rows: dict[tuple[str, str], tuple[list[str], list[tuple[str, list[str]]]]] = {}
    for source, dest, e in edges:
        labels = [src for src, _, _ in e.pairs]
        seen, dests = rows.setdefault((source, split_label(labels[0])[0]), ([], []))
        seen.extend(lab for lab in labels if lab not in seen)
        dests.append((dest, labels))
    return rows


def connection_table(w: Wiring) -> str:
    """Signal, source block and destination blocks, one row a signal.

    Rows follow the signal flow: interconnect inputs first, then by source
    block in flow order and by the block's output order.  ``(input)`` and
    ``(output)`` stand for the interconnect's own inputs and outputs; a
    destination that receives only part of the signal names the part.

    Parameters
    ----------
    w : Wiring
        From :func:`tdcr_sys.diagram.walk.wiring`.

    Returns
    -------
    str
        A plain-text table, one line a row, ending in a newline.
    """
    block_rank = {b.name: k for k, b in enumerate(w.blocks)}
    rows = _rows(w)

    def row_key(key):
        source, base = key
        if source == "(input)":
            return (-1, 0)
        outs = [split_label(lab)[0] for lab in w.block(source).outputs]
        return (block_rank[source], outs.index(base) if base in outs else len(outs))

    table = [("signal", "source", "destinations")]
    for key in sorted(rows, key=row_key):
        seen, dests = rows[key]
        signal = ", ".join(group_labels(sorted(seen, key=lambda lab: split_label(lab)[1] or 0)))
        parts = []
        for dest, labels in dests:
            part = ", ".join(group_labels(labels))
            parts.append(dest if part == signal else f"{dest} ({part})")
        table.append((signal, key[0], ", ".join(parts)))
    width = [max(len(r[k]) for r in table) for k in range(3)]
    table.insert(1, tuple("-" * n for n in width))
    return "".join(f"{r[0]:<{width[0]}}  {r[1]:<{width[1]}}  {r[2]}".rstrip() + "\n" for r in table)
