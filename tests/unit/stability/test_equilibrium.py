"""Tests of the operating point (``tdcr_sys.stability.equilibrium``).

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
from support.stability_reference import (
    CIRCLE_START,
    PSI0_A,
    ROBOT,
    common_mode_basis,
    eq11,
    wrap,
)

from tdcr_sys import stability as st
from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import LoopEvaluator, closed_loop


def test_operating_point_is_found_by_simulation_not_assumed(eq_psi0):
    eq = eq_psi0
    # it started straight, far from the target, and the loop moved it there
    assert eq.search["start_psi"] == [0.0] * 6
    assert np.linalg.norm(ROBOT.tip(np.zeros(6)) - ROBOT.tip(PSI0_A)) > 30.0
    assert eq.search["steps"] > 100 and eq.search["t_simulated_s"] > 1.0
    # ... and reached the pose psi0 (compare poses: phi is undefined where theta = 0)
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
    # The paper's null-space term drives theta_3 to 0 here (where it jumps).
    with pytest.raises(st.NoEquilibriumError, match="theta_3") as info:
        st.find_equilibrium(target=(30.0, 0.0, 135.0))
    assert "no clean equilibrium" in str(info.value)
    assert info.value.diagnostics["min_theta_rad_last_10s"] < 0.05
    # the straight pose: the loop sits there, but the linearization is undefined
    with pytest.raises(st.NoEquilibriumError, match="straight"):
        st.analyze(target=(0.0, 0.0, 150.0))


def test_search_stuck_at_the_straight_start_says_why():
    # On the axis J# e = 0 at the straight start, so the loop never moves; the
    # message must say so, not only "|e| = 10 mm is not 0".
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
def test_invalid_input_raises_parameter_error(bad, match):
    with pytest.raises(ParameterError, match=match):
        st.analyze(**bad)
