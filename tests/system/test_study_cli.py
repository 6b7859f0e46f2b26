"""``tdcr-sys study`` end to end: bad files, a killed run resumed, failed cases retried."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from support.study import journal_keys, table, write

from tdcr_sys import study as st
from tdcr_sys.cli import main


def test_cli_bad_study_exits_2_with_one_line(tmp_path, capsys):
    path = write(tmp_path, "[sweep]\nkpp = [1, 2]\n", name="bad.toml")
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sweep.kpp" in err[0]
    assert main(["study", "run", str(tmp_path / "missing.toml"), "--out", "x"]) == 2
    assert main(["study", "report", str(tmp_path / "nothing")]) == 2


# -- running --------------------------------------------------------------------


def test_killed_study_resumes(tmp_path):
    """SIGKILL a 2-worker study after a few cases; the resumed table equals a clean run."""
    # 1.5 s runs (~0.3 s of compute each): the kill lands well before the end.
    path = write(
        tmp_path,
        """
        name = "kill"
        metrics = ["max_error_mm", "saturation_fraction"]
        [base]
        scenario = "circle"
        disturbance = "paper"
        duration = 1.5
        [sweep]
        kp = [5, 10, 15, 20, 25, 30]
        omega_max = [0.4, 0.6]
        """,
    )
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "tdcr_sys.cli", "study", "run", str(path), "--out", str(out)]
    proc = subprocess.Popen(
        cmd + ["--workers", "2", "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    journal = out / st.JOURNAL
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.exists() and len(journal.read_text().splitlines()) >= 3:
                break
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    first = set(journal_keys(out))
    study = st.load_study(path)
    assert 3 <= len(first) < len(study.cases()), "the study was not interrupted midway"
    res = st.run_study(study, out, workers=1)
    assert res.executed == len(study.cases()) - len(first)
    keys = journal_keys(out)
    assert len(keys) == len(set(keys)) == len(study.cases())  # no case recorded twice
    st.run_study(study, tmp_path / "ref", workers=2)
    assert table(out) == table(tmp_path / "ref")


def test_failed_cases_are_recorded_and_retried(tmp_path, capsys):
    path = write(
        tmp_path,
        """
        metrics = ["max_error_mm"]
        [base]
        duration = 0.2
        [sweep]
        k0 = [1.0, -1.0]
        trajectory.radius = [40.0, 200.0]
        """,
    )
    out = tmp_path / "run"
    args = ["study", "run", str(path), "--out", str(out), "--workers", "1", "--no-progress"]
    assert main(args) == 0
    rows = {(r["k0"], r["trajectory.radius"]): r for r in st.load_results(out)}
    assert rows[(1.0, 40.0)]["status"] == "ok" and rows[(1.0, 40.0)]["max_error_mm"] > 0
    assert rows[(1.0, 200.0)]["status"] == "failed"
    assert "unreachable" in rows[(1.0, 200.0)]["error"]
    for radius in (40.0, 200.0):
        r = rows[(-1.0, radius)]
        assert r["status"] == "failed" and r["max_error_mm"] is None
        assert r["error"].startswith("ParameterError: k0 must be >= 0")
    assert "1 ok, 3 failed" in capsys.readouterr().out
    assert main(args) == 0  # failed cases are results: not run again
    assert len(journal_keys(out)) == 4
    assert main(args + ["--retry-failed"]) == 0
    keys = journal_keys(out)
    assert len(keys) == 7
    failed_keys = {r["key"] for r in rows.values() if r["status"] == "failed"}
    assert set(keys[4:]) == failed_keys  # only the failed ones ran again
    again = {(r["k0"], r["trajectory.radius"]): r for r in st.load_results(out)}
    assert len(again) == 4
    assert again[(1.0, 40.0)]["max_error_mm"] == rows[(1.0, 40.0)]["max_error_mm"]


def test_report_of_a_log_spaced_sweep_whose_metric_never_has_a_value(tmp_path, capsys):
    """A metric with no finite value on a log-spaced axis is drawn empty, not a crash."""
    path = write(
        tmp_path,
        """
        name = "never"
        metrics = ["settling_time_s", "max_error_mm"]
        [base]
        scenario = "circle"
        duration = 0.02
        [sweep]
        omega_max = [0.01, 0.3, 0.5]
        """,
    )
    out = tmp_path / "out"
    assert main(["study", "run", str(path), "--out", str(out), "--workers", "1"]) == 0
    assert main(["study", "report", str(out)]) == 0
    assert "settling_time_s" in (out / "report.md").read_text()
