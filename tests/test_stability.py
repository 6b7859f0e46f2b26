"""Tests of the linearized stability analysis in ``tdcr_sys.stability``.

The expected values come from outside the module under test: SPEC section
9 (eigenvalues -Kp, -k0, 0 at FK(psi0); 1 - Kp dt; the boundary Kp dt = 2),
the numbers SPEC section 12 measured at the circle's start point, and an
independent computation written here: eq. 11 in plain numpy (numpy's SVD
pseudo-inverse, no block, no tendon space, no python-control) differenced
by central differences in configuration space.  Equilibria are checked with
the test's own formulas for e and the null-space term.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import control as ct
import numpy as np
import pytest

from tdcr_sys import stability as st
from tdcr_sys.loop import LoopEvaluator, closed_loop
from tdcr_sys.robot import Robot

ROBOT = Robot()
CIRCLE_START = np.array([50.0, 0.0, 90.0])
# Bent configurations (all bending angles well away from 0), rad.
PSI0_A = np.array([0.6, 0.3, 0.8, 2.0, 0.4, -1.0])
PSI0_B = np.array([1.0, -2.0, 0.5, 1.0, 0.7, 0.3])
PSI0_C = np.array([0.9, -0.4, 0.2, -2.5, 1.1, 1.5])
# SPEC section 12 at (50, 0, 90), psi0 = 0, Kp = 30, k0 = 1 (printed to 3 decimals).
SPEC_NULL = np.array([-2.789, -1.712, -0.524])


# --------------------------------------------------------------------------
# independent references
# --------------------------------------------------------------------------
def wrap(a):
    """Angles to (-pi, pi], written here (not the module's helper)."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


def eq11(psi, target, psi0, kp, k0, objective="paper"):
    """Eq. 11 with a fixed target: psi_dot = J# Kp e + k0 (I - J# J) z, rad/s.

    ``z = wrap(psi0 - psi)`` (the paper) or its bending-angle part only
    (``"min-bending"``, SPEC section 4).
    """
    jac = ROBOT.task_jacobian(psi)
    jp = np.linalg.pinv(jac)
    e = np.asarray(target) - ROBOT.tip(psi)
    z = np.asarray(psi0, dtype=float) - psi
    z[1::2] = wrap(z[1::2]) if objective == "paper" else 0.0
    return jp @ (kp * e) + k0 * (np.eye(6) - jp @ jac) @ z


def eq11_linearization(psi, target, psi0, kp, k0, objective="paper", h=1e-6):
    """Central-difference Jacobian of eq. 11 in configuration space (6 x 6), 1/s."""
    cols = []
    for i in range(6):
        d = np.zeros(6)
        d[i] = h
        plus = eq11(psi + d, target, psi0, kp, k0, objective)
        minus = eq11(psi - d, target, psi0, kp, k0, objective)
        cols.append((plus - minus) / (2 * h))
    return np.array(cols).T


def null_flow_eigenvalues(psi, target, psi0, kp, k0, objective="paper"):
    """Eigenvalues of eq. 11's linearization restricted to ker J (the self-motion), 1/s.

    At an equilibrium ker J is invariant under the linearized flow (J D = -Kp J
    because J N = 0 identically and N z = 0 there), so the restriction holds
    exactly the null-space modes.
    """
    d = eq11_linearization(psi, target, psi0, kp, k0, objective)
    _, _, vt = np.linalg.svd(ROBOT.task_jacobian(psi))
    basis = vt[3:].T
    return np.sort(np.linalg.eigvals(basis.T @ d @ basis).real), np.linalg.eigvals(d)


def common_mode_basis():
    """Uniform change of each segment's three tendons (9 x 3), orthonormal."""
    out = np.zeros((9, 3))
    for k in range(3):
        out[3 * k : 3 * k + 3, k] = 1.0 / math.sqrt(3.0)
    return out


def principal_angle(a, b):
    """Largest principal angle between the column spans of a and b, rad."""
    qa, _ = np.linalg.qr(a)
    qb, _ = np.linalg.qr(b)
    s = np.linalg.svd(qa.T @ qb, compute_uv=False)
    return float(np.arccos(np.clip(s.min(), -1.0, 1.0)))


def sorted_real(z):
    return np.sort(np.real(np.asarray(z)))


# --------------------------------------------------------------------------
# shared operating points (each search runs the loop for tens of seconds of
# loop time; module-scoped so the file stays fast)
# --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def eq_circle():
    return st.find_equilibrium()


@pytest.fixture(scope="module")
def an_circle(eq_circle):
    return st.analyze(equilibrium=eq_circle)


@pytest.fixture(scope="module")
def an_circle_dt(eq_circle):
    return st.analyze(equilibrium=eq_circle, dt=1e-3)


@pytest.fixture(scope="module")
def eq_psi0():
    return st.find_equilibrium(psi0=PSI0_A)


# --------------------------------------------------------------------------
# the operating point
# --------------------------------------------------------------------------
def test_operating_point_is_found_by_simulation_not_assumed(eq_psi0):
    eq = eq_psi0
    # it started straight, far from the target, and the loop moved it there
    assert eq.search["start_psi"] == [0.0] * 6
    assert np.linalg.norm(ROBOT.tip(np.zeros(6)) - ROBOT.tip(PSI0_A)) > 30.0
    assert eq.search["steps"] > 100 and eq.search["t_simulated_s"] > 1.0
    # ... and reached the pose psi0 (compare poses, SPEC section 2)
    assert np.allclose(ROBOT.forward(eq.psi), ROBOT.forward(PSI0_A), atol=1e-9)
    # The tendons differ from tendon_lengths(psi0) only by common mode: the
    # motors saturated on the way (clipping is not zero-sum per segment).
    diff = eq.q - ROBOT.tendon_lengths(PSI0_A)
    cm = common_mode_basis()
    assert np.linalg.norm(diff - cm @ (cm.T @ diff)) < 1e-8
    # equilibrium conditions checked here, independently of the module
    assert np.linalg.norm(ROBOT.tip(ROBOT.config_from_tendons(eq.q)) - ROBOT.tip(PSI0_A)) < 1e-9
    assert np.linalg.norm(eq11(eq.psi, ROBOT.tip(PSI0_A), PSI0_A, 30.0, 1.0)) < 1e-9
    rates = LoopEvaluator(closed_loop(dt=0, trajectory=ROBOT.tip(PSI0_A), psi0=PSI0_A)).rhs(
        0.0, eq.q
    )
    assert np.linalg.norm(rates) < 1e-9


def test_equilibrium_at_other_target_has_zero_error_and_zero_nullspace_term(eq_circle):
    eq = eq_circle
    assert np.allclose(eq.target, CIRCLE_START)
    psi = ROBOT.config_from_tendons(eq.q)
    assert np.linalg.norm(CIRCLE_START - ROBOT.tip(psi)) < 1e-9
    jac = ROBOT.task_jacobian(psi)
    jp = np.linalg.pinv(jac)
    z = -psi.copy()
    z[1::2] = wrap(z[1::2])
    assert np.linalg.norm((np.eye(6) - jp @ jac) @ z) < 1e-9
    # it is not a trivial point: the null-space pull psi0 - psi itself is large
    assert np.linalg.norm(z) > 1.0
    assert eq.min_theta > 0.5


def test_no_clean_equilibrium_is_reported_not_linearized():
    # SPEC section 12: the paper's null-space term drives theta_3 to 0 here.
    with pytest.raises(st.NoEquilibriumError, match="theta_3") as info:
        st.find_equilibrium(target=(30.0, 0.0, 135.0))
    assert "no clean equilibrium" in str(info.value)
    assert info.value.diagnostics["min_theta_rad_last_10s"] < 0.05
    # the straight pose: the loop sits there, but the linearization is undefined
    with pytest.raises(st.NoEquilibriumError, match="straight"):
        st.analyze(target=(0.0, 0.0, 150.0))


def test_search_stuck_at_the_straight_start_says_why():
    # On the axis J# e = 0 at the straight start, so the loop never moves; the
    # message used to stop at "|e| = 10 mm is not 0".
    with pytest.raises(st.NoEquilibriumError, match="rank-deficient") as info:
        st.find_equilibrium(target=(0.0, 0.0, 140.0))
    assert "|e| = 10 mm" in str(info.value) and "psi_start" in str(info.value)
    assert info.value.diagnostics["t_simulated_s"] > 0


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"target": (200.0, 0.0, 0.0)}, "unreachable"),
        ({"target": (np.nan, 0.0, 90.0)}, "finite"),
        ({"kp": -1.0}, "kp"),
        ({"kp": 0.0}, "kp"),
        ({"k0": -0.5}, "k0"),
        ({"psi0": [0.1] * 5}, "psi0"),
        ({"dist_amplitude": 1.0}, "unknown or unsupported"),
    ],
)
def test_invalid_input_raises_value_error(bad, match):
    with pytest.raises(ValueError, match=match):
        st.analyze(**bad)


