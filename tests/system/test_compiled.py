"""The compiled engine over the paper's whole runs, on the command line and in studies.

The Python references are the suite's shared runs (tests/support/runs.py: made once,
on the worker of their group), so this tier adds only the C runs (~0.1-0.3 s each):
the undisturbed 30 s circle and 50 s spiral, tip within 1e-9 mm over the first 5 s
from straight and over the whole run, every metric equal. The three disturbances are
compared from straight and from a bent start in tests/unit/compiled/test_engine.py;
tests/system/test_experiments.py checks the paper's disturbed runs on this engine.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.runs import DT, run, sharing
from support.study import grid_study, write

from tdcr_sys import study as st
from tdcr_sys.simulate import simulate

TIP_TOL = 1e-9  # mm

WHOLE_RUNS = [
    sharing(sc, d, scenario=sc, disturbance=d) for sc in ("circle", "spiral") for d in ("none",)
]


@pytest.mark.parametrize("scenario, disturbance", WHOLE_RUNS)
def test_whole_paper_runs_equal_the_python_engine(scenario, disturbance):
    ref = run(scenario, disturbance)
    got = simulate(scenario, disturbance, dt=DT, engine="compiled")
    np.testing.assert_array_equal(got.time, ref.time)
    tip = np.max(np.abs(got.outputs["p"] - ref.outputs["p"]), axis=0)
    assert tip[ref.time <= 5.0].max() <= TIP_TOL
    assert tip.max() <= TIP_TOL
    for key in ("psi", "q", "q_dot", "omega", "hold", "e"):
        np.testing.assert_allclose(got.outputs[key], ref.outputs[key], rtol=0, atol=1e-9)
    for key, val in ref.metrics.items():
        if key != "wall_time_s":
            assert got.metrics[key] == (val if val is None else pytest.approx(val, rel=1e-9)), key
    # what the engine is for: the same run in a small fraction of the time
    assert got.metrics["wall_time_s"] < ref.metrics["wall_time_s"] / 5


# the orientation tasks' whole scenarios (30 s): the C blocks of fmu/orientation.c
ORIENTATION_RUNS = [("pointing-circle", "pointing"), ("pose-circle", "pose")]


@pytest.mark.parametrize("scenario, task", ORIENTATION_RUNS)
def test_whole_orientation_runs_equal_the_python_engine(scenario, task):
    """Tip within 1e-9 mm and the orientation error within 1e-9 rad at every step of the
    30 s runs; every metric (the orientation's in degrees too) equal."""
    ref = run(scenario, task=task)
    got = simulate(scenario, dt=DT, engine="compiled", task=task)
    np.testing.assert_array_equal(got.time, ref.time)
    assert np.max(np.abs(got.outputs["p"] - ref.outputs["p"])) <= TIP_TOL
    assert np.max(np.abs(got.outputs["e_o"] - ref.outputs["e_o"])) <= 1e-9
    for key in ("psi", "q", "q_dot", "rot", "dir_d" if task == "pointing" else "rot_d"):
        np.testing.assert_allclose(got.outputs[key], ref.outputs[key], rtol=0, atol=1e-9)
    assert ref.metrics["orientation_settling_time_s"] is not None
    for key, val in ref.metrics.items():
        if key != "wall_time_s":
            assert got.metrics[key] == (val if val is None else pytest.approx(val, rel=1e-9)), key


# the paper's experiments with the other disturbances, objective and saturation,
# over their first 5 s from straight (the whole undisturbed runs are above)
OPTION_RUNS = [
    ("circle", "paper", {}),
    ("spiral", "paper", {}),
    ("circle", "differential", {}),
    ("spiral", "differential", {}),
    ("spiral", "none", {"objective": "min-bending"}),
    ("circle", "paper", {"saturation": "scale"}),
    ("spiral", "paper", {"saturation": "scale"}),
]


@pytest.mark.parametrize("scenario, disturbance, option", OPTION_RUNS)
def test_the_other_objective_and_saturation_over_5_s(scenario, disturbance, option):
    ref = run(scenario, disturbance, duration=5.0, **option)
    got = simulate(scenario, disturbance, dt=DT, duration=5.0, engine="compiled", **option)
    tip = np.max(np.abs(got.outputs["p"] - ref.outputs["p"]), axis=0)
    assert tip[ref.time <= 5.0].max() <= TIP_TOL and tip.max() <= TIP_TOL
    np.testing.assert_allclose(got.outputs["q_dot"], ref.outputs["q_dot"], rtol=0, atol=1e-9)


def _summary(path):
    data = json.loads(path.read_text())
    data.pop("wall_time_s")
    data["params"].pop("engine")
    return data


def test_cli_engine_compiled_writes_the_same_files(cli, tmp_path):
    args = ["simulate", "--disturbance", "paper", "--duration", "1.5", "--psi-s"]
    args += ["0.3", "0.5", "0.2", "-1", "0.1", "2", "--no-companion", "--no-figures"]
    out = {}
    for eng in ("fast", "compiled"):
        out[eng] = tmp_path / eng
        res = cli(*args, "--engine", eng, "--out", str(out[eng]))
        assert res.returncode == 0, res.stderr
    names = sorted(p.name for p in out["fast"].iterdir())
    assert names == sorted(p.name for p in out["compiled"].iterdir())
    assert (out["compiled"] / "result.csv").read_bytes() == (
        out["fast"] / "result.csv"
    ).read_bytes()
    fast, comp = _summary(out["fast"] / "summary.json"), _summary(out["compiled"] / "summary.json")
    assert comp == fast
    assert json.loads((out["compiled"] / "summary.json").read_text())["params"]["engine"] == (
        "compiled"
    )


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--plant", "fmu"], "--engine compiled"),
    ],
)
def test_cli_refuses_what_the_engine_does_not_run(cli, extra, needle):
    res = cli("simulate", "--engine", "compiled", "--duration", "0.1", "--no-companion", *extra)
    assert res.returncode == 2
    assert needle in res.stderr and len(res.stderr.strip().splitlines()) == 1


