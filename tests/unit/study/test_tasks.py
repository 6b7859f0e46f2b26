"""Studies of the orientation tasks: task and its parameters as study parameters, the
orientation scenarios, the orientation metrics (the runs' own, as simulate() gives them)."""

from __future__ import annotations

import pytest
from support.study import table

from tdcr_sys import study as st
from tdcr_sys.errors import ParameterError
from tdcr_sys.simulate import simulate

METRICS = ["settling_time_s", "orientation_settling_time_s", "max_orientation_error_deg"]


def pointing_study(**kw) -> st.Study:
    args = dict(
        name="pointing",
        base=st.Base(
            scenario="pointing-circle", duration=1.5, params={"task": "pointing", "kp": 30.0}
        ),
        sweep={"ko": [10.0, 40.0], "trajectory.target": [[0.0, 0.0, 250.0], [0.0, 0.0, 300.0]]},
        metrics=METRICS,
    )
    args.update(kw)
    return st.Study(**args)


def test_a_study_of_the_pointing_task_records_the_runs_metrics(tmp_path):
    study = pointing_study()
    assert study.n_cases == 4
    res = st.run_study(study, tmp_path / "s", workers=1, engine="compiled")
    assert res.failed == 0
    rows = table(tmp_path / "s")
    assert len(rows) == 4
    # (a vector value is a column of its JSON text)
    row = next(r for r in rows if r["ko"] == 40.0 and r["trajectory.target"] == "[0.0,0.0,300.0]")
    from tdcr_sys.orientation_paths import PointAt
    from tdcr_sys.scenarios import Circle

    ref = simulate(
        "pointing-circle",
        trajectory=PointAt(Circle(), (0.0, 0.0, 300.0)),
        duration=1.5,
        task="pointing",
        ko=40.0,
    )
    for name in METRICS:
        assert row[name] == pytest.approx(ref.metrics[name], rel=1e-9)
    assert row["orientation_settling_time_s"] is not None


def test_orientation_metrics_of_a_position_run_fail_the_case_by_name(tmp_path):
    study = pointing_study(
        base=st.Base(scenario="circle", duration=0.2), sweep={"kp": [20.0]}, metrics=METRICS
    )
    res = st.run_study(study, tmp_path / "p", workers=1)
    assert res.failed == 1
    err = st.load_results(tmp_path / "p")[0]["error"]
    assert "orientation_settling_time_s" in err and "pointing" in err


def test_task_names_are_study_parameters_and_checked():
    with pytest.raises(ParameterError, match="unknown parameter 'k_o'"):
        pointing_study(sweep={"k_o": [1.0]})
    assert pointing_study(sweep={"adaptive_damping": [0.0, 5.0]}).n_cases == 2
    with pytest.raises(ParameterError, match="unknown scenario"):
        pointing_study(base=st.Base(scenario="twirl"))
