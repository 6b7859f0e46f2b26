"""The rod equations: strain ODE, fixed-step integration and pose reconstruction.

The backbone is a Cosserat rod (docs/model_rod.md).  Along the reference
arc length ``s`` its body-frame strains are ``v`` (shear and extension,
``v = e3`` unstrained) and ``u`` (curvature and torsion).  This module
integrates one *interval* of the rod per batch row, all rows at once:

* the strain ODE of Rucker and Webster (2011) with the tendon loads
  distributed along ``s`` (:func:`tendon_rhs`) or without tendon loads
  (:func:`free_rhs`, the rod pieces between the discs of the discrete
  tendon model), together with the local gravity vector
  ``gamma = R^T g`` (``gamma' = -u x gamma``) and the tendon path lengths
  ``|v + u x r_i|``, by the classical fixed-step RK4 on that vector state;
* the pose ``(R, p)`` from the strains by a fourth-order Magnus step per
  RK4 step, ``exp(h/6 (xi_1 + 2 xi_2 + 2 xi_3 + xi_4) + h^2/12 [xi_1, xi_4])``
  with the stage twists ``xi = (v, u)`` and the exact SE(3) exponential:
  exact for constant strain, so a tendon-loaded segment without external
  loads is an exact arc whatever the step.

Neither the strain ODE nor the path lengths depend on the pose (gravity
enters through ``gamma``), which is why the intervals can be integrated
side by side and the poses composed afterwards (multiple shooting,
:mod:`tdcr_sys.rod.shooting`).

Units: mm, N, N*mm, N/mm^2 (stiffness), kg/mm (mass per length), m/s^2
(gravity, so that mass per length times gravity is N/mm).  Every function
works on batches: leading axis ``B`` = rows.  The code is written for few,
large numpy operations (each costs about a microsecond whatever its size
here) and mirrors a plain loop over rows, so a C version is a direct copy.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "Tables",
    "tendon_rhs",
    "free_rhs",
    "tendon_wrench",
    "integrate",
    "se3_exp",
    "bracket",
    "hat",
]

_E3 = np.array([0.0, 0.0, 1.0])
# u @ _HAT reshaped (3, 3) is the cross-product matrix of u (row-major)
_HAT = np.zeros((3, 9))
_HAT[2, 1], _HAT[1, 2], _HAT[2, 3] = -1.0, 1.0, 1.0
_HAT[0, 5], _HAT[1, 6], _HAT[0, 7] = -1.0, -1.0, 1.0
# below this rotation angle squared the SE(3) exponential uses its series
_SERIES_THETA2 = 1e-2


def hat(w: np.ndarray) -> np.ndarray:
    """Cross-product matrices of vectors: ``hat(w) @ x == cross(w, x)``.

    Parameters
    ----------
    w : ndarray, shape (B, 3)
        Vectors.

    Returns
    -------
    ndarray, shape (B, 3, 3)
    """
    return (w @ _HAT).reshape(w.shape[0], 3, 3)


class Tables:
    """Constant arrays of a rod model that the vectorised equations multiply by.

    Parameters
    ----------
    holes : ndarray, shape (T, 3)
        Tendon positions ``r_i`` in the disc frame, mm (``r_z = 0``).
    kse : ndarray, shape (3,)
        Shear and axial stiffness ``(GA, GA, EA)``, N.
    kbt : ndarray, shape (3,)
        Bending and torsional stiffness ``(EI, EI, GJ)``, N*mm^2.

    Attributes
    ----------
    ce, cg : ndarray
        ``xi @ ce`` is every tendon's tangent ``e_i = v + u x r_i`` and
        ``xi @ cg`` its wrench direction ``[e_i; r_i x e_i]``, component-major.
    q : ndarray, shape (T, 36)
        Per tendon, ``J_i^T J_i`` flattened with ``J_i = [I, -hat(r_i)]``.
    rxy : ndarray, shape (T, 2)
        ``(r_x, r_y)`` of each tendon.
    kdiag : ndarray, shape (36,)
        ``diag(kse, kbt)`` flattened.
    """

    def __init__(self, holes, kse, kbt):
        self.holes = np.asarray(holes, dtype=float).reshape(-1, 3)
        self.kse = np.asarray(kse, dtype=float)
        self.kbt = np.asarray(kbt, dtype=float)
        t = self.holes.shape[0]
        self.n_tendons = t
        basis = np.eye(6)
        e = basis[:, None, :3] + np.cross(basis[:, None, 3:], self.holes[None])  # (6, T, 3)
        g = np.concatenate([e, np.cross(self.holes[None], e)], axis=2)  # (6, T, 6)
        self.ce = np.ascontiguousarray(e.transpose(0, 2, 1).reshape(6, 3 * t))
        self.cg = np.ascontiguousarray(g.transpose(0, 2, 1).reshape(6, 6 * t))
        rh = hat(self.holes)
        jac = np.concatenate([np.broadcast_to(np.eye(3), (t, 3, 3)), -rh], axis=2)  # (T, 3, 6)
        self.q = (jac.transpose(0, 2, 1) @ jac).reshape(t, 36)
        self.rxy = np.ascontiguousarray(self.holes[:, :2])
        self.kdiag = np.diag(np.concatenate([self.kse, self.kbt])).ravel()


def _tangents(tab: Tables, xi: np.ndarray, tau: np.ndarray):
    """Tendon tangents ``e`` (B, 3, T), their lengths (B, T) and ``w = tau/|e|``."""
    b = xi.shape[0]
    e = (xi @ tab.ce).reshape(b, 3, tab.n_tendons)
    length = np.sqrt(np.einsum("bct,bct->bt", e, e))
    return e, length, tau / length


def tendon_rhs(tab: Tables, y: np.ndarray, tau: np.ndarray, mu: np.ndarray, mask: np.ndarray):
    """Derivative of the state ``[v, u, gamma, path lengths]`` with distributed tendon loads.

    Rucker and Webster's equations, written with ``A_i = (tau_i/|e_i|)(I - t_i t_i^T)``:
    ``(K + sum_i J_i^T A_i J_i) [v'; u'] = [d; c]`` with
    ``d = -u x (K_se (v - e3) + sum_i tau_i t_i) - mu gamma`` and
    ``c = -u x K_bt u - v x K_se (v - e3) - sum_i (tau_i/|e_i|) r_i x (u x e_i)``.

    Parameters
    ----------
    tab : Tables
        The model's constant arrays.
    y : ndarray, shape (B, 9 + T)
        ``v`` (3), ``u`` (3, 1/mm), ``gamma`` (3, m/s^2), tendon path lengths (T, mm).
    tau : ndarray, shape (B, T)
        Tensions, N (zero for the tendons that do not run through the interval).
    mu : ndarray, shape (B, 1)
        Mass per length, kg/mm.
    mask : ndarray, shape (B, T)
        1 for the tendons that run through the interval, else 0.

    Returns
    -------
    ndarray, shape (B, 9 + T)
    """
    b = y.shape[0]
    xi = y[:, :6]
    v, u, gam = y[:, :3], y[:, 3:6], y[:, 6:9]
    e, length, w = _tangents(tab, xi, tau)
    g = (xi @ tab.cg).reshape(b, 6, tab.n_tendons)
    # (tensions may be negative in a Newton iterate: no square roots of them)
    gq = g * (w / (length * length))[:, None, :]
    mat = (w @ tab.q + tab.kdiag).reshape(b, 6, 6) - gq @ g.transpose(0, 2, 1)
    we = e * w[:, None, :]
    swe = we.sum(axis=2)
    sr = we @ tab.rxy  # (B, 3, 2): sum w r_x e, sum w r_y e
    nl = tab.kse * (v - _E3)
    ml = tab.kbt * u
    cols = np.empty((b, 3, 3))
    cols[:, :, 0], cols[:, :, 1], cols[:, :, 2] = nl + swe, ml, gam
    crossed = hat(u) @ cols  # u x (.), per column
    rdote = (sr[:, 0, 0] + sr[:, 1, 1])[:, None]
    bvec = u * rdote - (u[:, :1] * sr[:, :, 0] + u[:, 1:2] * sr[:, :, 1])
    vxn = (hat(v) @ nl[:, :, None])[:, :, 0]
    rhs = np.concatenate([-crossed[:, :, 0] - mu * gam, -crossed[:, :, 1] - vxn - bvec], axis=1)
    dxi = np.linalg.solve(mat, rhs[:, :, None])[:, :, 0]
    return np.concatenate([dxi, -crossed[:, :, 2], length * mask], axis=1)


def free_rhs(tab: Tables, y: np.ndarray, tau, mu: np.ndarray, mask):
    """Derivative of ``[v, u, gamma]`` of the rod without tendon loads (between discs).

    Parameters
    ----------
    tab : Tables
        The model's constant arrays.
    y : ndarray, shape (B, 9)
        ``v``, ``u`` (1/mm), ``gamma`` (m/s^2).
    tau : None
        Unused (the signature of :func:`tendon_rhs`).
    mu : ndarray, shape (B, 1)
        Mass per length, kg/mm.
    mask : None
        Unused.

    Returns
    -------
    ndarray, shape (B, 9)
    """
    v, u, gam = y[:, :3], y[:, 3:6], y[:, 6:9]
    nl = tab.kse * (v - _E3)
    ml = tab.kbt * u
    crossed = hat(u) @ np.stack([nl, ml, gam], axis=2)
    vxn = (hat(v) @ nl[:, :, None])[:, :, 0]
    dv = (-crossed[:, :, 0] - mu * gam) / tab.kse
    du = (-crossed[:, :, 1] - vxn) / tab.kbt
    return np.concatenate([dv, du, -crossed[:, :, 2]], axis=1)


def tendon_wrench(tab: Tables, xi: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Local wrench of the cross-section, rod plus tendons: ``[n + sum tau t; m + sum tau r x t]``.

    Across a cross-section the rod carries ``n = K_se (v - e3)``,
    ``m = K_bt u`` (body frame) and each tendon its tension along its unit
    tangent ``t_i``; their sum is what the distal part of the robot
    exerts, so it is continuous where tendons end (docs/model_rod.md).

    Parameters
    ----------
    tab : Tables
        The model's constant arrays.
    xi : ndarray, shape (B, 6)
        Strains ``(v, u)``.
    tau : ndarray, shape (B, T)
        Tensions of the tendons in the cross-section, N (others 0).

    Returns
    -------
    ndarray, shape (B, 6)
        Force (N) and moment (N*mm) in the body frame.
    """
    b = xi.shape[0]
    e, length, w = _tangents(tab, xi, tau)
    g = (xi @ tab.cg).reshape(b, 6, tab.n_tendons)
    tendons = np.einsum("bct,bt->bc", g, w)
    rod = np.concatenate([tab.kse * (xi[:, :3] - _E3), tab.kbt * xi[:, 3:]], axis=1)
    return rod + tendons


