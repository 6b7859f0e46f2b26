"""The connection table, in signal-flow order."""

from __future__ import annotations

from tdcr_sys import diagram


def test_connection_table_in_signal_flow_order(systems):
    table = diagram.connection_table(diagram.wiring(systems["fig3_loop"]))
    rows = [line.split() for line in table.splitlines()[2:]]
    assert [r[0] for r in rows] == [
        "p_d[0..2]",
        "v_d[0..2]",
        "v_cmd[0..2]",
        "e[0..2]",
        "psi_dot[0..5]",
        "q_dot_cmd[0..8]",
        "q_dot[0..8]",
        "omega[0..8]",
        "hold[0..8]",
        "p[0..2]",
        "psi[0..5]",
        "q[0..8]",
    ]
    assert rows[0][1] == "trajectory" and rows[-1][1] == "plant"
    psi = next(line for line in table.splitlines() if line.startswith("psi[0..5]"))
    assert psi.split(None, 2)[2] == "ik, tendon_map, (output)"
