"""The stability analysis of the orientation tasks (tdcr_sys.stability.tasks and analyze(task=)).

The references are independent of the classification: the modes of a loop with
J_task J_task# = I are -Kp (position), -Ko (orientation) and, for pointing, one
null-space mode, plus the 3 common modes at 0; the discrete loop's modes are 1 + dt
lambda, so its gain limits are Kp dt = 2 and Ko dt = 2; and the nonlinear discrete loop
(LoopEvaluator steps from a displaced state) must decay below the Ko limit and grow above
it.  The motor cut's sensitivity has the analysis' eigenvalues as poles.
"""

from __future__ import annotations

import numpy as np
import pytest

from tdcr_sys import stability as st
from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import LoopEvaluator
from tdcr_sys.orientation import task_jacobian
from tdcr_sys.robot import Robot
from tdcr_sys.stability import frequency as fq
from tdcr_sys.stability.linear import linearize_system
from tdcr_sys.stability.tasks import classify_task_modes, task_residuals
from tdcr_sys.task_blocks import task_inverse_apply

KO = 20.0  # unlike Kp = 30: the classes show by their eigenvalues too
# a start from which the pose search settles away from the near-straight segment 3
POSE_START = (1.0, 0.5, 1.0, -1.0, 1.0, 2.0)


@pytest.fixture(scope="module")
def eq_pointing():
    return st.find_equilibrium(task="pointing", ko=KO)


@pytest.fixture(scope="module")
def eq_pose():
    return st.find_equilibrium(task="pose", ko=KO, psi_start=POSE_START)


def kinds(an):
    return {k: an.eigenvalues_of(k) for k in ("task", "orientation", "null", "common")}


def test_pointing_modes(eq_pointing):
    an = st.analyze(equilibrium=eq_pointing)
    got = kinds(an)
    np.testing.assert_allclose(got["task"], [-30.0] * 3, rtol=1e-6)
    np.testing.assert_allclose(got["orientation"], [-KO] * 2, rtol=1e-6)
    assert got["null"].size == 1 and got["null"][0].real < -0.1
    np.testing.assert_allclose(got["common"], np.zeros(3), atol=1e-6)
    assert an.stable and "orientation modes at s = -20 (x2)" in an.verdict
    assert an.task == "pointing" and an.to_dict()["task"] == "pointing"
    # the equilibrium points where asked: the tip direction towards (0, 0, 250)
    d = Robot().forward(eq_pointing.psi)[:3, 2]
    want = (np.array([0.0, 0.0, 250.0]) - eq_pointing.target) / np.linalg.norm(
        np.array([0.0, 0.0, 250.0]) - eq_pointing.target
    )
    assert np.linalg.norm(np.cross(d, want)) < 1e-9 and d @ want > 0
    assert eq_pointing.error_mm < 1e-8 and eq_pointing.nullspace_residual < 1e-8


def test_pose_modes(eq_pose):
    an = st.analyze(equilibrium=eq_pose)
    got = kinds(an)
    np.testing.assert_allclose(got["task"], [-30.0] * 3, rtol=1e-6)
    np.testing.assert_allclose(got["orientation"], [-KO] * 3, rtol=1e-6)
    assert got["null"].size == 0
    np.testing.assert_allclose(got["common"], np.zeros(3), atol=1e-6)
    assert an.stable and "damping acts" not in an.verdict


def test_the_null_mode_is_the_self_motion_of_the_task_jacobian(eq_pointing):
    """The null mode moves psi in the null space of the 5x6 task Jacobian: its
    eigenvector's psi motion (the common modes move no psi) is in the Jacobian's null space,
    and it turns the tip about its own direction only (no e_o)."""
    loop = eq_pointing.loop(0)
    lin = linearize_system(loop, eq_pointing.q)
    cls = classify_task_modes(lin, 0.0, Robot())
    null = [m.eigenvalue for m in cls.modes if m.kind == "null"]
    assert len(null) == 1
    w, vecs = np.linalg.eig(lin.A)
    v = vecs[:, np.argmin(np.abs(w - null[0]))].real
    c_psi = lin.C[[loop.output_labels.index(f"psi[{i}]") for i in range(6)]]
    c_eo = lin.C[[loop.output_labels.index(f"e_o[{i}]") for i in range(3)]]
    dpsi = c_psi @ v
    jac = task_jacobian(Robot(), eq_pointing.psi, "pointing")
    assert np.linalg.norm(jac @ dpsi) < 1e-6 * np.linalg.norm(jac) * np.linalg.norm(dpsi)
    assert np.linalg.norm(c_eo @ v) < 1e-6 * np.linalg.norm(dpsi)
    # and it spins the tip: the full rotation changes
    c_rot = lin.C[[loop.output_labels.index(f"rot[{i}]") for i in range(9)]]
    assert np.linalg.norm(c_rot @ v) > 1e-3 * np.linalg.norm(dpsi)