# --------------------------------------------------------------------------
# continuous time
# --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kp, k0, psi0",
    [(30.0, 1.0, PSI0_A), (10.0, 3.0, PSI0_B), (45.0, 0.5, PSI0_C), (5.0, 5.0, PSI0_A)],
)
def test_target_fk_psi0_gives_minus_kp_minus_k0_and_zero(kp, k0, psi0):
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


def test_zero_modes_are_the_common_mode_tendon_directions(eq_psi0):
    an = st.analyze(equilibrium=eq_psi0)
    a = an.a_matrix
    w, v = np.linalg.eig(a)
    zero = np.argsort(np.abs(w))[:3]
    assert np.max(np.abs(w[zero])) < 1e-6
    cm = common_mode_basis()
    # each eigenvector of the zero cluster is a common-mode vector ...
    for i in zero:
        vec = v[:, i] / np.linalg.norm(v[:, i])
        assert np.linalg.norm(vec - cm @ (cm.T @ vec)) < 1e-6
    # ... and together they are all of it: A's kernel (A has rank 6) is the span
    _, sv, vt = np.linalg.svd(a)
    assert sv[5] > 0.1 and sv[6] < 1e-6
    assert principal_angle(vt[6:].T, cm) < 1e-6
    # unobservable from p and psi: the test's own forward-difference linearization
    loop = closed_loop(dt=0, trajectory=ROBOT.tip(PSI0_A), psi0=PSI0_A)
    lin = ct.linearize(loop, eq_psi0.q, np.zeros(0), copy_names=True)
    rows = [
        lin.output_labels.index(f"{s}[{i}]") for s, n in (("p", 3), ("psi", 6)) for i in range(n)
    ]
    assert np.max(np.abs(lin.C[rows] @ cm)) < 1e-6
    assert np.max(np.abs(lin.A @ cm)) < 1e-5  # forward differences' own error ~1e-6
    # exactly, without differences: a finite uniform shift changes nothing
    ev = LoopEvaluator(loop)
    for k in range(3):
        shifted = eq_psi0.q + 0.5 * math.sqrt(3.0) * cm[:, k]
        assert np.max(np.abs(ev.rhs(0.0, shifted) - ev.rhs(0.0, eq_psi0.q))) < 1e-9
        out_a, out_b = ev.output(0.0, shifted), ev.output(0.0, eq_psi0.q)
        assert np.max(np.abs((out_a - out_b)[rows])) < 1e-9
    # and uncontrollable from the controller's command v_cmd
    assert an.checks["common_mode_in_controllable_subspace"] < 1e-6
    assert an.ranks["closed_loop"]["observability_p_psi"] == 6


