"""The committed block diagrams (diagrams/) against the live model.

The structural checks read the diagram back through the renderer's own
DOT parser (``graphviz-pure -Tjson``) and compare it with the
interconnect's ``connect_map``, ``input_map`` and ``output_map`` element
by element, independently of how :mod:`tdcr_sys.diagram` groups them.
"""

from __future__ import annotations

import argparse
import copy
import json
import re
import struct
from collections import Counter
from pathlib import Path

import control as ct
import numpy as np
import pytest

from tdcr_sys import diagram

REPO = Path(__file__).resolve().parent.parent
DIAGRAMS = REPO / "diagrams"
HINT = (
    f"the diagrams no longer match the model: run `{diagram.REGENERATE_COMMAND}` in the "
    f"repository root (renderer {diagram.RENDERER}=={diagram.RENDERER_VERSION}) and commit "
    "diagrams/"
)
SYSTEMS = {
    "fig3_loop": diagram.loop_system,
    "fig3_loop_fmu": diagram.fmu_loop_system,
    "plant": diagram.plant_system,
}


@pytest.fixture(scope="module")
def generated() -> dict[str, bytes]:
    return diagram.generate()


@pytest.fixture(scope="module")
def systems() -> dict[str, ct.InterconnectedSystem]:
    return {name: make() for name, make in SYSTEMS.items()}


# ------------------------------------------------------------ reading back


def expand(label: str) -> list[str]:
    """``q_dot[0..2,4]`` -> ``["q_dot[0]", "q_dot[1]", "q_dot[2]", "q_dot[4]"]``."""
    m = re.fullmatch(r"(.+)\[([\d.,]+)\]", label)
    if not m:
        return [label]
    out = []
    for part in m.group(2).split(","):
        a, _, b = part.partition("..")
        out += [f"{m.group(1)}[{i}]" for i in range(int(a), int(b or a) + 1)]
    return out


def expand_pair(label: str) -> list[tuple[str, str]]:
    """Element pairs (source, destination) of an edge label ``a[..]`` or ``a[..] -> b[..]``."""
    src, _, dst = label.partition(" -> ")
    s = expand(src)
    d = expand(dst) if dst else s
    assert len(s) == len(d), label
    return list(zip(s, d))


def parse(dot: str):
    """Nodes (name -> attributes) and visible edges (tail, head, label) of a DOT source.

    Edges drawn ``dir=back`` are returned in their logical direction.
    """
    graph = json.loads(diagram.render(dot, "json"))
    # Subgraphs (rank=same) are objects too; they list their nodes.
    nodes = {o["_gvid"]: o for o in graph["objects"] if "nodes" not in o}
    edges = []
    for e in graph.get("edges", []):
        if e.get("style") == "invis":
            continue
        tail, head = nodes[e["tail"]]["name"], nodes[e["head"]]["name"]
        if e.get("dir") == "back":
            tail, head = head, tail
        edges.append((tail, head, e.get("label", "")))
    return {o["name"]: o for o in nodes.values()}, edges


def lines_of(node: dict) -> list[str]:
    return node["label"].split("\\n")


def diagram_elements(dot: str, block_names) -> dict[str, Counter]:
    """Element-wise connections, inputs, outputs and free inputs drawn in a DOT source."""
    nodes, edges = parse(dot)
    blocks = set(block_names)
    succ: dict[str, list] = {}
    for t, h, lab in edges:
        succ.setdefault(t, []).append((h, lab))
    found = {"connections": Counter(), "outputs": Counter(), "inputs": Counter()}
    found["free"] = Counter()
    for t, h, lab in edges:
        if t in blocks and (h in blocks or h.startswith("fb")):
            # Follow a feedback route through its points and label node.
            labels, node = [lab] if lab else [], h
            while node not in blocks:
                if nodes[node].get("shape") == "plaintext":
                    labels.append(nodes[node]["label"])
                ((node, lab2),) = succ[node]
                if lab2:
                    labels.append(lab2)
            assert len(labels) == 1, f"{t} -> {node}: labels {labels}"
            for s, d in expand_pair(labels[0]):
                found["connections"][(t, s, node, d)] += 1
        elif t in blocks and h == f"out.{t}":
            for line in lines_of(nodes[h]):
                for s, d in expand_pair(line):
                    found["outputs"][(t, s, d)] += 1
        elif h in blocks and t == f"in.{h}":
            for line in lines_of(nodes[t]):
                for s, d in expand_pair(line):
                    found["inputs"][(h, s, d)] += 1
        elif h in blocks and t == f"free.{h}":
            for line in lines_of(nodes[t]):
                for s in expand(line.removesuffix(" = 0 (unconnected)")):
                    found["free"][(h, s)] += 1
    return found


