"""Per-block tests of the six Fig. 3 systems against independent numpy formulas."""

import math

import control as ct
import numpy as np
import pytest

from tdcr_sys import blocks
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle

ROBOT = Robot()
RNG = np.random.default_rng(7)


def sig(name, n):
    return [f"{name}[{i}]" for i in range(n)]


def bent_psi():
    """A random configuration away from the straight pose."""
    psi = RNG.uniform(-math.pi, math.pi, 6)
    psi[0::2] = RNG.uniform(0.3, 1.5, 3)
    return psi


@pytest.mark.parametrize(
    "factory, name, inputs, outputs, states",
    [
        (
            lambda: blocks.trajectory_block(Circle()),
            "trajectory",
            [],
            sig("p_d", 3) + sig("v_d", 3),
            [],
        ),
        (
            lambda: blocks.controller_block(),
            "controller",
            sig("p_d", 3) + sig("v_d", 3) + sig("p", 3),
            sig("v_cmd", 3) + sig("e", 3),
            [],
        ),
        (
            lambda: blocks.ik_block(ROBOT),
            "ik",
            sig("v_cmd", 3) + sig("psi", 6),
            sig("psi_dot", 6),
            [],
        ),
        (
            lambda: blocks.tendon_map_block(ROBOT),
            "tendon_map",
            sig("psi_dot", 6) + sig("psi", 6),
            sig("q_dot_cmd", 9),
            [],
        ),
        (
            lambda: blocks.motor_block(ROBOT),
            "motor",
            sig("q_dot_cmd", 9) + sig("q", 9),
            sig("q_dot", 9) + sig("omega", 9) + sig("hold", 9),
            [],
        ),
        (
            lambda: blocks.plant_block(ROBOT),
            "plant",
            sig("q_dot", 9),
            sig("p", 3) + sig("psi", 6) + sig("q", 9),
            sig("q", 9),
        ),
    ],
)
@pytest.mark.parametrize("dt", [0, 1e-3])
def test_block_names_and_signals_match_spec(factory, name, inputs, outputs, states, dt):
    sys = factory()
    assert isinstance(sys, ct.NonlinearIOSystem)
    assert sys.name == name
    assert sys.input_labels == inputs
    assert sys.output_labels == outputs
    assert sys.state_labels == states
    # finite on python-control's all-zero placeholder inputs
    y = sys._out(0.0, np.zeros(sys.nstates), np.zeros(sys.ninputs))
    assert np.all(np.isfinite(y))


def test_dt_selects_time_base():
    assert ct.isctime(blocks.plant_block(ROBOT, 0))
    assert blocks.plant_block(ROBOT, 1e-3).dt == 1e-3
    with pytest.raises(ValueError, match="dt"):
        blocks.plant_block(ROBOT, -1.0)


def test_trajectory_outputs_position_and_velocity():
    c = Circle()
    sys = blocks.trajectory_block(c)
    t = 2.7
    y = sys.output(t, [], [])
    w = 2 * math.pi / 30
    assert np.allclose(y[:3], [50 * math.cos(w * t), 50 * math.sin(w * t), 90], atol=1e-12)
    h = 1e-6
    fd = (np.array(c.position(t + h)) - np.array(c.position(t - h))) / (2 * h)
    assert np.allclose(y[3:], fd, atol=1e-6)


def test_controller_law_and_params():
    sys = blocks.controller_block()
    pd, vd, p = RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3)
    u = np.concatenate([pd, vd, p])
    y = sys.output(0, [], u)
    assert np.allclose(y[3:], pd - p, atol=0)
    assert np.allclose(y[:3], vd + 30.0 * (pd - p), rtol=1e-14)
    y = sys.output(0, [], u, params={"kp": 7.0})
    assert np.allclose(y[:3], vd + 7.0 * (pd - p), rtol=1e-14)
    kp = np.diag([1.0, 2.0, 3.0]) + 0.1
    y = sys.output(0, [], u, params={"kp": kp})
    assert np.allclose(y[:3], vd + kp @ (pd - p), rtol=1e-13)


