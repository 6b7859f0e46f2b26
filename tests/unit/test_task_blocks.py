"""The blocks of the orientation tasks (tdcr_sys.task_blocks, through the factories of
tdcr_sys.blocks) against independent references: scipy's Rotation for the errors, numpy's
SVD for the pseudo-inverses and the singular-value bound, finite differences (through
tdcr_sys.orientation, itself tested against them) for the task velocities, and scipy's
least_squares on the forward kinematics for the converged pose.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from tdcr_sys import block, blocks, orientation
from tdcr_sys.errors import ParameterError
from tdcr_sys.orientation_paths import PointAt, TurningPose
from tdcr_sys.parameters import (
    TASK_PARAMS,
    loop_parameters,
    task_parameters,
    validate_params,
    validate_task_params,
)
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle, get_scenario
from tdcr_sys.so3 import swing_rotation
from tdcr_sys.task_blocks import _cholesky, _smallest_singular_squared, task_inverse_apply

ROBOT = Robot()


def params(**kw) -> dict:
    """Every loop and task parameter with its default (task removed), overridden by kw."""
    full = {**loop_parameters(), **task_parameters(), **kw}
    full.pop("task")
    return full


def out(block, u, p, t=0.0):
    return np.array(block.outfcn(t, None, np.asarray(u, dtype=float), p))


def rotmat(v):
    return Rotation.from_rotvec(v).as_matrix()


# -------------------------------------------------------------- signals


def test_signal_names_of_the_orientation_tasks():
    traj = get_scenario("pose-circle").trajectory
    for task, sig, size in (("pointing", "dir_d", 3), ("pose", "rot_d", 9)):
        tr = blocks.trajectory_block(traj, 1e-3, task=task)
        assert tr.output_labels == (
            blocks.signal("p_d", 3)
            + blocks.signal("v_d", 3)
            + blocks.signal(sig, size)
            + blocks.signal("w_d", 3)
        )
        ctrl = blocks.controller_block(1e-3, task=task)
        assert ctrl.input_labels == (
            blocks.signal("p_d", 3)
            + blocks.signal("v_d", 3)
            + blocks.signal(sig, size)
            + blocks.signal("w_d", 3)
            + blocks.signal("p", 3)
            + blocks.signal("rot", 9)
        )
        assert ctrl.output_labels == (
            blocks.signal("v_cmd", 3)
            + blocks.signal("e", 3)
            + blocks.signal("w_cmd", 3)
            + blocks.signal("e_o", 3)
        )
        ik = blocks.ik_block(ROBOT, 1e-3, task=task)
        assert ik.input_labels == (
            blocks.signal("v_cmd", 3) + blocks.signal("w_cmd", 3) + blocks.signal("psi", 6)
        )
        assert ik.output_labels == blocks.signal("psi_dot", 6)
    plant = blocks.plant_block(ROBOT, 1e-3, orientation=True)
    assert plant.output_labels[-9:] == blocks.signal("rot", 9)
    assert blocks.plant_block(ROBOT, 1e-3).output_labels == plant.output_labels[:-9]


def test_trajectory_block_outputs_the_paths_orientation():
    pointing = get_scenario("pointing-circle").trajectory
    pose = get_scenario("pose-circle").trajectory
    for t in (0.0, 3.3, 17.0):
        y = out(blocks.trajectory_block(pointing, task="pointing"), [], {}, t)
        assert np.array_equal(
            y,
            [
                *pointing.position(t),
                *pointing.velocity(t),
                *pointing.direction(t),
                *pointing.angular_velocity(t),
            ],
        )
        y = out(blocks.trajectory_block(pose, task="pose"), [], {}, t)
        assert np.array_equal(y[6:15], np.array(pose.rotation(t)).ravel())
        y = out(blocks.trajectory_block(pose, task="pointing"), [], {}, t)
        assert np.array_equal(y[6:9], pose.direction(t))


# ----------------------------------------------------------- controller


def test_pose_controller_error_is_the_rotation_vector_of_rd_rt():
    rng = np.random.default_rng(3)
    ko = [[20.0, 1.0, 0.0], [1.0, 25.0, -2.0], [0.0, -2.0, 10.0]]
    for gain in (12.0, ko):
        blk = blocks.controller_block(1e-3, task="pose")
        p = params(ko=validate_task_params({"ko": gain})["ko"], kp=7.0)
        for _ in range(20):
            r = rotmat(rng.normal(size=3))
            rd = rotmat(rng.normal(size=3) * 0.9) @ r
            p_d, v_d, w_d, tip = rng.normal(size=(4, 3))
            y = out(blk, [*p_d, *v_d, *rd.ravel(), *w_d, *tip, *r.ravel()], p)
            e_o = Rotation.from_matrix(rd @ r.T).as_rotvec()
            assert np.allclose(y[9:12], e_o, atol=1e-12)
            assert np.allclose(
                y[6:9],
                w_d + np.asarray(gain) @ e_o if np.ndim(gain) else w_d + gain * e_o,
                atol=1e-12,
            )
            assert np.allclose(y[:3], v_d + 7.0 * (p_d - tip)) and np.allclose(y[3:6], p_d - tip)


def test_pointing_controller_error_is_the_cross_product():
    rng = np.random.default_rng(4)
    blk = blocks.controller_block(1e-3, task="pointing")
    for _ in range(20):
        r = rotmat(rng.normal(size=3))
        d_d = rng.normal(size=3)
        d_d /= np.linalg.norm(d_d)
        w_d = rng.normal(size=3)
        y = out(blk, [0, 0, 0, 0, 0, 0, *d_d, *w_d, 0, 0, 0, *r.ravel()], params())
        assert np.array_equal(y[9:12], np.cross(r[:, 2], d_d))
        assert np.allclose(y[6:9], w_d + TASK_PARAMS["controller"]["ko"] * y[9:12])


# ------------------------------------------------------- pseudo-inverse


def test_task_inverse_is_the_pseudo_inverse_without_damping():
    rng = np.random.default_rng(5)
    for k in (3, 5, 6):
        for _ in range(50):
            jac = rng.normal(size=(k, 6)) * rng.uniform(0.1, 100.0)
            w = rng.normal(size=k)
            got = task_inverse_apply(jac.tolist(), w.tolist())
            assert np.allclose(got, np.linalg.pinv(jac) @ w, rtol=1e-10, atol=1e-12)
        rank_lost = rng.normal(size=(k, 6))
        rank_lost[-1] = rank_lost[0] - rank_lost[1]
        w = rng.normal(size=k)
        got = task_inverse_apply(rank_lost.tolist(), w.tolist())
        assert np.allclose(got, np.linalg.pinv(rank_lost, rcond=1e-10) @ w, atol=1e-10)


def test_singular_value_bound_and_adaptive_damping():
    """1/trace((J J^T)^-1) lies in [sigma_min^2 / k, sigma_min^2]; the damped solution is the
    damped least squares of lambda^2 = adaptive^2 - that bound where it is below adaptive^2."""
    rng = np.random.default_rng(6)
    for k in (5, 6):
        for scale in (1e-4, 1e-2, 1.0, 10.0):
            jac = rng.normal(size=(k, 6)) * 20.0
            jac[-1] = jac[0] + scale * rng.normal(size=6)  # nearly dependent rows
            a = jac @ jac.T
            s2 = _smallest_singular_squared(_cholesky(a.tolist(), 0.0))
            sv = np.linalg.svd(jac, compute_uv=False)
            smin2 = sv[-1] ** 2
            # the Cholesky factor of J J^T carries round-off of eps cond(J J^T)
            tol = 1e-15 * (sv[0] / sv[-1]) ** 2
            assert smin2 / k * (1 - tol) <= s2 <= smin2 * (1 + tol)
            w = rng.normal(size=k)
            adaptive, damping = 5.0, 0.3
            lam2 = damping**2 + max(0.0, adaptive**2 - s2)
            want = jac.T @ np.linalg.solve(a + lam2 * np.eye(k), w)
            got = task_inverse_apply(jac.tolist(), w.tolist(), damping, adaptive)
            assert np.allclose(got, want, rtol=1e-9, atol=1e-12)
    # far from singular, the adaptive damping is off: the exact least-norm solution
    jac = np.diag([30.0, 40.0, 50.0, 60.0, 70.0]) @ np.eye(5, 6)
    w = rng.normal(size=5)
    assert np.allclose(
        task_inverse_apply(jac.tolist(), w.tolist(), 0.0, 5.0), np.linalg.pinv(jac) @ w
    )


# ------------------------------------------------------------------- IK


def task_rows(psi, task, weight):
    """The task Jacobian and the task velocity's map from (v, w), written out for the test."""
    rot, _, jac, ang = orientation.pose_and_jacobians(ROBOT, psi)
    if task == "pose":
        return np.vstack([jac, weight * ang]), np.eye(3)
    axes = rot[:, :2].T
    return np.vstack([jac, weight * axes @ ang]), axes


