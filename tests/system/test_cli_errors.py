"""The command line under bad input: one line on stderr, exit 2, no half-written files."""

import signal
import subprocess
import sys
import time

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
    """Ctrl-C while the results stream to their temporary file: exit 130, nothing left."""
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tdcr_sys.cli", "simulate", "--duration", "30", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        # a suite started in the background (`pytest &`) ignores SIGINT, and
        # so would the child it inherits that from: the run finished, exit 0
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    # interrupted mid-write, not at a guessed moment of its start-up
    deadline = time.monotonic() + 60
    while not list(out.glob(".result.csv.*")) and proc.poll() is None:
        assert time.monotonic() < deadline, "the run never started writing"
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    # the folder the run made goes with it: no result, whole or half
    assert not out.exists()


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
def test_huge_runs_exit_2_with_one_line(args, cli):
    proc = cli("simulate", *args, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "steps are allowed" in lines[0], proc.stderr


@pytest.mark.parametrize("option", ["--out", "--trajectory", "--fmu"])
def test_empty_path_options_are_errors(option, cli):
    """`--out ""` used to exit 0 writing nothing, `--trajectory ""` ran the default circle."""
    proc = cli("simulate", "--duration", "0.01", option, "", timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and "file or folder name" in lines[0]


def test_solver_warnings_do_not_add_lines_to_an_error(cli):
    """An absurd motor limit makes LSODA warn and fail: the user sees the error line only."""
    proc = cli(
        "simulate", "--solver", "adaptive", "--omega-max", "1e300", "--duration", "1", timeout=120
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tdcr-sys: error:"), proc.stderr


def test_a_failed_run_leaves_no_output_folder_behind(tmp_path, cli):
    out = tmp_path / "new"
    proc = cli("simulate", "--duration", "1e12", "--out", str(out), timeout=60)
    assert proc.returncode == 2
    assert not out.exists()


def test_unwritable_out_fails_before_the_run(tmp_path, monkeypatch, capsys):
    """The folder is made (and locked) first: the run never starts when --out cannot be written."""
    import importlib

    # (the package attribute tdcr_sys.simulate is the function; take the module)
    simmod = importlib.import_module("tdcr_sys.simulate")

    def must_not_run(*args, **kwargs):
        raise AssertionError("the simulation ran before --out was checked")

    monkeypatch.setattr(simmod, "simulate", must_not_run)
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["simulate", "--out", str(blocker / "run")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_figures_follow_the_overwrite_rule(tmp_path, cli):
    out = tmp_path / "run"
    out.mkdir()
    (out / "circle_figure.png").write_bytes(b"mine")
    proc = cli("simulate", "--duration", "0.01", "--out", str(out), timeout=120)
    assert proc.returncode == 2 and "circle_figure.png" in proc.stderr and "--force" in proc.stderr
    assert (out / "circle_figure.png").read_bytes() == b"mine"
    assert not (out / "result.csv").exists()


def test_two_runs_into_one_folder_do_not_both_succeed(tmp_path):
    """Without --force, one of two concurrent runs wins and the other exits 2 (never both 0)."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "tdcr_sys", "simulate", "--duration", "2", "--out", str(out)]
    cmd += ["--no-figures"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in "ab"]
    results = [(p.wait(timeout=300), p.stderr.read().decode()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, 2], results
    loser = next(err for rc, err in results if rc == 2)
    assert ("another `tdcr-sys simulate`" in loser) or ("already holds results" in loser)


def test_sigterm_while_writing_leaves_no_temporary_file(tmp_path):
    """SIGTERM in the middle of the CSV write: temporary files are removed, exit 143."""
    import signal
    import time

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "tdcr_sys", "simulate", "--duration", "30", "--out", str(out)]
    proc = subprocess.Popen(cmd + ["--no-figures"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and any(p.name.endswith(".tmp") for p in out.iterdir()):
            proc.send_signal(signal.SIGTERM)
            break
        time.sleep(0.005)
    else:
        pytest.skip("the CSV write was not caught in flight")
    proc.communicate(timeout=60)
    assert proc.returncode == 143
    # the folder this run made is removed again; in any case no temporary file stays
    left = [p.name for p in out.iterdir()] if out.exists() else []
    assert not [n for n in left if n.endswith(".tmp")] and "summary.json" not in left
