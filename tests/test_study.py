"""Design-space studies: parsing, case keys, local and Dask runs, resume, failures, report."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from tdcr_sys import study as st
from tdcr_sys.cli import main
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle
from tdcr_sys.simulate import simulate

# Short runs: 0.2-0.5 s of the circle at 1 ms (0.04-0.1 s of compute each).
METRICS = ["max_error_mm", "final_error_mm", "saturation_fraction", "tendon_margin_mm"]


def grid_study(**kw) -> st.Study:
    """2 x 2 grid over kp and omega_max on a 0.3 s circle with the paper disturbance."""
    args = dict(
        name="grid",
        base=st.Base(scenario="circle", disturbance="paper", dt=1e-3, duration=0.3),
        sweep={"kp": [10, 30], "omega_max": [0.3, 0.5]},
        metrics=METRICS,
    )
    args.update(kw)
    return st.Study(**args)


def mc_study(count=6, seed=3) -> st.Study:
    return st.Study(
        name="mc",
        base=st.Base(scenario="circle", disturbance="differential", dt=1e-3, duration=0.2),
        sample=st.Sample(
            count=count,
            seed=seed,
            params={
                "dist_amplitude": st.Uniform(0.0, 8.0),
                "dist_phase": {"distribution": "uniform", "low": 0.0, "high": 6.283},
            },
        ),
        metrics=["max_error_mm", "saturation_fraction"],
    )


def table(out_dir) -> list[dict]:
    """Result rows without the timing columns (which differ between runs)."""
    return [
        {k: v for k, v in row.items() if k not in st.TIMING_COLUMNS}
        for row in st.load_results(out_dir)
    ]


def journal_keys(out_dir) -> list[str]:
    path = out_dir / st.JOURNAL
    return [json.loads(line)["key"] for line in path.read_text().splitlines() if line.strip()]


def write(tmp_path, text: str, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


# -- description ----------------------------------------------------------------


def test_metric_keys_match_simulate():
    m = simulate("circle", "none", dt=1e-3, duration=0.01).metrics
    assert set(m) == set(st.METRIC_KEYS)
    for name in st.LIST_METRICS:
        assert isinstance(m[name], list)


def test_toml_forms_trajectory_and_vector_parameters(tmp_path):
    path = write(
        tmp_path,
        """
        metrics = ["max_error_mm"]
        [base]
        scenario = "circle"
        duration = 0.2
        dist_amplitude = 2.0            # scalar: all segments
        trajectory.z = 95.0
        [sweep]
        trajectory.radius = [30, 40]
        disturbance = ["none", "differential"]
        omega_max = { start = 0.4, stop = 0.6, step = 0.1 }
        [sample]
        count = 2
        seed = 1
        [sample."segment_lengths[2]"]
        distribution = "normal"
        mean = 50.0
        std = 0.5
        low = 49.0
        high = 51.0
        """,
    )
    study = st.load_study(path)
    assert study.name == "study"
    assert study.varied == ["trajectory.radius", "disturbance", "omega_max", "segment_lengths[2]"]
    assert study.sweep["omega_max"] == pytest.approx([0.4, 0.5, 0.6])
    cases = study.cases()
    assert len(cases) == 2 * 2 * 3 * 2
    c = cases[0]
    assert c.values["trajectory.radius"] == 30 and c.spec["disturbance"] == "none"
    seg = c.spec["params"]["segment_lengths"]
    assert seg[:2] == [50.0, 50.0] and 49 <= seg[2] <= 51
    assert c.spec["params"]["trajectory.z"] == 95.0
    kwargs = st._simulate_kwargs(c.spec)
    assert kwargs["trajectory"] == Circle(radius=30.0, period=30.0, z=95.0)
    assert "trajectory.radius" not in kwargs
    # Grid points share the samples (common random numbers).
    assert cases[2].values["segment_lengths[2]"] == c.values["segment_lengths[2]"]
    rec = st.run_case({"key": c.key, "spec": cases[7].spec, "metrics": ["max_error_mm"]})
    assert rec["status"] == "ok", rec["error"]
    # Round trip through study.json's form.
    again = st.parse_study(json.loads(json.dumps(study.to_dict())))
    assert [k.key for k in again.cases()] == [k.key for k in cases]


def test_several_elements_of_one_vector_and_of_psi_s(tmp_path):
    """Elements of one vector combine (not the last one wins); psi_s[i] varies the start."""
    path = write(
        tmp_path,
        """
        metrics = ["settling_time_s"]
        [base]
        scenario = "circle"
        duration = 0.05
        psi_s = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]
        [sweep]
        "psi0[0]" = [0.25]
        "psi0[4]" = [0.5]
        [sample]
        count = 3
        seed = 4
        "psi_s[0]" = { distribution = "uniform", low = 1e-3, high = 2e-3 }
        "psi_s[5]" = { distribution = "uniform", low = -1.0, high = 1.0 }
        """,
    )
    cases = st.load_study(path).cases()
    assert len(cases) == 3
    for c in cases:
        assert c.spec["params"]["psi0"] == [0.25, 0.0, 0.0, 0.0, 0.5, 0.0]
        psi_s = c.spec["psi_s"]
        assert 1e-3 <= psi_s[0] <= 2e-3 and -1 <= psi_s[5] <= 1
        assert psi_s[1:5] == [0.0, 0.1, 0.0, 0.0]
        assert psi_s[0] == c.values["psi_s[0]"] and "psi_s" not in c.spec["params"]
    assert len({c.key for c in cases}) == 3
    rec = st.run_case({"key": cases[0].key, "spec": cases[0].spec, "metrics": ["max_error_mm"]})
    assert rec["status"] == "ok", rec["error"]
    # The run really starts from the sampled configuration.
    start = Robot().tip(cases[0].spec["psi_s"])
    p_d0 = np.array([50.0, 0.0, 90.0])
    assert rec["metrics"]["max_error_mm"] == pytest.approx(np.linalg.norm(start - p_d0))


def test_base_elements_of_a_vector_go_into_it(tmp_path):
    """``"psi0[0]" = x`` in [base] sets that element (it used to reach simulate() by name)."""
    path = write(
        tmp_path,
        """
        metrics = ["max_error_mm"]
        [base]
        duration = 0.05
        "psi0[0]" = 0.3
        "psi_s[2]" = 0.2
        [sweep]
        "psi0[4]" = [0.5]
        """,
    )
    (c,) = st.load_study(path).cases()
    assert c.spec["params"] == {"psi0": [0.3, 0.0, 0.0, 0.0, 0.5, 0.0]}
    assert c.spec["psi_s"] == [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]
    rec = st.run_case({"key": c.key, "spec": c.spec, "metrics": ["max_error_mm"]})
    assert rec["status"] == "ok", rec["error"]
    start = Robot().tip(c.spec["psi_s"])
    assert rec["metrics"]["max_error_mm"] == pytest.approx(np.linalg.norm(start - [50, 0, 90]))
    # An element in [base] of a vector swept as a whole would be lost.
    with pytest.raises(ValueError, match=r"base\.psi0\[0\]: psi0 is varied as a whole"):
        st.parse_study({"base": {"psi0[0]": 0.3}, "sweep": {"psi0": [[0.0] * 6]}})


def test_vector_elements_follow_the_base_robot_size():
    """psi_s[i] and psi0[i] of a 4-segment robot have 8 elements, not the paper robot's 6."""
    study = st.parse_study(
        {
            "metrics": ["max_error_mm"],
            "base": {"duration": 0.05, "segment_lengths": [40.0] * 4},
            "sweep": {"psi_s[6]": [0.1], "psi0[7]": [0.2]},
        }
    )
    (c,) = study.cases()
    assert c.spec["psi_s"] == [0.0] * 6 + [0.1, 0.0]
    assert c.spec["params"]["psi0"] == [0.0] * 7 + [0.2]
    rec = st.run_case({"key": c.key, "spec": c.spec, "metrics": ["max_error_mm"]})
    assert rec["status"] == "ok", rec["error"]


