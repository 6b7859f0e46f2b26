"""Robustness to model error: the lagged plant, the stability measure and the stable ranges.

Checked against what does not come from the module: the exact
zero-order-hold step of the lag (scipy's matrix exponential), the analytic
boundaries of a wrong d (it scales every commanded tendon rate, so the
task modes of the 1 ms loop sit at 1 - f Kp dt and leave the unit circle
at f = 2/(Kp dt)) and of wrong segment lengths (the model's task Jacobian
is S times the robot's, so the task modes sit at 1 - Kp dt / S: S =
Kp dt / 2), the task modes of a lagged loop (roots of tau s^2 + s + Kp,
and in discrete time the poles of python-control's own c2d and feedback),
the analysis' classified modes, and nonlinear simulations.
"""

import math

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from tdcr_sys import blocks
from tdcr_sys.cli import stability_robustness as cli_ext
from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import LoopEvaluator, closed_loop, lagged_plant_block
from tdcr_sys.robot import Robot
from tdcr_sys.stability import agreement, robustness
from tdcr_sys.stability.linear import linearize_system
from tdcr_sys.stability.robustness_report import format_robustness

DT = 1e-3


def test_cli_names_are_the_library_names():
    assert cli_ext.MODEL_ERRORS == robustness.MODEL_ERRORS
    assert cli_ext.OFFSET_KINDS == agreement.OFFSET_KINDS


def test_lagged_plant_discrete_step_is_the_exact_zoh_step(robot):
    tau, nt = 0.02, robot.n_tendons
    plant = lagged_plant_block(robot, tau, DT)
    rng = np.random.default_rng(3)
    q = robot.tendon_lengths([0.5, 0.1, 0.3, 1.0, 0.2, 2.0])
    v, u = rng.normal(size=nt), rng.normal(size=nt)
    x = np.concatenate([q, v])
    # continuous [q, v]' = [[0, I], [0, -I/tau]] [q, v] + [0, I/tau] u, held over DT
    m = np.zeros((2 * nt + nt, 2 * nt + nt))
    m[:nt, nt : 2 * nt] = np.eye(nt)
    m[nt : 2 * nt, nt : 2 * nt] = -np.eye(nt) / tau
    m[nt : 2 * nt, 2 * nt :] = np.eye(nt) / tau
    expected = (expm(m * DT) @ np.concatenate([x, u]))[: 2 * nt]
    assert np.allclose(plant.dynamics(0.0, x, u), expected, rtol=0, atol=1e-12)
    # the outputs are the plain plant's
    plain = blocks.plant_block(robot, DT)
    assert np.allclose(plant.output(0.0, x, u), plain.output(0.0, q, u), atol=0)


def test_lagged_plant_continuous_rates_and_tau_check(robot):
    tau, nt = 0.05, robot.n_tendons
    plant = lagged_plant_block(robot, tau, 0)
    x = np.concatenate([robot.tendon_lengths(robot.home()), np.ones(nt)])
    u = np.full(nt, 3.0)
    assert np.allclose(plant.dynamics(0.0, x, u), np.concatenate([np.ones(nt), np.full(nt, 40.0)]))
    with pytest.raises(ParameterError, match="tau"):
        lagged_plant_block(robot, 0.0, DT)


def test_model_robot_none_is_the_robot_and_sizes_are_checked(robot):
    psi = [0.5, 0.1, 0.3, 1.0, 0.2, 2.0]
    q = robot.tendon_lengths(psi)

    def commanded(**kw):
        sys = closed_loop(dt=DT, **kw)
        rows = [sys.output_labels.index(f"q_dot_cmd[{i}]") for i in range(robot.n_tendons)]
        return LoopEvaluator(sys).output(0.0, q)[rows]

    base = commanded()
    assert np.array_equal(commanded(model_robot=Robot()), base)
    # a model with a 10 % larger d commands 10 % larger tendon rates for the same psi_dot
    assert np.allclose(commanded(model_robot=Robot(d=4.4)), 1.1 * base, rtol=1e-12)
    with pytest.raises(ParameterError, match="model_robot"):
        closed_loop(dt=DT, model_robot=Robot(segment_lengths=(50.0, 50.0)))