def test_other_target_task_modes_stay_minus_kp_and_null_modes_match_spec(an_circle):
    an = an_circle
    assert np.allclose(sorted_real(an.eigenvalues_of("task")), [-30.0] * 3, atol=1e-6)
    null = sorted_real(an.eigenvalues_of("null"))
    assert np.allclose(null, SPEC_NULL, atol=1e-3)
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
def test_null_modes_match_an_independent_linearization_of_eq11(target, psi0, kp, k0):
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


def test_linearization_is_of_the_interconnect_and_follows_its_parameters(eq_psi0):
    loop = closed_loop(dt=0, trajectory=ROBOT.tip(PSI0_A), psi0=PSI0_A, kp=30.0, k0=1.0)
    nat = np.sort(np.linalg.eigvals(st.linearize_system(loop, eq_psi0.q).A).real)
    assert np.allclose(nat, np.sort([-30.0] * 3 + [-1.0] * 3 + [0.0] * 3), atol=1e-6)
    # the same system object, block parameters changed through ct.linearize's params
    for kp, k0 in ((12.0, 1.0), (30.0, 2.5), (7.0, 0.25)):
        a = st.linearize_system(loop, eq_psi0.q, params={"kp": kp, "k0": k0}).A
        got = np.sort(np.linalg.eigvals(a).real)
        assert np.allclose(got, np.sort([-kp] * 3 + [-k0] * 3 + [0.0] * 3), atol=1e-6)
    # and through analyze(), which keeps the equilibrium (independent of Kp)
    an = st.analyze(equilibrium=eq_psi0, kp=12.0)
    assert np.allclose(sorted_real(an.eigenvalues_of("task")), [-12.0] * 3, atol=1e-6)
    # a changed block (a 3x3 Kp matrix in the controller) moves the task modes
    gain = np.diag([5.0, 10.0, 20.0])
    a = st.linearize_system(loop, eq_psi0.q, params={"kp": gain.tolist()}).A
    got = np.sort(np.linalg.eigvals(a).real)
    assert np.allclose(got, np.sort([-5.0, -10.0, -20.0] + [-1.0] * 3 + [0.0] * 3), atol=1e-6)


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
    # They used to be ignored without a word (the analysis ran undamped, at
    # the old target, and accepted misspelled names).
    with pytest.raises(ValueError, match=match):
        st.analyze(equilibrium=eq_circle, **extra)
    # the equilibrium's own values are fine
    an = st.analyze(equilibrium=eq_circle, target=CIRCLE_START, psi0=np.zeros(6), damping=0.0)
    assert an.stable