@pytest.mark.parametrize("task", ["pointing", "pose"])
def test_ik_realises_the_commanded_task_velocity(task):
    """Away from singularities (adaptive damping off there) J psi_dot = [v_cmd; L P w_cmd]."""
    rng = np.random.default_rng(8)
    blk = blocks.ik_block(ROBOT, 1e-3, task=task)
    p = params(k0=1.3)
    checked = 0
    for _ in range(200):
        psi = rng.uniform(-3, 3, 6)
        psi[0::2] = rng.uniform(0.5, 2.5, 3)
        jac, axes = task_rows(psi, task, ROBOT.total_length)
        if np.linalg.svd(jac, compute_uv=False)[-1] < 10.0:
            continue
        checked += 1
        v, w = rng.normal(size=3) * 10.0, rng.normal(size=3) * 0.2
        psi_dot = out(blk, [*v, *w, *psi], p)
        target = np.concatenate([v, ROBOT.total_length * axes @ w])
        assert np.allclose(jac @ psi_dot, target, rtol=1e-9, atol=1e-9)
        if task == "pointing":
            # the redundant motion is the null-space pull, as in the position task
            z = block.null_target(psi.tolist(), p)
            null = np.eye(6) - np.linalg.pinv(jac) @ jac
            assert np.allclose(null @ psi_dot, 1.3 * null @ z, atol=1e-9)
    assert checked > 50


