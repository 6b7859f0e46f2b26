"""Running studies: serial, process-pool and Dask runs, interruption and resume, Monte Carlo."""

from __future__ import annotations

import pytest
from support.study import grid_study, journal_keys, mc_study, table

from tdcr_sys import study as st
from tdcr_sys.study import runner


def test_grid_local_and_dask_give_identical_tables(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    study = grid_study()
    local = st.run_study(study, tmp_path / "local", workers=1)
    assert (local.ok, local.failed, local.executed) == (4, 0, 4)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        res = st.run_study(study, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert res.backend.startswith("dask(") and res.executed == 4
    rows = table(tmp_path / "local")
    assert rows == table(tmp_path / "dask")
    assert [r["case"] for r in rows] == [0, 1, 2, 3]
    assert [(r["kp"], r["omega_max"]) for r in rows] == [(10, 0.3), (10, 0.5), (30, 0.3), (30, 0.5)]
    for r in rows:
        assert r["status"] == "ok" and r["error"] is None
        assert r["tendon_margin_mm[8]"] > 0 and r["min_tendon_margin_mm"] > 0
        assert r["hold_events"] == 0
    csv_lines = (tmp_path / "local" / st.RESULTS_CSV).read_text().splitlines()
    assert len(csv_lines) == 5 and csv_lines[0].startswith("case,grid_point,sample,key,status")


def test_interrupt_then_resume_runs_each_case_once(tmp_path, monkeypatch):
    study = grid_study(sweep={"kp": [10, 20, 30], "omega_max": [0.3, 0.5]})
    ref = tmp_path / "ref"
    st.run_study(study, ref, workers=1)

    calls = []
    real = runner.run_case

    def counting(payload):
        calls.append(payload["key"])
        return real(payload)

    monkeypatch.setattr(runner, "run_case", counting)

    def stop_after_2(record, n):
        if n == 2:
            raise KeyboardInterrupt

    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        st.run_study(study, out, workers=1, on_record=stop_after_2)
    assert len(journal_keys(out)) == 2
    assert len(st.load_results(out)) == 2  # the tables were rewritten on the way out
    res = st.run_study(study, out, workers=1)
    assert (res.skipped, res.executed, res.ok) == (2, 4, 6)
    assert sorted(calls) == sorted(c.key for c in study.cases())  # each case ran once
    assert sorted(journal_keys(out)) == sorted(set(calls))
    assert table(out) == table(ref)
    # A third run has nothing left to do.
    assert st.run_study(study, out, workers=1).executed == 0


def test_montecarlo_reproducible_across_worker_counts(tmp_path):
    study = mc_study()
    one = st.run_study(study, tmp_path / "w1", workers=1)
    two = st.run_study(mc_study(), tmp_path / "w2", workers=2)
    assert one.backend == "serial" and two.backend == "processes(2)"
    rows = table(tmp_path / "w1")
    assert rows == table(tmp_path / "w2")
    assert [r["sample"] for r in rows] == list(range(6))
    assert len({r["dist_amplitude"] for r in rows}) == 6
    assert len({r["max_error_mm"] for r in rows}) > 1


def test_a_case_that_is_not_finite_fails(monkeypatch):
    """segment_lengths = 1e300 mm gave status "ok" with blank metrics (the inf errors were
    recorded as None); the case is refused (the robot's length bound), and an inf metric
    of any other cause fails the case too."""
    import math

    from tdcr_sys.simulate import simulate as real_simulate

    base = {"scenario": "circle", "disturbance": "none", "dt": 1e-3, "duration": 0.01}
    base |= {"solver": "fixed", "psi_s": None, "params": {}}
    payload = {"key": "k", "metrics": ["max_error_mm", "settling_time_s"]}
    huge = {**base, "params": {"segment_lengths": [1e300] * 3}}
    rec = runner.run_case({**payload, "spec": huge})
    assert rec["status"] == "failed" and "segment_lengths" in rec["error"], rec

    def inf_error(**kwargs):
        res = real_simulate(**kwargs)
        res.metrics["max_error_mm"] = math.inf
        return res

    import importlib

    monkeypatch.setattr(importlib.import_module("tdcr_sys.simulate"), "simulate", inf_error)
    rec = runner.run_case({**payload, "spec": base})
    assert rec["status"] == "failed", rec
    assert "NonFiniteError: metric max_error_mm is inf" in rec["error"]
