"""What the command line says: descriptions, help, defaults, one error prefix, readable numbers."""

from __future__ import annotations

import argparse
import re

import pytest

from tdcr_sys.cli import main
from tdcr_sys.cli.info import format_info
from tdcr_sys.cli.parser import ERROR_PREFIX, build_parser


def _commands(parser=None, prog="tdcr-sys"):
    """Every (sub-)command parser below ``parser`` that runs something, by its prog."""
    parser = parser or build_parser()
    out = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                inner = _commands(sub, f"{prog} {name}")
                out.update(inner or {f"{prog} {name}": sub})
    return out


COMMANDS = _commands()


def _options(parser):
    return [
        a
        for a in parser._actions
        if a.option_strings and not isinstance(a, (argparse._HelpAction, argparse._VersionAction))
    ]


def test_every_command_is_found():
    assert {"tdcr-sys info", "tdcr-sys study run", "tdcr-sys study report"} <= set(COMMANDS)
    assert {"tdcr-sys fmu build", "tdcr-sys fmu check", "tdcr-sys fmu build-ssp"} <= set(COMMANDS)


@pytest.mark.parametrize("prog", sorted(COMMANDS))
def test_every_command_has_a_description(prog):
    assert COMMANDS[prog].description, f"{prog} --help has no description"


@pytest.mark.parametrize("prog", sorted(COMMANDS))
def test_every_option_has_help_that_names_its_default(prog):
    """Each option says what it is; one with a default value says which."""
    bad = []
    for a in _options(COMMANDS[prog]):
        if not a.help:
            bad.append(f"{a.option_strings[0]}: no help")
            continue
        default = a.default
        if default in (None, False) or isinstance(default, bool):
            continue
        shown = {str(default), f"{default:g}" if isinstance(default, float) else str(default)}
        if isinstance(default, (list, tuple)):
            shown = {" ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in default)}
        if "default" not in a.help and not any(s in a.help for s in shown):
            bad.append(f"{a.option_strings[0]}: default {default!r} not named")
    assert not bad, bad


@pytest.mark.parametrize(
    "prog, option",
    [
        ("tdcr-sys simulate", "--duration"),
        ("tdcr-sys fmu build-ssp", "--duration"),
        ("tdcr-sys study report", "--margin"),
        ("tdcr-sys study report", "--bins"),
        ("tdcr-sys study report", "--rank"),
    ],
)
def test_options_without_a_fixed_default_say_what_they_default_to(prog, option):
    action = next(a for a in _options(COMMANDS[prog]) if option in a.option_strings)
    assert "default" in action.help, action.help


def test_study_run_shows_out_as_required(capsys):
    usage = COMMANDS["tdcr-sys study run"].format_usage()
    assert " --out DIR" in usage and "[--out DIR]" not in usage
    with pytest.raises(SystemExit) as exc:
        main(["study", "run", "study.toml"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and err[0].startswith(ERROR_PREFIX)


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--kp", "x"],
        ["stability", "--study", "nonsense"],
        ["study", "report"],
        ["fmu", "build", "--fmi-version", "9"],
        ["nonsense"],
    ],
)
def test_usage_errors_have_the_one_prefix(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tdcr-sys: error: "), err
    if len(argv) > 1:
        assert err[0].endswith("--help)"), err  # where the command's options are listed


def test_errors_of_a_run_have_the_same_prefix(capsys):
    assert main(["simulate", "--duration", "1e12"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tdcr-sys: error: "), err


def test_info_prints_readable_numbers(robot, capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert out.strip() == format_info(robot, "the paper's robot (tdcr_sys.Robot())")
    assert "{" not in out and "[[" not in out and "'" not in out.replace("paper's", "")
    # angles to 4 significant digits, with their degrees; no full-precision floats
    assert "0, 2.094, 4.189 rad (0, 120, 240 deg)" in out
    assert not re.search(r"\d\.\d{7,}", out), out
    assert "[37.434, 62.566] mm" in out and "(0, 0, 150) mm" in out