def test_pose_ik_has_no_null_space_term():
    blk = blocks.ik_block(ROBOT, 1e-3, task="pose")
    u = [1.0, -2.0, 0.5, 0.1, 0.0, -0.2, 0.7, 0.2, 1.9, -1.0, 1.2, 2.5]
    assert np.array_equal(out(blk, u, params(k0=0.0)), out(blk, u, params(k0=5.0, psi0=[1.0] * 6)))


def test_pose_ik_converges_to_the_pose_scipy_finds():
    """Iterate the pose task's controller and IK with a fixed target (psi += dt psi_dot) to
    convergence; the pose reached is the target pose, which scipy's least squares on the
    forward kinematics also reaches from its own start."""
    p_target = np.array([50.0, 0.0, 90.0])
    c = np.array([0.0, 0.0, 250.0])
    r_target = swing_rotation((c - p_target) / np.linalg.norm(c - p_target))

    def residual(x):
        t = ROBOT.forward(x)
        e_o = Rotation.from_matrix(r_target @ t[:3, :3].T).as_rotvec()
        return np.concatenate([(t[:3, 3] - p_target) / ROBOT.total_length, e_o])

    lo, hi = np.tile([0.0, -np.inf], 3), np.tile([math.pi, np.inf], 3)
    rng = np.random.default_rng(10)
    for _ in range(50):  # seeded random starts until one reaches the target
        x0 = np.r_[rng.uniform(0.1, 3.0, 3), rng.uniform(-3, 3, 3)][[0, 3, 1, 4, 2, 5]]
        ref = least_squares(residual, x0, bounds=(lo, hi), xtol=1e-15, ftol=1e-15)
        if np.abs(residual(ref.x)).max() < 1e-12:
            break
    assert np.abs(residual(ref.x)).max() < 1e-12  # the target is reachable

    ctrl = blocks.controller_block(1e-3, task="pose")
    ik = blocks.ik_block(ROBOT, 1e-3, task="pose")
    p = params()
    psi, dt = np.array([0.3, 0.2, 0.3, 1.0, 0.2, 2.0]), 1e-3
    zeros = [0.0] * 3
    for _ in range(20000):
        t = ROBOT.forward(psi)
        y = out(
            ctrl, [*p_target, *zeros, *r_target.ravel(), *zeros, *t[:3, 3], *t[:3, :3].ravel()], p
        )
        if np.linalg.norm(y[3:6]) < 1e-11 and np.linalg.norm(y[9:12]) < 1e-13:
            break
        psi = psi + dt * out(ik, [*y[0:3], *y[6:9], *psi], p)
    reached = ROBOT.forward(psi)
    scipy_pose = ROBOT.forward(ref.x)
    assert np.abs(reached[:3, 3] - scipy_pose[:3, 3]).max() < 1e-9  # mm
    assert (
        np.linalg.norm(Rotation.from_matrix(reached[:3, :3] @ scipy_pose[:3, :3].T).as_rotvec())
        < 1e-11
    )


