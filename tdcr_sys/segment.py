"""One constant-curvature segment: its rotation, position and their derivatives.

The building block of the chain (docs/model.md, "Forward kinematics"):
``R = Rz(phi) Ry(theta) Rz(-phi)`` and the arc's end point, written with
the curvature functions ``(1 - cos t)/t`` and ``sin t / t`` in a form that
is exact and smooth at and near ``theta = 0`` (a series below
:data:`_SERIES_BELOW`, and ``2 sin^2(t/2)`` for ``1 - cos t``).  Plain
floats and tuples: :class:`tdcr_sys.robot.Robot`'s hot paths call these
once per segment per step.
"""

from __future__ import annotations

import math

__all__ = ["bending_functions", "segment_transform", "matmul3", "matvec3", "EYE3"]

# Below this bending angle (rad) the curvature functions are their Taylor series:
# the closed forms lose digits to cancellation there.
_SERIES_BELOW = 1e-2


def bending_functions(t: float) -> tuple[float, float, float, float, float]:
    """Smooth curvature functions of a bending angle ``t`` (rad).

    Returns ``(f1, f2, df1, df2, vc)`` with ``f1 = (1 - cos t)/t``,
    ``f2 = sin t / t``, their derivatives with respect to ``t`` and
    ``vc = 1 - cos t``, all exact and finite at ``t = 0``.

    Parameters
    ----------
    t : float
        Bending angle, rad.
    """
    if abs(t) < _SERIES_BELOW:
        t2 = t * t
        f1 = t * (0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0 - t2 / 40320.0)))
        f2 = 1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 / 5040.0))
        df1 = 0.5 - t2 * (0.125 - t2 * (1.0 / 144.0 - t2 / 5760.0))
        df2 = -t * (1.0 / 3.0 - t2 * (1.0 / 30.0 - t2 / 840.0))
        vc = t * f1
        return f1, f2, df1, df2, vc
    h = math.sin(0.5 * t)
    vc = 2.0 * h * h
    s = math.sin(t)
    f1 = vc / t
    f2 = s / t
    return f1, f2, (s - f1) / t, (math.cos(t) - f2) / t, vc


def matmul3(a, b):
    """3x3 @ 3x3 on nested tuples (unrolled: generators cost more than the maths).

    Parameters
    ----------
    a, b : tuple of 3 tuples of 3 floats
        The matrices.
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b
    return (
        (
            a00 * b00 + a01 * b10 + a02 * b20,
            a00 * b01 + a01 * b11 + a02 * b21,
            a00 * b02 + a01 * b12 + a02 * b22,
        ),
        (
            a10 * b00 + a11 * b10 + a12 * b20,
            a10 * b01 + a11 * b11 + a12 * b21,
            a10 * b02 + a11 * b12 + a12 * b22,
        ),
        (
            a20 * b00 + a21 * b10 + a22 * b20,
            a20 * b01 + a21 * b11 + a22 * b21,
            a20 * b02 + a21 * b12 + a22 * b22,
        ),
    )


def matvec3(a, v):
    """3x3 @ 3-vector on tuples.

    Parameters
    ----------
    a : tuple of 3 tuples of 3 floats
        The matrix.
    v : sequence of 3 floats
        The vector.
    """
    return (
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    )


EYE3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def segment_transform(theta: float, phi: float, length: float, derivatives: bool):
    """Rotation, position and (optionally) their psi-derivatives of one segment.

    Returns ``(R, P)`` or ``(R, P, dR_dtheta, dP_dtheta, dR_dphi, dP_dphi)``
    as nested tuples (eqs. 2-3; docs/model.md, "Forward kinematics").

    Parameters
    ----------
    theta, phi : float
        Bending angle and bending-plane angle, rad.
    length : float
        Arc length, mm.
    derivatives : bool
        Also the derivatives by theta and phi.
    """
    f1, f2, df1, df2, vc = bending_functions(theta)
    cp = math.cos(phi)
    sp = math.sin(phi)
    st = math.sin(theta)
    ct = math.cos(theta)
    cc = cp * cp
    ss = sp * sp
    sc = sp * cp
    rot = (
        (1.0 - cc * vc, -sc * vc, cp * st),
        (-sc * vc, 1.0 - ss * vc, sp * st),
        (-cp * st, -sp * st, ct),
    )
    pos = (length * cp * f1, length * sp * f1, length * f2)
    if not derivatives:
        return rot, pos
    d_rot_t = (
        (-cc * st, -sc * st, cp * ct),
        (-sc * st, -ss * st, sp * ct),
        (-cp * ct, -sp * ct, -st),
    )
    d_pos_t = (length * cp * df1, length * sp * df1, length * df2)
    c2 = (cc - ss) * vc
    d_rot_p = (
        (2.0 * sc * vc, -c2, -sp * st),
        (-c2, -2.0 * sc * vc, cp * st),
        (sp * st, -cp * st, 0.0),
    )
    d_pos_p = (-length * sp * f1, length * cp * f1, 0.0)
    return rot, pos, d_rot_t, d_pos_t, d_rot_p, d_pos_p
