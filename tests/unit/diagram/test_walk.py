"""The model walk: blocks in signal-flow order, feedback found, signals grouped by vector."""

from __future__ import annotations

import control as ct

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
