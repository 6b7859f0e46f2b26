"""The C orientation tasks of fmu/orientation.c against the Python blocks of
tdcr_sys.task_blocks (and the kinematics of tdcr_sys.orientation, tdcr_sys.so3), on
thousands of random inputs (seeded) plus the edge cases, as test_c_blocks.py does for the
position task.

Bit-identical (np.array_equal) wherever C does the Python operations: the tip rotation and
angular Jacobian, the logarithm of SO(3) on both of its branches, the desired orientations,
the controller, the damped (Cholesky) and least-norm (Gram-Schmidt) branches of the task
pseudo-inverse and the IK on them.  The one exception is as for the position task: where
the task Jacobian loses rank without damping, Python calls numpy's pinv (LAPACK's SVD) and
C a one-sided Jacobi SVD, which agree within 1e-12 relative, or, where the singular values
kept reach down to sigma_r << sigma_max (near straight poses), within
1e-14 sigma_max / sigma_r relative: the round-off of either SVD in the smallest singular
vector, amplified by 1/sigma_r.  The test records which rows took that branch.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdcr_sys import blocks as pyblocks
from tdcr_sys import orientation, so3, task_blocks
from tdcr_sys.compiled import blocks as cblocks
from tdcr_sys.compiled import structs
from tdcr_sys.errors import ParameterError
from tdcr_sys.orientation_paths import OrientedWaypoints, PointAt, TurningPose
from tdcr_sys.parameters import loop_parameters, task_parameters, validate_task_params
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle, Spiral, StaticPoint, WaypointTrajectory, get_scenario

from .test_c_blocks import configurations, params_of

ROBOT = Robot()
N = 2000


def full_params(**kw) -> dict:
    """Validated loop parameters plus the task parameters (task removed)."""
    task = validate_task_params({k: v for k, v in kw.items() if k in task_parameters()})
    loop = params_of(**{k: v for k, v in kw.items() if k not in task_parameters()})
    out = {**loop, **{k: v for k, v in task_parameters().items() if k != "task"}, **task}
    out.pop("task", None)
    return out


@pytest.fixture
def rng():
    return np.random.default_rng(20270102)


# ----------------------------------------------------------------- kinematics


def test_pose_chain_bit_identical(clib, rng):
    psi = configurations(rng)
    rot, tip, jac, ang = cblocks.pose_chain(ROBOT, psi)
    expected = [orientation.pose_and_jacobians(ROBOT, p) for p in psi]
    for i, got in enumerate((rot, tip, jac, ang)):
        assert np.array_equal(got, np.array([e[i] for e in expected]))
    # the plant's rotation output
    assert np.array_equal(cblocks.tip_rotation(ROBOT, psi), rot)
    other = Robot(segment_lengths=(40.0, 55.5, 61.0), d=3.3)
    r2, t2, j2, a2 = cblocks.pose_chain(other, psi[:300])
    assert np.array_equal(a2, np.array([orientation.angular_jacobian(other, p) for p in psi[:300]]))


def test_rotation_log_bit_identical_on_both_branches(clib, rng):
    axes = rng.normal(size=(N, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate(
        [
            rng.uniform(0.0, math.pi, N // 2),
            math.pi - 10.0 ** -rng.uniform(0, 16, N // 4),  # the symmetric branch
            10.0 ** -rng.uniform(0, 16, N // 4),
        ]
    )
    mats = Rotation.from_rotvec(axes * angles[:, None]).as_matrix()
    mats[0] = np.eye(3)
    mats[1] = np.diag([1.0, -1.0, -1.0])  # exactly pi
    expected = np.array([so3._log(tuple(map(tuple, m))) for m in mats])
    assert np.array_equal(cblocks.rotation_log(mats), expected)


# --------------------------------------------------------- trajectories


ORIENTED = {
    "point-at-circle": PointAt(Circle(), (0.0, 0.0, 250.0)),
    "point-at-spiral": PointAt(Spiral(), (20.0, -30.0, 400.0)),
    "point-at-point": PointAt(StaticPoint((30.0, 10.0, 100.0)), (0.0, 0.0, 200.0)),
    "turning-pose": get_scenario("pose-circle").trajectory,
    "turning-other": TurningPose(
        Spiral(), Rotation.from_rotvec([0.3, -1.0, 0.2]).as_matrix(), -0.7
    ),
}


def waypoints(rng, end="error"):
    t = np.cumsum(rng.uniform(0.1, 2.0, 12))
    pts = rng.normal(0.0, 40.0, (12, 3))
    dirs = np.c_[0.3 * np.sin(t), 0.3 * np.cos(t), 1.0 + 0 * t]
    return OrientedWaypoints(WaypointTrajectory(t, pts, end=end), directions=dirs)


def compare_orientation(traj, task, t):
    blk = cblocks.CBlocks(ROBOT, full_params(), traj, task=task)
    orient, w_d, status = blk.orientation(t)
    p_d, v_d, status_p = blk.trajectory(t)
    assert not status.any() and not status_p.any()
    py = pyblocks.trajectory_block(traj, 1e-3, task=task)
    expected = np.array([py.outfcn(float(x), None, np.zeros(0), {}) for x in t])
    assert np.array_equal(np.concatenate([p_d, v_d, orient, w_d], 1), expected)


@pytest.mark.parametrize("name", list(ORIENTED))
def test_desired_orientations_bit_identical(clib, rng, name):
    traj = ORIENTED[name]
    t = np.concatenate([[0.0, 1e-3, 30.0], rng.uniform(0.0, 60.0, N)])
    compare_orientation(traj, "pointing", t)
    if traj.orientation == "rotation":
        compare_orientation(traj, "pose", t)


def test_waypoint_directions_bit_identical(clib, rng):
    traj = waypoints(rng)
    times = np.array(traj.path.times)
    t = np.concatenate([times, rng.uniform(times[0] - 1.0, times[-1], 500)])
    compare_orientation(traj, "pointing", t)
    held = waypoints(np.random.default_rng(1), end="hold")
    compare_orientation(held, "pointing", np.concatenate([t, times[-1] + rng.uniform(0, 5, 50)]))


def test_orientation_error_statuses(clib):
    traj = waypoints(np.random.default_rng(2))
    blk = cblocks.CBlocks(ROBOT, full_params(), traj, task="pointing")
    _, w_d, status = blk.orientation([traj.duration, traj.duration + 1.0, np.nan])
    assert list(status) == [0, -1, -1] and np.isnan(w_d[1:]).all()
    through = PointAt(Circle(), (50.0, 0.0, 90.0))  # the path passes its target at t = 0
    _, _, status = cblocks.CBlocks(ROBOT, full_params(), through, task="pointing").orientation(0.0)
    assert status == -1


def test_quaternion_waypoints_need_the_python_engine():
    path = WaypointTrajectory([0.0, 1.0, 2.0], [[0, 0, 90], [10, 0, 90], [10, 10, 90]])
    quat = OrientedWaypoints(path, quaternions=[[1, 0, 0, 0], [1, 0.1, 0, 0], [1, 0, 0.1, 0]])
    with pytest.raises(ParameterError, match="engine='fast'"):
        cblocks.CBlocks(ROBOT, full_params(), quat, task="pose")


# ------------------------------------------------------------ controller


@pytest.mark.parametrize("ko", [30.0, 0.0, [[10.0, 1.0, -2.0], [1.0, 20.0, 0.5], [-2.0, 0.5, 5.0]]])
@pytest.mark.parametrize("task", ["pointing", "pose"])
def test_task_controller_bit_identical(clib, rng, task, ko):
    p = full_params(ko=ko, kp=[[9.0, 0, 1.0], [0, 30.0, 0], [1.0, 0, 4.0]])
    n = 1000
    p_d, v_d, w_d, tip = (rng.normal(0.0, 50.0, (n, 3)) for _ in range(4))
    rot = Rotation.random(n, random_state=5).as_matrix()
    rot_d = Rotation.from_rotvec(rng.normal(size=(n, 3)) * 1.2) * Rotation.from_matrix(rot)
    rot_d = rot_d.as_matrix()
    rot_d[:100] = rot[:100]  # no error
    rot_d[100:200] = (
        Rotation.from_rotvec(rng.normal(size=(100, 3)) * 0 + [0, 0, math.pi - 1e-9])
        * Rotation.from_matrix(rot[100:200])
    ).as_matrix()  # near a half turn
    orient = rot_d[:, :, 2] if task == "pointing" else rot_d.reshape(n, 9)
    got = cblocks.CBlocks(ROBOT, p, task=task).task_controller(
        p_d, v_d, orient, w_d, tip, rot.reshape(n, 9)
    )
    block = pyblocks.controller_block(1e-3, task=task)
    u = np.concatenate([p_d, v_d, orient, w_d, tip, rot.reshape(n, 9)], 1)
    expected = np.array([block.outfcn(0.0, None, row, p) for row in u])
    assert np.array_equal(np.concatenate(got, 1), expected)


# ------------------------------------------------------------------- IK


def compare_task_inverse(jac, w, damping, adaptive, pinv_calls):
    expected, fallback = [], []
    for j, x in zip(jac, w):
        before = len(pinv_calls)
        expected.append(task_blocks.task_inverse_apply(j.tolist(), x.tolist(), damping, adaptive))
        fallback.append(len(pinv_calls) > before)
    expected, fallback = np.array(expected), np.array(fallback)
    got = cblocks.task_inverse_apply(jac, w, damping, adaptive)
    assert np.array_equal(got[~fallback], expected[~fallback])
    scale = np.maximum(np.linalg.norm(expected[fallback], axis=1, keepdims=True), 1e-300)
    assert np.all(np.abs(got[fallback] - expected[fallback]) <= 1e-12 * scale)
    return fallback


@pytest.mark.parametrize("k", [3, 5, 6])
def test_task_inverse_bit_identical_on_every_branch(clib, rng, pinv_calls, k):
    n = 1000
    jac = rng.normal(size=(n, k, 6)) * rng.uniform(1e-2, 1e2, (n, 1, 1))
    jac[: n // 4, -1] = jac[: n // 4, 0] - 2.0 * jac[: n // 4, 1]  # rank lost
    jac[n // 4 : n // 2, -1] = jac[n // 4 : n // 2, 0] + 1e-7 * rng.normal(size=(n // 4, 6))
    w = rng.normal(size=(n, k))
    # least norm (and the pinv fallback where the rank is lost)
    fallback = compare_task_inverse(jac, w, 0.0, 0.0, pinv_calls)
    assert fallback[: n // 4].all() and not fallback[n // 2 :].any()
    # constant and adaptive damping: the Cholesky branch, never a fallback
    for damping, adaptive in ((0.5, 0.0), (0.0, 5.0), (0.2, 50.0), (1e-9, 0.0)):
        fallback = compare_task_inverse(jac, w, damping, adaptive, pinv_calls)
        assert not fallback.any() or damping == 1e-9  # a negligible damping is none


def test_jacobi_svd_of_k_rows_is_numpy_pinv(clib, rng):
    for k in (1, 4, 5, 6):
        jac = rng.normal(size=(300, k, 6))
        jac[:100, -1] = 0.0
        w = rng.normal(size=(300, k))
        expected = np.array([np.linalg.pinv(j, rcond=1e-10) @ x for j, x in zip(jac, w)])
        norm = np.array([np.linalg.norm(np.linalg.pinv(j, rcond=1e-10), 2) for j in jac])
        got = cblocks.pinv_svd_rows_apply(jac, w)
        assert np.all(np.abs(got - expected) <= 1e-12 * (norm * np.linalg.norm(w, axis=1))[:, None])


def task_jacobian(psi, task, weight):
    """The IK's task Jacobian, written out: J on L J_w (pose) or on L [x_t y_t]^T J_w."""
    rot, _, jac, ang = orientation.pose_and_jacobians(ROBOT, psi)
    axes = np.eye(3) if task == "pose" else rot[:, :2].T
    return np.vstack([jac, weight * axes @ ang])


