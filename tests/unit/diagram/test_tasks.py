"""The diagram of an orientation task's loop (tdcr-sys diagram --task), read back through the
renderer's DOT parser, against the interconnect closed_loop(task=...) builds, element by
element (support.diagram.mismatches), as the paper loop's diagrams are checked."""

from __future__ import annotations

import pytest
from support.diagram import mismatches, parse

from tdcr_sys import diagram
from tdcr_sys.cli import main
from tdcr_sys.loop import closed_loop


@pytest.mark.parametrize("task", ["pointing", "pose"])
def test_the_task_diagram_draws_the_task_loop(task):
    sources = diagram.diagram_sources(task=task)
    assert set(sources) == {f"fig3_loop_{task}.dot", f"fig3_loop_{task}.mmd"}
    dot = sources[f"fig3_loop_{task}.dot"]
    loop = closed_loop(f"{task}-circle", dt=1e-3, task=task)
    assert mismatches(dot, loop) == []
    nodes, _ = parse(dot)
    assert sorted(n for n, a in nodes.items() if a.get("shape", "box") == "box") == sorted(
        s.name for s in loop.syslist
    )
    mmd = sources[f"fig3_loop_{task}.mmd"]
    desired = "dir_d" if task == "pointing" else "rot_d"
    for edge in (
        'plant -.->|"rot[0..8]"| controller',
        'controller -->|"w_cmd[0..2]"| ik',
        f'trajectory -->|"{desired}[0..{2 if task == "pointing" else 8}]"| controller',
    ):
        assert edge in mmd


def test_the_command_writes_the_task_diagram_and_leaves_the_paper_loops(tmp_path, capsys):
    assert main(["diagram", "--task", "pose", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f"fig3_loop_pose.{ext}" for ext in ("dot", "mmd", "png", "svg")]
    assert main(["diagram", "--table", "--task", "pointing"]) == 0
    assert "rot[0..8]        plant       controller" in capsys.readouterr().out
    assert main(["diagram", "--check", "--task", "pointing"]) == 2
