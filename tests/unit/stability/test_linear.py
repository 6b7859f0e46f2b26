"""Tests of the linearization, subspaces, ranks and margins (``tdcr_sys.stability.linear``).

The expected values come from outside the package: the closed form at
FK(psi0) (eigenvalues -Kp, -k0, 0; the discrete loop's 1 - Kp dt and its
boundary Kp dt = 2), numbers measured once at the circle's start point,
and an independent computation in ``support.stability_reference``: eq. 11
in plain numpy differenced by central differences in configuration space.
Equilibria are checked with the tests' own formulas for e and the
null-space term.
"""

import math

import control as ct
import numpy as np
import pytest
from support.stability_reference import (
    NULL_AT_CIRCLE_START,
    PSI0_A,
    ROBOT,
    common_mode_basis,
    principal_angle,
    sorted_real,
)

from tdcr_sys import stability as st
from tdcr_sys.loop import LoopEvaluator, closed_loop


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


@pytest.mark.parametrize("kp, dt", [(1.5e5, 0.0), (1e6, 0.0), (1.9e5, 1e-5)])
def test_high_gain_linearization_stays_inside_the_motor_limit(eq_circle, kp, dt):
    # At eps = 1e-4 mm the commanded tendon rates of the differences would
    # reach the 5 mm/s clip from Kp ~ 1e5 1/s: positive "eigenvalues", UNSTABLE.
    an = st.analyze(equilibrium=eq_circle, kp=kp, dt=dt)
    expected = 1.0 - kp * dt if dt else -kp
    assert np.allclose(an.eigenvalues_of("task"), expected, rtol=1e-6, atol=1e-6)
    null = sorted_real(an.eigenvalues_of("null", continuous=True))
    assert np.allclose(null, NULL_AT_CIRCLE_START, atol=1e-3)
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
