"""The model walk: blocks in signal-flow order, feedback found, signals grouped by vector."""

from __future__ import annotations

import re

import control as ct
from support.diagram import REPO

from tdcr_sys import diagram


def test_fig3_has_the_paper_structure(systems):
    w = diagram.wiring(systems["fig3_loop"])
    assert [b.name for b in w.blocks] == [
        "trajectory",
        "controller",
        "ik",
        "tendon_map",
        "motor",
        "plant",
    ]
    forward = {(e.source, e.dest, e.signal) for e in w.connections if not e.feedback}
    back = {(e.source, e.dest, e.signal) for e in w.connections if e.feedback}
    assert ("motor", "plant", "q_dot[0..8]") in forward
    assert back == {
        ("plant", "controller", "p[0..2]"),
        ("plant", "ik", "psi[0..5]"),
        ("plant", "tendon_map", "psi[0..5]"),
        ("plant", "motor", "q[0..8]"),
    }
    assert w.unconnected == ()
    assert w.block("plant").states == ("q[0..8]",)


def test_group_labels_keeps_an_unindexed_label_and_its_indexed_namesakes():
    assert diagram.group_labels(["x", "x[0]", "x[1]"]) == ("x", "x[0..1]")
    assert diagram.group_labels(["x[0]", "x", "x[1]"]) == ("x[0]", "x", "x[1]")


def test_wiring_keeps_an_unindexed_signal_apart_from_indexed_namesakes():
    src = ct.nlsys(None, lambda t, x, u, p: u, inputs=["u"], outputs=["y", "y[0]"], name="src")
    dst = ct.nlsys(None, lambda t, x, u, p: u, inputs=["y", "y[0]"], outputs=["z"], name="dst")
    sys = ct.interconnect(
        [src, dst],
        connections=[["dst.y", "src.y"], ["dst.y[0]", "src.y[0]"]],
        inplist=["src.u"],
        outlist=["dst.z"],
        name="t",
    )
    w = diagram.wiring(sys)
    assert sorted(e.signal for e in w.connections) == ["y", "y[0]"]
    assert w.block("src").outputs == ("y", "y[0]")


def _equations(text: str) -> set:
    """The equation numbers a text cites: "eq. 12", "eqs. 14, 17", "eqs. 1-5"."""
    nums = set()
    for group in re.findall(r"eqs?\.\s*([\d ,\-–]+)", text):
        for part in re.split(r"[ ,]+", group.strip(" ,")):
            lo, _, hi = part.replace("–", "-").partition("-")
            if lo:
                nums.update(range(int(lo), int(hi or lo) + 1))
    return nums


def test_captions_cite_the_equations_of_the_model_page():
    """Each block's caption cites the equations docs/model.md gives that block."""
    text = (REPO / "docs" / "model.md").read_text(encoding="utf-8")
    table = text.split("## Blocks and signals", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) > 2 and (m := re.fullmatch(r"`(\w+)`", cells[0])):
            rows[m.group(1)] = cells[1]
    assert set(rows) == set(diagram.CAPTIONS)
    for name, caption in diagram.CAPTIONS.items():
        assert _equations(caption) == _equations(rows[name]), (name, caption, rows[name])
    assert _equations("eqs. 1-3, 7") == {1, 2, 3, 7}