def test_step_range_keeps_integers_and_ends_on_stop():
    # stop itself, not 0.6000000000000001 (which would be another case key than 0.6).
    assert st.parse_sweep_values("k", {"start": 0.4, "stop": 0.6, "step": 0.1})[-1] == 0.6
    values = st.parse_sweep_values("k", {"start": 3, "stop": 5, "step": 1})
    assert values == [3, 4, 5] and all(type(v) is int for v in values)
    # An integer parameter swept by a range: 4.0 used to fail every case.
    study = st.parse_study(
        {
            "metrics": ["max_error_mm"],
            "base": {"duration": 0.05},
            "sweep": {"tendons_per_segment": {"start": 3, "stop": 4, "step": 1}},
        }
    )
    c = study.cases()[1]
    rec = st.run_case({"key": c.key, "spec": c.spec, "metrics": ["max_error_mm"]})
    assert rec["status"] == "ok", rec["error"]


def test_case_key_is_canonical_and_stable():
    spec = {"scenario": "circle", "dt": 0.001, "params": {"kp": 30, "omega_max": 0.5}}
    same = {"params": {"omega_max": 0.5, "kp": 30.0}, "dt": 0.001, "scenario": "circle"}
    assert st.case_key(spec) == st.case_key(same)
    # A fixed value: a change here would orphan every study folder on disk.
    assert st.case_key(spec) == "61281d075b8e645aa3b65eb61b62b5df16de63b025d091ba056e75bbd958b83a"
    assert st.canonical_json(spec) == (
        '{"dt":0.001,"params":{"kp":30.0,"omega_max":0.5},"scenario":"circle"}'
    )
    assert st.case_key({**spec, "dt": 0.002}) != st.case_key(spec)


