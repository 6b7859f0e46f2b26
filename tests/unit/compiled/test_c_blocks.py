"""The C blocks of fmu/blocks.c (and the kinematics of fmu/kinematics.c) against the Python
blocks of tdcr_sys.blocks, on thousands of random inputs (seeded) plus the edge cases.

Bit-identical (np.array_equal) wherever C does the Python operations: every block and
every branch, except the Moore-Penrose fallback of the IK where J loses rank (the
straight pose and its neighbours): numpy's pinv runs LAPACK's SVD, the C code a
one-sided Jacobi SVD, so those agree within 1e-12 relative only, and the test says
which cases took that branch (it records numpy's pinv calls).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdcr_sys import block as pyblock
from tdcr_sys import blocks as pyblocks
from tdcr_sys.compiled import blocks as cblocks
from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import loop_parameters, validate_params
from tdcr_sys.robot import Robot, bending_functions
from tdcr_sys.scenarios import (
    Circle,
    FunctionTrajectory,
    Spiral,
    StaticPoint,
    WaypointTrajectory,
    disturbance_params,
)

ROBOT = Robot()
N = 2000


def params_of(**kw) -> dict:
    """A validated full parameter dict, as closed_loop's sys.params."""
    return validate_params({**loop_parameters(), **kw}, ROBOT)


def py_rows(block, u_rows, params, t=0.0):
    """The Python block's output function on each row of inputs."""
    fn = block.outfcn
    if np.ndim(t) == 0:
        return np.array([fn(t, None, u, params) for u in u_rows])
    return np.array([fn(float(ti), None, u, params) for ti, u in zip(t, u_rows)])


def configurations(rng, n=N) -> np.ndarray:
    """Random psi with the edge cases: straight, single straight segments, theta near
    the 1e-2 series switch (both sides), phi near +-pi, tiny and large bends."""
    psi = np.empty((n, 6))
    psi[:, 0::2] = rng.uniform(0.0, 3.0, (n, 3))
    psi[:, 1::2] = rng.uniform(-math.pi, math.pi, (n, 3))
    k = n // 10
    psi[:k, 0::2] = 0.0  # straight
    for seg in range(3):  # one straight segment
        rows = slice(k * (1 + seg), k * (2 + seg))
        psi[rows, 2 * seg] = 0.0
    switch = np.array([1e-2, np.nextafter(1e-2, 0), np.nextafter(1e-2, 1), -1e-2, 5e-3])
    rows = slice(4 * k, 5 * k)
    psi[rows, 0::2] = rng.choice(switch, (k, 3))
    rows = slice(5 * k, 6 * k)
    psi[rows, 1::2] = rng.choice([math.pi, -math.pi, np.nextafter(math.pi, 0), 3.1], (k, 3))
    rows = slice(6 * k, 7 * k)
    psi[rows, 0::2] = rng.uniform(0.0, 1e-6, (k, 3))  # nearly straight
    psi[7 * k, :] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    psi[7 * k + 1, :] = [-0.0, -0.0, -0.0, -0.0, -0.0, -0.0]
    return psi


@pytest.fixture
def rng():
    # one per test: a test's inputs do not depend on which tests ran before it
    # on its worker (xdist's order varies)
    return np.random.default_rng(20261221)


# ----------------------------------------------------------------- kinematics


def test_bending_functions_bit_identical(clib, rng):
    t = np.concatenate(
        [
            rng.uniform(-3.2, 3.2, N),
            rng.uniform(-0.02, 0.02, N),
            [0.0, -0.0, 1e-2, -1e-2, np.nextafter(1e-2, 0), np.nextafter(1e-2, 1), 1e-300],
        ]
    )
    expected = np.array([bending_functions(float(x)) for x in t])
    assert np.array_equal(cblocks.bending(t), expected)


def test_tip_and_task_jacobian_bit_identical(clib, rng):
    psi = configurations(rng)
    tip, jac = cblocks.chain(ROBOT, psi)
    expected = [ROBOT.chain(list(p), True) for p in psi]
    assert np.array_equal(tip, np.array([e[1] for e in expected]))
    assert np.array_equal(jac, np.array([np.array(e[2]).T for e in expected]))
    # the plant's tip and tendon map go through the same kinematics.c
    assert np.array_equal(cblocks.tip(ROBOT, psi), tip)
    lengths = np.array([ROBOT.tendon_lengths(p) for p in psi])
    assert np.array_equal(cblocks.plant_tendon_lengths(ROBOT, psi), lengths)


