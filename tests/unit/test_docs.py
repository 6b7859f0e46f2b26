"""The repository's Markdown files: clean bytes, and every relative link resolves in the checkout.

The links are checked against the repository as it is committed, not
against a docs build: a link into a folder the build generates (the
gallery's ``auto_examples/``, ``_build/``, ...; the folders of
``docs/.gitignore``) is broken for a reader of the repository.  A link
with an anchor (``model.md#tendon-map``) must name a heading of its
target, with the anchors GitHub and MyST (``myst_heading_anchors``) make.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
SKIP = {".git", ".venv", "build", "out", "node_modules"}


def _generated() -> list[Path]:
    """The folders and files the docs build makes (docs/.gitignore, one pattern a line)."""
    lines = (DOCS / ".gitignore").read_text(encoding="utf-8").splitlines()
    names = [ln.strip().rstrip("/") for ln in lines if ln.strip() and not ln.startswith("#")]
    return [DOCS / name for name in names]


GENERATED = _generated()


def _markdown_files() -> list[Path]:
    files = []
    for path in sorted(REPO.rglob("*.md")):
        rel = path.relative_to(REPO)
        if SKIP & set(rel.parts) or any(g == path or g in path.parents for g in GENERATED):
            continue
        files.append(path)
    return files


MARKDOWN = _markdown_files()
_IDS = [str(p.relative_to(REPO)) for p in MARKDOWN]

_FENCE = re.compile(r"^(```|~~~).*?^\1", flags=re.S | re.M)
_CODE = re.compile(r"`[^`\n]*`")
# [text](target) and ![alt](target), with an optional "title"
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
# the path argument of a MyST directive that names a file: ```{image} ../diagrams/x.svg
_DIRECTIVE = re.compile(r"^```\{(?:image|figure|include|literalinclude)\}\s+(\S+)", flags=re.M)


def _slug(heading: str) -> str:
    """The anchor of a heading, as GitHub makes it (and MyST's myst_heading_anchors)."""
    text = re.sub(r"`([^`]*)`", r"\1", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = _FENCE.sub("", path.read_text(encoding="utf-8"))
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*$", text, flags=re.M)}


def links(path: Path) -> list[str]:
    """The relative link targets of a Markdown file (code spans and blocks left out).

    Parameters
    ----------
    path : Path
        A Markdown file.
    """
    raw = path.read_text(encoding="utf-8")
    targets = [m.group(1) for m in _DIRECTIVE.finditer(raw)]
    text = _CODE.sub("", _FENCE.sub("", raw))
    targets += [m.group(1) for m in _LINK.finditer(text)]
    return [t for t in targets if not re.match(r"[a-zA-Z][a-zA-Z+.-]*:", t)]


def broken_link(source: Path, target: str) -> str | None:
    """Why ``target`` (a link in ``source``) does not resolve in the repository, or None.

    Parameters
    ----------
    source : Path
        The Markdown file that holds the link.
    target : str
        The link target as written (a relative path, optionally with ``#anchor``).
    """
    path, _, anchor = target.partition("#")
    dest = (source.parent / path).resolve() if path else source
    if not dest.exists():
        return "no such file"
    if any(g == dest or g in dest.parents for g in GENERATED):
        return "made only by the docs build"
    if REPO not in dest.parents and dest != REPO:
        return "outside the repository"
    if anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
        return f"no heading with the anchor #{anchor}"
    return None


def test_the_markdown_files_are_found():
    names = set(_IDS)
    assert {"README.md", "docs/index.md", "docs/validation.md", "docs/guide/ssp.md"} <= names


@pytest.mark.parametrize("path", MARKDOWN, ids=_IDS)
def test_no_control_bytes(path):
    """No CR or other control byte (a Python escape such as "\\r" typed into a string)."""
    data = path.read_bytes()
    bad = sorted({b for b in data if b < 0x20 and b != 0x0A or b == 0x7F})
    assert not bad, [
        f"line {data[: data.index(bytes([b]))].count(10) + 1}: byte {b:#04x}" for b in bad
    ]


@pytest.mark.parametrize("path", MARKDOWN, ids=_IDS)
def test_every_relative_link_resolves(path):
    bad = [(t, why) for t in links(path) if (why := broken_link(path, t))]
    assert not bad, bad


def test_the_link_check_can_fail(tmp_path):
    page = DOCS / "guide" / "simulate.md"
    assert broken_link(page, "../auto_examples/quickstart.rst") is not None
    assert broken_link(page, "../model.md#no-such-heading") is not None
    assert broken_link(page, "../model.md#tendon-map") is None
    assert broken_link(page, "../../examples/quickstart.py") is None
    (tmp_path / "a.md").write_text("# A b `c`\n\n[x](b.md) ![y](a.md#a-b-c)\n", encoding="utf-8")
    assert links(tmp_path / "a.md") == ["b.md", "a.md#a-b-c"]


def _guide_pages() -> list[Path]:
    """The pages of the user guide's table of contents (docs/guide/index.md), in order."""
    text = (DOCS / "guide" / "index.md").read_text(encoding="utf-8")
    block = re.search(r"```\{toctree\}\n(.*?)```", text, flags=re.S).group(1)
    names = [ln.strip() for ln in block.splitlines() if ln.strip() and not ln.startswith(":")]
    return [DOCS / "guide" / f"{name}.md" for name in names]


@pytest.mark.parametrize("name", ["README.md", "docs/index.md"])
def test_the_guide_lists_name_every_guide_page(name):
    """README.md and the docs' front page link every page of the user guide."""
    source = REPO / name
    linked = {(source.parent / t.partition("#")[0]).resolve() for t in links(source)}
    pages = _guide_pages()
    assert len(pages) >= 11
    missing = [p.name for p in pages if p.resolve() not in linked]
    assert not missing, f"{name} does not link the guide pages {missing}"


# A timing typed into prose ("about 3 s", "~120x", "took 8.5 s", "60x faster") goes
# stale: the pages take theirs from the docs build (docs/design.md, "Numbers in the
# docs").  The paper's own numbers are no timings.
_TIMING = re.compile(
    r"(?:\babout|~)\s?\d+(?:\.\d+)?\s?(?:ms|s|min|x)\b"
    r"|\b\d+(?:\.\d+)?x (?:faster|slower)"
    r"|\b(?:takes|took) (?:about )?\d+(?:\.\d+)?\s?(?:ms|s|min)\b"
)
_PAPER = ("the spiral takes 3 s",)


def typed_timings(text: str) -> list[str]:
    """The typed timings of a Markdown text's prose (code blocks and spans left out).

    Parameters
    ----------
    text : str
        A Markdown page.
    """
    prose = _CODE.sub("", _FENCE.sub("", text))
    return [
        m.group(0)
        for m in _TIMING.finditer(prose)
        if not any(p in prose[max(0, m.start() - 20) : m.end()] for p in _PAPER)
    ]


@pytest.mark.parametrize(
    "path",
    [p for p in MARKDOWN if p.name != "CHANGELOG.md"],
    ids=lambda p: str(p.relative_to(REPO)),
)
def test_no_typed_timings(path):
    """The changelog records history; every other page measures its timings or names a bench."""
    assert not typed_timings(path.read_text(encoding="utf-8"))


def test_the_timing_scan_finds_typed_timings():
    text = "It takes about 12 s. ~120x faster (a 30 s circle in ~45 ms); 60x faster; took 8.5 s"
    assert typed_timings(text) == [
        "takes about 12 s",
        "~120x",
        "~45 ms",
        "60x faster",
        "took 8.5 s",
    ]
    assert typed_timings("`about 3 s` in code, **Why the spiral takes 3 s.**") == []
