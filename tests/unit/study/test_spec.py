"""Study descriptions: TOML forms, vector elements, sweeps, case keys, sampling, bad files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.study import mc_study, write

from tdcr_sys import study as st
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
    ],
)
def test_example_studies_parse(name, cases, varied):
    study = st.load_study(EXAMPLES / name)
    assert len(study.cases()) == cases and study.varied == varied