def bracket(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Lie bracket of twists ``(v, w)`` of se(3): ``(w_a x v_b - w_b x v_a, w_a x w_b)``.

    Parameters
    ----------
    a, b : ndarray, shape (B, 6)
        Twists ``(v, w)``.
    """
    wa = hat(a[:, 3:])
    wb = hat(b[:, 3:])
    lin = (wa @ b[:, :3, None])[:, :, 0] - (wb @ a[:, :3, None])[:, :, 0]
    return np.concatenate([lin, (wa @ b[:, 3:, None])[:, :, 0]], axis=1)


def se3_exp(omega: np.ndarray):
    """Exponential of twists ``(rho, phi)``: rotation (B, 3, 3) and translation (B, 3).

    ``R = I + A hat(phi) + B hat(phi)^2`` and ``p = (I + B hat(phi) + C hat(phi)^2) rho``
    with ``A = sin t / t``, ``B = (1 - cos t)/t^2``, ``C = (t - sin t)/t^3``,
    ``t = |phi|``; series below ``t = 0.1`` (exact to double precision).

    Parameters
    ----------
    omega : ndarray, shape (B, 6)
        Twists times step length: ``rho`` (mm), ``phi`` (rad).
    """
    rho, phi = omega[:, :3], omega[:, 3:]
    t2 = np.einsum("bi,bi->b", phi, phi)
    small = t2 < _SERIES_THETA2
    t2s = np.where(small, 1.0, t2)  # the closed forms see no zero angle
    t = np.sqrt(t2s)
    s = np.sin(t)
    half = np.sin(0.5 * t)
    ca = np.where(small, 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0)), s / t)
    cb = np.where(
        small, 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)), 2.0 * half * half / t2s
    )
    cc = np.where(
        small, 1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)), (t - s) / (t * t2s)
    )
    w = hat(phi)
    w2 = w @ w
    eye = np.eye(3)
    rot = eye + ca[:, None, None] * w + cb[:, None, None] * w2
    vmat = eye + cb[:, None, None] * w + cc[:, None, None] * w2
    return rot, (vmat @ rho[:, :, None])[:, :, 0]


def integrate(rhs, tab, y0, tau, mu, mask, h, steps, keep=False):
    """Integrate every row over ``steps`` RK4 steps of length ``h``; compose its pose.

    Parameters
    ----------
    rhs : callable
        :func:`tendon_rhs` or :func:`free_rhs`.
    tab : Tables
        The model's constant arrays.
    y0 : ndarray, shape (B, S)
        Start states ``[v, u, gamma, (path lengths)]``.
    tau, mask : ndarray, shape (B, T), or None
        Tensions (N) and the tendons present, for :func:`tendon_rhs`.
    mu : ndarray, shape (B, 1)
        Mass per length, kg/mm.
    h : ndarray, shape (B, 1)
        Step length of each row, mm.
    steps : int
        RK4 steps (the same for every row).
    keep : bool, optional
        Also return the state and pose after every step.

    Returns
    -------
    dict
        ``y`` (B, S) end state, ``rot`` (B, 3, 3) and ``pos`` (B, 3) pose of
        the end in the start frame; with ``keep``, ``ys`` (steps + 1, B, S),
        ``rots`` (steps + 1, B, 3, 3), ``poss`` (steps + 1, B, 3).
    """
    half = 0.5 * h
    y = y0
    omegas = []
    ys = [y0]
    for _ in range(steps):
        k1 = rhs(tab, y, tau, mu, mask)
        y2 = y + half * k1
        k2 = rhs(tab, y2, tau, mu, mask)
        y3 = y + half * k2
        k3 = rhs(tab, y3, tau, mu, mask)
        y4 = y + h * k3
        k4 = rhs(tab, y4, tau, mu, mask)
        xi1, xi4 = y[:, :6], y4[:, :6]
        mean = (xi1 + 2.0 * (y2[:, :6] + y3[:, :6]) + xi4) / 6.0
        omegas.append(h * mean + (h * h / 12.0) * bracket(xi1, xi4))
        y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        ys.append(y)
    b = y0.shape[0]
    rots, poss = se3_exp(np.concatenate(omegas, axis=0))
    rots = rots.reshape(steps, b, 3, 3)
    poss = poss.reshape(steps, b, 3)
    rot = np.broadcast_to(np.eye(3), (b, 3, 3))
    pos = np.zeros((b, 3))
    kept_r, kept_p = [rot], [pos]
    for k in range(steps):
        pos = pos + (rot @ poss[k][:, :, None])[:, :, 0]
        rot = rot @ rots[k]
        kept_r.append(rot)
        kept_p.append(pos)
    out = {"y": y, "rot": rot, "pos": pos}
    if keep:
        out.update(ys=np.array(ys), rots=np.array(kept_r), poss=np.array(kept_p))
    return out
