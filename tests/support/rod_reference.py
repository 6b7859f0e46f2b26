"""An independent Cosserat-rod model of a TDCR, solved with scipy.integrate.solve_bvp.

Written from Rucker and Webster (IEEE T-RO 27(6), 2011) and the public
reference code SvenLilge/tdcr-modeling (``cosseratrodmodel.cpp``) as read,
not from tdcr_sys.rod: the state is ``[p, R (row-major), v, u]`` per
segment, the tendon loads are assembled tendon by tendon with the
matrices ``A_i, B_i, G, H`` of the paper, and every segment is a stretch of
one two-point boundary value problem on ``t in [0, 1]`` (``s = S_k t``).
Units: mm, N, N*mm, N/mm^2 (``E`` in GPa times 1000).

Two ways to join the segments where tendons end:

* ``"reference"``: the rod's internal wrench jumps by the terminating
  tendons' pull, ``n+ = n- + sum_term T t_i``, ``m+ = m- + sum_term T
  (R r_i) x t_i`` (``cosseratrodmodel.cpp``, ``get_res``);
* ``"consistent"``: the wrench of rod plus tendons is continuous, which
  also counts the kink of the tendons that run on (tdcr_sys's model).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_bvp

E3 = np.array([0.0, 0.0, 1.0])


def hat(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def hat_n(w):
    """Cross-product matrices of the rows of ``w`` (N, 3)."""
    out = np.zeros((w.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -w[:, 2], w[:, 1]
    out[:, 1, 0], out[:, 1, 2] = w[:, 2], -w[:, 0]
    out[:, 2, 0], out[:, 2, 1] = -w[:, 1], w[:, 0]
    return out


class ReferenceRod:
    """Rod parameters: ``lengths`` (mm), hole positions ``routing`` (T, 3) mm, material.

    ``segment_of[i]`` is the segment whose last disc tendon ``i`` ends at;
    ``mass_per_length[k]`` in kg/mm.
    """

    def __init__(self, lengths, routing, segment_of, E_gpa, nu, radius, mass_per_length=None):
        self.lengths = np.asarray(lengths, float)
        self.routing = np.asarray(routing, float)
        self.segment_of = np.asarray(segment_of)
        e = E_gpa * 1e3
        g = e / (2.0 * (1.0 + nu))
        a = np.pi * radius**2
        i = np.pi * radius**4 / 4.0
        self.kse = np.diag([g * a, g * a, e * a])
        self.kbt = np.diag([e * i, e * i, 2.0 * g * i])
        n = len(self.lengths)
        self.mu = np.zeros(n) if mass_per_length is None else np.asarray(mass_per_length, float)

    @property
    def n(self):
        return len(self.lengths)

    def ode(self, y, tau, k, gravity):
        """d/ds of one segment's states ``y`` (18, N): Rucker and Webster, as the reference code."""
        nn = y.shape[1]
        R = y[3:12].T.reshape(nn, 3, 3)
        v, u = y[12:15].T, y[15:18].T
        uh, vh = hat_n(u), hat_n(v)
        a_tot, b_tot = np.zeros((nn, 3, 3)), np.zeros((nn, 3, 3))
        g_tot, h_tot = np.zeros((nn, 3, 3)), np.zeros((nn, 3, 3))
        a_vec, b_vec = np.zeros((nn, 3)), np.zeros((nn, 3))
        for i, r in enumerate(self.routing):
            if self.segment_of[i] < k:
                continue  # ended before this segment
            rh = hat(r)
            pb = uh @ r + v
            pbh = hat_n(pb)
            a_i = -(tau[i] / np.linalg.norm(pb, axis=1) ** 3)[:, None, None] * (pbh @ pbh)
            b_i = rh @ a_i
            a_tot += a_i
            b_tot += b_i
            g_tot += -a_i @ rh
            h_tot += -b_i @ rh
            ai = np.einsum("nij,nj->ni", a_i @ uh, pb)
            a_vec += ai
            b_vec += ai @ rh.T
        f = self.mu[k] * gravity
        nl = (v - E3) @ self.kse.T
        c = -np.einsum("nij,nj->ni", uh, u @ self.kbt.T) - np.einsum("nij,nj->ni", vh, nl) - b_vec
        d = -np.einsum("nij,nj->ni", uh, nl) - np.einsum("nji,j->ni", R, f) - a_vec
        mat = np.zeros((nn, 6, 6))
        mat[:, :3, :3] = self.kse + a_tot
        mat[:, :3, 3:] = g_tot
        mat[:, 3:, :3] = b_tot
        mat[:, 3:, 3:] = self.kbt + h_tot
        vu = np.linalg.solve(mat, np.concatenate([d, c], axis=1)[:, :, None])[:, :, 0]
        dp = np.einsum("nij,nj->ni", R, v)
        dR = (R @ uh).reshape(nn, 9)
        return np.concatenate([dp, dR, vu], axis=1).T

    def tendon_terms(self, y, tau, which):
        """Force and moment (base frame) of tendons ``which`` pulling back at this point."""
        R = y[3:12].reshape(3, 3)
        v, u = y[12:15], y[15:18]
        force, moment = np.zeros(3), np.zeros(3)
        for i in which:
            t = R @ (np.cross(u, self.routing[i]) + v)
            t = t / np.linalg.norm(t)
            force += tau[i] * t
            moment += tau[i] * np.cross(R @ self.routing[i], t)
        return force, moment

    def rod_wrench(self, y):
        R = y[3:12].reshape(3, 3)
        return R @ self.kse @ (y[12:15] - E3), R @ self.kbt @ y[15:18]