def test_the_ik_rows_are_the_task_jacobian(eq_pose):
    """task_blocks' list arithmetic and orientation.task_jacobian agree on J# t."""
    robot = Robot()
    for task in ("pointing", "pose"):
        jac = task_jacobian(robot, eq_pose.psi, task)
        t = np.linspace(-1.0, 1.0, jac.shape[0])
        got = task_inverse_apply(jac.tolist(), t.tolist())
        np.testing.assert_allclose(got, np.linalg.pinv(jac) @ t, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("task", ["pointing", "pose"])
def test_discrete_modes_and_gain_limits(task, eq_pointing, eq_pose):
    eq = eq_pointing if task == "pointing" else eq_pose
    dt = 1e-3
    an = st.analyze(equilibrium=eq, dt=dt)
    got = kinds(an)
    np.testing.assert_allclose(got["task"], [1 - 30.0 * dt] * 3, atol=1e-8)
    np.testing.assert_allclose(
        got["orientation"], [1 - KO * dt] * (2 if task == "pointing" else 3), atol=1e-8
    )
    lim = an.gain_limits
    assert lim["kp_dt"] == pytest.approx(2.0, rel=1e-6)
    assert lim["ko_dt"] == pytest.approx(2.0, rel=1e-6)
    assert an.to_dict()["discrete_gain_limits"] == lim
    assert "Ko dt = 2.000000" in an.report()


def _orientation_envelope(eq, ko: float, dt: float, steps: int) -> np.ndarray:
    """|e_o| of the nonlinear discrete loop from its equilibrium, displaced along its
    fastest orientation mode by 1e-4 mm, over the steps."""
    sys_d, x = eq.discrete(dt)
    lin = linearize_system(sys_d, x)
    cls = classify_task_modes(lin, dt, eq.robot)
    v = cls.bases["orientation"][:, 0]
    ev = LoopEvaluator(sys_d, {"ko": ko})
    rows = [sys_d.output_labels.index(f"e_o[{i}]") for i in range(3)]
    state = x + 1e-4 * v / np.linalg.norm(v)
    out = []
    for k in range(steps):
        y, state = ev.step(k * dt, state)
        out.append(np.linalg.norm(y[rows]))
    return np.array(out)


def test_the_ko_limit_holds_in_the_nonlinear_loop(eq_pointing):
    dt = 1e-3
    limit = st.analyze(equilibrium=eq_pointing, dt=dt).gain_limits["ko"]
    below = _orientation_envelope(eq_pointing, 0.97 * limit, dt, 200)
    above = _orientation_envelope(eq_pointing, 1.03 * limit, dt, 200)
    assert below[-20:].max() < 0.1 * below[:20].max()
    assert above[-20:].max() > 10.0 * above[:20].max()


def test_the_motor_cut_closes_on_the_analysis_modes(eq_pointing):
    an = st.analyze(equilibrium=eq_pointing)
    cut = fq.cut_margins(fq.loop_transfer(eq_pointing, "motor"))
    poles = np.sort_complex(cut.transfer.S.poles())
    live = np.sort_complex(an.eigenvalues[np.abs(an.eigenvalues) > 1e-6])
    for lam in live:
        assert np.min(np.abs(poles - lam)) < 1e-6 * max(1.0, abs(lam))
    assert cut.mimo["closed_loop_unstable_poles"] == 0
    assert all(ch["phase_margin_deg"] > 60.0 for ch in cut.channels)


def test_an_equilibrium_where_the_damping_acts_says_so():
    """From straight the pose search settles with segment 3 nearly straight, where the
    adaptive damping acts: the report says the grouping mixes position and orientation."""
    eq = st.find_equilibrium(task="pose")
    res = task_residuals(eq.robot, eq.psi, eq.psi0, "pose", eq.loop(0).params)
    assert res["damped"] and eq.jacobian_singular_values[-1] < 5.0
    an = st.analyze(equilibrium=eq)
    assert "damping acts at this equilibrium" in an.verdict


def test_task_arguments_are_checked():
    with pytest.raises(ParameterError, match="unsupported parameter"):
        st.find_equilibrium(ko=3.0)
    with pytest.raises(ParameterError, match="is the tip target itself"):
        st.find_equilibrium(task="pointing", target=(0.0, 0.0, 140.0), pointing_target=(0, 0, 140))
    eq = st.find_equilibrium(task="pointing")
    with pytest.raises(ParameterError, match="differs from the equilibrium's 'pointing'"):
        st.analyze(equilibrium=eq, task="pose")
    with pytest.raises(ParameterError, match="pointing_target"):
        st.analyze(equilibrium=eq, pointing_target=(0.0, 0.0, 300.0))
    position = st.analyze().to_dict()
    assert "task" not in position and "discrete_gain_limits" not in position