IK_CASES = [
    {},
    {"adaptive_damping": 0.0},
    {"adaptive_damping": 0.0, "damping": 0.5},
    {"adaptive_damping": 20.0, "orientation_weight": 60.0},
    {"objective": "min-bending", "psi0": [0.5, 1.0, 0.2, -1.0, 0.7, 0.0], "k0": 0.7},
    {"k0": 0.0, "adaptive_damping": 0.0},
]


@pytest.mark.parametrize("kw", IK_CASES, ids=lambda kw: ",".join(kw) or "defaults")
@pytest.mark.parametrize("task", ["pointing", "pose"])
def test_task_ik_equals_python(clib, rng, pinv_calls, task, kw):
    p = full_params(**kw)
    psi = configurations(rng)
    v = rng.normal(0.0, 10.0, (len(psi), 3))
    w = rng.normal(0.0, 0.3, (len(psi), 3))
    block = pyblocks.ik_block(ROBOT, 1e-3, task=task)
    expected, fallback = [], []
    for a, b, c in zip(v, w, psi):
        before = len(pinv_calls)
        expected.append(block.outfcn(0.0, None, np.concatenate([a, b, c]), p))
        fallback.append(len(pinv_calls) > before)
    expected, fallback = np.array(expected), np.array(fallback)
    got = cblocks.CBlocks(ROBOT, p, task=task).task_ik(v, w, psi)
    assert np.array_equal(got[~fallback], expected[~fallback])
    # Two SVDs agree on J# t to eps sigma_max / sigma_r relative, sigma_r the smallest
    # singular value kept (above 1e-10 sigma_max): near straight poses the task Jacobian
    # keeps values of 1e-8 sigma_max, and the result (up to 1e5 rad/s) carries that.
    weight = p["orientation_weight"] or ROBOT.total_length
    for g, e, x in zip(got[fallback], expected[fallback], psi[fallback]):
        sv = np.linalg.svd(task_jacobian(x, task, weight), compute_uv=False)
        kept = sv[sv > 1e-10 * sv[0]]
        tol = max(1e-12, 1e-14 * sv[0] / kept[-1]) * max(np.linalg.norm(e), 1e-300)
        assert np.abs(g - e).max() <= tol
    undamped = kw.get("adaptive_damping", 1.0) == 0.0 and not kw.get("damping")
    assert fallback.any() == undamped  # the straight rows lose rank


def test_task_structs_carry_the_python_numbers():
    tp = structs.task_params({"ko": [[1.0, 2, 0], [2, 5, 0], [0, 0, 1]]}, "pointing", ROBOT)
    assert tp.task == 1 and tp.ko_scalar == 0 and list(tp.ko)[:3] == [1.0, 2.0, 0.0]
    assert tp.orientation_weight == ROBOT.total_length  # None: the model's length
    tp = structs.task_params({"orientation_weight": 75.0, "kp": 3.0}, "pose", ROBOT)
    assert tp.task == 2 and tp.ko_scalar == 1 and tp.ko[0] == 30.0 and tp.orientation_weight == 75.0
    assert set(structs.task_parameters()) - set(loop_parameters()) == set(task_parameters())
