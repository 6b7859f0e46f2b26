"""Linear versus nonlinear agreement: the linear half in closed form, offsets by bisection.

Independent checks: the linearized tip error of the continuous loop is
``e(0) exp(-Kp t)`` (its task modes are exactly -Kp); a smooth nonlinearity
makes the disagreement proportional to the offset for small offsets; the
null-space start leaves the tip on target; and each 1 %/5 % offset is a
crossing, checked by fresh runs just below and above it (not a grid point).
"""

import numpy as np
import pytest

from tdcr_sys.errors import ParameterError
from tdcr_sys.stability import agreement
from tdcr_sys.stability.robustness_report import format_agreement


@pytest.fixture(scope="module")
def tip_range(eq_circle):
    # the 1 % level alone keeps the scan short; the system test runs both levels
    return agreement.agreement_range(eq_circle, "tip", 0.0, levels=(0.01,))


def test_linear_tip_error_decays_at_kp(eq_circle):
    run = agreement.agreement_run(eq_circle, "tip", 0.2)
    expected = run.linear[:, :1] * np.exp(-eq_circle.kp * run.time)[None, :]
    assert np.allclose(run.linear, expected, atol=1e-6 * 0.2)
    # the nonlinear loop starts 0.2 mm off the target, the linear one to first order
    assert np.linalg.norm(run.nonlinear[:, 0]) == pytest.approx(0.2, rel=1e-9)
    assert np.linalg.norm(run.linear[:, 0]) == pytest.approx(0.2, rel=1e-2)


def test_small_offsets_disagree_in_proportion(eq_circle):
    a = agreement.agreement_run(eq_circle, "tip", 0.05).disagreement
    b = agreement.agreement_run(eq_circle, "tip", 0.1).disagreement
    assert 0 < a < 1e-3
    assert b / a == pytest.approx(2.0, rel=0.02)


def test_null_offset_keeps_the_tip_on_target(eq_circle):
    s = agreement._setup(eq_circle, "null", 0.0)
    psi = agreement._start_config(eq_circle, s, 0.05)
    assert np.linalg.norm(eq_circle.robot.tip(psi) - eq_circle.target) < 1e-9
    assert np.linalg.norm(psi - eq_circle.psi) == pytest.approx(0.05, rel=0.05)
    # the direction moves psi but, to first order, not the tip
    jac = eq_circle.robot.task_jacobian(eq_circle.psi)
    assert np.linalg.norm(jac @ s.direction) < 1e-6 * np.linalg.norm(jac)


def test_one_percent_is_a_crossing(eq_circle, tip_range):
    r = tip_range
    assert r.open == {0.01: False}
    offset = r.limits[0.01]
    # the scan doubles from 0.05 mm: a crossing is not one of its points
    assert 0.4 < offset < 0.8 and offset not in (0.4, 0.8)
    below = agreement.agreement_run(eq_circle, "tip", 0.99 * offset).disagreement
    above = agreement.agreement_run(eq_circle, "tip", 1.01 * offset).disagreement
    assert below < 0.01 < above


def test_text_json_and_bad_input(eq_circle, tip_range):
    study = agreement.AgreementStudy(
        dt=0.0, kp=eq_circle.kp, k0=eq_circle.k0, ranges={"tip": tip_range}
    )
    text = format_agreement(study)
    assert f"within 1 % up to {tip_range.limits[0.01]:.4g} mm" in text
    d = study.to_dict()["ranges"]["tip"]
    assert d["limits"] == {"1%": tip_range.limits[0.01]} and d["open"] == {"1%": False}
    with pytest.raises(ParameterError, match="offset kind"):
        agreement.agreement_run(eq_circle, "tilt", 0.1)
    with pytest.raises(ParameterError, match="offset"):
        agreement.agreement_run(eq_circle, "tip", 0.0)