# support.study.grid_study() as a study file
GRID = """
name = "grid"
metrics = ["max_error_mm", "final_error_mm", "saturation_fraction", "tendon_margin_mm"]
[base]
scenario = "circle"
disturbance = "paper"
dt = 0.001
duration = 0.3
[sweep]
kp = [10, 30]
omega_max = [0.3, 0.5]
"""


def _metrics(out):
    return {r["key"]: r["metrics"] for r in st.storage.read_journal(out).values()}


def test_a_study_with_the_compiled_engine_equals_the_fast_one(cli, tmp_path):
    study = grid_study()
    fast = st.run_study(study, tmp_path / "fast", workers=1)
    path = write(tmp_path, GRID + '[run]\nengine = "compiled"\n')
    assert st.load_study(path).engine == "compiled"
    res = cli("study", "run", str(path), "--out", str(tmp_path / "file"), "--workers", "1")
    assert res.returncode == 0, res.stderr
    # the flag, and 2 workers: the worker processes load the library too
    flag = ["--out", str(tmp_path / "flag"), "--workers", "2", "--engine", "compiled"]
    over = cli("study", "run", str(write(tmp_path, GRID, name="plain.toml")), *flag)
    assert over.returncode == 0, over.stderr
    ref = _metrics(tmp_path / "fast")
    assert fast.ok == 4
    for folder in ("file", "flag"):
        got = _metrics(tmp_path / folder)
        assert got.keys() == ref.keys()
        for key, metrics in ref.items():
            assert got[key].keys() == metrics.keys()
            for name, val in metrics.items():
                want = val if val is None else pytest.approx(val, rel=1e-9)
                assert got[key][name] == want, (folder, name)


def test_the_engine_reaches_every_case_and_the_flag_overrides_the_file(cli, tmp_path):
    # python-control's engine steps the discrete loop only: a case of the
    # adaptive solver run by it fails, and says so
    text = '[base]\nsolver = "adaptive"\nduration = 0.01\n[run]\nengine = "control"\n'
    path = write(tmp_path, text)
    res = cli("study", "run", str(path), "--out", str(tmp_path / "a"), "--workers", "1")
    assert res.returncode == 0, res.stderr
    (rec,) = st.storage.read_journal(tmp_path / "a").values()
    assert rec["status"] == "failed" and "engine='control' needs solver='fixed'" in rec["error"]
    flag = ["--out", str(tmp_path / "b"), "--workers", "1", "--engine", "fast"]
    assert cli("study", "run", str(path), *flag).returncode == 0
    (rec,) = st.storage.read_journal(tmp_path / "b").values()
    assert rec["status"] == "ok"
