"""The command line under bad input: one line on stderr, exit 2, no half-written files."""

import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tdcr_sys.cli import main
from tdcr_sys.cli.parser import build_parser

TOKENS = [
    "simulate",
    "scenarios",
    "info",
    "--scenario",
    "circle",
    "spiral",
    "square",
    "--disturbance",
    "none",
    "paper",
    "wind",
    "--kp",
    "--k0",
    "--dt",
    "--duration",
    "--solver",
    "fixed",
    "adaptive",
    "--psi0",
    "--out",
    "--force",
    "nan",
    "inf",
    "-1",
    "0",
    "1e-3",
    "abc",
    "",
    "--trajectory",
    "--plant",
    "fmu",
    "--help-me",
    "3",
]


def test_interrupted_cli_run_leaves_no_half_written_files(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tdcr_sys.cli", "simulate", "--duration", "30", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    import time

    time.sleep(1.5)
    proc.send_signal(subprocess.signal.SIGINT)
    proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert not (out / "result.csv").exists() and not (out / "summary.json").exists()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=8))
def test_fuzz_cli_parser_gives_clean_errors(argv):
    parser = build_parser()
    try:
        parser.parse_args(argv)
    except SystemExit as exc:
        assert exc.code in (0, 2)


def test_cli_unknown_fmu_path_is_a_clean_error(tmp_path):
    code = main(
        ["simulate", "--duration", "0.01", "--plant", "fmu", "--fmu", str(tmp_path / "missing.fmu")]
    )
    assert code == 2


@pytest.mark.parametrize(
    "args",
    [
        ["--duration", "1e12"],
        ["--dt", "1e-20", "--duration", "0.01"],
        ["--duration", "1e308"],
        ["--dt", "5e-324"],
    ],
)
def test_huge_runs_exit_2_with_one_line(args, run_cli):
    proc = run_cli("simulate", *args, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "steps are allowed" in lines[0], proc.stderr
