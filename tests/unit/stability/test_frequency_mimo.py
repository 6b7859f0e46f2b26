"""The multivariable measures of stability.mimo against closed forms and a second route.

Closed forms: mu of diagonal and rank-one matrices; disk gain/phase
ranges; ||S||inf = 2/(2 - a) and the gain margin 2/a of a/(z - 1); the
delay margin of a/(z - 1) against the roots of z^N (z - 1) + a; SISO disk
margins against python-control's own ``ct.disk_margins`` (SISO needs no
slycot); and, where slycot is installed, the MIMO bound against it.
"""

import math

import control as ct
import numpy as np
import pytest

from tdcr_sys.stability import mimo

RNG = np.random.default_rng(7)


def _cplx(*shape):
    return RNG.normal(size=shape) + 1j * RNG.normal(size=shape)


def test_mu_of_a_diagonal_matrix_is_its_largest_entry():
    d = _cplx(6)
    assert mimo.mu_upper_bound(np.diag(d)) == pytest.approx(np.max(np.abs(d)), rel=1e-9)


def test_mu_of_a_rank_one_matrix_is_the_sum_of_products():
    u, v = _cplx(9), _cplx(9)
    exact = float(np.sum(np.abs(u) * np.abs(v)))
    assert mimo.mu_upper_bound(np.outer(u, v.conj())) == pytest.approx(exact, rel=1e-7)


def test_mu_bound_lies_between_spectral_radius_and_largest_singular_value():
    for _ in range(5):
        m = _cplx(5, 5)
        mu = mimo.mu_upper_bound(m)
        assert max(abs(np.linalg.eigvals(m))) <= mu * (1 + 1e-12)
        assert mu <= np.linalg.svd(m, compute_uv=False)[0] * (1 + 1e-12)


def test_mu_bound_matches_slycot_where_installed():
    ab13md = pytest.importorskip("slycot").ab13md
    for n in (3, 9):
        m = _cplx(n, n)
        ref = ab13md(m, np.ones(n, dtype=int), 2 * np.ones(n, dtype=int))[0]
        assert mimo.mu_upper_bound(m) == pytest.approx(ref, rel=1e-8)


@pytest.mark.parametrize("alpha", [0.3, 1.0, 1.9])
def test_balanced_disk_ranges(alpha):
    d = mimo.disk_gain_phase(alpha, 0.0)
    assert d["gain_min"] == pytest.approx((2 - alpha) / (2 + alpha))
    assert d["gain_max"] == pytest.approx((2 + alpha) / (2 - alpha))
    assert d["phase_margin_deg"] == pytest.approx(math.degrees(2 * math.atan(alpha / 2)))


@pytest.mark.parametrize("alpha", [0.3, 0.8])
def test_sensitivity_disk_ranges(alpha):
    d = mimo.disk_gain_phase(alpha, 1.0)
    assert d["gain_min"] == pytest.approx(1 / (1 + alpha))
    assert d["gain_max"] == pytest.approx(1 / (1 - alpha))
    assert d["phase_margin_deg"] == pytest.approx(math.degrees(2 * math.asin(alpha / 2)))


def test_siso_disk_margin_matches_python_control():
    loop = ct.ss(ct.tf([2.0, 1.0], [1.0, 1.5, 0.8, 0.0]))
    sens = ct.feedback(ct.ss([], [], [], [[1.0]]), loop)
    ours = mimo.disk_margin(sens, np.logspace(-2, 2, 400), 0.0)
    # python-control takes the minimum over its grid: a dense one for the comparison
    dm, dgm, dpm = ct.disk_margins(loop, np.logspace(-2, 2, 10000))
    assert ours["alpha"] <= dm * (1 + 1e-12)  # the refined minimum is never above the grid's
    assert ours["alpha"] == pytest.approx(dm, rel=1e-5)
    assert ours["gain_margin_db"] == pytest.approx(dgm, rel=1e-5)
    assert ours["phase_margin_deg"] == pytest.approx(dpm, rel=1e-5)


def _integrators(a, dt, n=3):
    return ct.ss(np.eye(n), dt * np.eye(n), (a / dt) * np.eye(n), np.zeros((n, n)), dt)


def test_discrete_integrator_sensitivity_peak_and_margins():
    dt, a = 1e-3, 0.03
    loop = _integrators(a, dt)
    eye = ct.ss([], [], [], np.eye(3))
    sens, comp = ct.feedback(eye, loop), ct.feedback(loop, eye)
    omega = mimo.frequency_grid(sens.poles(), dt)
    sm = mimo.sensitivity_margins(sens, comp, loop, omega)
    assert sm["S_inf"] == pytest.approx(2 / (2 - a), rel=1e-9)
    assert sm["S_peak_rad_s"] == pytest.approx(math.pi / dt, rel=1e-6)
    assert sm["min_sigma_I_plus_L"] == pytest.approx(1 - a / 2, rel=1e-9)
    ch = mimo.siso_margins(mimo.loop_at_a_time(loop, 1), omega[0], math.pi / dt)
    assert ch["gain_margin"] == pytest.approx(2 / a, rel=1e-9)
    wc = 2 / dt * math.asin(a / 2)
    assert ch["gain_crossover_rad_s"] == pytest.approx(wc, rel=1e-9)
    assert ch["phase_margin_deg"] == pytest.approx(90 - math.degrees(wc * dt / 2), rel=1e-9)


def test_delay_margin_in_samples_against_the_roots_of_the_delayed_loop():
    dt, a = 1e-3, 0.03
    loop = _integrators(a, dt)
    tau, _ = mimo.simultaneous_delay_margin(loop, mimo.frequency_grid([1 - a], dt))
    n_ok = math.floor(tau / dt)

    def radius(n):  # z^n (z - 1) + a = 0: the loop a/(z - 1) with n samples of delay
        return max(abs(np.roots(np.concatenate([[1.0, -1.0], np.zeros(n - 1), [a]]))))

    assert radius(n_ok) < 1 < radius(n_ok + 1)


def test_loop_at_a_time_equals_one_over_s_ii_minus_one():
    a = -np.diag([1.0, 2.0, 4.0]) + 0.3 * RNG.normal(size=(3, 3))
    loop = ct.ss(a, RNG.normal(size=(3, 3)), RNG.normal(size=(3, 3)), np.zeros((3, 3)))
    sens = ct.feedback(ct.ss([], [], [], np.eye(3)), loop)
    for i in range(3):
        li = mimo.loop_at_a_time(loop, i)
        for w in (0.1, 1.0, 10.0):
            expect = 1 / mimo.evaluate(sens, w)[i, i] - 1
            assert mimo.evaluate(li, w)[0, 0] == pytest.approx(expect, rel=1e-9)


def test_continuous_integrators_delay_margin():
    kp = 30.0
    loop = ct.ss(np.zeros((3, 3)), np.eye(3), kp * np.eye(3), np.zeros((3, 3)))
    tau, w = mimo.simultaneous_delay_margin(loop, np.logspace(-1, 4, 500))
    assert w == pytest.approx(kp, rel=1e-9)
    assert tau == pytest.approx(math.pi / (2 * kp), rel=1e-9)