def reference_ik(psi, v, k0=1.0, psi0=None, damping=0.0, objective="paper"):
    """Eq. 11 in plain numpy (SVD pseudo-inverse), independent of the block's maths."""
    jac = ROBOT.task_jacobian(psi)
    if damping > 0:
        jp = jac.T @ np.linalg.inv(jac @ jac.T + damping**2 * np.eye(3))
    else:
        jp = np.linalg.pinv(jac, rcond=1e-10)
    psi0 = np.zeros(6) if psi0 is None else np.asarray(psi0)
    z = psi0 - psi
    if objective == "paper":
        z[1::2] = np.angle(np.exp(1j * z[1::2]))
    else:
        z[1::2] = 0.0
    return jp @ v + k0 * (np.eye(6) - jp @ jac) @ z


@pytest.mark.parametrize("trial", range(10))
def test_ik_matches_eq11_and_tracks_the_task_velocity(trial):
    sys = blocks.ik_block(ROBOT)
    psi, v = bent_psi(), RNG.normal(scale=20, size=3)
    for params in (
        {},
        {"k0": 0.0},
        {"k0": 2.5, "psi0": list(bent_psi())},
        {"objective": "min-bending"},
        {"damping": 0.5},
    ):
        y = sys.output(0, [], np.concatenate([v, psi]), params=params)
        kw = {k: params[k] for k in params}
        ref = reference_ik(psi, v, **kw)
        assert np.allclose(y, ref, rtol=1e-9, atol=1e-9), params
        if "damping" not in params:
            # J psi_dot = v: the null-space term never moves the tip
            assert np.allclose(ROBOT.task_jacobian(psi) @ y, v, atol=1e-8)


def test_ik_at_straight_pose_is_moore_penrose():
    sys = blocks.ik_block(ROBOT)
    v = np.array([1500.0, 10.0, -1800.0])
    y = sys.output(0, [], np.concatenate([v, np.zeros(6)]))
    assert np.all(np.isfinite(y))
    assert np.allclose(y, reference_ik(np.zeros(6), v), atol=1e-9)


def test_ik_wraps_phi_difference_the_short_way():
    sys = blocks.ik_block(ROBOT)
    psi = bent_psi()
    psi[3] = -math.pi + 0.1
    psi0 = np.zeros(6)
    psi0[3] = math.pi - 0.1
    psi0[2] = psi[2]
    y = sys.output(
        0, [], np.concatenate([np.zeros(3), psi]), params={"psi0": list(psi0), "k0": 1.0}
    )
    assert np.allclose(y, reference_ik(psi, np.zeros(3), psi0=psi0), atol=1e-9)
    # the wrapped difference is -0.2, not 2 pi - 0.2
    z = psi0 - psi
    assert abs(np.angle(np.exp(1j * z[3])) + 0.2) < 1e-12


def test_tendon_map_is_the_tendon_jacobian_times_rates():
    sys = blocks.tendon_map_block(ROBOT)
    for _ in range(5):
        psi, pd = bent_psi(), RNG.normal(size=6)
        y = sys.output(0, [], np.concatenate([pd, psi]))
        h = 1e-6
        fd = (ROBOT.tendon_lengths(psi + h * pd) - ROBOT.tendon_lengths(psi - h * pd)) / (2 * h)
        assert np.allclose(y, fd, atol=1e-7)


def motor_out(cmd, q, t=0.0, **params):
    sys = blocks.motor_block(ROBOT, **params)
    y = sys.output(t, [], np.concatenate([cmd, q]))
    return y[:9], y[9:18], y[18:]


def test_motor_saturates_at_r_omega_max():
    q = ROBOT.tendon_lengths(np.zeros(6))
    cmd = np.array([-20, -5, -1, 0, 1, 4.999, 5, 7, 100.0])
    qd, om, hold = motor_out(cmd, q)
    assert np.array_equal(qd, np.clip(cmd, -5, 5))
    assert np.allclose(om, np.clip(cmd, -5, 5) / 10.0, rtol=1e-15)
    assert not hold.any()


def test_motor_disturbance_with_and_without_compensation():
    q = ROBOT.tendon_lengths(np.zeros(6))
    cmd = RNG.uniform(-1, 1, 9)
    t = 0.4
    params = dict(
        dist_amplitude=[1.0, 2.0, 3.0],
        dist_weights=[[1, 0.5, 0]] * 3,
        dist_frequency=2.0,
        dist_phase=0.3,
    )
    delta = np.repeat([1.0, 2.0, 3.0], 3) * np.tile([1, 0.5, 0], 3) * math.sin(2 * t + 0.3)
    qd, om, _ = motor_out(cmd, q, t, compensation=1.0, **params)
    assert np.allclose(qd, cmd, atol=1e-14)  # compensated while unsaturated
    assert np.allclose(om * 10.0, cmd + delta, atol=1e-14)
    qd, om, _ = motor_out(cmd, q, t, compensation=0.0, **params)
    assert np.allclose(qd, cmd - delta, atol=1e-14)
    assert np.allclose(om * 10.0, cmd, atol=1e-14)


