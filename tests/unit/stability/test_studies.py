"""Tests of the gain, saturation and path studies (``tdcr_sys.stability`` studies).

The expected values come from outside the package: the closed form at
FK(psi0) (eigenvalues -Kp, -k0, 0; the discrete loop's 1 - Kp dt and its
boundary Kp dt = 2), numbers measured once at the circle's start point,
and an independent computation in ``support.stability_reference``: eq. 11
in plain numpy differenced by central differences in configuration space.
Equilibria are checked with the tests' own formulas for e and the
null-space term.
"""

import numpy as np
import pytest
from support.stability_reference import NULL_AT_CIRCLE_START, PSI0_A, ROBOT

from tdcr_sys import stability as st
from tdcr_sys.errors import ParameterError


def test_gain_sweep_finds_the_boundary_and_simulation_confirms_it(eq_circle):
    dt = 1e-3
    g = st.gain_study(eq_circle, dt, n=11)
    assert g.kp_boundary_dt == pytest.approx(2.0, rel=0.01)
    assert g.kp_boundary_dt == pytest.approx(2.0, rel=1e-6)  # in fact much closer
    for row in g.kp_sweep:
        assert np.allclose([z[0] for z in row["task"]], 1.0 - row["kp_dt"], atol=1e-6)
    # k0: the null modes scale with k0, so the boundary is 2 / (dt |lambda_null(k0=1)|)
    assert g.k0_boundary == pytest.approx(2.0 / (dt * abs(NULL_AT_CIRCLE_START[0])), rel=1e-3)
    conf = g.confirmation
    inside, outside = conf.inside, conf.outside
    assert inside.converges and not inside.diverges
    assert outside.diverges and outside.alternating
    for run in (inside, outside):
        assert run.saturation_fraction == 0.0  # the check ran in the linear regime
        assert run.measured_factor == pytest.approx(run.predicted_factor, abs=1e-4)
    # with the paper's motors the growth saturates into a bounded oscillation
    sat = conf.outside_paper_motors
    assert sat.saturation_fraction > 0 and sat.alternating
    assert sat.max_error_mm < 1.0
    # measured from the trace: the last two quarters of the run have the same
    # envelope (still x2.7 per quarter for the unsaturated outside run)
    en = sat.error_mm
    q = en.size // 4
    assert en[-q:].max() == pytest.approx(en[-2 * q : -q].max(), rel=1e-3)
    assert outside.error_mm[-50:].max() > 2.0 * outside.error_mm[-100:-50].max()
    assert sat.bounded and not sat.diverges
    assert sat.tail_amplitude_mm == pytest.approx(en[-q:].max())
    assert sat.final_error_mm > 10 * sat.initial_error_mm  # it did grow first
    text = st.format_gain_study(g)
    line = next(ln for ln in text.splitlines() if "outside_paper_motors" in ln)
    assert "bounded oscillation of" in line and "diverge" not in line
    assert "grows to the end of the run" in next(
        ln for ln in text.splitlines() if ln.strip().startswith("outside ")
    )


def test_saturation_limit_of_the_linear_prediction(eq_circle):
    ss = st.saturation_study(eq_circle, 1e-3, factors=(0.5, 4.0), duration=0.4, from_home=False)
    # the predicted onset, recomputed here: r omega_max / (Kp max_i |row_i(J_q J#)|)
    g = ROBOT.tendon_jacobian(eq_circle.psi) @ np.linalg.pinv(ROBOT.task_jacobian(eq_circle.psi))
    assert ss.e_sat_mm == pytest.approx(5.0 / (30.0 * np.max(np.linalg.norm(g, axis=1))))
    small, large = ss.runs
    assert not small.saturated and small.max_deviation < 1e-3
    assert large.saturated and large.max_deviation > 0.02
    assert large.t_95_sim_s > large.t_95_lin_s
    # the 1 % and 5 % crossings are bisected, not grid points: rerun the
    # simulator just below and just above each and see the level crossed
    for c, found in zip(ss.crossings, (ss.linear_up_to_mm, ss.nonlinear_from_mm)):
        assert c["bisection_runs"] == st.saturation.BISECTION_STEPS
        lo, hi = c["bracket_mm"]
        assert found == pytest.approx((lo + hi) / 2) and small.e0_mm < lo < hi < large.e0_mm
        assert hi - lo == pytest.approx((large.e0_mm - small.e0_mm) / 2**8)
        # one run each: a single factor brackets nothing, so nothing is bisected
        below, above = (
            st.saturation_study(
                eq_circle, 1e-3, factors=(e / ss.e_sat_mm,), duration=0.4, from_home=False
            ).runs[0]
            for e in (lo, hi)
        )
        assert below.max_deviation < c["level"] <= above.max_deviation
    assert ss.linear_up_to_mm < ss.nonlinear_from_mm
    text = st.format_saturation_study(ss)
    assert f"deviation 1 % crossed at e0 = {ss.linear_up_to_mm:.4g} mm" in text


@pytest.mark.parametrize(
    "target, psi0, factors",
    [(None, PSI0_A, (10.0, 20.0)), ((20.0, 0.0, 148.0), None, (2.0, 5.0))],
)
def test_saturation_study_starts_at_the_requested_error(target, psi0, factors, request):
    # Large offsets send plain Newton steps through theta = 0 and past pi: the
    # run would fail ("psi_s puts tendons outside their length limits") or
    # silently start mm (up to 150 mm) away from e0.
    if target is None and psi0 is PSI0_A:
        eq = request.getfixturevalue("eq_psi0")  # the same search, shared
    else:
        eq = st.find_equilibrium(target=target, psi0=psi0)
    ss = st.saturation_study(eq, 1e-3, factors=factors, duration=0.02, from_home=False)
    assert [r.factor for r in ss.runs] == list(factors)
    for run in ss.runs:
        assert run.e0_mm == pytest.approx(run.factor * ss.e_sat_mm, rel=1e-9)
    # still a worst direction: +-u saturate alike
    u = np.asarray(ss.direction)
    g = ROBOT.tendon_jacobian(eq.psi) @ np.linalg.pinv(ROBOT.task_jacobian(eq.psi))
    assert np.max(np.abs(g @ u)) == pytest.approx(np.max(np.linalg.norm(g, axis=1)), rel=1e-9)


def test_saturation_study_refuses_a_continuous_dt(eq_circle):
    with pytest.raises(ParameterError, match="dt must be > 0"):
        st.saturation_study(eq_circle, 0.0, factors=(0.5,), duration=0.01, from_home=False)


def test_path_study_circle_points_are_stable(tmp_path):
    ps = st.path_study("circle", 3)
    found = [p for p in ps.points if p["equilibrium"]]
    assert len(found) >= 2 and ps.all_stable
    for p in found:
        assert np.allclose([z[0] for z in p["task"]], -30.0, atol=1e-6)
        assert max(z[0] for z in p["null_continuous"]) < 0
    (out,) = ps.save(tmp_path, dpi=50)
    assert out.name == "stability_path.png"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_saturation_crossings_not_bracketed_by_the_grid_are_not_invented(eq_circle):
    # both starts stay unsaturated: no pair of grid points brackets 1 % or 5 %
    ss = st.saturation_study(eq_circle, 1e-3, factors=(0.25, 0.5), duration=0.05, from_home=False)
    assert ss.linear_up_to_mm is None and ss.nonlinear_from_mm is None
    assert all(c["bisection_runs"] == 0 and c["bracket_mm"] is None for c in ss.crossings)
    assert "deviation 1 %: not bracketed by the grid's initial errors" in (
        st.format_saturation_study(ss)
    )