def model_elements(sys) -> dict[str, Counter]:
    """Element-wise connections, inputs, outputs and free inputs of an interconnect."""
    out_owner, out_label, in_owner, in_label = [], [], [], []
    for s in sys.syslist:
        out_owner += [s.name] * s.noutputs
        out_label += list(s.output_labels)
        in_owner += [s.name] * s.ninputs
        in_label += list(s.input_labels)
    cmap = np.asarray(sys.connect_map)
    imap = np.asarray(sys.input_map).reshape(len(in_label), sys.ninputs)
    omap = np.asarray(sys.output_map)
    assert set(np.unique(cmap)) <= {0.0, 1.0}, "unit gains only in these models"
    conns = Counter(
        (out_owner[j], out_label[j], in_owner[i], in_label[i]) for i, j in zip(*np.nonzero(cmap))
    )
    inputs = Counter(
        (in_owner[i], sys.input_labels[k], in_label[i]) for i, k in zip(*np.nonzero(imap))
    )
    outputs = Counter(
        (out_owner[j], out_label[j], sys.output_labels[r]) for r, j in zip(*np.nonzero(omap))
    )
    driven = np.any(cmap != 0, axis=1) | np.any(imap != 0, axis=1)
    free = Counter((in_owner[i], in_label[i]) for i in np.nonzero(~driven)[0])
    return {"connections": conns, "inputs": inputs, "outputs": outputs, "free": free}


def mismatches(dot: str, sys) -> list[str]:
    """What the DOT source draws differently from the interconnect (empty: none)."""
    names = [s.name for s in sys.syslist]
    drawn = diagram_elements(dot, names)
    model = model_elements(sys)
    problems = []
    for kind in model:
        for item in sorted(set(model[kind]) | set(drawn[kind])):
            if drawn[kind][item] != model[kind][item]:
                problems.append(
                    f"{kind} {item}: drawn {drawn[kind][item]}x, in the model {model[kind][item]}x"
                )
    return problems


def dropped_copy(sys, block: str, signal: str):
    """A copy of sys whose connect_map lost the connection into block's input signal."""
    bad = copy.copy(sys)
    bad.connect_map = np.array(sys.connect_map, copy=True)
    offset = 0
    for s in sys.syslist:
        if s.name == block:
            row = offset + list(s.input_labels).index(signal)
            break
        offset += s.ninputs
    assert np.count_nonzero(bad.connect_map[row]) == 1
    bad.connect_map[row, :] = 0
    return bad


# ------------------------------------------------------ committed == model


@pytest.mark.parametrize("name", diagram.DIAGRAM_NAMES)
@pytest.mark.parametrize("ext", ["dot", "mmd"])
def test_committed_text_diagrams_match_model(name, ext):
    fname = f"{name}.{ext}"
    text = diagram.diagram_sources()[fname]
    path = DIAGRAMS / fname
    assert path.is_file(), f"diagrams/{fname} is missing; {HINT}"
    assert path.read_text(encoding="utf-8") == text, f"diagrams/{fname}: {HINT}"


@pytest.mark.parametrize("name", diagram.DIAGRAM_NAMES)
@pytest.mark.parametrize("ext", ["svg", "png"])
def test_committed_pictures_match_model(generated, name, ext):
    fname = f"{name}.{ext}"
    path = DIAGRAMS / fname
    assert path.is_file(), f"diagrams/{fname} is missing; {HINT}"
    assert path.read_bytes() == generated[fname], f"diagrams/{fname}: {HINT}"


def test_diagrams_folder_holds_exactly_the_generated_files(generated):
    on_disk = sorted(p.name for p in DIAGRAMS.iterdir() if p.is_file())
    assert on_disk == sorted(generated), HINT


def test_regeneration_is_byte_identical(generated):
    again = diagram.generate()
    assert again.keys() == generated.keys()
    for fname, data in generated.items():
        assert again[fname] == data, fname


def test_pictures_carry_no_version_time_or_path(generated):
    needles = [str(REPO), "/tmp/", "graphviz version", "16.1.0"]
    if len(str(Path.home())) > 1:
        needles.append(str(Path.home()))
    for fname, data in generated.items():
        for needle in needles:
            assert needle.encode() not in data, (fname, needle)
        if fname.endswith(".png"):
            chunks, pos = [], 8
            while pos < len(data):
                (size,) = struct.unpack(">I", data[pos : pos + 4])
                chunks.append(data[pos + 4 : pos + 8])
                pos += 12 + size
            assert set(chunks) <= {b"IHDR", b"IDAT", b"IEND", b"PLTE", b"tRNS"}, (fname, chunks)