def test_model_robot_has_the_error_and_nothing_else(robot):
    m = robustness.model_robot(robot, "d", 3.0)
    assert m.d == 12.0 and m.segment_lengths == robot.segment_lengths
    m = robustness.model_robot(robot, "length", 0.5)
    assert m.segment_lengths == (25.0, 25.0, 25.0) and m.d == robot.d
    m = robustness.model_robot(robot, "hole_angle", 0.2)
    assert np.allclose(m.gamma, robot.gamma + 0.2)
    with pytest.raises(ParameterError, match="length"):
        robustness.model_robot(robot, "length", -1.0)
    with pytest.raises(ParameterError, match="model error"):
        robustness.model_robot(robot, "radius", 1.0)


def test_measure_at_no_error_is_the_analysis_slowest_mode(an_circle, eq_circle):
    live = np.r_[an_circle.eigenvalues_of("task"), an_circle.eigenvalues_of("null")]
    m = robustness.stability_measure(eq_circle, 0.0, "d", 1.0)
    assert m == pytest.approx(float(np.max(live.real)), abs=1e-6)


def test_wrong_d_boundary_is_two_over_kp_dt(eq_circle):
    r = robustness.stable_range(eq_circle, DT, "d", confirm_runs=False)
    assert r.upper == pytest.approx(2.0 / (eq_circle.kp * DT), rel=2e-3)
    assert not r.upper_open
    # a smaller d only slows the loop down: no lower end in the search
    assert r.lower_open and r.lower == robustness.SEARCH_RANGES["d"][0]


def test_wrong_length_boundary_is_kp_dt_over_two(eq_circle):
    s = eq_circle.kp * DT / 2.0
    assert robustness.stability_measure(eq_circle, DT, "length", 1.03 * s) < 1.0
    assert robustness.stability_measure(eq_circle, DT, "length", 0.97 * s) > 1.0


@pytest.mark.parametrize("dt", [0.0, DT])
def test_lagged_task_modes_are_the_second_order_loop(eq_circle, dt):
    tau, kp = 0.02, eq_circle.kp
    sys = robustness.error_loop(eq_circle, dt, "tau", tau)
    x = robustness.error_equilibrium(eq_circle, sys, dt)
    lam = np.linalg.eigvals(np.asarray(linearize_system(sys, x).A))
    if dt:
        expected = ct.feedback(ct.c2d(ct.tf([kp], [tau, 1.0, 0.0]), dt, "zoh"), 1).poles()
    else:
        expected = np.roots([tau, 1.0, kp])
    for z in expected:
        # each task direction has the pair: three times
        assert np.sum(np.abs(lam - z) < 1e-6 * max(1.0, abs(z))) == 3, (z, lam)


@pytest.fixture(scope="module")
def hole_range(eq_circle):
    return robustness.stable_range(eq_circle, 0.0, "hole_angle")


def test_hole_angle_range_is_bracketed_and_confirmed_by_simulation(hole_range, eq_circle):
    r = hole_range
    assert not (r.lower_open or r.upper_open)
    # a clocking error beyond 90 deg turns the commanded bending against the error
    assert -math.pi / 2 < r.lower < -1.3 and 1.3 < r.upper < math.pi / 2
    for end in (r.lower, r.upper):
        assert abs(robustness.stability_measure(eq_circle, 0.0, "hole_angle", end)) < 1e-3
    assert len(r.runs) == 4
    for run in r.runs:
        assert run.expected_stable == (r.lower < run.value < r.upper)
        # the nonlinear loop does what the linearization says, by about as much
        assert run.stable_in_simulation == run.expected_stable
        assert run.nonlinear_ratio == pytest.approx(run.linear_ratio, rel=0.2)


def test_hole_angle_text_and_json(hole_range, eq_circle):
    study = robustness.RobustnessStudy(
        dt=0.0, kp=eq_circle.kp, k0=eq_circle.k0, ranges={"hole_angle": hole_range}
    )
    text = format_robustness(study)
    assert f"{hole_range.upper:+.4g} rad" in text
    assert text.count("as the linearization predicts") == 4 and "UNLIKE" not in text
    d = study.to_dict()["ranges"]["hole_angle"]
    assert d["confirmed"] is True and d["lower"] == hole_range.lower


def test_open_tau_range_is_said_to_be_the_search_end(eq_circle):
    r = robustness.stable_range(eq_circle, 0.0, "tau", confirm_runs=False)
    assert r.upper_open and r.upper == robustness.SEARCH_RANGES["tau"][1]
    # a lag slows the loop but the continuous task loop tau s^2 + s + Kp never turns unstable
    assert all(m < 0 for _, m in r.scan)
    study = robustness.RobustnessStudy(dt=0.0, kp=eq_circle.kp, k0=eq_circle.k0, ranges={"tau": r})
    assert "end of the search; no instability found" in format_robustness(study)