@pytest.mark.parametrize("kp, dt", [(1.5e5, 0.0), (1e6, 0.0), (1.9e5, 1e-5)])
def test_high_gain_linearization_stays_inside_the_motor_limit(eq_circle, kp, dt):
    # At eps = 1e-4 mm the commanded tendon rates of the differences reached
    # the 5 mm/s clip from Kp ~ 1e5 1/s: positive "eigenvalues", UNSTABLE.
    an = st.analyze(equilibrium=eq_circle, kp=kp, dt=dt)
    expected = 1.0 - kp * dt if dt else -kp
    assert np.allclose(an.eigenvalues_of("task"), expected, rtol=1e-6, atol=1e-6)
    null = sorted_real(an.eigenvalues_of("null", continuous=True))
    assert np.allclose(null, SPEC_NULL, atol=1e-3)
    assert an.stable


def test_ranks_of_plant_actuated_plant_and_loop(eq_psi0, an_circle):
    an = st.analyze(equilibrium=eq_psi0)
    for a in (an, an_circle):
        r = a.ranks
        assert r["plant"]["controllability"] == 9
        assert r["plant"]["observability_p"] == 3
        assert r["plant"]["observability_psi"] == 6
        assert r["plant"]["observability_p_psi"] == 6
        assert r["closed_loop"]["observability_p"] == 3
        assert r["closed_loop"]["observability_psi"] == 6
        assert r["actuated_plant"]["observability_p"] == 3
    # from v_cmd only the task space is reachable at FK(psi0); elsewhere the
    # curvature couples the null-space modes in, never the common mode
    assert an.ranks["actuated_plant"]["controllability"] == 3
    assert an_circle.ranks["actuated_plant"]["controllability"] == 6
    assert an_circle.checks["common_mode_in_controllable_subspace"] < 1e-6


def test_margins_continuous(an_circle):
    for ch in an_circle.margins["channels"]:
        assert ch["gain_margin"] is None  # infinite: L = Kp/s never reaches -180 deg
        assert ch["phase_margin_deg"] == pytest.approx(90.0, abs=1e-6)
        assert ch["gain_crossover_rad_s"] == pytest.approx(30.0, rel=1e-6)
        assert ch["order"] == 1
    assert an_circle.margins["coupling"] < 1e-5


# --------------------------------------------------------------------------
# discrete time
# --------------------------------------------------------------------------
def test_discrete_eigenvalues_are_one_plus_dt_lambda(an_circle, an_circle_dt):
    dt = 1e-3
    an = an_circle_dt
    assert np.allclose(an.eigenvalues_of("task"), 1.0 - 30.0 * dt, atol=1e-6)
    assert np.allclose(an.eigenvalues_of("common"), 1.0, atol=1e-6)
    expected_null = 1.0 + dt * sorted_real(an_circle.eigenvalues_of("null"))
    assert np.allclose(sorted_real(an.eigenvalues_of("null")), expected_null, atol=1e-9)
    assert np.allclose(sorted_real(an.eigenvalues_of("null")), 1.0 + dt * SPEC_NULL, atol=1e-6)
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


