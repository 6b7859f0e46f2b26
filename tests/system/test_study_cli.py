"""``tdcr-sys study`` end to end: bad files, killed runs (resumed, no process left), timeouts."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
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
    # 0.6 s runs (~0.1 s of compute each): after the third record there are
    # still ~0.4 s of cases left, the poll below looks every 20 ms
    path = write(
        tmp_path,
        """
        name = "kill"
        metrics = ["max_error_mm", "saturation_fraction"]
        [base]
        scenario = "circle"
        disturbance = "paper"
        duration = 0.6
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
    # the clean run in this process (a case's numbers do not depend on where it runs)
    st.run_study(study, tmp_path / "ref", workers=1)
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


# -- stopping a run --------------------------------------------------------------


def _group(pgid: int) -> list[str]:
    """Live processes (not zombies) of process group ``pgid``: "pid state command"."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2 :].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(f"{stat.parent.name} {fields[0]} {text[: text.rindex(')') + 1]}")
    return out


def _read_to_eof(fh, seconds: float) -> bytes:
    """Everything on a pipe until end of file; fails if no EOF comes within ``seconds``."""
    data, deadline = b"", time.monotonic() + seconds
    while True:
        left = deadline - time.monotonic()
        assert left > 0, "the pipe is still held open (by a process left behind)"
        ready, _, _ = select.select([fh], [], [], left)
        if ready:
            chunk = os.read(fh.fileno(), 65536)
            if not chunk:
                return data
            data += chunk


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_killing_a_study_run_leaves_no_process_behind(tmp_path, sig):
    """The fork server, the workers and the resource tracker used to outlive a killed run,
    holding its stdout open: a pipeline reading it hung."""
    path = write(
        tmp_path,
        """
        metrics = ["max_error_mm"]
        [base]
        duration = 60.0
        [sweep]
        kp = [5, 10, 15, 20]
        """,
    )
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "tdcr_sys.cli", "study", "run", str(path), "--out", str(out)]
    proc = subprocess.Popen(
        cmd + ["--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        # main, resource tracker, fork server and two workers
        deadline = time.monotonic() + 120
        while len(_group(proc.pid)) < 5 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.1)
        assert len(_group(proc.pid)) >= 5, _group(proc.pid)
        time.sleep(0.5)
        os.kill(proc.pid, sig)  # the parent only, as a CI runner or `kill PID` does
        proc.wait(timeout=30)
        _read_to_eof(proc.stdout, 10)
        err = _read_to_eof(proc.stderr, 5).decode().strip().splitlines()
        deadline = time.monotonic() + 5
        while _group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _group(proc.pid) == []
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.stdout.close()
        proc.stderr.close()
    if sig == signal.SIGTERM:
        assert proc.returncode == 143
        assert err == ["tdcr-sys: terminated (SIGTERM); the recorded cases are kept"]
        assert (out / st.RESULTS_CSV).exists()
    else:
        assert proc.returncode == -signal.SIGKILL


# -- options, connections, folders -------------------------------------------------


def test_progress_bars_only_on_a_terminal(tmp_path, capsys, monkeypatch):
    """`study run` drew tqdm bars into a non-tty stderr (a log, a CI step)."""
    seen = []

    def fake_run_study(study, out_dir, **kw):
        seen.append(kw["progress"])
        return st.StudyRun(out_dir, 0, 0, 0, 0, 0, "serial", 0.0, {"parquet": "p", "csv": "c"})

    monkeypatch.setattr(st, "run_study", fake_run_study)
    path = write(tmp_path, "[base]\nduration = 0.02\n")
    args = ["study", "run", str(path), "--out", str(tmp_path / "out")]
    assert main(args) == 0
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(args) == 0
    assert main(args + ["--no-progress"]) == 0
    assert seen == [False, True, False]


def test_an_unknown_scheduler_fails_before_the_folder_is_made(tmp_path, cli):
    pytest.importorskip("dask.distributed")
    path = write(tmp_path, "[base]\nduration = 0.02\n")
    out = tmp_path / "out"
    proc = cli("study", "run", str(path), "--out", str(out), "--scheduler", "bogus://x")
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "cannot connect to the Dask scheduler 'bogus://x'" in err[0]
    assert not out.exists()
    proc = cli(
        "study",
        "run",
        str(path),
        "--out",
        str(out),
        "--case-timeout",
        "5",
        "--scheduler",
        "tcp://127.0.0.1:1",
    )
    assert proc.returncode == 2 and "a time limit per case needs local workers" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not out.exists()


def test_case_timeout_from_the_command_line(tmp_path, capsys):
    path = write(
        tmp_path,
        """
        metrics = ["max_error_mm"]
        [base]
        duration = 0.05
        [sweep]
        kp = [10, 30]
        [run]
        timeout = 600
        """,
    )
    out = tmp_path / "out"
    # No case ends within a microsecond: all are recorded as timed out.
    args = ["study", "run", str(path), "--out", str(out), "--workers", "1"]
    assert main(args + ["--case-timeout", "1e-6"]) == 0
    assert "0 ok, 2 failed" in capsys.readouterr().out
    rows = st.load_results(out)
    assert [r["error"] for r in rows] == ["timed out after 1e-06 s"] * 2
    # The study file's limit is ample; the flag needs a positive number.
    assert main(args + ["--retry-failed"]) == 0
    assert [r["status"] for r in st.load_results(out)] == ["ok", "ok"]
    with pytest.raises(SystemExit):
        main(args + ["--case-timeout", "0"])


def test_corrupt_study_files_exit_2_or_warn(tmp_path, capsys):
    """study.json holding [] was an AttributeError traceback; a bad journal line a TypeError."""
    path = write(
        tmp_path, "metrics = ['max_error_mm']\n[base]\nduration = 0.02\n[sweep]\nkp = [10, 30]\n"
    )
    out = tmp_path / "out"
    args = ["study", "run", str(path), "--out", str(out), "--workers", "1"]
    assert main(args) == 0
    journal = out / st.JOURNAL
    lines = journal.read_text().splitlines()
    journal.write_text(lines[0] + "\n" + lines[1].replace('"key": "', '"key": [1], "x": "') + "\n")
    capsys.readouterr()
    assert main(args) == 0
    cap = capsys.readouterr()
    assert cap.err.splitlines() == [
        f"tdcr-sys: warning: {journal}:2: skipped an invalid journal line ('key' must be text, "
        "got [1]); its case runs again"
    ]
    assert "1 run now, 1 recorded before" in cap.out
    (out / st.STUDY_JSON).write_text("[]")
    assert main(["study", "report", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{out / st.STUDY_JSON}: a study must be a table" in err[0]
