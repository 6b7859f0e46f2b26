"""The orientation tasks in the stability analysis: fixed targets, residuals, modes, limits.

The analysis of ``task="pointing"`` or ``"pose"`` (docs/model.md,
"Orientation tasks") linearizes the same loop the simulator runs
(:func:`tdcr_sys.loop.closed_loop` with ``task=``), at an equilibrium with
a fixed target position and a fixed desired orientation: the tip points at
``pointing_target`` from the target (pointing), or takes the frame that
points there without roll (pose, :func:`tdcr_sys.so3.swing_rotation`), as
the scenarios ``pointing-circle`` and ``pose-circle`` do at their start.

Modes are grouped by invariant subspaces as for the position task
(:func:`tdcr_sys.stability.linear.classify_modes`), with the orientation
error ``e_o`` as a further output (rad, weighted by the task's length
``L`` to mm as the task Jacobian's rows are; for pointing it does not see
the spin about the tip direction, which the task leaves free): the
subspace unobservable from ``p`` holds the orientation, null-space and
common modes; the one unobservable from ``(p, L e_o)`` the null-space and
common modes; the one unobservable from ``(p, L e_o, psi)`` the common
modes.  So the classes are ``task`` (-Kp x3), ``orientation`` (-Ko, x2
pointing, x3 pose), ``null`` (one for pointing, none for the pose) and
``common`` (0 x3).
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.orientation import task_jacobian
from tdcr_sys.orientation_paths import DEFAULT_POINTING_TARGET, PointAt, TurningPose
from tdcr_sys.parameters import TASK_PARAMS
from tdcr_sys.redundancy import nullspace_term
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import StaticPoint
from tdcr_sys.so3 import orientation_angles
from tdcr_sys.stability.linear import (
    _CLASS_TOL,
    ModeGroups,
    _basis,
    _best_direction,
    _common_mode_angle,
    _mode,
    linearize_system,
    output_rows,
    unobservable_subspace,
)
from tdcr_sys.validation import check_array

__all__ = [
    "ORIENTATION_KINDS",
    "TASK_STABILITY_PARAMS",
    "check_pointing_target",
    "fixed_orientation",
    "task_residuals",
    "orientation_error_deg",
    "classify_task_modes",
    "task_saturation",
    "discrete_gain_limits",
]

# The mode classes of an orientation task's loop, in report order.
ORIENTATION_KINDS = ("task", "orientation", "null", "common")

# The orientation tasks' parameters the analysis accepts (TASK_PARAMS' names).
TASK_STABILITY_PARAMS = tuple(k for values in TASK_PARAMS.values() for k in values)


def check_pointing_target(target, pointing_target, name: str = "pointing_target") -> np.ndarray:
    """The point the tip points at (mm), checked: 3 finite numbers, not the target itself.

    Parameters
    ----------
    target : array_like, shape (3,)
        The fixed tip target, mm.
    pointing_target : array_like, shape (3,) or None
        The point, mm (None: (0, 0, 250), the pointing circle's).
    name : str, optional
        The name in the message.
    """
    c = check_array(
        name,
        DEFAULT_POINTING_TARGET if pointing_target is None else pointing_target,
        (3,),
        what="point the tip points at, mm",
    )
    if not np.linalg.norm(c - np.asarray(target, dtype=float)) > 1e-6:
        raise ParameterError(
            f"{name} {c.tolist()} mm is the tip target itself: no direction to point in",
            name=name,
            value=c.tolist(),
        )
    return c


def fixed_orientation(target, task: str, pointing_target):
    """The fixed target of an orientation task's equilibrium, as a trajectory.

    Parameters
    ----------
    target : array_like, shape (3,)
        Tip position, mm.
    task : {"pointing", "pose"}
        The task.
    pointing_target : array_like, shape (3,)
        The point the tip's direction (pointing) or frame's z axis (pose) points at, mm.

    Returns
    -------
    PointAt or TurningPose
        On a :class:`~tdcr_sys.scenarios.StaticPoint` (a pose that does not turn).
    """
    point = StaticPoint(tuple(float(v) for v in target))
    c = tuple(float(v) for v in pointing_target)
    return PointAt(point, c) if task == "pointing" else TurningPose.pointing_at(point, c, 0.0)


def _weight(robot: Robot, params: dict):
    weight = params.get("orientation_weight", TASK_PARAMS["ik"]["orientation_weight"])
    return robot.total_length if weight is None else float(weight)


def task_residuals(robot: Robot, psi, psi0, task: str, params: dict) -> dict:
    """The null-space residual, the task Jacobian's singular values and the damping at ``psi``.

    With plain numpy (:func:`tdcr_sys.orientation.task_jacobian`,
    :func:`tdcr_sys.redundancy.nullspace_term`), not the IK's arithmetic.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi, psi0 : array_like, shape (2n,)
        Configuration and null-space target, rad.
    task : {"pointing", "pose"}
        The task.
    params : dict
        Block parameters (``objective``, ``damping``, ``orientation_weight``,
        ``adaptive_damping``; defaults where missing).

    Returns
    -------
    dict
        ``nullspace_residual`` (rad; 0 for the pose, which has no null
        space), ``singular_values`` (mm/rad) and ``damped`` (whether the
        IK's damping acts there: a constant one, or the adaptive one since
        the Jacobian's bound ``1/trace((J J^T)^-1)`` is below its square).
    """
    jac = task_jacobian(robot, psi, task, _weight(robot, params))
    sv = np.linalg.svd(jac, compute_uv=False)
    null = 0.0
    if task == "pointing":
        term = nullspace_term(robot, psi, psi0, params.get("objective", "paper"), jac)
        null = float(np.linalg.norm(term))
    adaptive = float(params.get("adaptive_damping", TASK_PARAMS["ik"]["adaptive_damping"]))
    gram = jac @ jac.T
    bound = 1.0 / float(np.trace(np.linalg.inv(gram))) if sv[-1] > 0 else 0.0
    damped = float(params.get("damping", 0.0)) > 0.0 or bound < adaptive * adaptive
    return {"nullspace_residual": null, "singular_values": sv, "damped": bool(damped)}


def orientation_error_deg(robot: Robot, psi, desired, task: str) -> float:
    """The angle between the tip's orientation at ``psi`` and the desired one, deg.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like, shape (2n,)
        Configuration, rad.
    desired : PointAt or TurningPose
        The fixed desired orientation (:func:`fixed_orientation`).
    task : {"pointing", "pose"}
        The task.
    """
    rot = robot.forward(psi)[:3, :3].reshape(9, 1)
    if task == "pointing":
        want = np.asarray(desired.direction(0.0), dtype=float).reshape(3, 1)
    else:
        want = np.asarray(desired.rotation(0.0), dtype=float).reshape(9, 1)
    return float(np.degrees(orientation_angles(rot, want)[0]))


def _complement(big: np.ndarray, small: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the part of the subspace ``big`` orthogonal to ``small`` in it."""
    proj = big - small @ (small.T @ big) if small.shape[1] else big
    basis, _, _ = _basis(proj, 1e-3)
    return basis[:, : big.shape[1] - small.shape[1]]


def classify_task_modes(
    lin, dt: float, robot: Robot, weight: float | None = None, tol: float = _CLASS_TOL
) -> ModeGroups:
    """Modes of an orientation task's linearized loop: task, orientation, null space, common.

    As :func:`tdcr_sys.stability.linear.classify_modes`, with the output
    ``e_o`` (see the module docstring): each class is the quotient of two
    nested A-invariant subspaces, so its eigenvalues are a block of A in an
    orthonormal basis adapted to them.

    Parameters
    ----------
    lin : control.StateSpace
        Linearized loop with outputs ``p``, ``e_o`` and ``psi``.
    dt : float
        Sample time, s (0 = continuous).
    robot : Robot
        Gives the size of ``psi``, the common-mode vectors and the default weight.
    weight : float, optional
        ``L``, mm/rad (default the robot's total length).
    tol : float, optional
        Relative observability below which a direction counts as unseen.

    Returns
    -------
    ModeGroups
        Kinds from :data:`ORIENTATION_KINDS`.
    """
    from scipy.optimize import linear_sum_assignment

    a = np.asarray(lin.A, dtype=float)
    c_p = lin.C[output_rows(lin, "p", 3)]
    length = robot.total_length if weight is None else float(weight)
    c_r = length * lin.C[output_rows(lin, "e_o", 3)]
    c_psi = lin.C[output_rows(lin, "psi", robot.n_config)]
    u_cm, _ = unobservable_subspace(a, np.vstack([c_p, c_r, c_psi]), dt, tol)
    u_pr, _ = unobservable_subspace(a, np.vstack([c_p, c_r]), dt, tol)
    u_p, v_task = unobservable_subspace(a, c_p, dt, tol)
    bases = {
        "common": u_cm,
        "null": _complement(u_pr, u_cm),
        "orientation": _complement(u_p, u_pr),
        "task": v_task,
    }
    groups = [
        (kind, lam)
        for kind in ("common", "null", "orientation", "task")
        if bases[kind].shape[1]
        for lam in np.linalg.eigvals(bases[kind].T @ a @ bases[kind])
    ]
    eig = np.linalg.eigvals(a)
    cost = np.abs(eig[:, None] - np.array([g[1] for g in groups])[None, :])
    rows, cols = linear_sum_assignment(cost)
    kinds = [None] * a.shape[0]
    for r, c in zip(rows, cols):
        kinds[r] = groups[c][0]
    scale = max(1.0, float(np.max(np.abs(eig)))) if dt == 0 else 1.0 / dt
    order = sorted(
        range(a.shape[0]),
        key=lambda i: (ORIENTATION_KINDS.index(kinds[i]), eig[i].real, eig[i].imag),
    )
    modes = [_mode(eig[i], kinds[i], dt, 1e-7 * scale) for i in order]
    counts = {k: sum(1 for m in modes if m.kind == k) for k in ORIENTATION_KINDS}
    return ModeGroups(modes, eig, counts, _common_mode_angle(robot, u_cm), bases)


def task_saturation(robot: Robot, psi, task: str, kp: float, params: dict, rate_limit) -> dict:
    """Errors at which an orientation task's linear loop reaches the motor limit.

    In the linear regime ``q_dot_cmd = J_q J_task# t`` with the task
    velocity ``t = [Kp e; L Ko e_o]`` (the orientation part in the rows of
    :func:`tdcr_sys.orientation.task_jacobian`); motor ``i`` saturates
    once ``|row_i| |t|`` reaches ``r omega_max``.  Position errors (with
    ``e_o = 0``) as :func:`tdcr_sys.stability.linear.saturation_error`;
    orientation errors (with ``e = 0``) in the worst direction, as an angle
    (pointing: ``|e_o|`` is its sine).

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like, shape (2n,)
        Operating configuration, rad.
    task : {"pointing", "pose"}
        The task.
    kp : float
        Kp, 1/s.
    params : dict
        Block parameters (``ko``, ``orientation_weight``).
    rate_limit : float
        ``r omega_max``, mm/s.

    Returns
    -------
    dict
        The keys of :func:`~tdcr_sys.stability.linear.saturation_error`
        (position errors, mm) and ``worst_orientation_deg``.
    """
    weight = _weight(robot, params)
    ko = float(params.get("ko", TASK_PARAMS["controller"]["ko"]))
    jac = task_jacobian(robot, psi, task, weight)
    g_all = robot.tendon_jacobian(psi) @ np.linalg.pinv(jac, rcond=1e-12)
    g = g_all[:, :3]
    rows = np.linalg.norm(g, axis=1)
    i = int(np.argmax(rows))
    best = rate_limit / (kp * max(np.max(np.abs(g @ _best_direction(g))), 1e-300))
    rows_o = np.linalg.norm(weight * g_all[:, 3:], axis=1)
    size = rate_limit / (max(ko, 1e-300) * max(float(rows_o.max()), 1e-300))
    angle = math.asin(min(1.0, size)) if task == "pointing" else min(size, math.pi)
    return {
        "worst_direction_mm": float(rate_limit / (kp * rows[i])),
        "best_direction_mm": float(best),
        "worst_direction": (g[i] / rows[i]).tolist(),
        "rate_limit_mm_s": float(rate_limit),
        "gain_singular_values": np.linalg.svd(g, compute_uv=False).tolist(),
        "worst_orientation_deg": float(math.degrees(angle)),
    }


def _radius(sys_d, x, dt, robot, params, eps) -> float:
    """The discrete loop's spectral radius over its task, orientation and null-space modes."""
    weight = _weight(robot, sys_d.params)
    lin = linearize_system(sys_d, x, params=params, eps=eps)
    cls = classify_task_modes(lin, dt, robot, weight)
    return float(max(abs(m.eigenvalue) for m in cls.modes if m.kind != "common"))


def discrete_gain_limits(eq, dt: float, eps: float = 1e-4) -> dict:
    """The largest Kp and Ko (1/s) for which an orientation task's discrete loop stays stable.

    Each by Brent's method on the spectral radius of the loop linearized
    at its equilibrium (the equilibrium set depends on neither gain), the
    other gain kept; bracketed from the continuous modes' prediction
    ``2 g / (dt |lambda|)`` of each class (the discrete modes are
    ``1 + dt lambda``).

    Parameters
    ----------
    eq : Equilibrium
        An orientation task's operating point.
    dt : float
        Sample time, s (> 0).
    eps : float, optional
        Linearization step, mm.

    Returns
    -------
    dict
        ``kp`` and ``ko`` (the boundaries, 1/s), ``kp_dt`` and ``ko_dt``
        (times dt), and the continuous predictions ``kp_predicted``,
        ``ko_predicted``.
    """
    from scipy.optimize import brentq

    sys_d, x = eq.discrete(dt)
    sys_c = eq.loop(0)
    lin = linearize_system(sys_c, eq.q, eps=eps)
    cont = classify_task_modes(lin, 0.0, eq.robot, _weight(eq.robot, sys_c.params))
    gains = {"kp": eq.kp, "ko": float(sys_c.params["ko"])}
    kind_of = {"kp": "task", "ko": "orientation"}
    out = {}
    for name, gain in gains.items():
        fastest = max(abs(m.eigenvalue.real) for m in cont.modes if m.kind == kind_of[name])
        predicted = 2.0 * gain / (dt * fastest)

        def excess(k, name=name):
            return _radius(sys_d, x, dt, eq.robot, {name: k}, eps) - 1.0

        lo, hi = 0.5 * predicted, 1.5 * predicted
        out[name] = float(brentq(excess, lo, hi, xtol=1e-9 * hi, rtol=1e-12))
        out[f"{name}_dt"] = out[name] * dt
        out[f"{name}_predicted"] = predicted
    return out