def test_gain_sweep_finds_the_boundary_and_simulation_confirms_it(eq_circle):
    dt = 1e-3
    g = st.gain_study(eq_circle, dt, n=11)
    assert g["kp_boundary_dt"] == pytest.approx(2.0, rel=0.01)
    assert g["kp_boundary_dt"] == pytest.approx(2.0, rel=1e-6)  # in fact much closer
    for row in g["kp_sweep"]:
        assert np.allclose([z[0] for z in row["task"]], 1.0 - row["kp_dt"], atol=1e-6)
    # k0: the null modes scale with k0, so the boundary is 2 / (dt |lambda_null(k0=1)|)
    assert g["k0_boundary"] == pytest.approx(2.0 / (dt * abs(SPEC_NULL[0])), rel=1e-3)
    conf = g["confirmation"]
    inside, outside = conf["inside"], conf["outside"]
    assert inside["converges"] and not inside["diverges"]
    assert outside["diverges"] and outside["alternating"]
    for run in (inside, outside):
        assert run["saturation_fraction"] == 0.0  # the check ran in the linear regime
        assert run["measured_factor"] == pytest.approx(run["predicted_factor"], abs=1e-4)
    # with the paper's motors the growth saturates into a bounded oscillation
    sat = conf["outside_paper_motors"]
    assert sat["saturation_fraction"] > 0 and sat["alternating"]
    assert sat["max_error_mm"] < 1.0


# --------------------------------------------------------------------------
# saturation, path
# --------------------------------------------------------------------------
def test_saturation_limit_of_the_linear_prediction(eq_circle):
    ss = st.saturation_study(eq_circle, 1e-3, factors=(0.5, 4.0), duration=0.4, from_home=False)
    # the predicted onset, recomputed here: r omega_max / (Kp max_i |row_i(J_q J#)|)
    g = ROBOT.tendon_jacobian(eq_circle.psi) @ np.linalg.pinv(ROBOT.task_jacobian(eq_circle.psi))
    assert ss["e_sat_mm"] == pytest.approx(5.0 / (30.0 * np.max(np.linalg.norm(g, axis=1))))
    small, large = ss["runs"]
    assert not small["saturated"] and small["max_deviation"] < 1e-3
    assert large["saturated"] and large["max_deviation"] > 0.02
    assert large["t_95_sim_s"] > large["t_95_lin_s"]


@pytest.mark.parametrize(
    "target, psi0, factors",
    [(None, PSI0_A, (10.0, 20.0)), ((20.0, 0.0, 148.0), None, (2.0, 5.0))],
)
def test_saturation_study_starts_at_the_requested_error(target, psi0, factors):
    # Large offsets used to send plain Newton steps through theta = 0 and past
    # pi: the run either failed ("psi_s puts tendons outside their length
    # limits") or silently started mm (up to 150 mm) away from e0.
    eq = st.find_equilibrium(target=target, psi0=psi0)
    ss = st.saturation_study(eq, 1e-3, factors=factors, duration=0.02, from_home=False)
    assert [r["factor"] for r in ss["runs"]] == list(factors)
    for run in ss["runs"]:
        assert run["e0_mm"] == pytest.approx(run["factor"] * ss["e_sat_mm"], rel=1e-9)
    # still a worst direction: +-u saturate alike
    u = np.asarray(ss["direction"])
    g = ROBOT.tendon_jacobian(eq.psi) @ np.linalg.pinv(ROBOT.task_jacobian(eq.psi))
    assert np.max(np.abs(g @ u)) == pytest.approx(np.max(np.linalg.norm(g, axis=1)), rel=1e-9)


def test_saturation_study_refuses_a_continuous_dt(eq_circle):
    with pytest.raises(ValueError, match="dt must be > 0"):
        st.saturation_study(eq_circle, 0.0, factors=(0.5,), duration=0.01, from_home=False)