def test_sampling_is_seeded_and_prefix_stable():
    a, b = mc_study(6, 3), mc_study(9, 3)
    va = [c.values for c in a.cases()]
    assert va == [c.values for c in mc_study(6, 3).cases()]
    assert [c.values for c in b.cases()][:6] == va
    assert [c.values for c in mc_study(6, 4).cases()] != va
    assert all(0 <= v["dist_amplitude"] < 8 for v in va)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[sweep]\nkp = [1, 2", "invalid TOML"),
        ("[sweep]\nkpp = [1, 2]", "sweep.kpp: unknown parameter 'kpp'"),
        ("[base]\ngain = 3", "base.gain: unknown parameter"),
        ("[sweep]\nkp = []", "sweep.kp: needs at least one value"),
        ("[sweep]\nkp = { start = 1, stop = 2 }", "sweep.kp: a range needs exactly one"),
        ("[sweep]\nkp = 3", "sweep.kp: a swept parameter needs a list"),
        (
            '[sample]\ncount = 4\nseed = 1\nk0 = { distribution = "gauss", mean = 1 }',
            "sample.k0.distribution: unknown distribution 'gauss'",
        ),
        (
            '[sample]\ncount = 4\nseed = 1\nk0 = { distribution = "uniform", low = 1 }',
            "sample.k0: uniform needs ['high']",
        ),
        (
            '[sample]\ncount = 4\nseed = 1\nk0 = { distribution = "uniform", low = 2, high = 1 }',
            "sample.k0: high must be > low",
        ),
        (
            '[sample]\ncount = 4\nseed = 1\nk0 = { distribution = "uniform", lo = 0, high = 1 }',
            "sample.k0: unknown field(s) ['lo']",
        ),
        (
            '[sample]\ncount = 4\nk0 = { distribution = "uniform", low = 0, high = 1 }',
            "sample.seed",
        ),
        ('metrics = ["max_error_mm", "speed"]', "metrics[1]: unknown metric 'speed'"),
        ("[sweeps]\nkp = [1]", "unknown key 'sweeps'"),
        ('[base]\nscenario = "square"', "base.scenario: unknown scenario 'square'"),
        ('[sweep]\ndisturbance = ["none", "wind"]', "sweep.disturbance[1]: unknown disturbance"),
        (
            '[base]\nscenario = "spiral"\n[sweep]\ntrajectory.z = [80, 90]',
            "sweep.trajectory.z: the spiral trajectory has no field 'z'",
        ),
        ('[sweep]\n"segment_lengths[3]" = [40, 60]', "index out of range"),
        # psi0[00] and psi0[0] would be one element, one value silently lost.
        ('[sweep]\n"psi0[00]" = [0.1]', "sweep.psi0[00]: write the index without leading zeros"),
        (
            "[sweep]\nkp = [1, 2]\n[sample]\ncount = 2\nseed = 1\n"
            'kp = { distribution = "uniform", low = 0, high = 1 }',
            "sweep.kp and sample.kp",
        ),
    ],
)
def test_bad_study_names_the_key(tmp_path, text, needle):
    path = write(tmp_path, text, name="bad.toml")
    with pytest.raises(ValueError) as exc:
        st.load_study(path)
    assert needle in str(exc.value)
    assert str(exc.value).startswith("bad.toml: ")


