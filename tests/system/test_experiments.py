"""Whole-system runs of the paper's experiments on the interconnected model."""

import math

import numpy as np
import pytest
from support import reference_model as spec
from support.runs import DT, run, shares, sharing

from tdcr_sys.robot import Robot
from tdcr_sys.simulate import simulate


def paper_run(scenario, disturbance, solver="fixed", **kw):
    """A shared run of the paper's experiments: the Python engine, or its C twin.

    The undisturbed fixed-step runs are the Python engine's; the disturbed
    ones and the continuous loop (LSODA on the blocks) use the compiled
    engine, the C twin of the blocks. It gives the Python engine's bits
    (tests/system/test_compiled.py compares the undisturbed whole runs step
    by step, tests/unit/compiled the three disturbances and the adaptive
    solver from straight and from a bent start), and these whole runs on
    the Python blocks would cost about a minute of this suite.
    """
    if disturbance != "none" or solver != "fixed":
        kw["engine"] = "compiled"
    return run(scenario, disturbance, solver=solver, **kw)


def one_step_motion(result):
    """Largest tendon travel in one step: motor limit plus disturbance, mm."""
    amp = result.system.params.get("dist_amplitude") or [0.0]
    return DT * (10.0 * 0.5 + max(abs(a) for a in amp)) + 1e-12


def check_guarantees(result):
    m = result.metrics
    assert np.all(np.isfinite(result.response.outputs))
    assert m["max_tendon_limit_violation_mm"] <= one_step_motion(result)
    assert m["max_motor_speed_rad_s"] <= 0.5 * (1 + 1e-12)


@pytest.mark.parametrize(
    "disturbance",
    [
        sharing("none", scenario="circle", disturbance="none"),
        "paper",
    ],
)
def test_circle_settles_by_paper_time(disturbance):
    r = paper_run("circle", disturbance)
    m = r.metrics
    assert m["settling_time_s"] is not None and m["settling_time_s"] <= 3.6
    assert m["max_error_after_settling_mm"] < 1.0
    assert m["max_error_after_5s_mm"] < 1.0
    assert m["steps"] == 30000
    check_guarantees(r)


def test_spiral_continuous_loop_settles_by_paper_time():
    r = paper_run("spiral", "none", solver="adaptive")
    assert r.metrics["settling_time_s"] <= 3.0
    assert r.metrics["max_error_after_settling_mm"] < 1.0


@pytest.mark.parametrize(
    "disturbance, solver",
    [
        sharing("none", "fixed", scenario="spiral", disturbance="none", solver="fixed"),
        ("none", "adaptive"),
        ("paper", "fixed"),
        ("paper", "adaptive"),
    ],
)
def test_spiral_settles_by_the_paper_time(disturbance, solver):
    """The paper's "3 s", given to one significant figure: |e| < 1 mm for good by 3.5 s.

    From the exactly straight start, at 1 ms and in the continuous loop. The
    measured 3.02 s / 3.17 s (1 ms) and 2.99 s / 3.13 s (continuous) come from
    the paper's null-space term saturating segment 3's motors at 2.2-3.7 s; the
    independent reference model gives the same times (test below), and the
    near-straight test shows how sensitive the exactly straight start is.
    """
    m = paper_run("spiral", disturbance, solver=solver).metrics
    assert m["settling_time_s"] is not None and m["settling_time_s"] <= 3.5
    assert m["max_error_after_settling_mm"] < 1.0


@pytest.mark.parametrize(
    "scenario, disturbance, omega",
    [
        sharing("circle", "none", None, scenario="circle", disturbance="none"),
        sharing("spiral", "none", None, scenario="spiral", disturbance="none"),
        ("spiral", "paper", 1.0),
    ],
)
def test_loop_matches_an_independent_implementation_of_spec(scenario, disturbance, omega):
    """The package's loop against tests/support/reference_model.py (no shared code) for 4 s.

    This is what pins the spiral's settling times to the model itself: both
    implementations give the same |e| to ~1e-7 mm, including the null-space
    saturation episode that makes the spiral miss the paper's 3.0 s. The
    first 4 s of the shared 30 s run are compared (a run does not depend on
    its length); its settling time equals the reference's because |e| stays
    below 1 mm after 4 s (asserted on the whole run).
    """
    r = paper_run(scenario, disturbance)
    assert r.metrics["hold_events"] == 0  # the reference leaves the length-limit hold out
    trajectory = spec.circle if scenario == "circle" else spec.spiral
    dist = None if omega is None else spec.paper_disturbance(omega)
    time, err = spec.run(trajectory, 4.0, disturbance=dist)
    n = len(time)
    np.testing.assert_array_equal(r.time[:n], time)
    e = np.linalg.norm(r.outputs["e"], axis=0)
    np.testing.assert_allclose(e[:n], err, rtol=0, atol=1e-6)
    assert e[n:].max() < 1.0
    assert r.metrics["settling_time_s"] == pytest.approx(spec.settling_time(time, err), abs=1e-9)


# Starts 1e-9 rad off straight (bending planes from examples/straight_start_montecarlo.toml)
NEAR_STRAIGHT = [
    [1e-9, -2.593, 1e-9, 0.362, 1e-9, -2.915],
    [1e-9, 1.551, 1e-9, 0.941, 1e-9, 2.761],
    [1e-9, 0.123, 1e-9, -1.671, 1e-9, -2.858],
    [1e-9, -2.907, 1e-9, 1.487, 1e-9, 2.520],
]


