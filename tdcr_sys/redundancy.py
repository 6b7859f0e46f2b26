"""The robot's redundancy: the task Jacobian's pseudo-inverse and the null-space term of eq. 11.

Six configuration variables serve three task coordinates, so the IK
(:func:`tdcr_sys.blocks.ik_block`) adds a motion ``(I - J# J) z`` that
leaves the tip where it is.  These are the same quantities written with
plain numpy (``numpy.linalg.pinv``), independent of the IK block's own
arithmetic: the analyses check an equilibrium with them rather than
restating the block.
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.robot import Robot, wrap_angle

__all__ = ["jacobian_pinv", "nullspace_term"]


def jacobian_pinv(jac: np.ndarray) -> np.ndarray:
    """Pseudo-inverse of a task Jacobian as the analyses use it (rcond 1e-12).

    Parameters
    ----------
    jac : ndarray (3, 2n)
        Task Jacobian, mm/rad.
    """
    return np.linalg.pinv(jac, rcond=1e-12)


def nullspace_term(robot: Robot, psi, psi0, objective: str = "paper", jac=None) -> np.ndarray:
    """The null-space term ``(I - J# J) z`` of eq. 11 (rad), written with plain numpy.

    ``z = wrap(psi0 - psi)`` (the paper) or the bending-angle part only
    (``"min-bending"``).  Independent of the IK block's arithmetic, so it
    checks an equilibrium rather than restating the block.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi, psi0 : array_like, shape (2n,)
        Configuration and null-space target, rad.
    objective : {"paper", "min-bending"}
        Null-space objective: the paper's ``psi0 - psi``, or only its
        bending angles (the rotation angles' part set to 0).
    jac : array_like, shape (k, 2n), optional
        The task Jacobian whose null space is meant (default the position
        task's ``J``; e.g. :func:`tdcr_sys.orientation.task_jacobian`).
    """
    psi = np.asarray(psi, dtype=float)
    z = np.asarray(psi0, dtype=float) - psi
    z[1::2] = wrap_angle(z[1::2]) if objective == "paper" else 0.0
    jac = robot.task_jacobian(psi) if jac is None else np.asarray(jac, dtype=float)
    return z - jacobian_pinv(jac) @ (jac @ z)