def reference_for(model) -> ReferenceRod:
    """The reference rod of a ``tdcr_sys.rod.RodModel``'s parameters (read, not computed)."""
    return ReferenceRod(
        model.segment_lengths,
        model.holes(),
        model.tendon_segments(),
        model.youngs_modulus,
        model.poisson,
        model.backbone_radius,
        model.mass_per_length(),
    )


def solve(
    rod: ReferenceRod,
    tau,
    force=(0, 0, 0),
    moment=(0, 0, 0),
    gravity=(0, 0, 0),
    joint="consistent",
    nodes=41,
    tol=1e-9,
    guess=None,
):
    """Solve the BVP; returns ``(tip position (3,), tip rotation (3, 3), solution)``.

    ``guess``: a function ``k, t -> state (18,)`` of segment k at ``t in [0, 1]``;
    default the straight rod.
    """
    tau = np.asarray(tau, float)
    force, moment, gravity = (np.asarray(x, float) for x in (force, moment, gravity))
    n = rod.n
    everyone = np.arange(len(tau))

    def fun(t, y):
        out = np.empty_like(y)
        for k in range(n):
            blk = slice(18 * k, 18 * k + 18)
            out[blk] = rod.lengths[k] * rod.ode(y[blk], tau, k, gravity)
        return out

    def bc(ya, yb):
        res = [ya[0:3], ya[3:12] - np.eye(3).ravel()]
        for k in range(n - 1):
            end, nxt = yb[18 * k : 18 * k + 18], ya[18 * (k + 1) : 18 * (k + 2)]
            res += [nxt[0:12] - end[0:12]]
            ending = everyone[rod.segment_of == k]
            running = everyone[rod.segment_of > k]
            n_end, m_end = rod.rod_wrench(end)
            n_nxt, m_nxt = rod.rod_wrench(nxt)
            fe, me = rod.tendon_terms(end, tau, ending)
            if joint == "reference":
                res += [n_nxt - (n_end + fe), m_nxt - (m_end + me)]
            else:
                fr_end, mr_end = rod.tendon_terms(end, tau, running)
                fr_nxt, mr_nxt = rod.tendon_terms(nxt, tau, running)
                res += [
                    n_nxt + fr_nxt - (n_end + fe + fr_end),
                    m_nxt + mr_nxt - (m_end + me + mr_end),
                ]
        tip = yb[18 * (n - 1) :]
        n_tip, m_tip = rod.rod_wrench(tip)
        ft, mt = rod.tendon_terms(tip, tau, everyone[rod.segment_of == n - 1])
        res += [n_tip + ft - force, m_tip + mt - moment]
        return np.concatenate(res)

    t = np.linspace(0.0, 1.0, nodes)
    y0 = np.zeros((18 * n, nodes))
    for k in range(n):
        for j, tj in enumerate(t):
            if guess is None:
                st = np.zeros(18)
                st[2] = rod.lengths[:k].sum() + rod.lengths[k] * tj
                st[3:12] = np.eye(3).ravel()
                st[14] = 1.0
            else:
                st = guess(k, tj)
            y0[18 * k : 18 * k + 18, j] = st
    sol = solve_bvp(fun, bc, t, y0, tol=tol, max_nodes=20000)
    if not sol.success:
        raise RuntimeError(f"solve_bvp: {sol.message}")
    tip = sol.sol(1.0)[18 * (n - 1) :]
    return tip[0:3], tip[3:12].reshape(3, 3), sol


def guess_from(result, rod: ReferenceRod):
    """A start for :func:`solve` from sampled poses and strains (any solver's).

    ``result`` needs ``backbone`` with ``s``, ``positions``, ``rotations``,
    ``strains``; the guess interpolates them linearly.
    """
    bb = result.backbone
    s = bb["s"]
    starts = np.concatenate([[0.0], np.cumsum(rod.lengths)])

    def guess(k, t):
        sk = starts[k] + rod.lengths[k] * t
        st = np.empty(18)
        for c in range(3):
            st[c] = np.interp(sk, s, bb["positions"][:, c])
        rot = np.array(
            [[np.interp(sk, s, bb["rotations"][:, i, j]) for j in range(3)] for i in range(3)]
        )
        uu, _, vt = np.linalg.svd(rot)
        st[3:12] = (uu @ vt).ravel()
        for c in range(6):
            st[12 + c] = np.interp(sk, s, bb["strains"][:, c])
        return st

    return guess


def solve_continued(
    rod: ReferenceRod,
    tau,
    force=(0, 0, 0),
    moment=(0, 0, 0),
    gravity=(0, 0, 0),
    joint="consistent",
    ramps=(0.25, 0.5, 0.75, 1.0),
    tol=1e-9,
):
    """:func:`solve` with every load ramped up from the straight rod in a few steps.

    Each step starts from the previous one's solution, so large loads that
    a start from the straight rod does not reach are followed from zero.
    """
    try:
        return _ramp(rod, tau, force, moment, gravity, joint, ramps, tol)
    except RuntimeError:
        # a step too large for solve_bvp's mesh: ramp in five
        return _ramp(rod, tau, force, moment, gravity, joint, (0.2, 0.4, 0.6, 0.8, 1.0), tol)


def _ramp(rod, tau, force, moment, gravity, joint, ramps, tol):
    tau = np.asarray(tau, float)
    sol = None
    for lam in ramps:
        guess = None if sol is None else (lambda k, t, s=sol: s.sol(t)[18 * k : 18 * k + 18])
        tip, rot, sol = solve(
            rod,
            lam * tau,
            lam * np.asarray(force, float),
            lam * np.asarray(moment, float),
            lam * np.asarray(gravity, float),
            joint=joint,
            tol=tol,
            guess=guess,
        )
    return tip, rot, sol