def test_spiral_settling_is_decided_by_the_clip_at_the_straight_start():
    """The paper's per-motor clip: 1e-9 rad off straight moves settling by seconds.

    Near the rank-1 straight pose the IK commands >= 1e4 mm/s; the clip keeps
    only their signs, which pick the redundant configuration. Direction-keeping
    saturation (scale) settles every one of these starts by the paper's 3.0 s.
    """
    # the compiled engine (the Python engine's bits, tests/unit/compiled): nine 6 s runs
    kw = dict(scenario="spiral", disturbance="none", dt=DT, duration=6.0, engine="compiled")
    exact = simulate(**kw).metrics["settling_time_s"]
    clip = [simulate(psi_s=p, **kw).metrics["settling_time_s"] for p in NEAR_STRAIGHT]
    scale = [
        simulate(psi_s=p, saturation="scale", **kw).metrics["settling_time_s"]
        for p in NEAR_STRAIGHT
    ]
    assert exact == pytest.approx(3.023, abs=1e-9)
    assert min(clip) < 1.0 and max(clip) - min(clip) > 1.0
    assert all(t is not None and t <= 3.0 for t in scale)
    assert max(scale) - min(scale) < 1.0


@pytest.mark.parametrize(
    "disturbance",
    [
        sharing("none", scenario="spiral", disturbance="none"),
        "paper",
    ],
)
def test_spiral_tracks_within_bounds(disturbance):
    """Regression guard on the measured spiral: settled by 3.2 s at 1 ms, then within 1 mm."""
    r = paper_run("spiral", disturbance)
    m = r.metrics
    assert m["settling_time_s"] <= 3.2
    assert m["max_error_after_settling_mm"] < 1.0
    assert m["max_error_after_5s_mm"] < 1.0
    check_guarantees(r)


def test_min_bending_objective_settles_spiral_fast():
    m = run("spiral", "none", objective="min-bending", duration=10.0, engine="compiled").metrics
    assert m["settling_time_s"] <= 3.0
    assert m["max_error_after_settling_mm"] < 1.0


@pytest.mark.parametrize("scenario", ["circle", "spiral"])
def test_differential_disturbance_bends_the_robot_and_is_rejected(scenario):
    r = paper_run(scenario, "differential")
    assert r.metrics["max_error_after_5s_mm"] < 2.0
    check_guarantees(r)
    # open loop (Kp = 0): the disturbance really moves the tip (by 29 mm on the
    # circle and 61 mm on the spiral within 3 s)
    dist = run(scenario, "differential", kp=0.0, duration=3.0, engine="compiled")
    clean = run(scenario, "none", kp=0.0, duration=3.0, engine="compiled")
    gap = np.linalg.norm(dist.outputs["p"] - clean.outputs["p"], axis=0)
    assert gap.max() > 10.0


@pytest.mark.parametrize("kp, k0, floor", [(10.0, 0.0, 1e-7), (30.0, 0.0, 1e-7), (30.0, 1.0, 1e-3)])
def test_error_decays_at_rate_kp_while_unsaturated(kp, k0, floor):
    """Small initial error, no saturation: |e| ~ exp(-Kp t) (eq. 13).

    With the null-space term on, the Euler step's second-order tip motion
    (dt^2 |psi_dot|^2 curvature) leaves an error floor of ~5e-5 mm, so the
    fit stops at ``floor``.
    """
    robot = Robot()
    psi_s = np.array([0.6, 0.4, 0.7, 2.0, 0.5, -1.0])
    target = robot.tip(psi_s) + np.array([0.3, -0.2, 0.25])
    r = simulate("circle", trajectory=target, psi_s=psi_s, kp=kp, k0=k0, duration=0.6, dt=DT)
    assert r.metrics["saturation_fraction"] == 0.0
    err = np.linalg.norm(r.outputs["e"], axis=0)
    window = (err < 0.3) & (err > floor)
    t = r.time[window]
    slope = np.polyfit(t, np.log(err[window]), 1)[0]
    # discrete loop: e[k+1] = (1 - Kp dt) e[k] => rate -ln(1 - Kp dt)/dt
    expected = -math.log(1 - kp * DT) / DT
    assert abs(-slope - kp) / kp < 0.05
    assert abs(-slope - expected) / expected < 0.01


@shares("circle", "none")
def test_continuous_and_discrete_circle_agree_after_transient():
    fixed = run("circle", "none")
    adaptive = paper_run("circle", "none", solver="adaptive")
    late = fixed.time >= 5.0
    gap = np.linalg.norm(fixed.outputs["p"][:, late] - adaptive.outputs["p"][:, late], axis=0)
    assert gap.max() < 0.1
    assert adaptive.metrics["settling_time_s"] <= 3.6


def test_reachability_is_checked_before_the_run():
    from tdcr_sys.scenarios import Circle

    with pytest.raises(ValueError, match=r"unreachable at t = 0 s.*p_d = \(160\.000"):
        simulate("circle", trajectory=Circle(radius=160.0, z=0.0), duration=1.0)


@pytest.mark.parametrize("scenario, bound", [("circle", 3.6), ("spiral", 3.0)])
def test_direction_preserving_saturation_option(scenario, bound):
    """saturation="scale" (not the paper's clip) keeps the null-space motion out of the task."""
    r = paper_run(scenario, "paper", saturation="scale", duration=10.0)
    assert r.metrics["settling_time_s"] <= bound
    assert r.metrics["max_error_after_settling_mm"] < 1.0
    check_guarantees(r)
