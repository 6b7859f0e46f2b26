"""The six blocks of the paper's Fig. 3 as python-control systems.

One factory per block (docs/model.md, "Blocks and signals"), each returning a
:class:`control.NonlinearIOSystem` with the block and signal names of the
table below, so that the blocks are wired by name and can be replaced one
at a time:

=============  =====================  ============================  ==========
block          inputs                 outputs                       states
=============  =====================  ============================  ==========
trajectory     --                     p_d[0..2], v_d[0..2]          --
controller     p_d, v_d, p            v_cmd[0..2], e[0..2]          --
ik             v_cmd, psi             psi_dot[0..5]                 --
tendon_map     psi_dot, psi           q_dot_cmd[0..8]               --
motor          q_dot_cmd, q           q_dot[0..8], omega[0..8],     --
                                      hold[0..8]
plant          q_dot                  p[0..2], psi[0..5], q[0..8]   q[0..8]
=============  =====================  ============================  ==========

Numeric parameters (gains, motor limits, disturbance) go through
python-control's ``params`` so that ``input_output_response(...,
params=...)`` and ``linearize(..., params=...)`` can change them; the robot
geometry and the trajectory are fixed when the block is built.  Every
block takes its kinematics from :mod:`tdcr_sys.robot`; none re-derives an
equation.  ``dt = 0`` builds continuous-time blocks (the plant is an
integrator ``q' = q_dot``); ``dt > 0`` builds discrete-time blocks (the
plant steps ``q[k+1] = q[k] + dt q_dot[k]``: a digital controller with
zero-order hold, exact for the integrator plant).

All blocks are evaluated by python-control on all-zero placeholder inputs
while it looks for the fixed point of the interconnection; they return
finite values there (the IK falls back to the Moore-Penrose pseudo-inverse
at the rank-deficient straight pose).
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys import task_blocks
from tdcr_sys.block import Block, dot, dt_kw, feedback, gain_matrix, null_target, signal
from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import (
    BLOCK_PARAMS,
    IK_OBJECTIVES,
    SATURATIONS,
    TASK_PARAMS,
    TASKS,
    orientation_task,
)
from tdcr_sys.robot import Robot
from tdcr_sys.validation import check_choice, check_names

__all__ = [
    "trajectory_block",
    "controller_block",
    "ik_block",
    "tendon_map_block",
    "motor_block",
    "plant_block",
    "plant_outputs",
    "Block",
    "signal",
]


def trajectory_block(trajectory, dt: float = 0, name: str = "trajectory", task: str = "position"):
    """Desired tip position and velocity (eqs. 14, 17), a static block.

    Parameters
    ----------
    trajectory : object
        Has ``position(t) -> (3,)`` in mm and ``velocity(t) -> (3,)`` in
        mm/s (see :mod:`tdcr_sys.scenarios`).
    dt : float, optional
        0 for continuous time, else the sample time in s.
    name : str, optional
        Block name.
    task : {"position", "pointing", "pose"}, optional
        What the loop controls; the orientation tasks add the desired
        orientation (:func:`tdcr_sys.task_blocks.trajectory_block`).

    Returns
    -------
    control.NonlinearIOSystem
        Outputs ``p_d[0..2]`` (mm) and ``v_d[0..2]`` (mm/s).
    """
    if orientation_task(task):
        return task_blocks.trajectory_block(trajectory, task, dt, name)
    pos = trajectory.position
    vel = trajectory.velocity

    def outfcn(t, x, u, params):
        return [*pos(t), *vel(t)]

    return Block(
        None,
        outfcn,
        inputs=[],
        outputs=signal("p_d", 3) + signal("v_d", 3),
        name=name,
        **dt_kw(dt),
    )


def controller_block(
    dt: float = 0,
    kp=30.0,
    name: str = "controller",
    task: str = "position",
    ko=TASK_PARAMS["controller"]["ko"],
):
    """Proportional task-space controller with feed-forward (eq. 12).

    ``e = p_d - p`` and ``v_cmd = v_d + Kp e``.

    Parameters
    ----------
    dt : float, optional
        0 for continuous time, else the sample time in s.
    kp : float or (3, 3) array_like, optional
        Proportional gain Kp, 1/s (parameter ``kp``).
    name : str, optional
        Block name.
    task : {"position", "pointing", "pose"}, optional
        What the loop controls; the orientation tasks also control the
        orientation (:func:`tdcr_sys.task_blocks.controller_block`).
    ko : float or (3, 3) array_like, optional
        Orientation gain Ko, 1/s (parameter ``ko``; orientation tasks only).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``p_d`` (mm), ``v_d`` (mm/s), ``p`` (mm); outputs
        ``v_cmd[0..2]`` (mm/s) and ``e[0..2]`` (mm).
    """
    if orientation_task(task):
        return task_blocks.controller_block(task, dt, kp, ko, name)

    def outfcn(t, x, u, params):
        g = gain_matrix(params["kp"])
        pd0, pd1, pd2, vd0, vd1, vd2, p0, p1, p2 = u.tolist()
        e = (pd0 - p0, pd1 - p1, pd2 - p2)
        return [*feedback(g, (vd0, vd1, vd2), e), *e]

    return Block(
        None,
        outfcn,
        inputs=signal("p_d", 3) + signal("v_d", 3) + signal("p", 3),
        outputs=signal("v_cmd", 3) + signal("e", 3),
        params={"kp": kp},
        name=name,
        **dt_kw(dt),
    )


def pseudo_inverse_apply(jac, w, damping: float = 0.0):
    """Apply the (damped) pseudo-inverse of a 3 x N Jacobian to a 3-vector.

    ``J# w`` with ``J# = J^T (J J^T + damping^2 I)^-1`` (docs/model.md, "Control law",
    corrected eq. 8).  For ``damping = 0`` the least-norm solution is
    computed from a Gram-Schmidt factorisation ``J^T = Q R`` (no squared
    condition number); where ``J`` loses rank (the straight pose) it falls
    back to the SVD-based Moore-Penrose pseudo-inverse.

    Parameters
    ----------
    jac : sequence of 3 sequences of float
        Rows of J (mm/rad).
    w : sequence of 3 float
        Task-space vector (mm/s).
    damping : float, optional
        Damped-least-squares factor lambda, mm.

    Returns
    -------
    list of float
        ``J# w`` (rad/s), length N.
    """
    r0, r1, r2 = jac
    n = len(r0)
    if damping > 0.0:
        l2 = damping * damping
        a00 = dot(r0, r0) + l2
        a11 = dot(r1, r1) + l2
        a22 = dot(r2, r2) + l2
        a01 = dot(r0, r1)
        a02 = dot(r0, r2)
        a12 = dot(r1, r2)
        # Cholesky of the SPD 3x3 J J^T + lambda^2 I.
        l00 = math.sqrt(a00)
        l10 = a01 / l00
        l20 = a02 / l00
        l11 = math.sqrt(a11 - l10 * l10)
        l21 = (a12 - l20 * l10) / l11
        l22 = math.sqrt(a22 - l20 * l20 - l21 * l21)
        y0 = w[0] / l00
        y1 = (w[1] - l10 * y0) / l11
        y2 = (w[2] - l20 * y0 - l21 * y1) / l22
        z2 = y2 / l22
        z1 = (y1 - l21 * z2) / l11
        z0 = (y0 - l10 * z1 - l20 * z2) / l00
        return [r0[i] * z0 + r1[i] * z1 + r2[i] * z2 for i in range(n)]
    out = (_least_norm6 if n == 6 else _least_norm)(r0, r1, r2, w)
    if out is not None:
        return out
    pinv = np.linalg.pinv(np.array(jac), rcond=1e-10)
    return (pinv @ np.asarray(w, dtype=float)).tolist()


def _least_norm(r0, r1, r2, w):
    """The least-norm ``J# w`` by Gram-Schmidt on ``J^T``; None where J has not full rank.

    Parameters
    ----------
    r0, r1, r2 : sequence of float
        Rows of J (mm/rad).
    w : sequence of 3 float
        Task-space vector (mm/s).
    """
    n = len(r0)
    n0 = math.sqrt(dot(r0, r0))
    # Rank tolerance relative to the largest row (~ sigma_max, as pinv's
    # rcond), not to row 0: near the straight pose with phi = pi/2 the x row
    # is itself tiny, and a test against it took a rank-1 J for full rank.
    tol = 1e-10 * max(n0, math.sqrt(dot(r1, r1)), math.sqrt(dot(r2, r2)))
    if n0 > tol:
        q0 = [x / n0 for x in r0]
        c01 = dot(q0, r1)
        t1 = [b - c01 * a for a, b in zip(q0, r1)]
        n1 = math.sqrt(dot(t1, t1))
        if n1 > tol:
            q1 = [x / n1 for x in t1]
            c02 = dot(q0, r2)
            t2 = [b - c02 * a for a, b in zip(q0, r2)]
            c12 = dot(q1, t2)
            t2 = [b - c12 * a for a, b in zip(q1, t2)]
            n2 = math.sqrt(dot(t2, t2))
            if n2 > tol:
                q2 = [x / n2 for x in t2]
                # J = L Q^T with L lower-triangular: solve L y = w.
                y0 = w[0] / n0
                y1 = (w[1] - c01 * y0) / n1
                y2 = (w[2] - c02 * y0 - c12 * y1) / n2
                return [q0[i] * y0 + q1[i] * y1 + q2[i] * y2 for i in range(n)]
    return None


def _least_norm6(r0, r1, r2, w):
    """:func:`_least_norm` for 6 columns, written out: the paper's robot's hot path.

    The same operations in the same order as :func:`_least_norm` (``dot``
    is ``0.0 + a0 b0 + ... + a5 b5``), on locals instead of lists; None
    where J has not full rank.

    Parameters
    ----------
    r0, r1, r2 : sequence of 6 float
        Rows of J (mm/rad).
    w : sequence of 3 float
        Task-space vector (mm/s).
    """
    a0, a1, a2, a3, a4, a5 = r0
    b0, b1, b2, b3, b4, b5 = r1
    c0, c1, c2, c3, c4, c5 = r2
    n0 = math.sqrt(0.0 + a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3 + a4 * a4 + a5 * a5)
    tol = 1e-10 * max(
        n0,
        math.sqrt(0.0 + b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3 + b4 * b4 + b5 * b5),
        math.sqrt(0.0 + c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3 + c4 * c4 + c5 * c5),
    )
    if not n0 > tol:
        return None
    # q0 = r0 / n0; t1 = r1 - c01 q0
    p0, p1, p2, p3, p4, p5 = a0 / n0, a1 / n0, a2 / n0, a3 / n0, a4 / n0, a5 / n0
    c01 = 0.0 + p0 * b0 + p1 * b1 + p2 * b2 + p3 * b3 + p4 * b4 + p5 * b5
    s0, s1, s2 = b0 - c01 * p0, b1 - c01 * p1, b2 - c01 * p2
    s3, s4, s5 = b3 - c01 * p3, b4 - c01 * p4, b5 - c01 * p5
    n1 = math.sqrt(0.0 + s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3 + s4 * s4 + s5 * s5)
    if not n1 > tol:
        return None
    # q1 = t1 / n1; t2 = r2 - c02 q0 - c12 q1
    e0, e1, e2, e3, e4, e5 = s0 / n1, s1 / n1, s2 / n1, s3 / n1, s4 / n1, s5 / n1
    c02 = 0.0 + p0 * c0 + p1 * c1 + p2 * c2 + p3 * c3 + p4 * c4 + p5 * c5
    g0, g1, g2 = c0 - c02 * p0, c1 - c02 * p1, c2 - c02 * p2
    g3, g4, g5 = c3 - c02 * p3, c4 - c02 * p4, c5 - c02 * p5
    c12 = 0.0 + e0 * g0 + e1 * g1 + e2 * g2 + e3 * g3 + e4 * g4 + e5 * g5
    g0, g1, g2 = g0 - c12 * e0, g1 - c12 * e1, g2 - c12 * e2
    g3, g4, g5 = g3 - c12 * e3, g4 - c12 * e4, g5 - c12 * e5
    n2 = math.sqrt(0.0 + g0 * g0 + g1 * g1 + g2 * g2 + g3 * g3 + g4 * g4 + g5 * g5)
    if not n2 > tol:
        return None
    f0, f1, f2, f3, f4, f5 = g0 / n2, g1 / n2, g2 / n2, g3 / n2, g4 / n2, g5 / n2
    y0 = w[0] / n0
    y1 = (w[1] - c01 * y0) / n1
    y2 = (w[2] - c02 * y0 - c12 * y1) / n2
    return [
        p0 * y0 + e0 * y1 + f0 * y2,
        p1 * y0 + e1 * y1 + f1 * y2,
        p2 * y0 + e2 * y1 + f2 * y2,
        p3 * y0 + e3 * y1 + f3 * y2,
        p4 * y0 + e4 * y1 + f4 * y2,
        p5 * y0 + e5 * y1 + f5 * y2,
    ]


def ik_block(
    robot: Robot,
    dt: float = 0,
    k0: float = 1.0,
    psi0=None,
    damping: float = 0.0,
    objective: str = "paper",
    name: str = "ik",
    task: str = "position",
    **task_params,
):
    """Differential inverse kinematics with null-space optimisation (eq. 11).

    ``psi_dot = J# v_cmd + k0 (I - J# J) z`` where ``z = wrap(psi0 - psi)``
    (the paper's objective) or ``z`` = ``theta0 - theta`` on the bending
    angles and 0 on the phi angles ("min-bending", smooth).  Computed as
    ``k0 z + J# (v_cmd - k0 J z)``.

    Parameters
    ----------
    robot : Robot
        Kinematics (task Jacobian).
    dt : float, optional
        0 for continuous time, else the sample time in s.
    k0 : float, optional
        Null-space gain, 1/s (parameter ``k0``, >= 0).
    psi0 : array_like, shape (2n,), optional
        Null-space target configuration, rad (parameter ``psi0``;
        default straight).
    damping : float, optional
        Damped-least-squares lambda, mm (parameter ``damping``; 0 = the
        Moore-Penrose pseudo-inverse).
    objective : {"paper", "min-bending"}, optional
        Null-space objective (parameter ``objective``).
    name : str, optional
        Block name.
    task : {"position", "pointing", "pose"}, optional
        What the loop controls; the orientation tasks take ``w_cmd`` too
        (:func:`tdcr_sys.task_blocks.ik_block`).
    **task_params
        The orientation tasks' ``orientation_weight`` (mm/rad) and
        ``adaptive_damping`` (mm) (:data:`tdcr_sys.parameters.TASK_PARAMS`).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``v_cmd`` (mm/s), ``psi`` (rad); outputs ``psi_dot[0..2n-1]``
        (rad/s).
    """
    if orientation_task(task):
        check_names("IK task parameter", task_params, TASK_PARAMS["ik"])
        return task_blocks.ik_block(
            robot, task, dt, k0, psi0, damping, objective, name=name, **task_params
        )
    if task_params:
        raise ParameterError(
            f"{sorted(task_params)} apply to the orientation tasks (task 'pointing' or 'pose'), "
            "not to task 'position'",
            name=sorted(task_params)[0],
            value=task,
            allowed=TASKS[1:],
        )
    nc = robot.n_config
    # the plant's chain at the same psi when it was computed (a new chain otherwise)
    chain = robot.chain_shared
    check_choice("objective", objective, IK_OBJECTIVES)

    def outfcn(t, x, u, params):
        ul = u.tolist()
        v = ul[:3]
        psi = ul[3:]
        k0_ = params["k0"]
        z = null_target(psi, params)
        # the Jacobian's rows (x, y, z) from its columns
        jac = tuple(zip(*chain(psi)[2]))
        if k0_ != 0.0:
            w = [v[r] - k0_ * dot(jac[r], z) for r in range(3)]
        else:
            w = v
        out = pseudo_inverse_apply(jac, w, params["damping"])
        if k0_ != 0.0:
            out = [o + k0_ * zi for o, zi in zip(out, z)]
        return out

    return Block(
        None,
        outfcn,
        inputs=signal("v_cmd", 3) + signal("psi", nc),
        outputs=signal("psi_dot", nc),
        params={"k0": k0, "psi0": psi0, "damping": damping, "objective": objective},
        name=name,
        **dt_kw(dt),
    )


def tendon_map_block(robot: Robot, dt: float = 0, name: str = "tendon_map"):
    """Configuration rates to commanded tendon rates (eq. 10).

    ``q_dot_cmd = J_q,psi(psi) psi_dot``.

    Parameters
    ----------
    robot : Robot
        Kinematics (tendon Jacobian).
    dt : float, optional
        0 for continuous time, else the sample time in s.
    name : str, optional
        Block name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``psi_dot`` (rad/s), ``psi`` (rad); outputs
        ``q_dot_cmd[0..nm-1]`` (mm/s).
    """
    nc = robot.n_config
    rates = robot.tendon_rates

    def outfcn(t, x, u, params):
        ul = u.tolist()
        return rates(ul[nc:], ul[:nc])

    return Block(
        None,
        outfcn,
        inputs=signal("psi_dot", nc) + signal("psi", nc),
        outputs=signal("q_dot_cmd", robot.n_tendons),
        name=name,
        **dt_kw(dt),
    )


def disturbance_vector(robot: Robot, params: dict, t: float) -> list[float]:
    """Actuation disturbance delta(t) per tendon, mm/s.

    ``delta_kj = amplitude_k * weight_kj * sin(frequency t + phase)``.

    Parameters
    ----------
    robot : Robot
        Gives the number of segments and tendons.
    params : dict
        ``dist_amplitude`` (n,) mm/s or None (= no disturbance),
        ``dist_weights`` (n, m) or None (= all 1), ``dist_frequency`` rad/s,
        ``dist_phase`` rad.
    t : float
        Time, s.
    """
    amp = params["dist_amplitude"]
    m = robot.tendons_per_segment
    if amp is None:
        return [0.0] * robot.n_tendons
    prof = math.sin(params["dist_frequency"] * t + params["dist_phase"])
    weights = params["dist_weights"]
    out = []
    for k in range(robot.n_segments):
        a = float(amp[k]) * prof
        for j in range(m):
            out.append(a * (1.0 if weights is None else float(weights[k][j])))
    return out


def motor_block(robot: Robot, dt: float = 0, name: str = "motor", **params):
    """Motors with speed saturation, hold at the length limits and disturbance (eq. 15).

    Per tendon: ``r omega = sat(q_dot_cmd + delta_hat)`` with
    ``sat`` = clip to ``[-r omega_max, r omega_max]`` (the paper), or, with
    ``saturation = "scale"``, all motors slowed by one common factor so that
    the fastest runs at its limit (keeps the direction
    of the commanded tendon velocity, hence the task/null-space split); the
    tendon moves at
    ``q_dot = r omega - delta``.  ``delta_hat = compensation * delta``.
    Where a tendon is at a length limit (``q >= L_max`` or ``q <= L_min``)
    and ``q_dot`` would push it further out, the motor holds:
    ``omega = 0`` and ``q_dot = 0`` (output ``hold = 1``).

    Parameters
    ----------
    robot : Robot
        Gives the tendon length limits (eq. 16).
    dt : float, optional
        0 for continuous time, else the sample time in s.
    name : str, optional
        Block name.
    **params
        Defaults for ``omega_max`` (rad/s, > 0), ``pulley_radius`` (mm,
        > 0), ``dist_amplitude`` ((n,) mm/s or None), ``dist_weights``
        ((n, m) or None), ``dist_frequency`` (rad/s), ``dist_phase`` (rad),
        ``compensation`` (0..1, the estimate delta_hat = compensation *
        delta), ``hold`` (bool), ``saturation`` (``"clip"`` or ``"scale"``).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``q_dot_cmd`` (mm/s), ``q`` (mm); outputs ``q_dot`` (mm/s),
        ``omega`` (rad/s), ``hold`` (1 where the motor holds, else 0).
    """
    nt = robot.n_tendons
    lo, hi = (a.tolist() for a in robot.tendon_limits())
    defaults = dict(BLOCK_PARAMS["motor"])
    check_names("motor parameter", params, defaults)
    defaults.update(params)
    check_choice("saturation", defaults["saturation"], SATURATIONS)

    def outfcn(t, x, u, params):
        ul = u.tolist()
        radius = params["pulley_radius"]
        vmax = radius * params["omega_max"]
        comp = params["compensation"]
        hold = params["hold"]
        delta = disturbance_vector(robot, params, t)
        cmd = [ul[i] + comp * delta[i] for i in range(nt)]
        scale = 1.0
        if params["saturation"] == "scale":
            peak = max(abs(c) for c in cmd)
            if peak > vmax:
                scale = vmax / peak
        elif params["saturation"] != "clip":
            check_choice("saturation", params["saturation"], SATURATIONS)
        qd_out = [0.0] * nt
        om_out = [0.0] * nt
        held = [0.0] * nt
        for i in range(nt):
            c = cmd[i] * scale
            rw = vmax if c > vmax else (-vmax if c < -vmax else c)
            qd = rw - delta[i]
            q = ul[nt + i]
            if hold and ((q >= hi[i] and qd > 0.0) or (q <= lo[i] and qd < 0.0)):
                held[i] = 1.0
                continue
            qd_out[i] = qd
            om_out[i] = rw / radius
        return qd_out + om_out + held

    return Block(
        None,
        outfcn,
        inputs=signal("q_dot_cmd", nt) + signal("q", nt),
        outputs=signal("q_dot", nt) + signal("omega", nt) + signal("hold", nt),
        params=defaults,
        name=name,
        **dt_kw(dt),
    )


def plant_outputs(robot: Robot, orientation: bool = False):
    """The FK plant's output map: tendon lengths to ``[p, psi, q]``, one function.

    ``psi = config_from_tendons(q)`` (the exact inverse), ``p = tip(psi)``;
    every plant of the package (this block, the lagged and the Jacobi
    plants, the tip of a run's states) takes its outputs from here.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    orientation : bool, optional
        Append the tip rotation ``rot`` (row-major, the chain's own).

    Returns
    -------
    callable
        ``outputs(q) -> list``: ``q`` a list of tendon lengths (mm, not
        checked: the hot path); the tip (mm), the configuration (rad) and
        ``q``.  Where the lengths are so large that theta overflowed, the
        tip is NaN (as fmu/model.c computes it), which the block's finite
        check reports on ``p``.
    """
    inverse = robot.config_from_tendons_list
    # the tip, leaving the chain for the IK at this psi
    tip = robot.tip_shared
    chain = robot.chain
    no_rotation = [math.nan] * 9 if orientation else []

    def outputs(ql: list) -> list:
        psi = inverse(ql)
        if not math.isfinite(sum(psi)):
            # no tip exists (math.sin(inf) would raise)
            return [math.nan] * 3 + psi + ql + no_rotation
        if orientation:
            rot, p, _ = chain(psi, False)
            return [*p, *psi, *ql, *rot[0], *rot[1], *rot[2]]
        return [*tip(psi), *psi, *ql]

    return outputs


def plant_block(robot: Robot, dt: float = 0, name: str = "plant", orientation: bool = False):
    """The FK plant: tendon lengths integrate their rates; outputs via the exact inverse.

    State ``q`` (tendon lengths, mm), input ``q_dot`` (mm/s).  Continuous
    time: ``q' = q_dot``; discrete time: ``q[k+1] = q[k] + dt q_dot[k]``.
    Outputs depend on the state only (no direct feedthrough):
    ``psi = config_from_tendons(q)``, ``p = tip(psi)``, ``q``.

    Parameters
    ----------
    robot : Robot
        Kinematics (inverse tendon map, forward kinematics).
    dt : float, optional
        0 for continuous time, else the sample time in s.
    name : str, optional
        Block name.
    orientation : bool, optional
        Also output the measured tip rotation ``rot[0..8]`` (row-major;
        what the orientation tasks feed back).

    Returns
    -------
    control.NonlinearIOSystem
        Input ``q_dot`` (mm/s); outputs ``p[0..2]`` (mm), ``psi[0..2n-1]``
        (rad), ``q[0..nm-1]`` (mm); states ``q[0..nm-1]`` (mm).
    """
    nt = robot.n_tendons
    labels = signal("p", 3) + signal("psi", robot.n_config) + signal("q", nt)
    labels += signal("rot", 9) if orientation else []
    outputs = plant_outputs(robot, orientation)
    kw = dt_kw(dt)
    step = kw["dt"]

    if step > 0:

        def updfcn(t, x, u, params):
            return x + step * u

    else:

        def updfcn(t, x, u, params):
            return u

    def outfcn(t, x, u, params):
        return outputs(x.tolist())

    return Block(
        updfcn,
        outfcn,
        inputs=signal("q_dot", nt),
        outputs=labels,
        states=signal("q", nt),
        name=name,
        feedthrough=False,
        **kw,
    )