def test_plant_with_orientation_outputs_the_tip_rotation():
    rng = np.random.default_rng(9)
    plain = blocks.plant_block(ROBOT, 1e-3)
    full = blocks.plant_block(ROBOT, 1e-3, orientation=True)
    for _ in range(20):
        psi = rng.uniform(0.0, 2.0, 6)
        q = ROBOT.tendon_lengths(psi)
        y = np.array(full.outfcn(0.0, q, None, {}))
        assert np.array_equal(y[:-9], plain.outfcn(0.0, q, None, {}))
        assert np.array_equal(y[-9:], orientation.tip_rotation(ROBOT, y[3:9]).ravel())


# ------------------------------------------------------------- refusals


def test_bad_tasks_and_task_parameters_are_refused():
    with pytest.raises(ParameterError, match="task"):
        blocks.controller_block(1e-3, task="orientation")
    with pytest.raises(ParameterError, match="needs a trajectory with a desired rotation"):
        blocks.trajectory_block(PointAt(Circle()), task="pose")
    with pytest.raises(ParameterError, match="direction or rotation"):
        blocks.trajectory_block(Circle(), task="pointing")
    with pytest.raises(ParameterError, match="orientation tasks"):
        blocks.ik_block(ROBOT, 1e-3, orientation_weight=100.0)
    with pytest.raises(ParameterError, match="unknown IK task parameter"):
        blocks.ik_block(ROBOT, 1e-3, task="pose", ko=3.0)
    # a pose trajectory serves both orientation tasks
    pose = TurningPose(Circle(), np.eye(3), 0.0)
    assert blocks.trajectory_block(pose, task="pointing").noutputs == 12


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"task": "orientation"}, "task"),
        ({"ko": -1.0}, "ko must be >= 0"),
        ({"ko": [[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]]}, "ko must be positive semidefinite"),
        ({"orientation_weight": 0.0}, "orientation_weight"),
        ({"orientation_weight": math.inf}, "finite"),
        ({"adaptive_damping": -0.1}, "adaptive_damping"),
        ({"kO": 3.0}, "unknown task parameter"),
    ],
)
def test_task_parameter_validation(kw, match):
    with pytest.raises(ParameterError, match=match):
        validate_task_params(kw)


def test_task_parameters_are_loop_parameters_of_the_orientation_tasks_only():
    """The position task's parameter set is the paper loop's; validate_params checks the task
    names by validate_task_params."""
    assert set(task_parameters()) == {"task", "ko", "orientation_weight", "adaptive_damping"}
    assert not set(task_parameters()) & set(loop_parameters())
    assert set(loop_parameters("pointing")) == set(loop_parameters()) | (
        set(task_parameters()) - {"task"}
    )
    assert validate_params({"task": "pointing", "ko": 2}, ROBOT) == {"task": "pointing", "ko": 2.0}
    with pytest.raises(ParameterError, match="task"):
        validate_params({"task": "orientation"}, ROBOT)
    with pytest.raises(ParameterError, match="ko"):
        validate_params({"ko": -1.0}, ROBOT)
    assert validate_task_params({"task": "pose", "ko": 3, "orientation_weight": 90}) == {
        "task": "pose",
        "ko": 3.0,
        "orientation_weight": 90.0,
    }
