"""The loop's cuts against their closed forms and against the closed loop's own linearization.

At the ``v_cmd`` cut ``J J# = I`` gives ``L = Kp/s I`` (continuous, phase
margin 90 deg) and ``Kp dt/(z - 1) I`` (1 ms loop: gain margin
``2/(Kp dt)`` at the Nyquist frequency).  At the motor cut ``L = -A/s``
with ``A`` the closed loop's dynamics from :func:`tdcr_sys.stability.analyze`
(a second interconnect), and the common modes pass through ``S``
unchanged.  The disturbance's common mode is a pure integrator with gain
``1 - c``.
"""

import math

import numpy as np
import pytest

from tdcr_sys.stability import frequency as fq
from tdcr_sys.stability import mimo
from tdcr_sys.stability.linear import common_mode_vectors

DT = 1e-3
OMEGAS = (0.3, 3.0, 30.0, 300.0)


@pytest.fixture(scope="module")
def vcmd_c(eq_circle):
    return fq.cut_margins(fq.loop_transfer(eq_circle, "v_cmd", 0.0))


@pytest.fixture(scope="module")
def vcmd_d(eq_circle):
    return fq.cut_margins(fq.loop_transfer(eq_circle, "v_cmd", DT))


@pytest.fixture(scope="module")
def motor_c(eq_circle):
    return fq.loop_transfer(eq_circle, "motor", 0.0)


@pytest.fixture(scope="module")
def motor_d_margins(motor_cut_1ms):
    assert motor_cut_1ms.dt == DT
    return fq.cut_margins(motor_cut_1ms)


def test_vcmd_cut_is_kp_over_s(vcmd_c, eq_circle):
    kp = eq_circle.kp
    for w in OMEGAS:
        got = mimo.evaluate(vcmd_c.transfer.L, w)
        assert np.max(np.abs(got - kp / (1j * w) * np.eye(3))) < 1e-6 * kp / w


def test_vcmd_continuous_margins_are_90_deg_and_infinite_gain(vcmd_c, eq_circle):
    kp = eq_circle.kp
    for ch in vcmd_c.channels:
        assert ch["gain_margin"] is None
        assert ch["phase_margin_deg"] == pytest.approx(90.0, abs=1e-4)
        assert ch["gain_crossover_rad_s"] == pytest.approx(kp, rel=1e-6)
        assert ch["delay_margin_s"] == pytest.approx(math.pi / (2 * kp), rel=1e-5)
    sim = vcmd_c.mimo
    assert sim["delay_margin_s"] == pytest.approx(math.pi / (2 * kp), rel=1e-5)
    # |S| = w/sqrt(w^2 + Kp^2) < 1, approaching 1 at the top of the grid
    assert 0.999 < sim["S_inf"] <= 1 + 1e-6
    # balanced disk of Kp/s: |S - 1/2| = 1/2 at every frequency, alpha = 2
    assert sim["disk_balanced"]["alpha"] == pytest.approx(2.0, rel=1e-5)
    assert sim["disk_balanced"]["phase_margin_deg"] == pytest.approx(90.0, abs=1e-3)


def test_vcmd_discrete_margins_match_kp_dt_over_z_minus_1(vcmd_d, eq_circle):
    a = eq_circle.kp * DT
    wc = 2 / DT * math.asin(a / 2)
    for ch in vcmd_d.channels:
        assert ch["gain_margin"] == pytest.approx(2 / a, rel=1e-6)
        assert ch["phase_crossover_rad_s"] == pytest.approx(math.pi / DT, rel=1e-9)
        assert ch["gain_crossover_rad_s"] == pytest.approx(wc, rel=1e-6)
        assert ch["phase_margin_deg"] == pytest.approx(90 - math.degrees(wc * DT / 2), abs=1e-4)
        assert ch["delay_margin_samples"] == pytest.approx(
            (math.pi / 2 - wc * DT / 2) / wc / DT, rel=1e-5
        )
    sim = vcmd_d.mimo
    assert sim["S_inf"] == pytest.approx(2 / (2 - a), rel=1e-6)
    assert sim["min_sigma_I_plus_L"] == pytest.approx(1 - a / 2, rel=1e-6)
    assert vcmd_d.analytic["gain_margin"] == pytest.approx(2 / a)


def test_motor_cut_is_minus_a_over_s(motor_c, an_circle):
    a_loop = an_circle.a_matrix
    for w in OMEGAS:
        got = mimo.evaluate(motor_c.L, w) * (1j * w)
        assert np.max(np.abs(got + a_loop)) < 1e-6 * np.max(np.abs(a_loop))


def test_common_modes_pass_through_s_and_not_t(motor_c, eq_circle):
    v = common_mode_vectors(eq_circle.robot)
    for w in OMEGAS:
        s, t = mimo.evaluate(motor_c.S, w), mimo.evaluate(motor_c.T, w)
        assert np.max(np.abs(s @ v - v)) < 1e-8
        assert np.max(np.abs(t @ v)) < 1e-8
        # ... from either side (the common mode is a left null vector of L too)
        assert np.max(np.abs(v.T @ s - v.T)) < 1e-8


def test_motor_cut_loop_at_a_time_is_one_over_s_ii_minus_one(motor_c):
    for i in (0, 4, 8):
        li = mimo.loop_at_a_time(motor_c.L, i)
        for w in OMEGAS:
            expect = 1 / mimo.evaluate(motor_c.S, w)[i, i] - 1
            assert mimo.evaluate(li, w)[0, 0] == pytest.approx(expect, rel=1e-8)