# ------------------------------------------------------------- structure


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


def test_dropped_connection_is_detected(systems):
    sys = systems["fig3_loop"]
    bad = dropped_copy(sys, "plant", "q_dot[3]")
    committed = (DIAGRAMS / "fig3_loop.dot").read_text(encoding="utf-8")
    # The committed diagram no longer describes the changed model ...
    problems = mismatches(committed, bad)
    assert any("q_dot[3]" in p for p in problems), problems
    # ... and the diagram of the changed model differs from the committed one.
    title = "Fig. 3: closed-loop position control of the TDCR"
    redrawn = diagram.to_dot(diagram.wiring(bad), title)
    assert redrawn != committed
    assert mismatches(redrawn, bad) == []
    assert "q_dot[0..2,4..8]" in redrawn and "q_dot[3] = 0 (unconnected)" in redrawn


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


# ------------------------------------------------------------ FMU variant


def test_fmu_variant_is_the_loop_with_the_fmu_plant(systems):
    loop, fmu_loop = systems["fig3_loop"], systems["fig3_loop_fmu"]
    plant = next(s for s in loop.syslist if s.name == "plant")
    standin = next(s for s in fmu_loop.syslist if s.name == "plant")
    assert standin is not plant
    for attr in ("input_labels", "output_labels", "state_labels"):
        assert list(getattr(standin, attr)) == list(getattr(plant, attr))
    np.testing.assert_array_equal(fmu_loop.connect_map, loop.connect_map)
    np.testing.assert_array_equal(fmu_loop.output_map, loop.output_map)
    dot = (DIAGRAMS / "fig3_loop_fmu.dot").read_text(encoding="utf-8")
    assert "tdcr_plant.fmu, FMI 2.0 CoSimulation" in dot
    with pytest.raises(RuntimeError, match="stand-in"):
        standin._out(0.0, np.zeros(standin.nstates), np.zeros(standin.ninputs))


def test_fmu_standin_matches_the_fmu_variables():
    fmu = pytest.importorskip("tdcr_sys.fmu")
    if not all(hasattr(fmu, a) for a in ("MODEL_IDENTIFIER", "INPUT_NAMES", "OUTPUT_NAMES")):
        pytest.skip("tdcr_sys.fmu does not describe its variables")
    assert diagram.FMU_FILE == f"{fmu.MODEL_IDENTIFIER}.fmu"
    plant = next(s for s in diagram.loop_system().syslist if s.name == "plant")
    standin = diagram.fmu_plant_standin(plant)
    assert tuple(standin.input_labels) == tuple(fmu.INPUT_NAMES)
    assert tuple(standin.output_labels) == tuple(fmu.OUTPUT_NAMES)


# ------------------------------------------------------------------ table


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


def test_mermaid_lists_every_connection(systems):
    w = diagram.wiring(systems["fig3_loop"])
    text = (DIAGRAMS / "fig3_loop.mmd").read_text(encoding="utf-8")
    for e in w.connections:
        arrow = "-.->" if e.feedback else "-->"
        assert text.count(f'    {e.source} {arrow}|"{e.signal}"| {e.dest}\n') == 1, e.signal
    links = [line for line in text.splitlines() if "-->" in line or "-.->" in line]
    assert len(links) == len(w.connections) + len({e.source for e in w.outputs})


# -------------------------------------------------------------------- CLI