def test_other_robot_geometry_bit_identical(clib, rng):
    robot = Robot(segment_lengths=(40.0, 55.5, 61.0), d=3.3, segment_offset=0.3)
    psi = configurations(rng, 500)
    tip, jac = cblocks.chain(robot, psi)
    assert np.array_equal(tip, np.array([robot.chain(list(p), False)[1] for p in psi]))
    blk = cblocks.CBlocks(robot, params_of())
    psi_dot = rng.normal(0.0, 1.0, psi.shape)
    u = np.concatenate([psi_dot, psi], axis=1)
    expected = py_rows(pyblocks.tendon_map_block(robot), u, {})
    assert np.array_equal(blk.tendon_map(psi_dot, psi), expected)


# ---------------------------------------------------------------------- IK


def compare_ik(params, psi, v, pinv_calls, expect_fallback=True):
    block = pyblocks.ik_block(ROBOT, 1e-3)
    expected, fallback = [], []
    for a, b in zip(v, psi):
        before = len(pinv_calls)
        expected.append(block.outfcn(0.0, None, np.concatenate([a, b]), params))
        fallback.append(len(pinv_calls) > before)
    expected, fallback = np.array(expected), np.array(fallback)
    got = cblocks.CBlocks(ROBOT, params).ik(v, psi)
    same = ~fallback
    assert same.sum() > len(psi) // 2
    assert np.array_equal(got[same], expected[same])
    if expect_fallback:
        assert fallback.any()  # the straight rows: J has rank 2
    # the Jacobi SVD against LAPACK's: 1e-12 relative to the size of the result
    scale = np.maximum(np.linalg.norm(expected[fallback], axis=1, keepdims=True), 1e-300)
    assert np.all(np.abs(got[fallback] - expected[fallback]) <= 1e-12 * scale)
    return fallback


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"objective": "min-bending"},
        {"k0": 0.0},
        {"k0": 2.5, "psi0": [0.3, -2.0, 0.1, 3.1, 0.0, -3.1]},
        {"objective": "min-bending", "psi0": [0.5, 1.0, 0.2, -1.0, 0.7, 0.0], "k0": 0.7},
    ],
    ids=["paper", "min-bending", "k0=0", "psi0", "min-bending-psi0"],
)
def test_ik_equals_python(clib, rng, pinv_calls, kw):
    psi = configurations(rng)
    v = rng.normal(0.0, 10.0, (len(psi), 3))
    compare_ik(params_of(**kw), psi, v, pinv_calls)


@pytest.mark.parametrize("damping", [1e-3, 0.5, 5.0])
def test_ik_damped_least_squares_bit_identical(clib, rng, pinv_calls, damping):
    psi = configurations(rng, 1000)
    v = rng.normal(0.0, 10.0, (len(psi), 3))
    fallback = compare_ik(params_of(damping=damping), psi, v, pinv_calls, expect_fallback=False)
    assert not fallback.any()  # the Cholesky branch never needs the SVD


def test_pinv_fallback_is_numpy_pinv(clib, rng):
    """The Jacobi SVD alone on random full-rank, rank-2 and rank-1 matrices and on the
    Jacobians of straight poses."""
    n = 1000
    full = rng.normal(size=(n, 3, 6)) * rng.uniform(1e-3, 1e3, (n, 1, 1))
    rank2 = full.copy()
    rank2[:, 2] = 0.5 * rank2[:, 0] - 2.0 * rank2[:, 1]
    rank1 = np.einsum("ni,nj->nij", rng.normal(size=(n, 3)), rng.normal(size=(n, 6)))
    straight = np.zeros((4, 6))
    straight[1, 1::2] = rng.uniform(-3, 3, 3)
    straight[2, 0] = 0.4
    straight[3, 4] = 1.2
    _, jac_straight = cblocks.chain(ROBOT, straight)
    for jac in (full, rank2, rank1, jac_straight):
        w = rng.normal(size=(len(jac), 3))
        expected = np.array([np.linalg.pinv(j, rcond=1e-10) @ x for j, x in zip(jac, w)])
        got = cblocks.pinv_svd_apply(jac, w)
        # relative to |J#| |w|, what round-off in J# w is proportional to: for a w
        # almost orthogonal to the range of a rank-1 J, |J# w| is itself a
        # cancellation residue ~1e-5 |J#| |w|, not a scale of its error
        norm = np.array([np.linalg.norm(np.linalg.pinv(j, rcond=1e-10), 2) for j in jac])
        scale = (norm * np.linalg.norm(w, axis=1))[:, None]
        assert np.all(np.abs(got - expected) <= 1e-12 * scale)


