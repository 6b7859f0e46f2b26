"""Edge poses and property-based runs: the guarantees every closed-loop run keeps."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.runs import run, shares

from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle
from tdcr_sys.simulate import simulate

DT = 1e-3


def assert_guarantees(res, amp=0.0):
    """Finite values, tendons within one step's motion of their limits, motors within limit."""
    assert np.all(np.isfinite(res.response.outputs))
    assert np.all(np.isfinite(res.states))
    lo, hi = res.system.robot.tendon_limits()
    q = res.outputs["q"]
    step = (
        res.params["dt"]
        * (res.system.params["pulley_radius"] * res.system.params["omega_max"] + amp)
        + 1e-12
    )
    assert np.all(q >= lo[:, None] - step) and np.all(q <= hi[:, None] + step)
    wmax = res.system.params["omega_max"]
    assert np.all(np.abs(res.outputs["omega"]) <= wmax * (1 + 1e-12))


def test_straight_start_is_exact_and_finite():
    res = simulate("circle", duration=0.05)
    assert np.array_equal(res.outputs["psi"][:, 0], np.zeros(6))
    assert np.allclose(res.outputs["p"][:, 0], [0, 0, 150], atol=0)
    assert_guarantees(res)


def test_tendons_hold_at_theta_max():
    """A target near the base needs more bending than theta_max allows: motors hold."""
    res = simulate("circle", trajectory=(20.0, 0.0, -30.0), duration=8.0)
    assert res.metrics["hold_events"] > 0
    assert res.metrics["max_tendon_limit_violation_mm"] <= 5.0 * DT + 1e-12
    assert_guarantees(res)


def test_target_on_the_workspace_boundary_stays_finite():
    res = simulate("circle", trajectory=(149.9, 0.0, 0.0), duration=5.0)
    assert_guarantees(res)
    assert res.metrics["settling_time_s"] is None  # not reachable by constant curvature


@pytest.mark.parametrize("objective", ["paper", "min-bending"])
def test_phi_crossing_pi_keeps_the_loop_finite(objective):
    """Turn the whole robot about z across phi = +-pi: the reported phi wraps by 2 pi."""
    robot = Robot()
    psi_s = np.array([0.8, math.pi - 0.05, 0.5, math.pi - 0.05, 0.3, math.pi - 0.05])
    psi_t = psi_s.copy()
    psi_t[1::2] = -math.pi + 0.25
    res = simulate(
        "circle",
        trajectory=robot.tip(psi_t),
        psi_s=psi_s,
        duration=3.0,
        k0=0.2,
        psi0=list(psi_t),
        objective=objective,
    )
    phi = res.outputs["psi"][1::2]
    assert (np.abs(np.diff(phi, axis=1)) > math.pi).any(), "phi should wrap across +-pi"
    assert_guarantees(res)
    assert res.metrics["final_error_mm"] < 1e-3


@shares("circle")
def test_theta_passing_through_zero_in_the_circle():
    """Segment 3 bends through straight ~40 times in the circle: phi flips by pi, all finite."""
    res = run("circle")
    phi3 = res.outputs["psi"][5]
    assert (np.abs(np.diff(phi3)) > 1.0).sum() >= 10
    assert_guarantees(res)
    assert res.metrics["max_error_after_settling_mm"] < 1.0


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lengths=st.lists(st.floats(30.0, 80.0), min_size=3, max_size=3),
    d=st.floats(2.0, 4.5),
    kp=st.floats(0.5, 150.0),
    k0=st.floats(0.0, 5.0),
    radius_frac=st.floats(0.05, 0.5),
    z_frac=st.floats(0.3, 0.8),
    period=st.floats(5.0, 60.0),
    omega_max=st.floats(0.1, 2.0),
    disturbance=st.sampled_from(["none", "paper", "differential"]),
    objective=st.sampled_from(["paper", "min-bending"]),
)
def test_random_robots_gains_and_trajectories_keep_the_guarantees(
    lengths, d, kp, k0, radius_frac, z_frac, period, omega_max, disturbance, objective
):
    total = sum(lengths)
    traj = Circle(radius=radius_frac * total, period=period, z=z_frac * total)
    res = simulate(
        "circle",
        disturbance,
        trajectory=traj,
        duration=0.3,
        segment_lengths=lengths,
        d=d,
        kp=kp,
        k0=k0,
        omega_max=omega_max,
        objective=objective,
    )
    assert_guarantees(res, amp=3.0 if disturbance != "none" else 0.0)