def test_path_study_circle_points_are_stable(tmp_path):
    ps = st.path_study("circle", 3)
    found = [p for p in ps["points"] if p["equilibrium"]]
    assert len(found) >= 2 and ps["all_stable"]
    for p in found:
        assert np.allclose([z[0] for z in p["task"]], -30.0, atol=1e-6)
        assert max(z[0] for z in p["null_continuous"]) < 0
    out = st.plot_path([ps], tmp_path / "path.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------
def _entries():
    """The CLI entry points: stability.main, and tdcr-sys's main once it registers the command."""
    out = [st.main]
    from tdcr_sys import cli

    parser = cli.build_parser()
    for action in parser._actions:
        if getattr(action, "choices", None) and "stability" in action.choices:
            out.append(cli.main)
    return out


def run_cli(entry, argv, capsys):
    try:
        rc = entry(argv)
    except SystemExit as exc:  # argparse syntax errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("entry", _entries())
def test_cli_json_has_the_spec_keys(entry, capsys):
    rc, out, err = run_cli(entry, ["stability", "--json"], capsys)
    assert rc == 0, err
    data = json.loads(out)
    for key in ("eigenvalues", "operating_point", "stable"):
        assert key in data
    assert data["stable"] is True
    assert len(data["eigenvalues"]) == 9 and all(len(z) == 2 for z in data["eigenvalues"])
    assert len(data["operating_point"]["psi"]) == 6 and len(data["operating_point"]["p"]) == 3
    assert np.allclose(data["operating_point"]["p"], CIRCLE_START, atol=1e-9)
    re = np.sort([z[0] for z in data["eigenvalues"]])
    assert np.allclose(re, np.sort(np.r_[[-30.0] * 3, SPEC_NULL, [0.0] * 3]), atol=1e-3)


def test_cli_psi0_sets_the_target_and_dt_gives_discrete_eigenvalues(capsys):
    argv = ["stability", "--psi0", *map(str, PSI0_A), "--kp", "20", "--k0", "2", "--json"]
    rc, out, err = run_cli(st.main, argv + ["--dt", "0.002"], capsys)
    assert rc == 0, err
    data = json.loads(out)
    assert np.allclose(data["operating_point"]["p"], ROBOT.tip(PSI0_A), atol=1e-9)
    assert data["time_domain"] == "discrete"
    z = np.sort([v[0] for v in data["eigenvalues"]])
    assert np.allclose(
        z, np.sort([1 - 20 * 0.002] * 3 + [1 - 2 * 0.002] * 3 + [1.0] * 3), atol=1e-6
    )


def test_cli_table_for_people(capsys):
    rc, out, err = run_cli(st.main, ["stability", "--target", "50", "0", "90"], capsys)
    assert rc == 0, err
    for text in ("eigenvalue", "task", "null", "common", "ranks", "margin", "verdict: STABLE"):
        assert text in out


def test_cli_no_clean_equilibrium_says_so(capsys):
    rc, out, err = run_cli(st.main, ["stability", "--target", "30", "0", "135", "--json"], capsys)
    assert rc == 1
    data = json.loads(out)
    assert data["equilibrium_found"] is False and data["stable"] is False
    assert data["eigenvalues"] == [] and "theta_3" in data["verdict"]


@pytest.mark.parametrize(
    "args",
    [
        ["--kp", "nan"],
        ["--kp", "-1"],
        ["--k0", "inf"],
        ["--dt", "-0.001"],
        ["--psi0", "0.1", "0.2", "0.3", "0.4", "0.5"],
        ["--psi0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7"],
        ["--psi0", "0.1", "nan", "0.3", "0.4", "0.5", "0.6"],
        ["--target", "200", "0", "0"],
        ["--target", "10", "inf", "90"],
        ["--kp", "abc"],
    ],
)
@pytest.mark.parametrize("entry", _entries())
def test_cli_bad_input_exits_2_with_one_line(entry, args, capsys):
    rc, out, err = run_cli(entry, ["stability", *args, "--json"], capsys)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "error" in lines[0] and "Traceback" not in err


def test_cli_as_a_program(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    bad = subprocess.run(
        [sys.executable, "-m", "tdcr_sys.stability", "stability", "--kp", "-1"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "kp" in bad.stderr


def test_cli_studies_write_plots(tmp_path, capsys):
    argv = [
        "stability",
        "--dt",
        "0.001",
        "--study",
        "gains",
        "--sweep-points",
        "5",
        "--plot",
        str(tmp_path / "plots"),
        "--json",
    ]
    rc, out, err = run_cli(st.main, argv, capsys)
    assert rc == 0, err
    data = json.loads(out)
    assert data["studies"]["gains"]["kp_boundary_dt"] == pytest.approx(2.0, rel=0.01)
    for name in ("stability_point.png", "stability_gains.png"):
        png = tmp_path / "plots" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ss = st.saturation_study(
        st.find_equilibrium(psi0=PSI0_A), 1e-3, factors=(0.5, 2.0), duration=0.2, from_home=False
    )
    png = st.plot_saturation(ss, tmp_path / "sat.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