def test_pseudo_inverse_apply_branches_bit_identical(clib, rng, pinv_calls):
    """Gram-Schmidt and Cholesky of blocks.pseudo_inverse_apply on the Jacobians of
    random poses; the rows that reach numpy's pinv agree within 1e-12 relative."""
    _, jac = cblocks.chain(ROBOT, configurations(rng, 1000))
    w = rng.normal(size=(len(jac), 3))
    for damping in (0.0, 0.1):
        expected, fallback = [], []
        for j, x in zip(jac, w):
            before = len(pinv_calls)
            expected.append(pyblocks.pseudo_inverse_apply(j.tolist(), x.tolist(), damping))
            fallback.append(len(pinv_calls) > before)
        expected, fallback = np.array(expected), np.array(fallback)
        got = cblocks.pseudo_inverse_apply(jac, w, damping)
        assert np.array_equal(got[~fallback], expected[~fallback])
        scale = np.linalg.norm(expected[fallback], axis=1, keepdims=True)
        assert np.all(np.abs(got[fallback] - expected[fallback]) <= 1e-12 * scale)
        assert fallback.any() == (damping == 0.0)


@pytest.mark.parametrize("damping", [1e-100, 1e-60, 1e-3, 1e150, 1e300])
def test_tiny_and_huge_dampings_bit_identical_and_finite(clib, rng, damping):
    """The damped branch from MIN_DAMPING up, at the straight pose (J has zero rows, where a
    squared damping that underflowed divided by zero) and at random poses."""
    psi = configurations(rng, 200)
    psi[:20] = 0.0
    _, jac = cblocks.chain(ROBOT, psi)
    w = rng.normal(size=(len(jac), 3))
    expected = np.array(
        [pyblocks.pseudo_inverse_apply(j.tolist(), x.tolist(), damping) for j, x in zip(jac, w)]
    )
    got = cblocks.pseudo_inverse_apply(jac, w, damping)
    assert np.all(np.isfinite(got))
    assert np.array_equal(got, expected)


def test_the_smallest_damping_is_the_same_in_c():
    import re

    from tdcr_sys.fmi.build import FMU_SOURCE_DIR
    from tdcr_sys.parameters import MIN_DAMPING

    header = (FMU_SOURCE_DIR / "blocks.h").read_text()
    value = re.search(r"#define TDCR_MIN_DAMPING (\S+)", header).group(1)
    assert float(value) == MIN_DAMPING


# -------------------------------------------------------------- tendon map


def test_tendon_map_bit_identical(clib, rng):
    psi = configurations(rng)
    psi_dot = rng.normal(0.0, 1.0, psi.shape)
    psi_dot[:10] = 0.0
    got = cblocks.CBlocks(ROBOT, params_of()).tendon_map(psi_dot, psi)
    expected = py_rows(pyblocks.tendon_map_block(ROBOT), np.concatenate([psi_dot, psi], 1), {})
    assert np.array_equal(got, expected)


# -------------------------------------------------------------- controller


@pytest.mark.parametrize(
    "kp",
    [30.0, 0.0, 1e3, [[10.0, 1.0, -2.0], [1.0, 20.0, 0.5], [-2.0, 0.5, 5.0]]],
    ids=["30", "0", "1e3", "matrix"],
)
def test_controller_bit_identical(clib, rng, kp):
    params = params_of(kp=kp)
    p_d, v_d, p = (rng.normal(0.0, 50.0, (N, 3)) for _ in range(3))
    v_cmd, e = cblocks.CBlocks(ROBOT, params).controller(p_d, v_d, p)
    block = pyblocks.controller_block(1e-3, kp=params["kp"])
    expected = py_rows(block, np.concatenate([p_d, v_d, p], 1), params)
    assert np.array_equal(np.concatenate([v_cmd, e], 1), expected)


