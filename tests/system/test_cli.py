"""The tdcr-sys command line: outputs on disk, exit codes, one-line errors."""

import csv
import json

import pytest

from tdcr_sys.cli import main
from tdcr_sys.simulate import SUMMARY_KEYS


def test_simulate_writes_csv_summary_and_figures(tmp_path):
    out = tmp_path / "run"
    code = main(["simulate", "--scenario", "circle", "--duration", "2", "--out", str(out)])
    assert code == 0
    with (out / "result.csv").open() as fh:
        header = next(csv.reader(fh))
        rows = list(csv.reader(fh))
    assert header[:5] == ["time", "p[0]", "p[1]", "p[2]", "p_d[0]"]
    for name in ("e[2]", "psi[5]", "q[8]", "q_dot_cmd[8]", "q_dot[8]", "omega[8]"):
        assert name in header
    assert len(rows) == 2001
    summary = json.loads((out / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in summary
    assert summary["steps"] == 2000
    assert summary["params"]["scenario"] == "circle"
    assert summary["params"]["psi_s"] == [0.0] * 6
    from tdcr_sys.plotting.simulation import figure_names

    # every figure the run names, the companion's panel (d) too
    for name in figure_names("circle"):
        assert (out / name).stat().st_size > 10_000
    assert not list(out.glob(".*.tmp"))


def test_simulate_from_a_given_start_configuration(tmp_path):
    from tdcr_sys.robot import Robot

    out = tmp_path / "run"
    psi_s = [0.4, 0.3, 0.2, -1.0, 0.5, 2.0]
    args = ["simulate", "--duration", "0.1", "--no-figures", "--out", str(out), "--psi-s"]
    assert main(args + [str(a) for a in psi_s]) == 0
    with (out / "result.csv").open() as fh:
        first = next(csv.DictReader(fh))
    tip = Robot().tip(psi_s)
    for i in range(3):
        assert float(first[f"p[{i}]"]) == pytest.approx(tip[i], abs=1e-9)
    assert json.loads((out / "summary.json").read_text())["params"]["psi_s"] == psi_s


def test_existing_results_need_force(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["simulate", "--duration", "0.1", "--no-figures", "--out", str(out)]
    assert main(args) == 0
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--force" in err[0]
    assert main(args + ["--force"]) == 0


@pytest.mark.parametrize(
    "args, needle",
    [
        (["simulate", "--scenario", "square"], "invalid choice"),
        (["simulate", "--kp", "nan"], "finite"),
        (["simulate", "--kp", "-3"], ">= 0"),
        (["simulate", "--dt", "0"], "> 0"),
        (["simulate", "--duration", "0.0015", "--dt", "0.001"], "multiple of dt"),
        (["simulate", "--trajectory", "no-such-file.csv"], "does not exist"),
        (["simulate", "--psi0", "1", "2"], "expected 6"),
        (["simulate", "--psi-s", "0", "0", "0", "0", "inf", "0"], "finite"),
        (["simulate", "--psi-s", "4", "0", "0", "0", "0", "0"], "theta_max"),
        (["nonsense"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, needle, cli):
    proc = cli(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines and needle in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len([ln for ln in lines if "error" in ln]) == 1


def test_trajectory_csv(tmp_path, cli):
    path = tmp_path / "path.csv"
    path.write_text("t,x,y,z\n0,40,0,120\n1,40,10,118\n2,35,20,115\n")
    out = tmp_path / "run"
    assert main(["simulate", "--trajectory", str(path), "--no-figures", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 2000
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,1,2\n")
    proc = cli("simulate", "--trajectory", str(bad))
    assert proc.returncode == 2 and "lacks column" in proc.stderr


def test_unreachable_trajectory_reports_time_and_point(tmp_path, cli):
    path = tmp_path / "far.csv"
    path.write_text("t,x,y,z\n0,40,0,120\n1,120,0,120\n")
    proc = cli("simulate", "--trajectory", str(path))
    assert proc.returncode == 2
    assert "unreachable at t = " in proc.stderr and "mm from the base" in proc.stderr


def test_scenarios_lists_presets(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for word in ("circle", "spiral", "none", "paper", "differential"):
        assert word in out


@pytest.mark.parametrize(
    "args, needle",
    [
        (["simulate", "--fmu", "plant.fmu"], "--plant fmu"),
        (["simulate", "--plant", "fmu", "--solver", "adaptive"], "--solver fixed"),
    ],
)
def test_options_that_would_be_ignored_or_clash_are_errors(args, needle, cli):
    proc = cli(*args, "--duration", "0.01")
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_unwritable_out_folder_is_a_clean_error(tmp_path, run_cli):
    afile = tmp_path / "afile"
    afile.write_text("not a folder\n")
    proc = run_cli("simulate", "--duration", "0.01", "--no-figures", "--out", str(afile / "run"))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Not a directory" in proc.stderr
