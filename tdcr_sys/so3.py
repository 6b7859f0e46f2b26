"""Rotations: the logarithm of SO(3) and the orientation errors of the orientation tasks.

The orientation tasks (docs/model.md, "Orientation tasks") compare the
tip's orientation with a desired one on SO(3):

* pose: ``e_o = log(R_d R^T)``, the rotation vector (axis times angle, rad)
  that turns the tip's frame ``R`` into the desired ``R_d``, in base
  coordinates;
* pointing: ``e_o = d x d_d``, the cross product of the tip's direction
  ``d`` and the desired one (``|e_o| = sin`` of the angle between them).

Both make ``w = Ko e_o`` turn the tip towards its target (``R' = hat(w) R``).
The per-call maths is written on plain floats (nested tuples for 3x3
matrices), as in :mod:`tdcr_sys.robot`, and ``fmu/orientation.c`` repeats it
operation by operation; the public functions take and return numpy arrays.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.validation import check_array

__all__ = [
    "orientation_angles",
    "rotation_log",
    "orientation_error",
    "pointing_error",
    "direction_angle",
    "swing_rotation",
    "rotation_from_quaternion",
]

# Below this cosine (angle above 2 pi/3) the axis comes from the symmetric
# part of R: the antisymmetric one, 2 sin(angle) u, vanishes towards pi.
_SYMMETRIC_BELOW = -1.0


def _log(r) -> tuple:
    """Rotation vector of a 3x3 rotation (nested tuples), rad: ``log(R)`` in [0, pi].

    ``R - R^T = 2 sin(a) hat(u)`` gives the axis where it is well
    conditioned; towards ``a = pi`` the symmetric part
    ``(R + R^T)/2 - cos(a) I = (1 - cos a) u u^T`` does, with the sign of
    ``u`` that of the antisymmetric part.  The angle is
    ``atan2(2 sin a, 2 cos a)``, accurate over the whole range (``acos``
    is not near 0 and pi).
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r
    a0 = r21 - r12
    a1 = r02 - r20
    a2 = r10 - r01
    s2 = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    c2 = r00 + r11 + r22 - 1.0
    angle = math.atan2(s2, c2)
    if c2 > _SYMMETRIC_BELOW:
        # angle / (2 sin angle), 1/2 at angle = 0
        f = 0.5 if s2 == 0.0 else angle / s2
        return (f * a0, f * a1, f * a2)
    c = 0.5 * c2
    omc = 1.0 - c
    d0, d1, d2 = r00 - c, r11 - c, r22 - c
    # the largest diagonal (the first of equal ones): its u_i^2 >= 1/3
    i, top = 0, d0
    if d1 > top:
        i, top = 1, d1
    if d2 > top:
        i = 2
    if i == 0:
        b = (d0, 0.5 * (r01 + r10), 0.5 * (r02 + r20))
    elif i == 1:
        b = (0.5 * (r10 + r01), d1, 0.5 * (r12 + r21))
    else:
        b = (0.5 * (r20 + r02), 0.5 * (r21 + r12), d2)
    n = math.sqrt(b[i] * omc)
    u0, u1, u2 = b[0] / n, b[1] / n, b[2] / n
    if u0 * a0 + u1 * a1 + u2 * a2 < 0.0:
        u0, u1, u2 = -u0, -u1, -u2
    return (angle * u0, angle * u1, angle * u2)


def _mul_bt(a, b) -> tuple:
    """``a b^T`` of two 3x3 nested tuples."""
    return tuple(
        tuple(a[i][0] * b[j][0] + a[i][1] * b[j][1] + a[i][2] * b[j][2] for j in range(3))
        for i in range(3)
    )


