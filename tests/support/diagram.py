"""Reading a DOT diagram back, independently of how :mod:`tdcr_sys.diagram` groups signals.

The structural checks read a diagram through the renderer's own DOT parser
(``graphviz-pure -Tjson``) and compare it with the interconnect's
``connect_map``, ``input_map`` and ``output_map`` element by element.
"""

from __future__ import annotations

import copy
import json
import re
from collections import Counter
from pathlib import Path

import control as ct
import numpy as np

from tdcr_sys import diagram

REPO = Path(__file__).resolve().parents[2]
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
FIG3_TITLE = "Fig. 3: closed-loop position control of the TDCR"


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
        # a long signal list is written on two lines: name, then its elements
        edges.append((tail, head, e.get("label", "").replace("\\n", "")))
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


def two_block_loop(ctrl_name: str, plant_name: str, signal: str = "y"):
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
