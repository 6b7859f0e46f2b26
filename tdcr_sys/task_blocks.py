"""The blocks of the orientation tasks: trajectory, controller and IK with the tip orientation.

:func:`tdcr_sys.blocks.trajectory_block`, :func:`~tdcr_sys.blocks.controller_block`
and :func:`~tdcr_sys.blocks.ik_block` build these for ``task="pointing"``
(tip position and direction: 5 task variables, 1 redundant) and
``task="pose"`` (tip position and rotation: 6, none redundant);
:func:`~tdcr_sys.blocks.plant_block` with ``orientation=True`` adds the
measured tip rotation (:func:`~tdcr_sys.blocks.plant_outputs`).  Signals
(docs/model.md, "Orientation tasks"):

=============  ===================================  =================================
block          inputs                               outputs
=============  ===================================  =================================
trajectory     --                                   p_d, v_d, dir_d[0..2] (pointing)
                                                    or rot_d[0..8] (pose), w_d[0..2]
controller     p_d, v_d, dir_d or rot_d, w_d,       v_cmd, e, w_cmd[0..2], e_o[0..2]
               p, rot
ik             v_cmd, w_cmd, psi                    psi_dot[0..5]
plant          q_dot                                p, psi, q, rot[0..8]
=============  ===================================  =================================

Rotations travel row-major (``rot[3 i + j] = R[i][j]``), in base
coordinates, as do the angular velocities ``w_d``, ``w_cmd`` (rad/s) and
the orientation error ``e_o`` (rad).  ``fmu/orientation.c`` repeats every
block operation by operation.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.block import Block, dot, dt_kw, feedback, gain_matrix, null_target, signal
from tdcr_sys.errors import ParameterError
from tdcr_sys.orientation import pose_chain
from tdcr_sys.parameters import IK_OBJECTIVES, TASK_PARAMS, TASKS
from tdcr_sys.robot import Robot
from tdcr_sys.so3 import _cross, _log, _mul_bt
from tdcr_sys.validation import check_choice

__all__ = [
    "ORIENTATION_TASKS",
    "DESIRED_ORIENTATION",
    "trajectory_block",
    "controller_block",
    "ik_block",
    "task_inverse_apply",
]

# The tasks with an orientation, and the signal of each one's desired orientation.
ORIENTATION_TASKS = TASKS[1:]
DESIRED_ORIENTATION = {"pointing": ("dir_d", 3), "pose": ("rot_d", 9)}

# A damping factor below this fraction of the Jacobian's largest row norm
# is none: lambda^2 would vanish beside J J^T in floating point.
_NO_DAMPING_BELOW = 1e-6


def _task(task) -> str:
    check_choice("task", task, ORIENTATION_TASKS)
    return task


def _rows3(v) -> tuple:
    """A row-major 9-sequence as a 3x3 nested tuple."""
    return (tuple(v[0:3]), tuple(v[3:6]), tuple(v[6:9]))


def trajectory_block(trajectory, task: str, dt: float = 0, name: str = "trajectory"):
    """Desired tip position, velocity and orientation, a static block.

    Parameters
    ----------
    trajectory : object
        An orientation trajectory (:mod:`tdcr_sys.orientation_paths`):
        ``position``, ``velocity``, ``direction``, ``angular_velocity`` and,
        for ``task="pose"``, ``rotation``.
    task : {"pointing", "pose"}
        What the loop controls.
    dt : float, optional
        0 for continuous time, else the sample time in s.
    name : str, optional
        Block name.

    Returns
    -------
    Block
        Outputs ``p_d`` (mm), ``v_d`` (mm/s), ``dir_d`` (unit; pointing) or
        ``rot_d`` (row-major; pose), and ``w_d`` (rad/s).
    """
    _task(task)
    kind = getattr(trajectory, "orientation", None)
    needs = ("rotation",) if task == "pose" else ("direction", "rotation")
    if kind not in needs:
        raise ParameterError(
            f"task {task!r} needs a trajectory with a desired "
            f"{'rotation' if task == 'pose' else 'direction or rotation'} "
            f"(tdcr_sys.orientation_paths); {type(trajectory).__name__} has "
            f"{'none' if kind is None else 'a ' + str(kind)}",
            name="trajectory",
            value=kind,
            allowed=needs,
        )
    pos, vel, rate = trajectory.position, trajectory.velocity, trajectory.angular_velocity
    if task == "pointing":
        direction = trajectory.direction

        def outfcn(t, x, u, params):
            return [*pos(t), *vel(t), *direction(t), *rate(t)]

    else:
        rotation = trajectory.rotation

        def outfcn(t, x, u, params):
            r = rotation(t)
            return [*pos(t), *vel(t), *r[0], *r[1], *r[2], *rate(t)]

    sig, size = DESIRED_ORIENTATION[task]
    return Block(
        None,
        outfcn,
        inputs=[],
        outputs=signal("p_d", 3) + signal("v_d", 3) + signal(sig, size) + signal("w_d", 3),
        name=name,
        caption=f"desired path and tip {'direction' if task == 'pointing' else 'frame'}",
        **dt_kw(dt),
    )


def controller_block(
    task: str,
    dt: float = 0,
    kp=30.0,
    ko=TASK_PARAMS["controller"]["ko"],
    name: str = "controller",
):
    """Proportional control of tip position and orientation with feed-forward.

    ``v_cmd = v_d + Kp e`` with ``e = p_d - p`` (as the position task) and
    ``w_cmd = w_d + Ko e_o`` with ``e_o = d x d_d`` (pointing; ``d`` the
    third column of ``rot``) or ``e_o = log(R_d R^T)`` (pose).

    Parameters
    ----------
    task : {"pointing", "pose"}
        What the loop controls.
    dt : float, optional
        0 for continuous time, else the sample time in s.
    kp : float or (3, 3) array_like, optional
        Position gain Kp, 1/s (parameter ``kp``).
    ko : float or (3, 3) array_like, optional
        Orientation gain Ko, 1/s (parameter ``ko``).
    name : str, optional
        Block name.

    Returns
    -------
    Block
        Inputs ``p_d``, ``v_d``, ``dir_d`` or ``rot_d``, ``w_d``, ``p``,
        ``rot``; outputs ``v_cmd`` (mm/s), ``e`` (mm), ``w_cmd`` (rad/s),
        ``e_o`` (rad).
    """
    _task(task)
    sig, size = DESIRED_ORIENTATION[task]
    pointing = task == "pointing"
    # offsets of w_d, p and rot in the inputs
    iw = 6 + size
    ip = iw + 3
    ir = ip + 3

    def outfcn(t, x, u, params):
        ul = u.tolist()
        p = ul[ip:ir]
        e = (ul[0] - p[0], ul[1] - p[1], ul[2] - p[2])
        v = feedback(gain_matrix(params["kp"]), ul[3:6], e)
        rot = ul[ir:]
        if pointing:
            e_o = _cross((rot[2], rot[5], rot[8]), ul[6:9])
        else:
            e_o = _log(_mul_bt(_rows3(ul[6:15]), _rows3(rot)))
        w = feedback(gain_matrix(params["ko"]), ul[iw:ip], e_o)
        return [*v, *e, *w, *e_o]

    return Block(
        None,
        outfcn,
        inputs=signal("p_d", 3)
        + signal("v_d", 3)
        + signal(sig, size)
        + signal("w_d", 3)
        + signal("p", 3)
        + signal("rot", 9),
        outputs=signal("v_cmd", 3) + signal("e", 3) + signal("w_cmd", 3) + signal("e_o", 3),
        params={"kp": kp, "ko": ko},
        name=name,
        caption="P + feed-forward, position and orientation",
        **dt_kw(dt),
    )


def _cholesky(a: list, floor: float):
    """Lower Cholesky factor of the symmetric ``a`` (lists); None if a pivot is not > ``floor``."""
    k = len(a)
    low = [[0.0] * k for _ in range(k)]
    for j in range(k):
        s = a[j][j]
        for m in range(j):
            s = s - low[j][m] * low[j][m]
        if not s > floor:
            return None
        d = math.sqrt(s)
        low[j][j] = d
        for i in range(j + 1, k):
            s = a[i][j]
            for m in range(j):
                s = s - low[i][m] * low[j][m]
            low[i][j] = s / d
    return low


def _smallest_singular_squared(low) -> float:
    """``1 / trace((J J^T)^-1)`` from its Cholesky factor: ``sigma_min^2`` within a factor k.

    ``trace(A^-1) = |L^-1|_F^2`` lies between ``1/sigma_min^2`` and
    ``k/sigma_min^2`` for a k x k ``A = J J^T``; this bound is a smooth
    function of J, as a damping factor should be.
    """
    k = len(low)
    total = 0.0
    for j in range(k):
        x = [0.0] * k
        x[j] = 1.0 / low[j][j]
        total = total + x[j] * x[j]
        for i in range(j + 1, k):
            s = 0.0
            for m in range(j, i):
                s = s + low[i][m] * x[m]
            x[i] = -s / low[i][i]
            total = total + x[i] * x[i]
    return 1.0 / total


def _least_norm_rows(rows, w):
    """The least-norm ``J# w`` by Gram-Schmidt on ``J^T``, any number of rows; None at rank loss.

    :func:`tdcr_sys.blocks._least_norm`'s operations, row after row.
    """
    tol = 1e-10 * max(math.sqrt(dot(r, r)) for r in rows)
    qs, ys = [], []
    for i, r in enumerate(rows):
        t = list(r)
        coefs = []
        for q in qs:
            c = dot(q, t)
            t = [b - c * a for a, b in zip(q, t)]
            coefs.append(c)
        norm = math.sqrt(dot(t, t))
        if not norm > tol:
            return None
        qs.append([x / norm for x in t])
        # J = L Q^T with L lower-triangular: solve L y = w row by row
        acc = w[i]
        for c, y in zip(coefs, ys):
            acc = acc - c * y
        ys.append(acc / norm)
    out = []
    for m in range(len(rows[0])):
        acc = qs[0][m] * ys[0]
        for q, y in zip(qs[1:], ys[1:]):
            acc = acc + q[m] * y
        out.append(acc)
    return out


def _cholesky_solve(rows, w, low) -> list:
    """``J^T (L L^T)^-1 w``: forward, then back substitution, then the rows of J."""
    k = len(low)
    y = []
    for i in range(k):
        acc = w[i]
        for m in range(i):
            acc = acc - low[i][m] * y[m]
        y.append(acc / low[i][i])
    z = [0.0] * k
    for i in range(k - 1, -1, -1):
        acc = y[i]
        for m in range(i + 1, k):
            acc = acc - low[m][i] * z[m]
        z[i] = acc / low[i][i]
    out = []
    for m in range(len(rows[0])):
        acc = rows[0][m] * z[0]
        for i in range(1, k):
            acc = acc + rows[i][m] * z[i]
        out.append(acc)
    return out


def task_inverse_apply(rows, w, damping: float = 0.0, adaptive: float = 0.0) -> list:
    """``J# w`` for a k x N task Jacobian: damped near singularities, else least norm.

    ``J# = J^T (J J^T + lambda^2 I)^-1`` with
    ``lambda^2 = damping^2 + max(0, adaptive^2 - s^2)``, where
    ``s^2 = 1/trace((J J^T)^-1)`` (0 where ``J`` has lost rank) is a smooth
    lower bound of ``sigma_min^2`` within a factor k: the damping grows
    from 0 to ``adaptive`` as the smallest singular value falls below about
    ``adaptive``.  Without damping (``lambda`` below 1e-6 of the largest
    row norm counts as none), the least-norm solution by Gram-Schmidt,
    and where ``J`` loses rank the Moore-Penrose pseudo-inverse
    (relative tolerance 1e-10), as :func:`tdcr_sys.blocks.pseudo_inverse_apply`.

    Parameters
    ----------
    rows : sequence of k sequences of float
        Rows of J, in commensurate units (mm/rad; docs/model.md, "Orientation tasks").
    w : sequence of k float
        Task-space vector (mm/s).
    damping : float, optional
        Constant damping lambda, mm (>= 0).
    adaptive : float, optional
        Largest adaptive damping, mm (>= 0).

    Returns
    -------
    list of float
        ``J# w`` (rad/s), length N.
    """
    k = len(rows)
    a = [[dot(rows[i], rows[j]) for j in range(k)] for i in range(k)]
    top = max(a[i][i] for i in range(k))
    lam2 = damping * damping
    if adaptive > 0.0:
        low = _cholesky(a, 1e-30 * top)
        s2 = 0.0 if low is None else _smallest_singular_squared(low)
        floor = adaptive * adaptive
        if s2 < floor:
            lam2 = lam2 + (floor - s2)
    if lam2 > _NO_DAMPING_BELOW * _NO_DAMPING_BELOW * top:
        damped = [[a[i][j] + lam2 if i == j else a[i][j] for j in range(k)] for i in range(k)]
        low = _cholesky(damped, 0.0)
        if low is not None:
            return _cholesky_solve(rows, w, low)
    out = _least_norm_rows(rows, w)
    if out is not None:
        return out
    pinv = np.linalg.pinv(np.array(rows), rcond=1e-10)
    return (pinv @ np.asarray(w, dtype=float)).tolist()


def _task_rows(chain, v, w, weight: float, pointing: bool) -> tuple:
    """The task Jacobian's rows and the task velocity of the IK (see :func:`ik_block`).

    ``chain`` is :func:`tdcr_sys.orientation.pose_chain`'s; the orientation
    rows are those of ``weight J_w`` along the tip frame's x and y axes
    (pointing) or along the base axes (pose).
    """
    rot, _, cols, wcols = chain
    rows = [tuple(c[r] for c in cols) for r in range(3)]
    task_v = list(v)
    if pointing:
        axes = [(rot[0][i], rot[1][i], rot[2][i]) for i in (0, 1)]
    else:
        axes = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    for b0, b1, b2 in axes:
        rows.append(tuple(weight * (b0 * c[0] + b1 * c[1] + b2 * c[2]) for c in wcols))
        task_v.append(weight * (b0 * w[0] + b1 * w[1] + b2 * w[2]))
    return rows, task_v


def ik_block(
    robot: Robot,
    task: str,
    dt: float = 0,
    k0: float = 1.0,
    psi0=None,
    damping: float = 0.0,
    objective: str = "paper",
    orientation_weight=TASK_PARAMS["ik"]["orientation_weight"],
    adaptive_damping: float = TASK_PARAMS["ik"]["adaptive_damping"],
    name: str = "ik",
):
    """Differential IK of the orientation tasks (docs/model.md, "Orientation tasks").

    The task Jacobian stacks ``J`` (mm/rad) on the orientation rows times
    the weight ``L`` (mm/rad, so that every row is in mm/rad): for
    ``"pose"`` the angular Jacobian ``L J_w`` (6 x 6, square), for
    ``"pointing"`` its components across the tip direction,
    ``L [x_t; y_t]^T J_w`` with ``x_t, y_t`` the first two columns of the
    model's tip rotation (5 x 6: a spin about the direction is free).  The
    task velocity stacks ``v_cmd`` on the same rows of ``L w_cmd``.
    Pointing keeps the redundant variable for the null-space term,
    ``psi_dot = k0 z + J# (t - k0 J z)`` as in the position task; the pose
    task has no redundancy and no null-space term (``k0``, ``psi0``,
    ``objective`` unused).  ``J#`` is :func:`task_inverse_apply` with
    ``damping`` and ``adaptive_damping``.

    Parameters
    ----------
    robot : Robot
        The controller's kinematic model.
    task : {"pointing", "pose"}
        What the loop controls.
    dt : float, optional
        0 for continuous time, else the sample time in s.
    k0 : float, optional
        Null-space gain, 1/s (parameter ``k0``; pointing only).
    psi0 : array_like, shape (2n,), optional
        Null-space target, rad (parameter ``psi0``; pointing only).
    damping : float, optional
        Constant damping lambda, mm (parameter ``damping``).
    objective : {"paper", "min-bending"}, optional
        Null-space objective (parameter ``objective``; pointing only).
    orientation_weight : float or None, optional
        ``L``, mm/rad (parameter ``orientation_weight``; None: the model's
        total length).
    adaptive_damping : float, optional
        Largest adaptive damping, mm (parameter ``adaptive_damping``).
    name : str, optional
        Block name.

    Returns
    -------
    Block
        Inputs ``v_cmd`` (mm/s), ``w_cmd`` (rad/s), ``psi`` (rad); outputs
        ``psi_dot[0..2n-1]`` (rad/s).
    """
    _task(task)
    check_choice("objective", objective, IK_OBJECTIVES)
    nc = robot.n_config
    pointing = task == "pointing"
    length = robot.total_length

    def outfcn(t, x, u, params):
        ul = u.tolist()
        v, w, psi = ul[:3], ul[3:6], ul[6:]
        weight = params["orientation_weight"]
        rows, task_v = _task_rows(
            pose_chain(robot, psi), v, w, length if weight is None else weight, pointing
        )
        k0_ = params["k0"] if pointing else 0.0
        if k0_ != 0.0:
            z = null_target(psi, params)
            task_v = [tv - k0_ * dot(row, z) for tv, row in zip(task_v, rows)]
        out = task_inverse_apply(rows, task_v, params["damping"], params["adaptive_damping"])
        if k0_ != 0.0:
            out = [o + k0_ * zi for o, zi in zip(out, z)]
        return out

    return Block(
        None,
        outfcn,
        inputs=signal("v_cmd", 3) + signal("w_cmd", 3) + signal("psi", nc),
        outputs=signal("psi_dot", nc),
        params={
            "k0": k0,
            "psi0": psi0,
            "damping": damping,
            "objective": objective,
            "orientation_weight": orientation_weight,
            "adaptive_damping": adaptive_damping,
        },
        name=name,
        caption="task IK, damped near singularities"
        + (", null space" if pointing else " (square)"),
        **dt_kw(dt),
    )
