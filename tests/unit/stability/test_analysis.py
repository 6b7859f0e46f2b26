"""Tests of one analysis: modes, verdict, continuous and discrete (``tdcr_sys.stability.analysis``).

The expected values come from outside the package: the closed form at
FK(psi0) (eigenvalues -Kp, -k0, 0; the discrete loop's 1 - Kp dt and its
boundary Kp dt = 2), numbers measured once at the circle's start point,
and an independent computation in ``support.stability_reference``: eq. 11
in plain numpy differenced by central differences in configuration space.
Equilibria are checked with the tests' own formulas for e and the
null-space term.
"""

import math

import numpy as np
import pytest
from support.stability_reference import (
    CIRCLE_START,
    NULL_AT_CIRCLE_START,
    PSI0_A,
    PSI0_B,
    PSI0_C,
    ROBOT,
    null_flow_eigenvalues,
    sorted_real,
    wrap,
)

from tdcr_sys import stability as st
from tdcr_sys.errors import ParameterError


@pytest.mark.parametrize(
    "kp, k0, psi0",
    [(30.0, 1.0, PSI0_A), (10.0, 3.0, PSI0_B), (45.0, 0.5, PSI0_C), (5.0, 5.0, PSI0_A)],
)
def test_target_fk_psi0_gives_minus_kp_minus_k0_and_zero(kp, k0, psi0, request):
    if psi0 is PSI0_A and (kp, k0) == (30.0, 1.0):
        # the session's search for this point (from straight, the default gains)
        an = st.analyze(equilibrium=request.getfixturevalue("eq_psi0"))
    else:
        an = st.analyze(psi0=psi0, kp=kp, k0=k0)
    # the operating point was found (search from straight) and is psi0's pose
    assert np.allclose(ROBOT.forward(an.equilibrium.psi), ROBOT.forward(psi0), atol=1e-9)
    eig = an.eigenvalues
    assert eig.shape == (9,)
    assert np.max(np.abs(eig.imag)) < 1e-6
    assert np.allclose(sorted_real(an.eigenvalues_of("task")), [-kp] * 3, atol=1e-6)
    assert np.allclose(sorted_real(an.eigenvalues_of("null")), [-k0] * 3, atol=1e-6)
    assert np.allclose(an.eigenvalues_of("common"), 0.0, atol=1e-6)
    # the full spectrum, independent of the grouping
    expected = np.sort([-kp] * 3 + [-k0] * 3 + [0.0] * 3)
    assert np.allclose(sorted_real(eig), expected, atol=1e-6)
    assert an.stable


def test_other_target_task_modes_stay_minus_kp_and_null_modes_match_the_measured_ones(an_circle):
    an = an_circle
    assert np.allclose(sorted_real(an.eigenvalues_of("task")), [-30.0] * 3, atol=1e-6)
    null = sorted_real(an.eigenvalues_of("null"))
    assert np.allclose(null, NULL_AT_CIRCLE_START, atol=1e-3)
    assert not np.allclose(null, -1.0, atol=0.1)  # not -k0 away from FK(psi0)
    assert np.allclose(an.eigenvalues_of("common"), 0.0, atol=1e-6)
    assert an.stable


@pytest.mark.parametrize(
    "target, psi0, kp, k0",
    [
        (CIRCLE_START, np.zeros(6), 30.0, 1.0),
        (ROBOT.tip(PSI0_A) + np.array([3.0, -2.0, 4.0]), PSI0_A, 20.0, 2.0),
    ],
)
def test_null_modes_match_an_independent_linearization_of_eq11(target, psi0, kp, k0, request):
    if np.array_equal(target, CIRCLE_START) and not psi0.any() and (kp, k0) == (30.0, 1.0):
        # the session's analysis is this point's (found from the straight pose)
        an = request.getfixturevalue("an_circle")
    else:
        an = st.analyze(target=target, psi0=psi0, kp=kp, k0=k0)
    eq = an.equilibrium
    null_ref, all_ref = null_flow_eigenvalues(eq.psi, target, psi0, kp, k0)
    assert np.allclose(sorted_real(an.eigenvalues_of("null")), null_ref, atol=1e-6)
    # eq. 11 in psi coordinates has -Kp (x3) and the same null modes
    assert np.allclose(sorted_real(all_ref), np.sort(np.r_[[-kp] * 3, null_ref]), atol=1e-6)
    assert np.allclose(sorted_real(an.eigenvalues_of("task")), [-kp] * 3, atol=1e-6)
    # away from FK(psi0) the null modes carry the constraint's curvature
    assert np.max(np.abs(null_ref + k0)) > 1e-2


def test_min_bending_objective_at_phi_equal_pi():
    # The smooth objective settles in a planar pose with phi_1 = pi exactly,
    # where the reported phi wraps: the linearization must not see a 2 pi jump.
    an = st.analyze(objective="min-bending")
    eq = an.equilibrium
    assert abs(abs(eq.psi[1]) - math.pi) < 1e-6
    null_ref, _ = null_flow_eigenvalues(eq.psi, CIRCLE_START, np.zeros(6), 30.0, 1.0, "min-bending")
    assert np.allclose(sorted_real(an.eigenvalues_of("null")), null_ref, atol=1e-6)
    assert np.allclose(sorted_real(an.eigenvalues_of("task")), [-30.0] * 3, atol=1e-6)
    assert an.ranks["closed_loop"]["observability_psi"] == 6 and an.stable