def test_motor_holds_at_length_limits():
    lo, hi = ROBOT.tendon_limits()
    q = ROBOT.tendon_lengths(np.zeros(6))
    q[0], q[1] = hi[0], lo[1]
    cmd = np.zeros(9)
    cmd[0], cmd[1], cmd[2] = 3.0, -3.0, 3.0  # both push further out; 2 is free
    qd, om, hold = motor_out(cmd, q)
    assert qd[0] == 0 and om[0] == 0 and hold[0] == 1
    assert qd[1] == 0 and om[1] == 0 and hold[1] == 1
    assert qd[2] == 3.0 and hold[2] == 0
    cmd[0], cmd[1] = -3.0, 3.0  # back inside: allowed
    qd, om, hold = motor_out(cmd, q)
    assert qd[0] == -3.0 and qd[1] == 3.0 and not hold.any()
    qd, om, hold = motor_out(np.full(9, 3.0), q, hold=False)
    assert qd[0] == 3.0 and not hold.any()


def test_motor_rejects_unknown_parameter():
    with pytest.raises(ValueError, match="omega_mx"):
        blocks.motor_block(ROBOT, omega_mx=1.0)


@pytest.mark.parametrize("dt", [0, 1e-3])
def test_plant_integrates_and_outputs_from_state(dt):
    sys = blocks.plant_block(ROBOT, dt)
    psi = bent_psi()
    q = ROBOT.tendon_lengths(psi)
    u = RNG.normal(size=9)
    nxt = sys.dynamics(0, q, u)
    assert np.allclose(nxt, q + dt * u if dt else u, atol=0)
    y = sys.output(0, q, u)
    assert np.allclose(y[:3], ROBOT.tip(psi), atol=1e-9)
    assert np.allclose(ROBOT.forward(y[3:9]), ROBOT.forward(psi), atol=1e-9)
    assert np.array_equal(y[9:], q)
    # no direct feedthrough: the input does not change the outputs
    assert np.array_equal(sys.output(0, q, 100 * u), y)


def test_motor_scale_saturation_keeps_the_direction():
    q = ROBOT.tendon_lengths(np.zeros(6))
    cmd = np.array([-20, -5, -1, 0, 1, 4.0, 5, 7, 10.0])
    qd, om, hold = motor_out(cmd, q, saturation="scale")
    assert np.allclose(qd, cmd * (5.0 / 20.0), rtol=1e-15)  # one common factor
    assert np.max(np.abs(om)) == pytest.approx(0.5, rel=1e-15)
    small = cmd / 10.0  # nothing above the limit: unchanged
    qd, _, _ = motor_out(small, q, saturation="scale")
    assert np.array_equal(qd, small)
    with pytest.raises(ValueError, match="saturation"):
        from tdcr_sys.loop import closed_loop

        closed_loop(saturation="tanh")


@pytest.mark.parametrize("phi", [0.0, math.pi / 4, math.pi / 2])
def test_ik_rank_decision_does_not_depend_on_the_azimuth(phi):
    """Near straight, J's numerical rank must not depend on which way the robot leans.

    At phi = pi/2 the x row of J is itself ~1e-9: a rank test relative to that
    row took the rank-1 J for full rank and returned ~1e9 rad/s.
    """
    sys = blocks.ik_block(ROBOT)
    v = np.array([1.0, 0.5, -0.3])
    psi = np.array([1e-11, phi] * 3)
    y = sys.output(0, [], np.concatenate([v, psi]), params={"k0": 0.0})
    assert np.allclose(y, reference_ik(psi, v, k0=0.0), atol=1e-9)


