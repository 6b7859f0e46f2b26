"""The model walk: blocks, signals and connections of a python-control interconnect.

:func:`wiring` reads an :class:`~control.InterconnectedSystem` -- its
``syslist``, the input and output labels of every subsystem, and the
connections as python-control holds them (``connect_map``, ``input_map``,
``output_map``) -- into a :class:`Wiring` of :class:`Block` and
:class:`Connection` records in signal-flow order.  Vector signals are
grouped (``q[0..8]``) so that one edge stands for one vector.

Feedback is found, not declared: an edge out of a block without direct
feedthrough (the plant, whose outputs depend on its state only) that
closes a cycle is a feedback edge.

:class:`Block` here is a record of the drawing; the python-control block
class is :class:`tdcr_sys.blocks.Block`, referred to as ``blocks.Block``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import has_feedthrough
from tdcr_sys.validation import check_choice

__all__ = ["Block", "Connection", "Wiring", "wiring", "group_labels", "split_label", "CAPTIONS"]

# What each block of the paper's Fig. 3 computes, shown under its name.  Only
# prose: blocks, signals and wiring always come from the model, and a
# tdcr_sys.blocks.Block may override its caption with its ``caption``.
CAPTIONS = {
    "trajectory": "desired path (eqs. 14, 17)",
    "controller": "P + feed-forward (eq. 12)",
    "ik": "differential IK, null space (eq. 11)",
    "tendon_map": "tendon Jacobian (eq. 10)",
    "motor": "saturation, hold, disturbance (eq. 15)",
    "plant": "FK plant: q integrates q_dot",
}

_INDEXED = re.compile(r"^(.*)\[(\d+)\]$")


@dataclass(frozen=True)
class Block:
    """One subsystem of the interconnect, with its signals grouped by vector.

    Attributes
    ----------
    name : str
        The subsystem's ``name``.
    inputs, outputs, states : tuple of str
        Grouped labels, e.g. ``("q_dot_cmd[0..8]", "q[0..8]")``.
    feedthrough : bool
        False where the outputs depend on the state only.
    caption : str
        One line on what the block computes.
    """

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    feedthrough: bool
    caption: str


@dataclass(frozen=True)
class Connection:
    """One edge of the diagram: a (vector) signal from one block to another.

    Attributes
    ----------
    signal : str
        Edge label, e.g. ``"q_dot[0..8]"``; ``"a[0..2] -> b[0..2]"`` where
        the names differ, with `` x<gain>`` where the gain is not 1.
    source, dest : str or None
        Block names; ``None`` for an external input (source) or an
        external output (dest) of the interconnect.
    pairs : tuple of (str, str, float)
        The element-wise connections this edge stands for: (source label,
        destination label, gain), as in python-control's maps.
    feedback : bool
        True for an edge that closes a loop against the signal flow.
    """

    signal: str
    source: str | None
    dest: str | None
    pairs: tuple[tuple[str, str, float], ...]
    feedback: bool = False


@dataclass(frozen=True)
class Wiring:
    """Blocks and connections of an interconnect, in signal-flow order.

    Attributes
    ----------
    name : str
        The interconnect's name.
    dt : float
        Its sample time, s (0 for continuous time).
    blocks : tuple of Block
        In signal-flow order (sources first, feedback cut at blocks
        without direct feedthrough).
    connections : tuple of Connection
        Block-to-block edges (``connect_map``), ordered by source block,
        source signal, destination block.
    inputs : tuple of Connection
        External inputs to blocks (``input_map``), ``source=None``.
    outputs : tuple of Connection
        Block signals exported as outputs (``output_map``), ``dest=None``.
    unconnected : tuple of (str, str)
        (block, grouped input label) of block inputs nothing drives
        (python-control holds them at 0).
    """

    name: str
    dt: float
    blocks: tuple[Block, ...]
    connections: tuple[Connection, ...]
    inputs: tuple[Connection, ...]
    outputs: tuple[Connection, ...]
    unconnected: tuple[tuple[str, str], ...]

    def block(self, name: str) -> Block:
        """The block called ``name``.

        Parameters
        ----------
        name : str
            The block's name.

        Raises
        ------
        ParameterError
            No block has that name (the message lists the names there are).
        """
        by_name = {b.name: b for b in self.blocks}
        return by_name[check_choice("block", name, list(by_name))]


# ------------------------------------------------------------------ labels


def split_label(label: str) -> tuple[str, int | None]:
    """A signal label as (base name, index): ``"q[3]"`` -> ``("q", 3)``, ``"x"`` -> ``("x", None)``.

    Parameters
    ----------
    label : str
        A python-control signal label.
    """
    m = _INDEXED.match(label)
    return (m.group(1), int(m.group(2))) if m else (label, None)


def _compact(base: str, indices) -> str:
    """``base[0..2,5]``: ascending runs of two or more collapse to ``a..b``."""
    idx = list(indices)
    if not idx or idx[0] is None:
        return base
    parts = []
    start = prev = idx[0]
    for i in idx[1:] + [None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        parts.append(f"{start}..{prev}" if prev > start else f"{start}")
        if i is not None:
            start = prev = i
    return f"{base}[{','.join(parts)}]"


def group_labels(labels) -> tuple[str, ...]:
    """Group consecutive ``name[i]`` labels: ``p[0], p[1], p[2]`` -> ``p[0..2]``.

    Parameters
    ----------
    labels : iterable of str
        Signal labels in their order; unindexed labels stay as they are.

    Returns
    -------
    tuple of str
        One label a run, gaps as ``q[0..2,4..8]``.
    """
    out = []
    run_base, run_idx = None, []
    for lab in labels:
        base, i = split_label(lab)
        # An unindexed "x" starts no run: "x[0]" after it is another signal.
        if run_idx and base == run_base and i is not None and run_idx[0] is not None:
            run_idx.append(i)
            continue
        if run_idx:
            out.append(_compact(run_base, run_idx))
        run_base, run_idx = base, [i]
    if run_idx:
        out.append(_compact(run_base, run_idx))
    return tuple(out)


def _edge_label(pairs) -> str:
    src = [split_label(s) for s, _, _ in pairs]
    dst = [split_label(d) for _, d, _ in pairs]
    label = _compact(src[0][0], [i for _, i in src])
    if src != dst:
        label += " -> " + _compact(dst[0][0], [i for _, i in dst])
    gains = sorted({g for _, _, g in pairs})
    if gains != [1.0]:
        label += " x" + ("/".join(f"{g:g}" for g in gains))
    return label


def _vector(label: str) -> tuple[str, bool]:
    """The vector a label belongs to: its base name, an unindexed label apart."""
    base, i = split_label(label)
    return base, i is None


def _group(elements, order_key) -> list[Connection]:
    """Element-wise connections -> one Connection per (source, signal, dest, signal)."""
    groups: dict[tuple, list] = {}
    for src, slab, dst, dlab, gain in elements:
        key = (src, _vector(slab), dst, _vector(dlab))
        groups.setdefault(key, []).append((slab, dlab, gain))
    out = [
        Connection(signal=_edge_label(pairs), source=key[0], dest=key[2], pairs=tuple(pairs))
        for key, pairs in groups.items()
    ]
    out.sort(key=order_key)
    return out


# -------------------------------------------------------------- flow order


def _flow_order(names, edges, feedthrough) -> list[str]:
    """Blocks in signal-flow order: a topological order once feedback is cut.

    Feedback is cut at blocks without direct feedthrough (their outputs at
    time t do not depend on their inputs at t, so the loop is closed
    through their state): such an edge u -> v is cut where v reaches u.
    Ties keep the ``syslist`` order; a remaining (algebraic) loop is
    broken at its first block in ``syslist`` order so a diagram still
    comes out.
    """
    succ = {n: set() for n in names}
    for u, v in edges:
        succ[u].add(v)

    def reaches(a, b):
        seen, todo = set(), [a]
        while todo:
            n = todo.pop()
            if n == b:
                return True
            if n not in seen:
                seen.add(n)
                todo.extend(succ[n])
        return False

    kept = {(u, v) for u, v in edges if feedthrough[u] or not (u == v or reaches(v, u))}
    order: list[str] = []
    while len(order) < len(names):
        left = [n for n in names if n not in order]
        ready = [n for n in left if all(u in order for u, v in kept if v == n and u != n)]
        order.append(ready[0] if ready else left[0])
    return order


def _caption(sys) -> str:
    own = getattr(sys, "caption", None) if isinstance(sys, blocks.Block) else None
    return str(own if own is not None else CAPTIONS.get(sys.name, ""))


# --------------------------------------------------------------- the walk


class _Signals:
    """Every subsystem output and input of an interconnect, in python-control's order.

    ``out_owner[j]``/``out_label[j]`` name column ``j`` of ``connect_map``
    and ``in_owner[i]``/``in_label[i]`` row ``i``, as python-control stacks
    the subsystems' signals in ``syslist`` order.
    """

    def __init__(self, sys):
        self.out_owner, self.out_label, self.in_owner, self.in_label = [], [], [], []
        for s in sys.syslist:
            self.out_owner += [s.name] * s.noutputs
            self.out_label += list(s.output_labels)
            self.in_owner += [s.name] * s.ninputs
            self.in_label += list(s.input_labels)
        self.cmap = np.asarray(sys.connect_map, dtype=float)
        self.imap = np.asarray(sys.input_map, dtype=float).reshape(len(self.in_label), sys.ninputs)
        self.omap = np.asarray(sys.output_map, dtype=float)
        self.out_pos = {key: k for k, key in enumerate(zip(self.out_owner, self.out_label))}
        self.in_pos = {key: k for k, key in enumerate(zip(self.in_owner, self.in_label))}

    def internal(self):
        """(source, label, dest, label, gain) of ``connect_map``, in signal order."""
        # Column-major (source position first) so that elements come in signal order.
        return [
            (
                self.out_owner[j],
                self.out_label[j],
                self.in_owner[i],
                self.in_label[i],
                float(self.cmap[i, j]),
            )
            for j, i in zip(*np.nonzero(self.cmap.T))
        ]

    def external_inputs(self, input_labels):
        """(None, interconnect input, dest, label, gain) of ``input_map``."""
        return [
            (None, input_labels[k], self.in_owner[i], self.in_label[i], float(self.imap[i, k]))
            for i, k in zip(*np.nonzero(self.imap))
        ]

    def external_outputs(self, output_labels):
        """(source, label, None, interconnect output, gain) of ``output_map``."""
        nout = len(self.out_label)
        out = []
        for r, j in zip(*np.nonzero(self.omap)):
            if j < nout:
                owner, label = self.out_owner[j], self.out_label[j]
            else:
                # python-control lets an outlist name a block input; it leaves the block.
                owner, label = self.in_owner[j - nout], self.in_label[j - nout]
            out.append((owner, label, None, output_labels[r], float(self.omap[r, j])))
        return out

    def unconnected(self, subs):
        """(block, grouped label) of the block inputs neither map drives."""
        driven = np.any(self.cmap != 0, axis=1) | np.any(self.imap != 0, axis=1)
        out = []
        for s in subs:
            labels = [lab for o, lab in zip(self.in_owner, self.in_label) if o == s.name]
            free = [lab for lab in labels if not driven[self.in_pos[(s.name, lab)]]]
            out += [(s.name, g) for g in group_labels(free)]
        return out


def _block_records(subs, order, feedthrough) -> tuple[Block, ...]:
    by_name = {s.name: s for s in subs}
    return tuple(
        Block(
            name=n,
            inputs=group_labels(by_name[n].input_labels),
            outputs=group_labels(by_name[n].output_labels),
            states=group_labels(by_name[n].state_labels),
            feedthrough=feedthrough[n],
            caption=_caption(by_name[n]),
        )
        for n in order
    )


def wiring(sys: ct.InterconnectedSystem) -> Wiring:
    """Walk an interconnected system: its blocks, signals and connections.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        E.g. :func:`tdcr_sys.loop.closed_loop`.

    Returns
    -------
    Wiring
        Blocks in signal-flow order; every nonzero entry of
        ``connect_map``, ``input_map`` and ``output_map`` in exactly one
        :class:`Connection`.

    Raises
    ------
    ParameterError
        Two subsystems share a name.
    """
    subs = list(sys.syslist)
    names = [s.name for s in subs]
    if len(set(names)) != len(names):
        raise ParameterError(
            f"block names must be unique for a diagram, got {names}", name="syslist", value=names
        )
    sig = _Signals(sys)
    internal = sig.internal()
    feedthrough = {s.name: has_feedthrough(s) for s in subs}
    order = _flow_order(names, {(e[0], e[2]) for e in internal}, feedthrough)
    rank = {n: k for k, n in enumerate(order)}

    def key_internal(c: Connection):
        return (rank[c.source], sig.out_pos[(c.source, c.pairs[0][0])], rank[c.dest])

    conns = [
        Connection(c.signal, c.source, c.dest, c.pairs, feedback=rank[c.source] >= rank[c.dest])
        for c in _group(internal, key_internal)
    ]
    inputs = _group(
        sig.external_inputs(sys.input_labels),
        lambda c: (rank[c.dest], sig.in_pos[(c.dest, c.pairs[0][1])], c.pairs[0][0]),
    )
    outputs = _group(
        sig.external_outputs(sys.output_labels),
        lambda c: (rank[c.source], sig.out_pos.get((c.source, c.pairs[0][0]), -1), c.pairs[0][1]),
    )
    unconnected = sorted(sig.unconnected(subs), key=lambda u: rank[u[0]])
    return Wiring(
        name=sys.name,
        dt=float(sys.dt or 0),
        blocks=_block_records(subs, order, feedthrough),
        connections=tuple(conns),
        inputs=tuple(inputs),
        outputs=tuple(outputs),
        unconnected=tuple(unconnected),
    )