def test_cli_bad_study_exits_2_with_one_line(tmp_path, capsys):
    path = write(tmp_path, "[sweep]\nkpp = [1, 2]\n", name="bad.toml")
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sweep.kpp" in err[0]
    assert main(["study", "run", str(tmp_path / "missing.toml"), "--out", "x"]) == 2
    assert main(["study", "report", str(tmp_path / "nothing")]) == 2


# -- running --------------------------------------------------------------------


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
    real = st.run_case

    def counting(payload):
        calls.append(payload["key"])
        return real(payload)

    monkeypatch.setattr(st, "run_case", counting)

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
        assert r["error"].startswith("ValueError: k0 must be >= 0")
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


def test_report_writes_plots_and_best_worst_table(tmp_path):
    out = tmp_path / "grid"
    study = grid_study(sample=st.Sample(count=2, seed=5, params={"dist_phase": st.Uniform(0, 6)}))
    st.run_study(study, out, workers=1)
    rep = st.report(out, margin_mm=100.0)  # every case counts as "at the limits"
    names = {p.name for p in rep.files}
    assert {"vs_kp.png", "vs_omega_max.png", "vs_dist_phase.png", "report.md"} <= names
    assert "heatmap_max_error_mm__kp__omega_max.png" in names
    for p in rep.files:
        assert p.stat().st_size > 1000
    assert "8 at the tendon limits" in rep.markdown
    assert "## Best 5 by max_error_mm" in rep.markdown and "## Worst 5" in rep.markdown
    assert (out / "report.md").read_text() == rep.markdown
    assert main(["study", "report", str(out), "--x", "omega_max", "--y", "kp"]) == 0
    assert (out / "heatmap_max_error_mm__omega_max__kp.png").exists()
    assert main(["study", "report", str(out), "--rank", "nope"]) == 2


def test_report_same_x_and_y_is_an_error(tmp_path):
    """--x kp --y kp used to write no heat map and say nothing."""
    out = tmp_path / "grid"
    st.run_study(grid_study(base=st.Base(duration=0.02)), out, workers=1)
    with pytest.raises(ValueError, match="--x and --y: give two different parameters"):
        st.report(out, x="kp", y="kp")


@pytest.mark.parametrize(
    "name, cases, varied",
    [
        ("kp_speed_grid.toml", 25, ["kp", "omega_max"]),
        ("disturbance_montecarlo.toml", 48, ["kp", "dist_amplitude", "dist_phase"]),
        (
            "straight_start_montecarlo.toml",
            100,
            ["saturation"] + [f"psi_s[{i}]" for i in (0, 2, 4, 1, 3, 5)],
        ),
    ],
)
def test_example_studies_parse(name, cases, varied):
    study = st.load_study(Path(__file__).parent.parent / "examples" / name)
    assert len(study.cases()) == cases and study.varied == varied
