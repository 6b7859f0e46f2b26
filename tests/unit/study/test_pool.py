"""Local worker processes: a case that kills its worker or runs too long is a failed result."""

from __future__ import annotations

import threading
import time

import pytest
from support.study import KILLER_KP, crashing_run_case, echo_case, grid_study, hanging_run_case

from tdcr_sys import study as st
from tdcr_sys.errors import ParameterError
from tdcr_sys.study import pool, runner


def _payloads(n):
    return [{"key": f"k{i}", "x": float(i)} for i in range(n)]


def test_pool_yields_every_record_and_records_unpicklable_payloads():
    payloads = _payloads(5) + [{"key": "bad", "x": threading.Lock()}]
    recs = {r["key"]: r for r in pool.run_local(echo_case, payloads, workers=2)}
    assert sorted(recs) == sorted(p["key"] for p in payloads)
    assert [recs[f"k{i}"]["metrics"]["x"] for i in range(5)] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert recs["bad"]["status"] == "failed" and "pickle" in recs["bad"]["error"]


def test_a_case_that_kills_its_worker_is_recorded_and_the_others_go_on(tmp_path, monkeypatch):
    """It used to stop the whole study with SolverError (BrokenProcessPool)."""
    monkeypatch.setattr(runner, "run_case", crashing_run_case)
    study = grid_study(sweep={"kp": [10, KILLER_KP, 30], "omega_max": [0.3]})
    res = st.run_study(study, tmp_path / "out", workers=2)
    assert (res.ok, res.failed, res.executed) == (2, 1, 3)
    rows = {r["kp"]: r for r in st.load_results(tmp_path / "out")}
    assert rows[KILLER_KP]["status"] == "failed"
    assert rows[KILLER_KP]["error"].startswith("worker died: killed by signal SIGKILL")
    assert rows[10]["status"] == rows[30]["status"] == "ok"
    # A failed case is a result: not run again unless asked.
    assert st.run_study(study, tmp_path / "out", workers=2).executed == 0


def test_case_timeout_records_the_slow_case_as_failed(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "run_case", hanging_run_case)
    study = grid_study(sweep={"kp": [KILLER_KP, 10], "omega_max": [0.3]})
    start = time.monotonic()
    # One worker: a case with a time limit runs in a process that can be stopped.
    # 2 s: ~30 times the other case's compute (its clock starts when its worker is ready)
    res = st.run_study(study, tmp_path / "out", workers=1, case_timeout_s=2.0)
    assert time.monotonic() - start < 60
    assert res.backend == "processes(1)" and (res.ok, res.failed) == (1, 1)
    rows = {r["kp"]: r for r in st.load_results(tmp_path / "out")}
    assert rows[KILLER_KP]["error"] == "timed out after 2 s"
    assert rows[KILLER_KP]["elapsed_s"] >= 2.0
    assert rows[10]["status"] == "ok"


def test_study_file_timeout_and_its_checks(tmp_path):
    study = st.parse_study({"base": {"duration": 0.02}, "run": {"timeout": 30}})
    assert study.case_timeout_s == 30.0 and study.to_dict()["run"] == {"timeout": 30.0}
    assert st.parse_study(study.to_dict()).case_timeout_s == 30.0
    with pytest.raises(ParameterError, match=r"run\.timeout must be > 0 s"):
        st.parse_study({"run": {"timeout": 0}})
    with pytest.raises(ParameterError, match=r"run\.timeot: unknown key; allowed: timeout"):
        st.parse_study({"run": {"timeot": 1}})
    with pytest.raises(ParameterError, match="case_timeout_s must be > 0 s"):
        st.run_study(study, tmp_path / "x", case_timeout_s=-1.0)
    with pytest.raises(ParameterError, match="a time limit per case needs local workers"):
        st.run_study(study, tmp_path / "y", scheduler="tcp://127.0.0.1:1")
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
