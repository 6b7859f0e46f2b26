"""Study descriptions: TOML forms, vector elements, sweeps, case keys, sampling, bad files."""

from __future__ import annotations

import hashlib
import itertools
import json
import re
import time
from pathlib import Path

import numpy as np
import pytest
from support.study import mc_study, write

from tdcr_sys import study as st
from tdcr_sys.cli import main
from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle
from tdcr_sys.simulate import simulate
from tdcr_sys.study import runner

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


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
    kwargs = runner._simulate_kwargs(c.spec)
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
        (
            "rod_sensitivity_montecarlo.toml",
            1000,
            [
                f"plant.{p}"
                for p in (
                    "youngs_modulus",
                    "backbone_radius",
                    "tip_force_magnitude",
                    "tip_force_azimuth",
                    "tip_force_cos_polar",
                )
            ],
        ),
    ],
)
def test_example_studies_parse(name, cases, varied):
    study = st.load_study(EXAMPLES / name)
    assert len(study.cases()) == cases and study.varied == varied


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_example_study_comments_count_their_cases(path):
    """A count of cases in an example's comments is its study's (a typed count goes stale)."""
    study = st.load_study(path)
    comments = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.startswith("#")]
    text = "\n".join(comments)
    cases = [int(n) for n in re.findall(r"(\d+) cases", text)]
    assert all(n == study.n_cases for n in cases), (cases, study.n_cases)
    samples = [int(n) for n in re.findall(r"(\d+) (?:samples|starts)", text)]
    assert all(n == study.n_samples for n in samples), (samples, study.n_samples)


# -- limits, counted before anything is made ----------------------------------------


@pytest.mark.parametrize(
    "spec, needle",
    [
        # (stop - start) / step overflows: this was an OverflowError traceback.
        ({"start": 0.0, "stop": 1.0, "step": 1e-310}, "gives more than 1e308 values"),
        ({"start": 0.0, "stop": 1.0, "step": 1e-300}, "gives about 1e+300 values"),
        ({"start": 0.0, "stop": 1.0, "step": 1e-6}, "gives 1 000 001 values"),
        ({"start": 0.0, "stop": 1.0, "num": 10_000_000}, "sweep.kp.num must be in [1, 100000]"),
        (list(range(100_001)), "the list gives 100 001 values"),
    ],
)
def test_a_swept_parameter_takes_at_most_max_sweep_values(spec, needle):
    with pytest.raises(ParameterError) as exc:
        st.parse_sweep_values("sweep.kp", spec)
    assert needle in str(exc.value)
    assert exc.value.name.startswith("sweep.kp")
    if "num" not in needle:
        assert "a swept parameter takes at most 100 000 values" in str(exc.value)
    assert len(st.parse_sweep_values("k", {"start": 0, "stop": 99_999, "step": 1})) == (
        st.MAX_SWEEP_VALUES
    )


def test_cases_are_counted_and_refused_before_any_is_made():
    """Two 100 000-point ranges (1e10 cases) and count = 1e10 used to spin or run out of memory."""
    big = {"start": 0.1, "stop": 1.0, "num": 100_000}
    uniform = {"distribution": "uniform", "low": 0.0, "high": 1.0}
    start = time.perf_counter()
    with pytest.raises(ParameterError) as exc:
        st.parse_study({"sweep": {"kp": big, "omega_max": big}})
    assert "the study has 10 000 000 000 cases (100000 x 100000 grid points x 1 samples)" in str(
        exc.value
    )
    assert "at most 1 000 000 are allowed" in str(exc.value) and exc.value.name == "cases"
    with pytest.raises(ParameterError, match=r"sample\.count must be in \[1, 1e\+06\]"):
        st.parse_study({"sample": {"count": 10**10, "seed": 1, "k0": uniform}})
    with pytest.raises(ParameterError, match="the study has 2 000 000 cases"):
        st.parse_study(
            {
                "sweep": {"kp": {"start": 1, "stop": 2, "num": 200}},
                "sample": {"count": 10_000, "seed": 1, "k0": uniform},
            }
        )
    assert time.perf_counter() - start < 10
    assert st.MAX_CASES == 1_000_000
    # At the limit a study is fine, and its cases are counted without making them.
    thousand = {"start": 0.0, "stop": 1.0, "num": 1000}
    ok = st.parse_study({"sweep": {"kp": thousand, "k0": thousand}})
    assert ok.n_cases == st.MAX_CASES
    first = list(itertools.islice(ok.iter_cases(), 3))
    assert [c.index for c in first] == [0, 1, 2] and first[1].values["k0"] > first[0].values["k0"]