# ------------------------------------------------------ disturbance, motor


DISTURBANCES = {
    "none": {},
    "paper": disturbance_params("paper", 3, 3),
    "differential": disturbance_params("differential", 3, 3),
    "random": {
        "dist_amplitude": [0.7, -1.3, 2.9],
        "dist_weights": [[1.0, 0.5, 0.0], [0.2, -1.0, 3.0], [1.0, 1.0, 0.25]],
        "dist_frequency": 2.3,
        "dist_phase": 0.4,
        "compensation": 0.5,
    },
}


@pytest.mark.parametrize("name", list(DISTURBANCES))
def test_disturbance_bit_identical(clib, rng, name):
    params = params_of(**DISTURBANCES[name])
    t = np.concatenate([[0.0], rng.uniform(0.0, 100.0, N)])
    got = cblocks.CBlocks(ROBOT, params).disturbance(t)
    expected = np.array([pyblocks.disturbance_vector(ROBOT, params, float(x)) for x in t])
    assert np.array_equal(got, expected)


def motor_inputs(rng, n=N):
    """Commands around the 5 mm/s limit and lengths at, inside and past both limits."""
    lo, hi = ROBOT.tendon_limits()
    cmd = rng.normal(0.0, 4.0, (n, 9))
    cmd[: n // 10] *= 10.0
    cmd[n // 10 : n // 5] = rng.choice([5.0, -5.0, 0.0, np.nextafter(5.0, 6)], (n // 10, 9))
    q = ROBOT.tendon_lengths(np.zeros(6)) + rng.normal(0.0, 1.0, (n, 9))
    choice = rng.integers(0, 5, (n, 9))
    q = np.where(choice == 0, lo, q)
    q = np.where(choice == 1, hi, q)
    q = np.where(choice == 2, hi + 0.5, q)
    q = np.where(choice == 3, lo - 0.5, q)
    return cmd, q


@pytest.mark.parametrize("saturation", ["clip", "scale"])
@pytest.mark.parametrize("hold", [True, False])
@pytest.mark.parametrize("name", list(DISTURBANCES))
def test_motor_bit_identical(clib, rng, saturation, hold, name):
    params = params_of(saturation=saturation, hold=hold, **DISTURBANCES[name])
    cmd, q = motor_inputs(rng, 1000)
    t = rng.uniform(0.0, 60.0, len(cmd))
    q_dot, omega, held = cblocks.CBlocks(ROBOT, params).motor(t, cmd, q)
    motor = {k: params[k] for k in pyblocks.BLOCK_PARAMS["motor"]}
    block = pyblocks.motor_block(ROBOT, 1e-3, **motor)
    expected = py_rows(block, np.concatenate([cmd, q], 1), params, t)
    assert np.array_equal(np.concatenate([q_dot, omega, held], 1), expected)
    if hold:  # held at both limits
        lo, hi = ROBOT.tendon_limits()
        assert (held.astype(bool) & (q >= hi)).any() and (held.astype(bool) & (q <= lo)).any()
    else:
        assert not held.any()


def test_motor_limits_are_the_plant_robot(clib, rng):
    """The motor holds at the plant's limits even when the controller's model differs."""
    plant = Robot(d=3.0, theta_max=2.0)
    params = params_of()
    blk = cblocks.CBlocks(plant, params, model_robot=ROBOT)
    lo, hi = plant.tendon_limits()
    q = np.where(np.arange(9) % 2 == 0, hi, lo)
    cmd = np.where(np.arange(9) % 2 == 0, 1.0, -1.0)
    q_dot, _, held = blk.motor(0.0, cmd, q)
    assert np.array_equal(held, np.ones(9)) and not q_dot.any()


# -------------------------------------------------------------- trajectory


def compare_trajectory(traj, t):
    p_d, v_d, status = cblocks.CBlocks(ROBOT, params_of(), traj).trajectory(t)
    assert not status.any()
    block = pyblocks.trajectory_block(traj, 1e-3)
    expected = np.array([block.outfcn(float(x), None, np.zeros(0), {}) for x in t])
    assert np.array_equal(np.concatenate([p_d, v_d], 1), expected)


@pytest.mark.parametrize("kind", ["circle", "spiral", "point"])
def test_analytic_trajectories_bit_identical(clib, rng, kind):
    t = np.concatenate([[0.0, 1e-3, 30.0], rng.uniform(0.0, 100.0, N)])
    for _ in range(5):
        radius, period, z = rng.uniform(1.0, 60.0), rng.uniform(0.5, 80.0), rng.uniform(-50, 150)
        if kind == "circle":
            traj = Circle(radius, period, z)
        elif kind == "spiral":
            traj = Spiral(radius, period, z, rng.uniform(-10.0, 10.0))
        else:
            traj = StaticPoint(tuple(rng.normal(0.0, 50.0, 3)))
        compare_trajectory(traj, t)


@pytest.mark.parametrize("n_points", [2, 3, 5, 40])
def test_waypoint_spline_bit_identical(clib, rng, n_points):
    for _ in range(4):
        times = np.cumsum(rng.uniform(0.05, 3.0, n_points)) - rng.uniform(0.0, 1.0)
        points = rng.normal(0.0, 50.0, (n_points, 3))
        t_end = times[-1]
        t = np.concatenate(
            [
                times,  # at every knot (the last interval closed)
                rng.uniform(times[0] - 1.0, t_end, 400),  # before the start: held
                [times[0] - 1e-12, np.nextafter(times[0], -1), np.nextafter(times[0], 1)],
                [np.nextafter(t_end, 0), t_end + 1e-10 * max(1.0, abs(t_end))],  # rounding
            ]
        )
        compare_trajectory(WaypointTrajectory(times, points), t)
        late = np.concatenate([t, t_end + rng.uniform(0.0, 10.0, 50)])
        compare_trajectory(WaypointTrajectory(times, points, end="hold"), late)


def test_waypoint_path_end_is_an_error_status(clib):
    traj = WaypointTrajectory([0.0, 1.0, 2.0], [[0, 0, 90], [10, 0, 90], [10, 10, 90]])
    t_end = 2.0
    inside, past = t_end + 1.9e-9, t_end + 2.1e-9  # covers: 1e-9 * max(1, t_end)
    p_d, v_d, status = cblocks.CBlocks(ROBOT, params_of(), traj).trajectory(
        [inside, past, 5.0, np.nan]
    )
    assert traj.covers(inside) and not traj.covers(past)
    assert list(status) == [0, -1, -1, -1]
    assert np.array_equal(p_d[0], traj.position(inside)) and not v_d[0].any()
    assert np.isnan(p_d[1:]).all()  # an error status, never a value that looks valid
    with pytest.raises(ParameterError, match="ends at"):
        traj.position(past)


def test_unsupported_trajectory_and_robot_are_refused():
    with pytest.raises(ParameterError, match="engine='fast'"):
        cblocks.CBlocks(ROBOT, params_of(), FunctionTrajectory(lambda t: (50.0, 0.0, 90.0)))
    with pytest.raises(ParameterError, match="3 segments of 3 tendons.*engine='fast'"):
        cblocks.CBlocks(Robot(segment_lengths=(50.0, 50.0)), params_of())
    with pytest.raises(ParameterError, match="3 segments of 3 tendons"):
        cblocks.CBlocks(ROBOT, params_of(), model_robot=Robot(tendons_per_segment=4))


@pytest.mark.parametrize("n", [6, 4, 3])
def test_python_dot_is_the_plain_sum_of_the_c_code(n):
    """block.dot is the plain left-to-right sum from 0.0 that blocks.c's dot_n does, not
    sum()'s compensated one (Python >= 3.12), which would give 1.0 here."""
    a = [1e16, 1.0, -1e16, 0.0, 0.0, 0.0][:n]
    assert pyblock.dot(a, [1.0] * n) == 0.0
    zero = pyblock.dot([-0.0] * n, [1.0] * n)
    assert zero == 0.0 and math.copysign(1.0, zero) == 1.0  # 0.0 + (-0.0) is +0.0
