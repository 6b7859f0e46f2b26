"""The layers: docs/design.md's layout table holds every module, and every import goes down.

The table gives each module a layer; a module may import (at module level
or inside a function) from its own layer and the layers below, and the
import graph has no cycle.  A package's ``__init__`` belongs to its folder.
"""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "tdcr_sys"
DESIGN = ROOT / "docs" / "design.md"

_ROW = re.compile(r"^\|\s*(\d+)\s*\|\s*`(tdcr_sys/[\w/]*)`\s*\|([^|]*)\|")


def _table() -> dict:
    """Module name (``tdcr_sys.loop.runner``) -> layer, from the design page's table."""
    layers = {}
    for line in DESIGN.read_text().splitlines():
        m = _ROW.match(line)
        if not m:
            continue
        layer, where = int(m.group(1)), m.group(2).strip("/").replace("/", ".")
        for name in re.findall(r"`(\w+)`", m.group(3)):
            mod = where if name == "__init__" else f"{where}.{name}"
            assert mod not in layers, f"{mod} is in the table twice"
            layers[mod] = layer
        if where != "tdcr_sys":
            layers.setdefault(where, layer)  # the folder's __init__
    return layers


def _modules() -> dict:
    """Module name -> file of every module of the package."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, modules) -> str | None:
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in modules:
            return cand
    return None


def _imports(path: Path, modules) -> set:
    """The package's modules a file imports, anywhere in it (functions too)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for n in names:
            if n.startswith("tdcr_sys"):
                target = _resolve(n, modules)
                if target is not None:
                    out.add(target)
    return out


@pytest.fixture(scope="module")
def graph():
    modules = _modules()
    return {m: _imports(p, modules) - {m} for m, p in modules.items()}


def _layer_of(mod: str, layers: dict) -> int:
    while mod not in layers and "." in mod:
        mod = mod.rsplit(".", 1)[0]
    return layers[mod]


def test_the_table_lists_every_module_once():
    layers, modules = _table(), _modules()
    assert set(layers) == set(modules) - {"tdcr_sys._csrc"}


def test_every_import_goes_down(graph):
    layers = _table()
    up = []
    for src, targets in graph.items():
        for dst in targets:
            if src.startswith(dst + ".") or dst.startswith(src + "."):
                continue  # a package and its own modules: its face
            if _layer_of(dst, layers) > _layer_of(src, layers):
                up.append(f"{src} ({_layer_of(src, layers)}) -> {dst} ({_layer_of(dst, layers)})")
    assert not up, "imports from a lower layer into a higher one:\n" + "\n".join(sorted(up))


def test_no_import_cycle(graph):
    color, stack, cycles = {}, [], []

    def visit(u):
        color[u] = 1
        stack.append(u)
        for v in sorted(graph.get(u, ())):
            if v.startswith(u + "."):
                continue  # a package's face hands its modules' names on
            if color.get(v) == 1:
                cycles.append(" -> ".join(stack[stack.index(v) :] + [v]))
            elif v not in color:
                visit(v)
        stack.pop()
        color[u] = 2

    for m in sorted(graph):
        if m not in color:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_check_sees_an_upward_import(tmp_path):
    """The parser finds a function-level import (the kind a lower layer would hide)."""
    f = tmp_path / "m.py"
    f.write_text("def g():\n    from tdcr_sys.cli import main\n    return main\n")
    assert _imports(f, _modules()) == {"tdcr_sys.cli.main"}
