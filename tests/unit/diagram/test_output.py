"""The committed block diagrams (diagrams/) against the live model, byte for byte."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest
from support.diagram import DIAGRAMS, HINT, REPO

from tdcr_sys import diagram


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


def test_mermaid_copied_into_the_docs_is_current():
    """The Mermaid blocks pasted into README.md and docs/design.md are generated ones, verbatim."""
    pasted = {}
    for name in ("README.md", "docs/design.md"):
        path = REPO / name
        text = path.read_text(encoding="utf-8") if path.is_file() else ""
        blocks = re.findall(r"```mermaid\n(.*?)```", text, flags=re.S)
        pasted[name] = [b for b in blocks if "by `tdcr-sys diagram`" in b]
    assert any(pasted.values()), "no generated Mermaid diagram in README.md or docs/design.md"
    current = {v for k, v in diagram.diagram_sources().items() if k.endswith(".mmd")}
    for name, blocks in pasted.items():
        for block in blocks:
            assert block in current, f"{name}: the Mermaid diagram is stale; paste it anew ({HINT})"
