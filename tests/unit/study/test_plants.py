"""Studies on the Cosserat-rod plant: plant.kind and plant.<option> as study parameters, the
rod's metrics, and the errors of a misnamed option (checked when the study is read)."""

from __future__ import annotations

import pytest
from support.study import table

from tdcr_sys import study as st
from tdcr_sys.errors import ParameterError
from tdcr_sys.plants.cosserat import CosseratPlant, step_load
from tdcr_sys.robot import Robot
from tdcr_sys.simulate import simulate

METRICS = ["final_error_mm", "max_tension_N", "max_cc_gap_mm"]
BASE = {"plant.kind": "cosserat", "plant.tip_force": [0.0, 0.0, 0.0], "plant.tip_force_time": 0.01}


def rod_study(**kw) -> st.Study:
    args = dict(
        name="rod",
        base=st.Base(scenario="circle", duration=0.03, params=dict(BASE)),
        sweep={"plant.youngs_modulus": [40.0, 54.0], "plant.tip_force[1]": [0.0, 0.5]},
        metrics=METRICS,
    )
    args.update(kw)
    return st.Study(**args)


def test_a_study_on_the_rod_records_the_runs_metrics(tmp_path):
    study = rod_study()
    assert study.n_cases == 4
    res = st.run_study(study, tmp_path / "s", workers=1)
    assert res.failed == 0
    rows = table(tmp_path / "s")
    row = next(r for r in rows if r["plant.youngs_modulus"] == 40.0 and r["plant.tip_force[1]"])
    # the case is the run simulate() makes of the same plant, metric for metric
    plant = CosseratPlant.from_options(
        Robot(), tip_force=[0.0, 0.5, 0.0], tip_force_time=0.01, youngs_modulus=40.0
    )
    ref = simulate("circle", duration=0.03, plant=plant).metrics
    for m in METRICS:
        assert row[m] == pytest.approx(ref[m], rel=1e-12), m
    # the modulus and the load change the run
    others = [r for r in rows if r is not row]
    assert all(r["max_tension_N"] != row["max_tension_N"] for r in others)


@pytest.mark.parametrize(
    "params, sweep, needle",
    [
        ({**BASE, "plant.youngs_moduls": 40.0}, {}, "no option 'youngs_moduls'"),
        ({"plant.youngs_modulus": 40.0}, {}, 'set base.plant.kind = "cosserat"'),
        ({"plant.kind": "cossrat"}, {}, "unknown plant 'cossrat'"),
        (BASE, {"plant.kind": ["cc", "cosserat"]}, "set plant.kind in [base]"),
        (BASE, {"plant.gravity[0]": [0.0, 9.81]}, "give base.plant.gravity as a full vector"),
        (BASE, {"plant.tip_force[3]": [0.0, 1.0]}, "index out of range"),
    ],
)
def test_misnamed_plant_options_are_refused_when_read(params, sweep, needle):
    with pytest.raises(ParameterError, match=needle.replace("[", r"\[").replace(".", r"\.")):
        st.Study(
            name="bad",
            base=st.Base(scenario="circle", duration=0.03, params=params),
            sweep=sweep or {"kp": [10.0, 20.0]},
            metrics=METRICS,
        )


def test_the_example_study_is_the_rod():
    from pathlib import Path

    study = st.load_study(Path(__file__).parents[3] / "examples" / "rod_load_montecarlo.toml")
    spec = study.cases()[0].spec
    assert spec["params"]["plant.kind"] == "cosserat"
    plant = step_load((0.0, spec["params"]["plant.tip_force"][1], 0.0), 1.0)
    assert plant.start == 1.0


def test_the_tip_force_by_magnitude_and_direction_is_the_rods_tip_force():
    import math

    from tdcr_sys.study.plant_options import plant_kwargs

    kw = plant_kwargs(
        {
            "youngs_modulus": 40.0,
            "tip_force_magnitude": 2.0,
            "tip_force_azimuth": math.pi / 2,
            "tip_force_cos_polar": 0.5,
        }
    )
    assert kw["youngs_modulus"] == 40.0 and set(kw) == {"youngs_modulus", "tip_force"}
    assert kw["tip_force"] == pytest.approx([0.0, math.sqrt(3.0), 1.0], abs=1e-12)
    # added to a base force; without the three keys the options stay as they are
    both = plant_kwargs({"tip_force": [1.0, 0.0, 0.0], "tip_force_magnitude": 1.0})
    assert both["tip_force"] == pytest.approx([2.0, 0.0, 0.0])
    assert plant_kwargs({"tip_force": [1.0, 0.0, 0.0]}) == {"tip_force": [1.0, 0.0, 0.0]}
    for bad in ({"tip_force_magnitude": -1.0}, {"tip_force_cos_polar": 1.5}):
        with pytest.raises(ParameterError):
            plant_kwargs(bad)


def test_a_study_samples_the_tip_force_by_magnitude_and_direction(tmp_path):
    study = rod_study(
        sweep={},
        sample=st.Sample(
            count=2,
            seed=1,
            params={
                "plant.tip_force_magnitude": st.Uniform(0.0, 0.5),
                "plant.tip_force_azimuth": st.Uniform(0.0, 6.283185307179586),
                "plant.tip_force_cos_polar": st.Uniform(-1.0, 1.0),
            },
        ),
    )
    res = st.run_study(study, tmp_path / "s", workers=1)
    assert res.failed == 0
    rows = table(tmp_path / "s")
    assert rows[0]["max_tension_N"] != rows[1]["max_tension_N"]
    # a misspelt one is refused when read, naming the allowed ones
    with pytest.raises(ParameterError, match="tip_force_cos_polar"):
        rod_study(sweep={"plant.tip_force_cospolar": [0.0, 1.0]})
