"""tdcr-sys simulate end to end: run names, path ends, streamed results, companion, SIGTERM."""

import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tdcr_sys.cli import main

PATH = "t,x,y,z\n0,40,0,120\n0.5,40,10,118\n1,35,20,115\n"


@pytest.fixture
def figure8(tmp_path):
    path = tmp_path / "figure8.csv"
    path.write_text(PATH)
    return path


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def test_a_csv_trajectory_is_named_by_its_file_everywhere(tmp_path, figure8, capsys):
    out = tmp_path / "run"
    args = ["simulate", "--trajectory", str(figure8), "--out", str(out), "--dpi", "50"]
    assert main(args) == 0
    text = capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    figures = [n for n in names if n.endswith(".png")]
    assert figures and all(n.startswith("figure8_") for n in figures)
    assert not [n for n in names if "circle" in n]
    summary = _summary(out)
    assert summary["name"] == "figure8" == summary["params"]["trajectory"]
    assert summary["params"]["scenario"] == "circle"  # it still sets the disturbance frequency
    assert summary["params"]["trajectory_end"] == "error"
    assert "circle /" not in text and "figure8 / none" in text
    assert "companion: figure8 / paper" in text
    # each metric once: at the top level, as SimulationResult.metrics; the companion's beside
    assert "metrics" not in summary
    comp = summary["companion"]
    assert comp["disturbance"] == "paper" and comp["name"] == "figure8"
    assert set(comp["metrics"]) <= set(summary) and comp["metrics"]["steps"] == 1000
    assert comp["metrics"]["saturation_fraction"] != summary["saturation_fraction"]
    # the informative metrics first, for the main run and the companion
    for part in text.split("companion:"):
        lines = [ln.split()[0] for ln in part.splitlines() if ln.startswith("  ")]
        assert lines.index("max_error_after_5s_mm") < lines.index("max_error_after_settling_mm")
        assert lines[0] == "settling_time_s"


def test_a_run_longer_than_the_path_is_refused_before_it_runs(tmp_path, figure8, capsys):
    out = tmp_path / "run"
    args = ["simulate", "--trajectory", str(figure8), "--duration", "1.5", "--no-figures"]
    assert main(args + ["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "1.5 s" in err and "ends at 1 s" in err and "--trajectory-end hold" in err
    assert not out.exists()  # refused before anything was made
    args += ["--no-companion", "--trajectory-end", "hold", "--out", str(out)]
    assert main(args) == 0
    assert _summary(out)["params"]["trajectory_end"] == "hold"
    with (out / "result.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1501
    for row in rows[1000:]:  # the last waypoint is held
        assert [float(row[f"p_d[{i}]"]) for i in range(3)] == [35.0, 20.0, 115.0]


def test_record_every_and_parquet_keep_the_metrics_of_every_step(tmp_path):
    import pyarrow.parquet as pq

    full, thin = tmp_path / "full", tmp_path / "thin"
    args = ["simulate", "--duration", "1", "--no-figures", "--no-companion"]
    assert main(args + ["--out", str(full)]) == 0
    extra = ["--record-every", "7", "--results-format", "parquet"]
    assert main(args + extra + ["--out", str(thin)]) == 0
    a, b = _summary(full), _summary(thin)
    for key in ("settling_time_s", "rms_error_after_settling_mm", "hold_steps", "tendon_min_mm"):
        assert a[key] == b[key]
    table = pq.read_table(thin / "result.parquet")
    assert table.num_rows == len(range(0, 1001, 7)) == b["result_file"]["rows"]
    assert b["result_file"]["record_every"] == 7 and b["result_file"]["format"] == "parquet"
    raw = (thin / "result.parquet").read_bytes()
    assert b["result_file"]["sha256"] == hashlib.sha256(raw).hexdigest()
    ref = np.loadtxt(full / "result.csv", delimiter=",", skiprows=1)
    assert np.array_equal(table.column("time").to_numpy(), np.arange(0, 1001, 7) * 1e-3)
    assert np.allclose(table.column("time").to_numpy(), ref[::7, 0], rtol=1e-11, atol=0)
    col = (full / "result.csv").read_text().splitlines()[0].split(",").index("q[4]")
    assert np.allclose(table.column("q[4]").to_numpy(), ref[::7, col], rtol=1e-11, atol=0)
    # the other format replaces the old file: never two runs' files side by side
    assert main(args + ["--out", str(thin), "--force"]) == 0
    assert not (thin / "result.parquet").exists() and (thin / "result.csv").exists()


def test_streamed_result_files_get_the_umask_mode(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "run"
        assert main(["simulate", "--duration", "0.1", "--no-figures", "--out", str(out)]) == 0
    finally:
        os.umask(old)
    for name in ("result.csv", "summary.json"):
        assert ((out / name).stat().st_mode & 0o777) == 0o644


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--record-every", "0", "--out", "x"], "must be >= 1"),
        (["--record-every", "1.5", "--out", "x"], "not an integer"),
        (["--record-every", "5"], "--record-every is only used"),
        (["--results-format", "parquet"], "--results-format is only used"),
        (["--results-format", "xlsx", "--out", "x"], "invalid choice"),
        (["--figure-format", "png,bmp", "--out", "x"], "bmp"),
        (["--dpi", "10", "--out", "x"], "[50, 1200]"),
        (["--dpi", "300", "--out", "x", "--no-figures"], "--dpi is only used"),
        (["--trajectory-end", "loop"], "invalid choice"),
    ],
)
def test_bad_output_options_are_one_line_errors(args, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(["simulate", "--duration", "0.01", *args])
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_sigterm_stops_the_run_and_its_companion_and_leaves_no_files(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "tdcr_sys", "simulate", "--duration", "60", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    children = []
    while time.monotonic() < deadline:
        staged = list(out.glob(".result.csv.*.tmp")) if out.exists() else []
        kids = f"/proc/{proc.pid}/task/{proc.pid}/children"
        children = open(kids).read().split() if os.path.exists(kids) else []
        if staged and children and staged[0].stat().st_size > 0:
            break
        time.sleep(0.2)
    assert children, "the companion process never started"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "terminated" in err
    # the folder this run made is removed again; nothing half-written is left in any case
    left = [p.name for p in out.iterdir()] if out.exists() else []
    assert not [n for n in left if n.endswith(".tmp")] and "summary.json" not in left
    assert "result.csv" not in left
    time.sleep(0.5)
    for pid in children:
        with pytest.raises(ProcessLookupError):
            os.kill(int(pid), 0)
