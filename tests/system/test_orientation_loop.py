"""The orientation tasks in closed loop: the blocks of tdcr_sys.task_blocks wired by signal
name with ct.interconnect by hand, and tdcr_sys.loop.closed_loop(task=...) against it.

The errors are measured here from the loop's signals, not read off the controller: the
angle between the plant's measured tip direction (the third column of ``rot``) and the
trajectory's ``dir_d``, and the angle of ``R_d R^T`` by scipy's logarithm.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdcr_sys import blocks
from tdcr_sys.loop import LoopEvaluator, closed_loop
from tdcr_sys.parameters import BLOCK_PARAMS, loop_parameters, task_parameters
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import get_scenario

pytestmark = pytest.mark.xdist_group("orientation_loop")

ROBOT = Robot()
DT = 1e-3
DURATION = 10.0
SCENARIOS = {"pointing": "pointing-circle", "pose": "pose-circle"}


def orientation_loop(task: str, dt: float = DT, **kw):
    """The loop of Fig. 3 for an orientation task.

    Outputs p, p_d, e, e_o, dir_d or rot_d, rot, omega, hold, q (indexed names).
    """
    scen = get_scenario(SCENARIOS[task])
    full = {**loop_parameters(), **task_parameters(), "dist_frequency": scen.dist_frequency, **kw}
    full.pop("task")
    syslist = [
        blocks.trajectory_block(scen.trajectory, dt, task=task),
        blocks.controller_block(dt, kp=full["kp"], task=task, ko=full["ko"]),
        blocks.ik_block(
            ROBOT,
            dt,
            k0=full["k0"],
            psi0=full["psi0"],
            damping=full["damping"],
            objective=full["objective"],
            task=task,
            orientation_weight=full["orientation_weight"],
            adaptive_damping=full["adaptive_damping"],
        ),
        blocks.tendon_map_block(ROBOT, dt),
        blocks.motor_block(ROBOT, dt, **{k: full[k] for k in BLOCK_PARAMS["motor"]}),
        blocks.plant_block(ROBOT, dt, orientation=True),
    ]
    desired = ("dir_d", 3) if task == "pointing" else ("rot_d", 9)
    outlist = []
    sigs = (("p", 3), ("p_d", 3), ("e", 3), ("e_o", 3), desired, ("rot", 9))
    for sig, n in sigs + (("omega", 9), ("hold", 9), ("q", 9)):
        outlist += blocks.signal(sig, n)
    return ct.interconnect(
        syslist, inplist=[], outlist=outlist, outputs=outlist, params=full, dt=dt
    )


def angle_error_deg(task: str, y: np.ndarray) -> np.ndarray:
    """The orientation error of each row of outputs, deg."""
    rot = y[:, -36:-27].reshape(-1, 3, 3)
    if task == "pointing":
        d, d_d = rot[:, :, 2], y[:, 12:15]
        cross = np.linalg.norm(np.cross(d, d_d), axis=1)
        return np.degrees(np.arctan2(cross, np.sum(d * d_d, axis=1)))
    rot_d = y[:, 12:21].reshape(-1, 3, 3)
    return np.degrees(
        np.linalg.norm(Rotation.from_matrix(rot_d @ rot.transpose(0, 2, 1)).as_rotvec(), axis=1)
    )


def settled_by(values: np.ndarray, tol: float) -> float:
    """The first time after which ``values`` stays below ``tol``, s."""
    bad = np.nonzero(values >= tol)[0]
    return 0.0 if bad.size == 0 else (bad[-1] + 1) * DT


@pytest.fixture(scope="module", params=list(SCENARIOS))
def run(request):
    task = request.param
    sys = orientation_loop(task)
    ev = LoopEvaluator(sys)
    x = ROBOT.tendon_lengths(np.zeros(6))
    rows = []
    for i in range(int(round(DURATION / DT)) + 1):
        y, x = ev.step(i * DT, x)
        rows.append(y)
    return task, np.array(rows)


@pytest.mark.parametrize("task", list(SCENARIOS))
def test_signal_flow_evaluation_equals_python_control(task):
    """The loop's one-pass evaluation equals ct.input_output_response bit for bit (50 steps)."""
    sys = orientation_loop(task)
    x0 = ROBOT.tendon_lengths(np.full(6, 1e-3))
    t = np.arange(50) * DT
    resp = ct.input_output_response(sys, t, 0.0, x0)
    ev = LoopEvaluator(sys)
    x, mine = x0, []
    for i in range(50):
        y, x = ev.step(i * DT, x)
        mine.append(y)
    assert np.array_equal(np.array(mine).T, resp.outputs)


@pytest.mark.parametrize("task", list(SCENARIOS))
def test_closed_loop_of_the_task_is_the_hand_wired_loop(task):
    """closed_loop(task=...) steps as the loop wired here, bit for bit (500 steps from a bent
    start), and outputs the same signals (its own order: the position loop's, then e_o, rot
    and the desired orientation)."""
    mine = orientation_loop(task)
    loop = closed_loop(SCENARIOS[task], dt=DT, task=task)
    assert set(loop.output_labels) - set(mine.output_labels) >= {"psi[0]", "q_dot[0]"}
    assert set(mine.output_labels) <= set(loop.output_labels)
    assert loop.output_labels[-(12 + (3 if task == "pointing" else 9)) :][0] == "e_o[0]"
    ev_a, ev_b = LoopEvaluator(mine), LoopEvaluator(loop)
    rows = [loop.output_labels.index(lab) for lab in mine.output_labels]
    x = xb = ROBOT.tendon_lengths(np.array([0.3, 0.2, 0.25, 1.0, 0.1, 2.0]))
    for i in range(500):
        ya, x = ev_a.step(i * DT, x)
        yb, xb = ev_b.step(i * DT, xb)
        assert np.array_equal(ya, yb[rows])
    assert np.array_equal(x, xb)


def test_position_and_orientation_settle(run):
    """|e| < 1 mm and the orientation error < 1 deg by 3 s from the straight start, and both
    for the rest of the run."""
    task, y = run
    pos = np.linalg.norm(y[:, 6:9], axis=1)
    ang = angle_error_deg(task, y)
    assert pos[0] > 70.0 and ang[0] > 10.0  # a real initial error
    assert settled_by(pos, 1.0) < 3.0
    assert settled_by(ang, 1.0) < 3.0
    late = slice(int(5.0 / DT), None)
    assert pos[late].max() < 0.05 and ang[late].max() < 0.05


def test_the_controllers_error_is_the_measured_one(run):
    """|e_o| is sin(angle) for pointing and the angle itself (rad) for the pose."""
    task, y = run
    ang = np.radians(angle_error_deg(task, y))
    e_o = np.linalg.norm(y[:, 9:12], axis=1)
    assert np.allclose(e_o, np.sin(ang) if task == "pointing" else ang, atol=1e-9)


def test_tendons_stay_within_their_limits(run):
    _, y = run
    lo, hi = ROBOT.tendon_limits()
    q = y[:, -9:]
    slack = DT * 5.0  # one step of the motor at its limit
    assert np.all(q >= lo - slack) and np.all(q <= hi + slack)
