"""The sensitivity indices of a study: RBD-FAST's S1 against the Ishigami function's values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdcr_sys.errors import ParameterError
from tdcr_sys.study import sensitivity as se

# Ishigami (a = 7, b = 0.1) on [-pi, pi]^3: V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2,
# S1 = (b pi^4/5 + b^2 pi^8/50 + 1/2) / V, a^2/8 / V, 0 (Saltelli et al. 2008).
A, B = 7.0, 0.1
_V = A**2 / 8 + B * math.pi**4 / 5 + B**2 * math.pi**8 / 18 + 0.5
ISHIGAMI_S1 = ((B * math.pi**4 / 5 + B**2 * math.pi**8 / 50 + 0.5) / _V, A**2 / 8 / _V, 0.0)


def ishigami(x):
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def _samples(n, seed=3):
    return np.random.default_rng(seed).uniform(-math.pi, math.pi, (n, 3))


def test_known_indices_of_the_ishigami_function_from_plain_random_samples():
    x = _samples(4000)
    res = se.first_order(x, ishigami(x))
    assert ISHIGAMI_S1 == pytest.approx((0.3139, 0.4424, 0.0), abs=1e-4)
    # RBD-FAST's error at 4000 cases is a few hundredths; the interval covers it.
    for s1, conf, known in zip(res["S1"], res["S1_conf"], ISHIGAMI_S1):
        assert abs(s1 - known) < 0.05
        assert abs(s1 - known) < max(conf, 0.02) * 1.5
    # x3 acts only through its interaction with x1: no first-order effect, no trend.
    assert abs(res["rho"][2]) < 0.05


def test_a_linear_model_has_the_shares_of_its_variances_and_the_signs_of_its_slopes():
    x = np.random.default_rng(1).uniform(0.0, 1.0, (2000, 2))
    y = 3.0 * x[:, 0] - 1.0 * x[:, 1]
    res = se.first_order(x, y)
    assert res["S1"] == pytest.approx([0.9, 0.1], abs=0.04)
    assert res["rho"][0] > 0.9 and res["rho"][1] < 0


def test_the_estimator_refuses_what_it_cannot_use():
    x = _samples(100)
    with pytest.raises(ParameterError, match="too few"):
        se.first_order(x[:10], ishigami(x[:10]))
    with pytest.raises(ParameterError, match="no spread"):
        se.first_order(x, np.ones(100))
    with pytest.raises(ParameterError, match="must be"):
        se.first_order(x, ishigami(x)[:-1])
    y = ishigami(x)
    y[3] = np.nan
    with pytest.raises(ParameterError, match="finite"):
        se.first_order(x, y)


def _rows(n=400):
    """Study rows of the Ishigami function; a metric that some cases lack; failed cases."""
    x = _samples(n, seed=11)
    y = ishigami(x)
    rows = []
    for i, (xi, yi) in enumerate(zip(x, y)):
        rows.append(
            {
                "case": i,
                "status": "ok" if i % 50 else "failed",
                "a": float(xi[0]),
                "b": float(xi[1]),
                "c": float(xi[2]),
                "scenario": "circle",
                "y": float(yi),
                "settling_time_s": float(xi[1] ** 2) if xi[1] > 0 else None,
                "flat": 1.0,
            }
        )
    return rows


def test_sensitivity_of_study_rows_uses_the_ok_cases_with_a_value():
    rows = _rows()
    res = se.sensitivity(rows, ["a", "b", "c", "scenario"], ["y", "settling_time_s", "flat"], "t")
    # the name-valued parameter is no input
    assert res.params == ["a", "b", "c"]
    assert (res.cases, res.failed) == (400, 8)
    y, settle, flat = res.metrics
    assert y.cases == 392 and y.lacking == 0
    assert y.S1 == pytest.approx(ISHIGAMI_S1, abs=0.12)
    # settling time depends on b alone (over the cases that settled)
    assert 0 < settle.cases < 392 and settle.lacking == 392 - settle.cases
    assert settle.S1[1] > 0.8 and settle.rho[1] > 0.9
    assert flat.S1 is None and "same value" in flat.note
    assert [m.metric for m in res.computed()] == ["y", "settling_time_s"]
    text = res.to_markdown()
    assert "## Sensitivity" in text and "flat: no indices" in text
    assert "(rho " in text and "without a value" in text
    assert res.to_dict()["metrics"][0]["metric"] == "y"


def test_at_the_fewest_cases_the_intervals_are_finite_and_not_zero():
    """SALib's bootstrap halves of a 40-case sample divided by zero, and 41-47
    cases gave intervals of width 0: MIN_CASES keeps clear of both."""
    x = _samples(se.MIN_CASES, seed=5)
    res = se.first_order(x, ishigami(x))
    assert np.all(np.isfinite(res["S1"]))
    assert min(res["S1_conf"]) > 0.0


def test_too_few_cases_give_no_indices_and_no_figure():
    res = se.sensitivity(_rows(30), ["a", "b", "c"], ["y"])
    assert res.metrics[0].S1 is None and "fewer than" in res.metrics[0].note
    assert res.figures() == {}
    # no numeric varied parameter: nothing to say
    assert se.sensitivity(_rows(60), ["scenario"], ["y"]).metrics == []


@pytest.mark.slow
def test_the_report_of_a_sampled_study_prints_and_draws_the_indices(tmp_path):
    from tdcr_sys import study as st

    study = st.Study(
        name="sens",
        base=st.Base(scenario="circle", disturbance="paper", dt=1e-3, duration=0.02),
        sample=st.Sample(
            count=se.MIN_CASES,
            seed=4,
            params={"kp": st.Uniform(5.0, 60.0), "dist_phase": st.Uniform(0, 6)},
        ),
        metrics=["max_error_mm", "final_error_mm"],
    )
    st.run_study(study, tmp_path / "s", workers=1)
    rep = st.report(tmp_path / "s", formats="svg")
    assert rep.sensitivity.params == ["kp", "dist_phase"]
    assert (tmp_path / "s" / "sensitivity.svg") in rep.files
    text = rep.report()
    assert "## Sensitivity" in text and "![first-order Sobol indices" in text
    assert rep.to_dict()["sensitivity"]["cases"] == se.MIN_CASES