def _cross(a, b) -> tuple:
    """``a x b`` of two 3-vectors."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _rotation(name: str, value) -> tuple:
    arr = check_array(name, value, (3, 3), what="3x3 rotation matrix")
    # a rotation, not any matrix: an error on SO(3) is meaningless otherwise
    if np.abs(arr @ arr.T - np.eye(3)).max() > 1e-6 or np.linalg.det(arr) < 0.0:
        raise ParameterError(
            f"{name} must be a rotation matrix (orthonormal, determinant +1), got {arr.tolist()}",
            name=name,
            value=arr.tolist(),
            allowed="R R^T = I, det R = 1",
        )
    return tuple(map(tuple, arr.tolist()))


def _direction(name: str, value) -> tuple:
    arr = check_array(name, value, (3,), what="unit direction")
    if abs(float(np.linalg.norm(arr)) - 1.0) > 1e-6:
        raise ParameterError(
            f"{name} must be a unit vector, got {arr.tolist()} (norm {np.linalg.norm(arr):.6g})",
            name=name,
            value=arr.tolist(),
            allowed="norm 1",
        )
    return tuple(arr.tolist())


def rotation_log(rot) -> np.ndarray:
    """Rotation vector ``log(R)`` (3,): axis times angle, rad, angle in [0, pi].

    Exact at and near the identity and near a half turn (see the module).

    Parameters
    ----------
    rot : array_like, shape (3, 3)
        A rotation matrix.
    """
    return np.array(_log(_rotation("rot", rot)))


def orientation_error(rot, rot_d) -> np.ndarray:
    """The pose task's orientation error ``log(R_d R^T)`` (3,), rad, in base coordinates.

    Parameters
    ----------
    rot : array_like, shape (3, 3)
        The tip's rotation ``R``.
    rot_d : array_like, shape (3, 3)
        The desired rotation ``R_d``.
    """
    return np.array(_log(_mul_bt(_rotation("rot_d", rot_d), _rotation("rot", rot))))


def pointing_error(direction, direction_d) -> np.ndarray:
    """The pointing task's orientation error ``d x d_d`` (3,), rad (small angles).

    Its norm is the sine of the angle between the directions; it vanishes
    when they agree and also, unstably, when they are opposite.

    Parameters
    ----------
    direction : array_like, shape (3,)
        The tip's unit direction ``d``.
    direction_d : array_like, shape (3,)
        The desired unit direction ``d_d``.
    """
    return np.array(
        _cross(_direction("direction", direction), _direction("direction_d", direction_d))
    )


def direction_angle(direction, direction_d) -> float:
    """Angle between two unit directions, rad, in [0, pi].

    ``atan2(|d x d_d|, d_d^T d)``: accurate for small and large angles alike.

    Parameters
    ----------
    direction, direction_d : array_like, shape (3,)
        Unit directions.
    """
    a = _direction("direction", direction)
    b = _direction("direction_d", direction_d)
    c = _cross(a, b)
    return math.atan2(
        math.sqrt(c[0] ** 2 + c[1] ** 2 + c[2] ** 2), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    )


def orientation_angles(rot, desired) -> np.ndarray:
    """The angle between measured and desired tip orientations at many steps, rad, in [0, pi].

    The angle of :func:`direction_angle` (``desired`` of 3 rows: unit
    directions ``d_d``, compared with the tip direction ``d``, the third
    column of ``R``), or the angle of ``R_d R^T`` (``desired`` of 9 rows:
    row-major rotations), ``atan2(|a|, trace - 1)`` from its antisymmetric
    part ``a`` as :func:`rotation_log` takes it.  Not ``|e_o|``: for
    pointing that is the sine of the angle.

    Parameters
    ----------
    rot : array_like, shape (9, N)
        The measured tip rotations, row-major (``rot[3 i + j] = R[i][j]``).
    desired : array_like, shape (3, N) or (9, N)
        Desired directions, or desired rotations (row-major).

    Returns
    -------
    ndarray, shape (N,)
    """
    r = np.asarray(rot, dtype=float)
    des = np.asarray(desired, dtype=float)
    if des.shape[0] == 3:
        d = r[[2, 5, 8]]
        c0 = d[1] * des[2] - d[2] * des[1]
        c1 = d[2] * des[0] - d[0] * des[2]
        c2 = d[0] * des[1] - d[1] * des[0]
        dot = d[0] * des[0] + d[1] * des[1] + d[2] * des[2]
        return np.arctan2(np.sqrt(c0 * c0 + c1 * c1 + c2 * c2), dot)

    # m = R_d R^T: m[i][j] = sum_k R_d[i][k] R[j][k], each step on its own (no
    # reduction across steps: the angles do not depend on how a run is chunked)
    def m(i, j):
        return des[3 * i] * r[3 * j] + des[3 * i + 1] * r[3 * j + 1] + des[3 * i + 2] * r[3 * j + 2]

    a0, a1, a2 = m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)
    return np.arctan2(np.sqrt(a0 * a0 + a1 * a1 + a2 * a2), m(0, 0) + m(1, 1) + m(2, 2) - 1.0)


def swing_rotation(direction) -> np.ndarray:
    """The rotation that tilts ``e_z`` onto ``direction`` about ``e_z x direction`` (3, 3).

    The tip frame "without roll": its third column is ``direction``, and it
    is the shortest turn from the base frame that gets there.  Undefined for
    a direction straight down (``-e_z``), which is refused.

    Parameters
    ----------
    direction : array_like, shape (3,)
        Unit direction.
    """
    dx, dy, dz = _direction("direction", direction)
    if dz <= -1.0 + 1e-9:
        raise ParameterError(
            f"direction {[dx, dy, dz]} points straight down: the tilt from +z has no axis",
            name="direction",
            value=[dx, dy, dz],
            allowed="not -e_z",
        )
    f = 1.0 / (1.0 + dz)
    return np.array(
        [
            [1.0 - dx * dx * f, -dx * dy * f, dx],
            [-dx * dy * f, 1.0 - dy * dy * f, dy],
            [-dx, -dy, dz],
        ]
    )


def rotation_from_quaternion(quaternion) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion ``(w, x, y, z)`` (scalar first; normalised here).

    Parameters
    ----------
    quaternion : array_like, shape (4,)
        ``w + x i + y j + z k``, not zero.
    """
    from scipy.spatial.transform import Rotation

    q = check_array("quaternion", quaternion, (4,), what="(w, x, y, z)")
    if not np.linalg.norm(q) > 1e-12:
        raise ParameterError(
            f"quaternion must not be zero, got {q.tolist()}", name="quaternion", value=q.tolist()
        )
    return Rotation.from_quat(q, scalar_first=True).as_matrix()