def test_dry_run_of_a_large_study_makes_only_the_cases_it_prints(tmp_path, capsys):
    path = write(
        tmp_path,
        "[sweep]\nkp = { start = 1, stop = 2, num = 1000 }\n"
        "k0 = { start = 0, stop = 1, num = 1000 }\n",
    )
    start = time.perf_counter()
    out_dir = tmp_path / "out"  # --out is required, and a dry run writes nothing into it
    assert main(["study", "run", str(path), "--out", str(out_dir), "--dry-run"]) == 0
    assert not out_dir.exists()
    assert time.perf_counter() - start < 20  # making 1e6 cases takes about a minute
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("study 'study': 1000000 cases") and out[-1] == "  ... 999990 more"
    for name in ("step", "num"):
        bad = write(
            tmp_path,
            f"[sweep]\nkp = {{ start = 0.0, stop = 1.0, {name} = "
            f"{'1e-310' if name == 'step' else '10000000'} }}\n",
            name=f"{name}.toml",
        )
        assert main(["study", "run", str(bad), "--out", str(out_dir), "--dry-run"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"tdcr-sys: error: {name}.toml: sweep.kp")


# -- case keys ---------------------------------------------------------------------


def test_negative_zero_is_the_case_of_zero():
    spec = {"scenario": "circle", "psi_s": [0.0, -0.0], "params": {"kp": 30, "k0": -0.0}}
    same = {"scenario": "circle", "psi_s": [0.0, 0.0], "params": {"kp": 30, "k0": 0}}
    assert st.case_key(spec) == st.case_key(same)
    assert st.canonical_json(spec) == (
        '{"params":{"k0":0.0,"kp":30.0},"psi_s":[0.0,0.0],"scenario":"circle"}'
    )
    study = st.parse_study({"base": {"duration": 0.02}, "sweep": {"k0": [0.0, -0.0, 1.0]}})
    keys = [c.key for c in study.cases()]
    assert keys[0] == keys[1] != keys[2]


# Keys of every case of the example studies, as written by earlier versions: a change
# would orphan every study folder run from them.
EXAMPLE_KEYS = {
    "disturbance_montecarlo.toml": (
        "b0cc9a1379bc20538efa02d6810f27503ab13bbb85ff48f66e926e222f4d9563"
    ),
    "kp_speed_grid.toml": ("da596cf0f2b44211cf4aceff4ce2b94459199b15dc0c805c1d134b5d613be79b"),
    "straight_start_montecarlo.toml": (
        "3a89d7c15df01a55217e8ee212a7b9096b8a769b625783675d49217c6b6a043b"
    ),
}


@pytest.mark.parametrize("name", sorted(EXAMPLE_KEYS))
def test_example_case_keys_do_not_change(name):
    keys = [c.key for c in st.load_study(EXAMPLES / name).cases()]
    assert hashlib.sha256("".join(keys).encode()).hexdigest() == EXAMPLE_KEYS[name]


def test_a_study_that_is_not_a_table_is_a_parameter_error():
    """study.json holding ``[]`` was an AttributeError traceback in `study report`."""
    for data in ([], "x", 5, None):
        with pytest.raises(ParameterError, match="study.json: a study must be a table"):
            st.parse_study(data, source="study.json")