def test_motor_cut_simultaneous_margins(motor_d_margins, vcmd_d):
    sim = motor_d_margins.mimo
    # 1/||S||inf and min sigma(I + L) are two routes to one number
    assert sim["min_sigma_I_plus_L"] == pytest.approx(1 / sim["S_inf"], rel=1e-6)
    # the task modes' eigenloci Kp dt/(z - 1) set the delay shared by all nine motors
    assert sim["delay_margin_s"] == pytest.approx(vcmd_d.mimo["delay_margin_s"], rel=1e-5)
    # independent perturbations are tolerated at least as well as coupled ones
    assert sim["disk_balanced"]["alpha"] >= sim["disk_balanced_full_block"]["alpha"] * (1 - 1e-9)
    assert sim["S_inf"] > 1.0  # the cut is coupled: unlike v_cmd, S peaks above 1


def test_motor_disk_margin_matches_python_control_with_slycot(motor_d_margins):
    pytest.importorskip("slycot")
    import control as ct

    omega = motor_d_margins.omega[::3]
    dm, _, _ = ct.disk_margins(motor_d_margins.transfer.L, omega)
    assert motor_d_margins.mimo["disk_balanced"]["alpha"] == pytest.approx(dm, rel=1e-3)


@pytest.mark.parametrize("comp", [0.0, 0.5])
def test_disturbance_common_mode_is_an_integrator(eq_circle, comp):
    dr = fq.disturbance_response(eq_circle, 0.0, comp, frequencies=(0.2, 2.0))
    for row in dr.common_mode["per_frequency"]:
        assert row["q_gain_times_omega"] == pytest.approx(1 - comp, rel=1e-6)
    assert dr.common_mode["integrator_poles"] == 3
    for g in dr.gains:
        # the paper's shape is uniform per segment: it never reaches the tip
        assert g["paper_shape_e_mm"] < 1e-6
        # each segment k integrates k mm/s: |q| = sqrt(3 (1 + 4 + 9)) (1 - c)/omega
        expect = math.sqrt(3 * 14) * (1 - comp) / g["omega_rad_s"]
        assert g["paper_shape_q_mm"] == pytest.approx(expect, rel=1e-6)


def test_bad_cut_and_compensation_are_refused(eq_circle):
    from tdcr_sys.errors import ParameterError

    with pytest.raises(ParameterError, match="cut"):
        fq.loop_transfer(eq_circle, "plant")
    with pytest.raises(ParameterError, match="compensation"):
        fq.disturbance_response(eq_circle, 0.0, 1.5)


def _unstable_modes(loop, n: int) -> int:
    """Eigenvalues outside the unit circle of the discrete loop with n samples of delay.

    States: the loop's and a shift register of n samples per channel; the
    delayed output of the register drives the loop, minus the loop's output
    enters it.  The three common modes stay at z = 1 (up to 3e-11 of
    difference noise) whatever the delay: the loop does not see them, so
    they are not counted.
    """
    m = loop.ninputs
    shift = np.kron(np.eye(m), np.eye(n, k=-1))
    first = np.kron(np.eye(m), np.eye(n, 1))
    last = np.kron(np.eye(m), np.eye(1, n, n - 1))
    a_cl = np.block([[loop.A, loop.B @ last], [-first @ loop.C, shift]])
    return int(np.sum(np.abs(np.linalg.eigvals(a_cl)) > 1.0 + 1e-8))


def test_motor_cut_delay_margin_against_the_delayed_loop(motor_d_margins):
    """N whole samples of delay in all nine motors: stable up to the margin, not beyond."""
    n_ok = math.floor(motor_d_margins.mimo["delay_margin_samples"])
    loop = motor_d_margins.transfer.L
    assert _unstable_modes(loop, n_ok) == 0
    # the three task modes cross together
    assert _unstable_modes(loop, n_ok + 1) >= 3


def test_discrete_cut_is_the_zero_order_hold_of_the_continuous_one(motor_c, motor_d_margins):
    """ct.c2d(L, dt, "zoh") of the continuous cut equals the cut of the 1 ms loop itself."""
    import control as ct

    zoh = ct.c2d(motor_c.L, DT, "zoh")
    lin_d = motor_d_margins.transfer.L
    for w in OMEGAS:
        a, b = mimo.evaluate(zoh, w), mimo.evaluate(lin_d, w)
        assert np.max(np.abs(a - b)) < 1e-6 * np.max(np.abs(b))


def test_an_unstable_loop_gets_no_guarantees(eq_circle):
    """Kp dt = 2.5: each axis' gain margin is 2/(Kp dt) = 0.8 (< 1), nothing is guaranteed."""
    cm = fq.cut_margins(fq.loop_transfer(eq_circle.with_kp(2500.0), "v_cmd", DT))
    assert cm.mimo["closed_loop_unstable_poles"] == 3
    assert cm.mimo["guaranteed_from_min_sigma"] is None
    assert cm.mimo["disk_balanced"] is None
    for ch in cm.channels:
        assert ch["gain_margin"] == pytest.approx(0.8, rel=1e-6)
    from tdcr_sys.stability.frequency_report import format_cut

    assert "NOT stable (3 unstable poles)" in format_cut(cm)