def test_damped_least_squares_settles_off_target_and_stays_stable():
    an = st.analyze(damping=1.0)
    eq = an.equilibrium
    # e = -(k0/Kp) lambda^2 (J J^T)^-1 J z at the equilibrium, checked here
    jac = ROBOT.task_jacobian(eq.psi)
    z = -eq.psi.copy()
    z[1::2] = wrap(z[1::2])
    expected = -(1.0 / 30.0) * np.linalg.solve(jac @ jac.T, jac @ z)
    assert np.allclose(CIRCLE_START - eq.p, expected, rtol=1e-3)
    assert 1e-3 < eq.error_mm < 1e-2
    counts = {k: len(an.eigenvalues_of(k)) for k in ("task", "null", "common")}
    assert counts == {"task": 3, "null": 3, "common": 3}
    assert np.allclose(sorted_real(an.eigenvalues_of("task")), -30.0, atol=0.05)
    assert an.stable and "off target" in an.verdict


def test_repeated_eigenvalues_keep_the_classification():
    # k0 = Kp: task and null modes coincide; the subspaces still separate them
    an = st.analyze(psi0=PSI0_B, kp=4.0, k0=4.0)
    counts = {k: len(an.eigenvalues_of(k)) for k in ("task", "null", "common")}
    assert counts == {"task": 3, "null": 3, "common": 3}
    assert np.allclose(sorted_real(an.eigenvalues), [-4.0] * 6 + [0.0] * 3, atol=1e-6)


@pytest.mark.parametrize(
    "extra, match",
    [
        ({"damping": 1.0}, "damping"),
        ({"objective": "min-bending"}, "objective"),
        ({"dampng": 1.0}, "unknown or unsupported"),
        ({"target": (60.0, 0.0, 90.0)}, "target"),
        ({"psi0": PSI0_A}, "psi0"),
    ],
)
def test_reused_equilibrium_refuses_other_target_psi0_or_parameters(eq_circle, extra, match):
    # Ignoring them would analyse another operating point than the one asked
    # for (undamped, at the equilibrium's target) or accept misspelled names.
    with pytest.raises(ParameterError, match=match):
        st.analyze(equilibrium=eq_circle, **extra)


def test_reused_equilibrium_accepts_its_own_target_psi0_and_parameters(eq_circle):
    # one analysis for all the refusals above: the same call every time
    an = st.analyze(equilibrium=eq_circle, target=CIRCLE_START, psi0=np.zeros(6), damping=0.0)
    assert an.stable


def test_discrete_eigenvalues_are_one_plus_dt_lambda(an_circle, an_circle_dt):
    dt = 1e-3
    an = an_circle_dt
    assert np.allclose(an.eigenvalues_of("task"), 1.0 - 30.0 * dt, atol=1e-6)
    assert np.allclose(an.eigenvalues_of("common"), 1.0, atol=1e-6)
    expected_null = 1.0 + dt * sorted_real(an_circle.eigenvalues_of("null"))
    assert np.allclose(sorted_real(an.eigenvalues_of("null")), expected_null, atol=1e-9)
    assert np.allclose(
        sorted_real(an.eigenvalues_of("null")), 1.0 + dt * NULL_AT_CIRCLE_START, atol=1e-6
    )
    assert an.stable
    # margins of L(z) = Kp dt / (z - 1): GM = 2/(Kp dt), PM = 90 deg - asin(Kp dt / 2)
    for ch in an.margins["channels"]:
        assert ch["gain_margin"] == pytest.approx(2.0 / (30.0 * dt), rel=1e-6)
        assert ch["phase_margin_deg"] == pytest.approx(
            90.0 - math.degrees(math.asin(30.0 * dt / 2.0)), abs=1e-5
        )


def test_discrete_loop_outside_the_boundary_is_unstable(eq_circle):
    an = st.analyze(equilibrium=eq_circle, kp=2100.0, dt=1e-3)
    assert np.allclose(an.eigenvalues_of("task"), 1.0 - 2.1, atol=1e-6)
    assert not an.stable
    assert "UNSTABLE" in an.verdict and "Kp dt" in an.verdict
    assert an.to_dict()["stable"] is False


def test_verdict_names_the_common_mode_drift_as_what_it_is(an_circle):
    # Uniform change of one segment's three tendons: independent of the package.
    cm = np.kron(np.eye(3), np.ones((3, 1))) / math.sqrt(3.0)
    # pure integrators: A v = 0, so a constant rate along v integrates without bound
    assert np.max(np.abs(an_circle.a_matrix @ cm)) < 1e-8
    text = an_circle.verdict
    assert "neither controllable nor observable" not in text
    assert "not bounded-input stable from the disturbance to q" in text
    r = an_circle.ranks
    assert r["plant"]["controllability"] == 9 and r["actuated_plant"]["controllability"] == 6
    assert "controllable pure integrators from the motor inputs q_dot (plant 9/9)" in text
    assert "uncontrollable from v_cmd (actuated plant 6/9)" in text
    assert "unobservable from (p, psi) (closed loop 6/9)" in text