def test_misspelled_objective_or_saturation_is_refused_not_replaced():
    """The blocks branch on these names, so a typo must be refused, not run the other branch."""
    with pytest.raises(ValueError, match=r"objective must be one of \['paper', 'min-bending'\]"):
        blocks.ik_block(ROBOT, objective="Paper")
    with pytest.raises(ValueError, match=r"saturation must be one of \['clip', 'scale'\]"):
        blocks.motor_block(ROBOT, saturation="Scale")
    # also as python-control parameters, which bypass the loop's validation
    u = np.concatenate([np.ones(3), bent_psi()])
    with pytest.raises(ValueError, match="objective must be one of"):
        blocks.ik_block(ROBOT).output(0, [], u, params={"objective": "min_bending"})
    u = np.concatenate([np.full(9, 20.0), ROBOT.tendon_lengths(np.zeros(6))])
    with pytest.raises(ValueError, match="saturation must be one of"):
        blocks.motor_block(ROBOT).output(0, [], u, params={"saturation": "Scale"})


def test_written_out_least_norm_solve_is_the_general_one_bit_for_bit():
    """The paper's 6-column Gram-Schmidt solve: the general loop's operations, and its rank test."""
    rng = np.random.default_rng(21)
    jacs = [ROBOT.task_jacobian(bent_psi()) for _ in range(20)]
    # near and at the straight pose (rank 2, J's x row tiny), a rank-1 and a zero J
    jacs += [ROBOT.task_jacobian([1e-11, phi] * 3) for phi in (0.0, math.pi / 2)]
    jacs += [np.outer([1.0, 2.0, -1.0], rng.normal(size=6)), np.zeros((3, 6))]
    jacs += [rng.normal(size=(3, 6)) * 10.0 ** rng.uniform(-8, 8) for _ in range(20)]
    full = 0
    for jac in jacs:
        rows = tuple(tuple(r) for r in jac.tolist())
        w = rng.normal(size=3).tolist()
        mine, ref = blocks._least_norm6(*rows, w), blocks._least_norm(*rows, w)
        assert (mine is None) == (ref is None)
        if ref is not None:
            full += 1
            assert np.array(mine).tobytes() == np.array(ref).tobytes()
            # and it is the least-norm solution (the check above can fail)
            assert np.allclose(mine, np.linalg.pinv(jac) @ w, rtol=1e-6, atol=1e-9)
    assert full == 40


def _damped_reference(jac, w, damping):
    """argmin |J x - w|^2 + lambda^2 |x|^2 from the SVD J = U S V^T: the filter factors
    s / (s^2 + lambda^2) on U^T w (no J J^T, no Cholesky; a zero s gives 0)."""
    u, s, vt = np.linalg.svd(np.asarray(jac, dtype=float), full_matrices=False)
    with np.errstate(over="ignore"):
        filt = np.where(s > 0, s / (s * s + damping * damping), 0.0)
    return vt.T @ (filt * (u.T @ w))


@pytest.mark.parametrize("damping", [1e-100, 1e-60, 1e-12, 1e-3, 1.0, 1e3, 1e100, 1e300])
def test_the_damped_solve_is_finite_and_right_for_every_accepted_damping(damping):
    """From the smallest damping the validator accepts up to huge ones, at the straight
    pose (J has a zero row) and at bent ones: finite, and the damped least-squares solution."""
    from tdcr_sys.parameters import MIN_DAMPING, validate_params

    assert validate_params({"damping": damping}, ROBOT)["damping"] == damping >= MIN_DAMPING
    w = np.array([3.0, -2.0, 1.0])
    for psi in [np.zeros(6), np.array([0.0, 0.3, 0.0, -1.0, 0.0, 2.0]), bent_psi(), bent_psi()]:
        jac = ROBOT.task_jacobian(psi)
        got = np.array(blocks.pseudo_inverse_apply(jac.tolist(), w.tolist(), damping))
        want = _damped_reference(jac, w, damping)
        assert np.all(np.isfinite(got)), (psi, got)
        assert np.allclose(got, want, rtol=1e-9, atol=1e-12 * np.linalg.norm(want)), (psi, got)


@pytest.mark.parametrize("damping", [1e-101, 1e-155, 1e-160, 1e-200, 1e-308, 5e-324])
def test_a_damping_too_small_to_square_is_refused(damping):
    """Below MIN_DAMPING lambda^2 underflows: the straight pose divided by zero
    (ZeroDivisionError) or gave NaN. Such a damping is refused, naming the range."""
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.simulate import simulate

    with pytest.raises(ParameterError, match=r"damping must be 0 \(no damping\) or >= 1e-100 mm"):
        simulate("circle", duration=0.01, damping=damping)