def _run(argv, capsys):
    parser = argparse.ArgumentParser(prog="tdcr-sys")
    diagram.add_cli(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    status = args.func(args)
    return status, capsys.readouterr().out


def test_cli_table(capsys, systems):
    status, out = _run(["diagram", "--table"], capsys)
    assert status == 0
    assert out == diagram.connection_table(diagram.wiring(systems["fig3_loop"]))


def test_cli_writes_the_committed_files(tmp_path, capsys):
    status, out = _run(["diagram", "--out", str(tmp_path)], capsys)
    assert status == 0
    for path in sorted(DIAGRAMS.iterdir()):
        assert (tmp_path / path.name).read_bytes() == path.read_bytes(), path.name
    assert _run(["diagram", "--check", "--out", str(tmp_path)], capsys)[0] == 0
    (tmp_path / "plant.dot").write_text("digraph {}\n", encoding="utf-8")
    status, out = _run(["diagram", "--check", "--out", str(tmp_path)], capsys)
    assert status == 1 and "plant.dot" in out and diagram.REGENERATE_COMMAND in out


def test_cli_registered_in_tdcr_sys(capsys):
    from tdcr_sys import cli

    parser = cli.build_parser()
    choices = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if "diagram" not in choices.choices:
        pytest.skip("tdcr_sys.cli does not register diagram.add_cli yet")
    assert cli.main(["diagram", "--table"]) == 0
    assert capsys.readouterr().out.startswith("signal")


def test_missing_renderer_names_the_package(monkeypatch, tmp_path, capsys):
    from tdcr_sys import cli

    monkeypatch.setattr(diagram.sysconfig, "get_path", lambda name: str(tmp_path))
    monkeypatch.setattr(diagram.shutil, "which", lambda name: None)
    with pytest.raises(diagram.RendererNotFound, match=r"pip install 'graphviz-pure==0\.2\.2'"):
        diagram.render("digraph {}", "svg")
    assert cli.main(["diagram", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "graphviz-pure" in err


def test_mermaid_copied_into_the_readme_is_current():
    """A Mermaid block pasted into README.md must be one of the generated ones, verbatim."""
    readme = REPO / "README.md"
    text = readme.read_text(encoding="utf-8") if readme.is_file() else ""
    blocks = re.findall(r"```mermaid\n(.*?)```", text, flags=re.S)
    pasted = [b for b in blocks if "by `tdcr-sys diagram`" in b]
    if not pasted:
        pytest.skip("README.md holds no generated Mermaid diagram")
    current = {v for k, v in diagram.diagram_sources().items() if k.endswith(".mmd")}
    for block in pasted:
        assert block in current, f"README.md: the Mermaid diagram is stale; paste it anew ({HINT})"


# ----------------------------------------------------------- unusual names


def _two_block_loop(ctrl_name: str, plant_name: str, signal: str = "y"):
    """A controller and a stateful plant in feedback, under the given names."""
    ctrl = ct.nlsys(
        None, lambda t, x, u, p: u[:1] - u[1:], inputs=["r", signal], outputs=["u"], name=ctrl_name
    )
    plant = ct.nlsys(
        lambda t, x, u, p: u,
        lambda t, x, u, p: x,
        inputs=["u"],
        outputs=[signal],
        states=1,
        name=plant_name,
    )
    return ct.interconnect(
        [ctrl, plant],
        connections=[
            [f"{plant_name}.u", f"{ctrl_name}.u"],
            [f"{ctrl_name}.{signal}", f"{plant_name}.{signal}"],
        ],
        inplist=[f"{ctrl_name}.r"],
        outlist=[f"{plant_name}.{signal}"],
        name="loop2",
    )


def test_dot_block_named_like_a_feedback_label_node_stays_a_block():
    """A block called fb1 used to be overwritten by the first feedback label node."""
    sys = _two_block_loop("fb1", "plant")
    dot = diagram.to_dot(diagram.wiring(sys), "t")
    nodes, _ = parse(dot)
    assert nodes["fb1"].get("shape", "box") == "box"
    assert mismatches(dot, sys) == []


# Mermaid takes only word characters as a node id, and these words are
# keywords of its flowchart grammar (an id like "end" or "sys[3]" -- the name
# python-control gives an unnamed system -- breaks the whole chart).
MERMAID_KEYWORDS = ["end", "graph", "flowchart", "subgraph", "style", "linkStyle"]
MERMAID_KEYWORDS += ["classDef", "class", "click", "call", "href", "interpolate"]


@pytest.mark.parametrize("name", ["sys[3]", "my block", "a-b", *MERMAID_KEYWORDS])
def test_mermaid_node_ids_are_safe_for_any_block_name(name):
    sys = _two_block_loop(name, "plant")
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
    text = diagram.to_mermaid(diagram.wiring(_two_block_loop("ctrl_1", "plant")), "t")
    assert '    ctrl_1["<b>ctrl_1</b>"]' in text
    assert "    plant -.->" in text


def test_mermaid_escapes_a_less_than_sign():
    """Mermaid reads ``<x`` in a label as an HTML tag and drops the text."""
    sys = _two_block_loop("ctrl", "plant", signal="y<x")
    text = diagram.to_mermaid(diagram.wiring(sys), "t")
    assert "<x" not in text
    assert '|"y#lt;x"|' in text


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
