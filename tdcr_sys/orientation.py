"""The tip's orientation: rotation, direction and their Jacobians (docs/model.md).

The constant-curvature chain of :mod:`tdcr_sys.robot` gives the tip frame
``R = R_0^n``; this module adds how it moves.  Segment ``k``'s rotation
``R_k = Rz(phi) Ry(theta) Rz(-phi)`` turns, relative to the frame at its
start, with the angular velocities (``dR_k R_k^T = hat(w)``)::

    dR_k/dtheta_k:  w_theta = (-sin phi, cos phi, 0)
    dR_k/dphi_k:    w_phi   = e_z - R_k e_z
                            = (-cos phi sin theta, -sin phi sin theta, 1 - cos theta)

so the tip's angular velocity in base coordinates is ``w = J_w psi_dot``
with the columns ``R_0^(k-1) w_theta`` and ``R_0^(k-1) w_phi`` (the angular
Jacobian, rad/s per rad/s).  Both are exact and smooth at ``theta = 0``
(``1 - cos theta`` comes from :func:`tdcr_sys.robot.bending_functions`);
there ``w_phi = 0``: turning the plane of a straight segment moves nothing.

The tip direction ``d = R e_z`` (the backbone tangent at the tip) moves as
``d' = w x d``, so its Jacobian's columns are ``J_w[:, i] x d``.

The chain's own products (:func:`tdcr_sys.segment.matmul3`) give ``R``, bit
for bit as :meth:`Robot.forward`; the tip and the task Jacobian come from
:meth:`Robot.chain` itself.  ``fmu/orientation.c`` repeats these
operations for the compiled code.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot
from tdcr_sys.segment import EYE3, bending_functions, matmul3, matvec3, segment_transform

__all__ = [
    "pose_chain",
    "tip_rotation",
    "tip_direction",
    "angular_jacobian",
    "direction_jacobian",
    "pose_and_jacobians",
    "task_jacobian",
]


def pose_chain(robot: Robot, p: list) -> tuple:
    """Tip rotation, tip, task Jacobian and angular Jacobian as tuples (the blocks' hot path).

    Parameters
    ----------
    robot : Robot
        Kinematics.
    p : list of float
        Configuration, rad (not checked).

    Returns
    -------
    tuple
        ``(rot, tip, cols, wcols)``: the tip rotation (3x3 nested tuples),
        the tip (mm), the task Jacobian's columns (mm/rad) and the angular
        Jacobian's columns (rad/rad), column ``i`` for ``psi[i]``.
    """
    _, tip, cols = robot.chain(p, True, False)
    rot = EYE3
    wcols = []
    for k, length in enumerate(robot.segment_lengths):
        theta, phi = p[2 * k], p[2 * k + 1]
        seg = segment_transform(theta, phi, length, False)[0]
        # w_phi = e_z - R_k e_z: -cos(phi) sin(theta), -sin(phi) sin(theta), 1 - cos(theta)
        w_phi = (-seg[0][2], -seg[1][2], bending_functions(theta)[4])
        wcols.append(matvec3(rot, (-math.sin(phi), math.cos(phi), 0.0)))
        wcols.append(matvec3(rot, w_phi))
        rot = matmul3(rot, seg)
    return rot, tip, cols, wcols


def _direction_columns(rot, wcols) -> list:
    """Columns ``w_i x d`` of the direction Jacobian, ``d`` the rotation's third column."""
    d0, d1, d2 = rot[0][2], rot[1][2], rot[2][2]
    return [(w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0) for w0, w1, w2 in wcols]


def tip_rotation(robot: Robot, psi) -> np.ndarray:
    """Tip rotation ``R_0^n`` (3, 3): maps tip-frame to base coordinates (eqs. 1-5).

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like, shape (2n,)
        Configuration, rad.
    """
    return np.array(pose_chain(robot, robot.psi_list(psi))[0])


def tip_direction(robot: Robot, psi) -> np.ndarray:
    """Tip direction ``d = R e_z`` (3,), the unit backbone tangent at the tip.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like, shape (2n,)
        Configuration, rad.
    """
    return tip_rotation(robot, psi)[:, 2].copy()


def angular_jacobian(robot: Robot, psi) -> np.ndarray:
    """Angular Jacobian ``J_w`` (3, 2n), rad/rad: the tip's angular velocity ``w = J_w psi_dot``.

    ``w`` is in base coordinates (``R' = hat(w) R``).  Columns are
    ``d/dtheta_1, d/dphi_1, ..., d/dphi_n``.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like, shape (2n,)
        Configuration, rad.
    """
    return np.array(pose_chain(robot, robot.psi_list(psi))[3]).T


def direction_jacobian(robot: Robot, psi) -> np.ndarray:
    """Direction Jacobian ``dd/dpsi`` (3, 2n), 1/rad: columns ``J_w[:, i] x d``.

    Its rows are orthogonal to ``d`` (a unit vector stays a unit vector),
    so it has rank 2 at most.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like, shape (2n,)
        Configuration, rad.
    """
    rot, _, _, wcols = pose_chain(robot, robot.psi_list(psi))
    return np.array(_direction_columns(rot, wcols)).T


def pose_and_jacobians(robot: Robot, psi) -> tuple:
    """Tip rotation, tip, task Jacobian and angular Jacobian in one pass.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like, shape (2n,)
        Configuration, rad.

    Returns
    -------
    rot : ndarray, shape (3, 3)
        Tip rotation.
    tip : ndarray, shape (3,)
        Tip position, mm.
    jac : ndarray, shape (3, 2n)
        Task Jacobian ``dP/dpsi``, mm/rad (:meth:`Robot.task_jacobian`).
    ang : ndarray, shape (3, 2n)
        Angular Jacobian, rad/rad (:func:`angular_jacobian`).
    """
    rot, tip, cols, wcols = pose_chain(robot, robot.psi_list(psi))
    return np.array(rot), np.array(tip), np.array(cols).T, np.array(wcols).T


def task_jacobian(robot: Robot, psi, task: str, weight: float | None = None) -> np.ndarray:
    """The orientation tasks' task Jacobian (docs/model.md, "Task Jacobians, weights and the IK").

    ``[J; L J_w]`` (6 x 2n) for the pose, ``[J; L x_t^T J_w; L y_t^T J_w]``
    (5 x 2n) for pointing, ``x_t, y_t`` the first two columns of the tip
    rotation; every row in mm/rad.

    Parameters
    ----------
    robot : Robot
        Kinematics (the controller's model).
    psi : array_like, shape (2n,)
        Configuration, rad.
    task : {"pointing", "pose"}
        The orientation task.
    weight : float, optional
        ``L``, mm/rad (default the robot's total length).

    Returns
    -------
    ndarray, shape (5, 2n) or (6, 2n)
    """
    if task not in ("pointing", "pose"):
        raise ParameterError(
            f"task must be 'pointing' or 'pose', got {task!r}",
            name="task",
            value=task,
            allowed=("pointing", "pose"),
        )
    rot, _, jac, ang = pose_and_jacobians(robot, psi)
    length = robot.total_length if weight is None else float(weight)
    axes = np.eye(3) if task == "pose" else rot[:, :2].T
    return np.vstack([jac, length * (axes @ ang)])
