"""The DOT diagrams, read back through the renderer's DOT parser, against the interconnect.

The checks compare the drawing with the interconnect's ``connect_map``,
``input_map`` and ``output_map`` element by element, independently of how
:mod:`tdcr_sys.diagram` groups them (see :mod:`support.diagram`).
"""

from __future__ import annotations

import re

import control as ct
import numpy as np
import pytest
from support.diagram import (
    DIAGRAMS,
    FIG3_TITLE,
    dropped_copy,
    mismatches,
    parse,
    two_block_loop,
)

from tdcr_sys import diagram


@pytest.mark.parametrize("name", diagram.DIAGRAM_NAMES)
def test_every_block_appears_exactly_once(systems, name):
    dot = (DIAGRAMS / f"{name}.dot").read_text(encoding="utf-8")
    nodes, _ = parse(dot)
    blocks = [s.name for s in systems[name].syslist]
    boxes = sorted(n for n, a in nodes.items() if a.get("shape", "box") == "box")
    assert boxes == sorted(blocks)
    for b in blocks:
        # Graphviz merges nodes of one name, so count the statements in the text.
        assert len(re.findall(rf'^  "{b}" \[label=', dot, flags=re.M)) == 1, b


@pytest.mark.parametrize("name", diagram.DIAGRAM_NAMES)
def test_every_connection_appears_exactly_once(systems, name):
    dot = (DIAGRAMS / f"{name}.dot").read_text(encoding="utf-8")
    assert mismatches(dot, systems[name]) == []


def test_dropped_connection_is_detected(systems):
    sys = systems["fig3_loop"]
    bad = dropped_copy(sys, "plant", "q_dot[3]")
    committed = (DIAGRAMS / "fig3_loop.dot").read_text(encoding="utf-8")
    # The committed diagram no longer describes the changed model ...
    problems = mismatches(committed, bad)
    assert any("q_dot[3]" in p for p in problems), problems
    # ... and the diagram of the changed model differs from the committed one.
    redrawn = diagram.to_dot(diagram.wiring(bad), FIG3_TITLE)
    assert redrawn != committed
    assert mismatches(redrawn, bad) == []
    # a long signal list is written as its name over its elements
    assert "q_dot\\n[0..2,4..8]" in redrawn and "q_dot[3] = 0 (unconnected)" in redrawn


def test_interconnect_built_without_one_connection_is_detected(systems):
    """Rebuild the loop from its own connections minus one, through ct.interconnect."""
    sys = systems["fig3_loop"]
    subs = sys.syslist
    in_off = np.cumsum([0] + [s.ninputs for s in subs])
    out_off = np.cumsum([0] + [s.noutputs for s in subs])

    def where(offsets, k):
        b = int(np.searchsorted(offsets, k, side="right") - 1)
        return b, int(k - offsets[b])

    conns = [[where(in_off, i), where(out_off, j)] for i, j in zip(*np.nonzero(sys.connect_map))]
    dropped = [
        c
        for c in conns
        if subs[c[0][0]].input_labels[c[0][1]] != "psi[2]" or subs[c[0][0]].name != "ik"
    ]
    assert len(dropped) == len(conns) - 1
    outlist = [where(out_off, int(np.nonzero(row)[0][0])) for row in sys.output_map]
    with pytest.warns(UserWarning, match="Unused input"):
        rebuilt = ct.interconnect(
            subs,
            connections=dropped,
            inplist=[],
            outlist=outlist,
            outputs=list(sys.output_labels),
            name=sys.name,
            dt=sys.dt,
        )
    committed = (DIAGRAMS / "fig3_loop.dot").read_text(encoding="utf-8")
    problems = mismatches(committed, rebuilt)
    assert any("psi[2]" in p for p in problems), problems
    w = diagram.wiring(rebuilt)
    assert ("plant", "ik", "psi[0..1,3..5]") in {
        (e.source, e.dest, e.signal) for e in w.connections
    }


def test_dot_block_named_like_a_feedback_label_node_stays_a_block():
    """A block called fb1 is not overwritten by the first feedback label node."""
    sys = two_block_loop("fb1", "plant")
    dot = diagram.to_dot(diagram.wiring(sys), "t")
    nodes, _ = parse(dot)
    assert nodes["fb1"].get("shape", "box") == "box"
    assert mismatches(dot, sys) == []
