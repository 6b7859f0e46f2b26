"""Independent references for the stability tests, written without the package's loop.

Eq. 11 of the paper with a fixed target in plain numpy (numpy's SVD
pseudo-inverse, no block, no tendon space, no python-control), its
central-difference linearization in configuration space, and the shared
operating points and expected numbers.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.robot import Robot

ROBOT = Robot()
CIRCLE_START = np.array([50.0, 0.0, 90.0])
# Bent configurations (all bending angles well away from 0), rad.
PSI0_A = np.array([0.6, 0.3, 0.8, 2.0, 0.4, -1.0])
PSI0_B = np.array([1.0, -2.0, 0.5, 1.0, 0.7, 0.3])
PSI0_C = np.array([0.9, -0.4, 0.2, -2.5, 1.1, 1.5])
# Null-space eigenvalues of the continuous loop at the circle's start point
# (50, 0, 90), psi0 = 0, Kp = 30, k0 = 1, measured once and printed to 3
# decimals, 1/s.
NULL_AT_CIRCLE_START = np.array([-2.789, -1.712, -0.524])


def wrap(a):
    """Angles to (-pi, pi], written here (not the package's helper)."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


def eq11(psi, target, psi0, kp, k0, objective="paper"):
    """Eq. 11 with a fixed target: psi_dot = J# Kp e + k0 (I - J# J) z, rad/s.

    ``z = wrap(psi0 - psi)`` (the paper) or its bending-angle part only
    (``"min-bending"``: the rotation angles' entries set to 0).
    """
    jac = ROBOT.task_jacobian(psi)
    jp = np.linalg.pinv(jac)
    e = np.asarray(target) - ROBOT.tip(psi)
    z = np.asarray(psi0, dtype=float) - psi
    z[1::2] = wrap(z[1::2]) if objective == "paper" else 0.0
    return jp @ (kp * e) + k0 * (np.eye(6) - jp @ jac) @ z


def eq11_linearization(psi, target, psi0, kp, k0, objective="paper", h=1e-6):
    """Central-difference Jacobian of eq. 11 in configuration space (6 x 6), 1/s."""
    cols = []
    for i in range(6):
        d = np.zeros(6)
        d[i] = h
        plus = eq11(psi + d, target, psi0, kp, k0, objective)
        minus = eq11(psi - d, target, psi0, kp, k0, objective)
        cols.append((plus - minus) / (2 * h))
    return np.array(cols).T


def null_flow_eigenvalues(psi, target, psi0, kp, k0, objective="paper"):
    """Eigenvalues of eq. 11's linearization restricted to ker J (the self-motion), 1/s.

    At an equilibrium ker J is invariant under the linearized flow (J D = -Kp J
    because J N = 0 identically and N z = 0 there), so the restriction holds
    exactly the null-space modes.
    """
    d = eq11_linearization(psi, target, psi0, kp, k0, objective)
    _, _, vt = np.linalg.svd(ROBOT.task_jacobian(psi))
    basis = vt[3:].T
    return np.sort(np.linalg.eigvals(basis.T @ d @ basis).real), np.linalg.eigvals(d)


def common_mode_basis():
    """Uniform change of each segment's three tendons (9 x 3), orthonormal."""
    out = np.zeros((9, 3))
    for k in range(3):
        out[3 * k : 3 * k + 3, k] = 1.0 / math.sqrt(3.0)
    return out


def principal_angle(a, b):
    """Largest principal angle between the column spans of a and b, rad."""
    qa, _ = np.linalg.qr(a)
    qb, _ = np.linalg.qr(b)
    s = np.linalg.svd(qa.T @ qb, compute_uv=False)
    return float(np.arccos(np.clip(s.min(), -1.0, 1.0)))


def sorted_real(z):
    """Real parts, sorted."""
    return np.sort(np.real(np.asarray(z)))
