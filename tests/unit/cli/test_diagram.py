"""``tdcr-sys diagram``: the table, writing the committed files, the freshness check, errors."""

from __future__ import annotations

import argparse

import pytest
from support.diagram import DIAGRAMS

from tdcr_sys import diagram
from tdcr_sys.cli import diagram as cli_diagram
from tdcr_sys.diagram import renderer
from tdcr_sys.errors import ToolNotFoundError


def _run(argv, capsys):
    parser = argparse.ArgumentParser(prog="tdcr-sys")
    cli_diagram.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    status = args.func(args)
    return status, capsys.readouterr().out


def test_cli_table(capsys):
    status, out = _run(["diagram", "--table"], capsys)
    assert status == 0
    assert out == diagram.connection_table(diagram.wiring(diagram.loop_system()))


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
    from tdcr_sys.cli.parser import build_parser

    parser = build_parser()
    choices = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert "diagram" in choices.choices
    assert cli.main(["diagram", "--table"]) == 0
    assert capsys.readouterr().out.startswith("signal")


def test_missing_renderer_names_the_package(monkeypatch, tmp_path, capsys):
    from tdcr_sys import cli

    monkeypatch.setattr(renderer.sysconfig, "get_path", lambda name: str(tmp_path))
    monkeypatch.setattr(renderer.shutil, "which", lambda name: None)
    with pytest.raises(ToolNotFoundError, match=r"pip install 'graphviz-pure==0\.2\.2'"):
        diagram.render("digraph {}", "svg")
    assert cli.main(["diagram", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "graphviz-pure" in err
