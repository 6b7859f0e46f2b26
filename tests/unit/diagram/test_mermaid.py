"""The Mermaid flowcharts: every connection listed, node ids safe for any block name."""

from __future__ import annotations

import re

import pytest
from support.diagram import DIAGRAMS, two_block_loop

from tdcr_sys import diagram

# Mermaid takes only word characters as a node id, and these words are
# keywords of its flowchart grammar (an id like "end" or "sys[3]" -- the name
# python-control gives an unnamed system -- breaks the whole chart).
MERMAID_KEYWORDS = ["end", "graph", "flowchart", "subgraph", "style", "linkStyle"]
MERMAID_KEYWORDS += ["classDef", "class", "click", "call", "href", "interpolate"]


def test_mermaid_lists_every_connection(systems):
    w = diagram.wiring(systems["fig3_loop"])
    text = (DIAGRAMS / "fig3_loop.mmd").read_text(encoding="utf-8")
    for e in w.connections:
        arrow = "-.->" if e.feedback else "-->"
        assert text.count(f'    {e.source} {arrow}|"{e.signal}"| {e.dest}\n') == 1, e.signal
    links = [line for line in text.splitlines() if "-->" in line or "-.->" in line]
    assert len(links) == len(w.connections) + len({e.source for e in w.outputs})


@pytest.mark.parametrize("name", ["sys[3]", "my block", "a-b", *MERMAID_KEYWORDS])
def test_mermaid_node_ids_are_safe_for_any_block_name(name):
    sys = two_block_loop(name, "plant")
    text = diagram.to_mermaid(diagram.wiring(sys), "t")
    body = text.split("flowchart LR\n", 1)[1].splitlines()
    word = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
    # Node statements: id then its shape; links: id, arrow, [label,] id.
    defined = [m.group(1) for ln in body if (m := re.match(r"    (\S+?)(?:\[\"|\(\[)", ln))]
    linked = [w for ln in body if "--" in ln for w in (ln.split()[0], ln.split()[-1])]
    classed = [i for ln in body if ln.startswith("    class ") for i in ln.split()[1].split(",")]
    assert len(defined) == len(set(defined)) == 4, defined  # 2 blocks, in_ and out_ ports
    for i in defined:
        assert word.fullmatch(i) and i not in MERMAID_KEYWORDS, i
    assert set(linked) == set(defined) and set(classed) == set(defined)
    # The block still shows its own name.
    assert f"<b>{name}</b>" in text


def test_mermaid_keeps_names_it_can_take():
    text = diagram.to_mermaid(diagram.wiring(two_block_loop("ctrl_1", "plant")), "t")
    assert '    ctrl_1["<b>ctrl_1</b>"]' in text
    assert "    plant -.->" in text


def test_mermaid_escapes_a_less_than_sign():
    """Mermaid reads ``<x`` in a label as an HTML tag and drops the text."""
    sys = two_block_loop("ctrl", "plant", signal="y<x")
    text = diagram.to_mermaid(diagram.wiring(sys), "t")
    assert "<x" not in text
    assert '|"y#lt;x"|' in text
