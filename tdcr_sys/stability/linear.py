"""Linear analysis of the loop: central-difference linearization, subspaces, modes, margins.

The loop is linearized with ``ct.linearize`` of the interconnect (continuous
time, or the discrete loop at ``dt``), as the average of a forward
(``eps``) and a backward (``-eps``) difference, i.e. a central difference
(python-control differences forward only; the forward error at its
default ``eps = 1e-6`` is ~5e-7 on the -Kp modes, the central one at
``eps = 1e-4`` mm below 1e-8).

Modes are grouped by invariant subspaces, not by guesswork on eigenvalues
(:func:`classify_modes`): the subspace unobservable from ``(p, psi)`` is
the common mode (uniform change of one segment's three tendons, checked
against those vectors); the subspace unobservable from ``p`` but not from
``psi`` carries the null-space (self-motion) modes; the rest are the
task-space modes, observable in ``p``.

Ranks are computed from scaled Krylov matrices; margins are loop-at-a-time
gain and phase margins of the loop transfer ``L = Kp C (sI - A)^-1 B`` cut
at the controller output ``v_cmd`` (:func:`actuated_plant`,
:func:`loop_margins`).  What a linearization does not capture: the motor
speed limit (the loop is linear only while every commanded tendon rate is
inside ``|r omega| <= 5`` mm/s, see :func:`saturation_error`), the hold at
the tendon length limits, and the jump of the paper's null-space term
where a ``phi`` difference crosses +-pi or a segment is straight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.parameters import BLOCK_PARAMS
from tdcr_sys.redundancy import jacobian_pinv
from tdcr_sys.robot import Robot, wrap_angle

__all__ = [
    "KINDS",
    "Mode",
    "complex_pairs",
    "ModeGroups",
    "motor_rate_limit",
    "linearize_system",
    "controllable_subspace",
    "unobservable_subspace",
    "ctrb_rank",
    "obsv_rank",
    "common_mode_vectors",
    "classify_modes",
    "output_rows",
    "loop_ranks",
    "actuated_plant",
    "minimal_siso_matrices",
    "frequency_response_matrices",
    "siso_grid_margins",
    "loop_margins",
    "saturation_error",
]

# Relative singular-value threshold for subspace ranks (central-difference
# noise in truly unobservable directions is ~1e-12).
_RANK_TOL = 1e-6
# Threshold for grouping modes (see classify_modes).
_CLASS_TOL = 1e-3

KINDS = ("task", "null", "common")


def motor_rate_limit(params: dict) -> float:
    """Motor limit ``pulley_radius * omega_max`` (mm/s) of loop parameters (block defaults).

    Parameters
    ----------
    params : dict
        Block parameters; missing ``pulley_radius`` (mm) and ``omega_max``
        (rad/s) take the motor block's defaults.
    """
    motor = BLOCK_PARAMS["motor"]
    return float(params.get("pulley_radius", motor["pulley_radius"])) * float(
        params.get("omega_max", motor["omega_max"])
    )


def _limited_step(sys, fwd, x, u, params, eps):
    """The step and forward linearization, the step shrunk to keep the motors unclipped."""
    cmd = [i for i, lab in enumerate(sys.output_labels) if lab.startswith("q_dot_cmd[")]
    merged = {**sys.params, **(params or {})}
    if cmd and "omega_max" in merged and "pulley_radius" in merged:
        # A step whose commanded tendon rates reach the motor limit measures
        # the clipped slope, not the linear one (from Kp ~ 1e5 1/s at eps =
        # 1e-4 mm): shrink it so they stay at half the limit.  The rows of
        # q_dot_cmd themselves are exact: the clipping is downstream of them.
        limit = motor_rate_limit(merged)
        peak = abs(eps) * float(np.max(np.abs(np.hstack([fwd.C[cmd], fwd.D[cmd]]))))
        if peak > 0.5 * limit:
            eps = eps * 0.5 * limit / peak
            fwd = ct.linearize(sys, x, u, params=params, eps=eps)
    return eps, fwd


def linearize_system(
    sys, x, u=None, params=None, eps: float = 1e-4, angle_outputs=None
) -> ct.StateSpace:
    """Central-difference linearization from two ``ct.linearize`` calls.

    ``ct.linearize`` differences forward; with ``-eps`` it differences
    backward; the mean is the central difference, whose error is
    O(eps^2) instead of O(eps).  Differences of angle outputs (the
    ``phi`` entries of ``psi``, reported in (-pi, pi]) are wrapped, so an
    operating point at ``phi = pi`` does not produce a 2 pi jump.

    Parameters
    ----------
    sys : control.InputOutputSystem
        The (interconnected) system.
    x : array_like
        Equilibrium state (mm).
    u : array_like, optional
        Equilibrium input (default zeros).
    params : dict, optional
        Parameter overrides passed to ``ct.linearize`` (e.g. ``{"kp": 10}``).
    eps : float, optional
        Difference step on states and inputs (mm, mm/s); made smaller
        where it would drive a commanded tendon rate (output ``q_dot_cmd``)
        past half the motor limit ``pulley_radius * omega_max``.
    angle_outputs : sequence of str, optional
        Output labels that are angles (default ``psi[1], psi[3], ...``).

    Returns
    -------
    control.StateSpace
        With the system's signal names and sample time.
    """
    u = np.zeros(sys.ninputs) if u is None else np.asarray(u, dtype=float)
    fwd = ct.linearize(sys, x, u, params=params, eps=eps)
    eps, fwd = _limited_step(sys, fwd, x, u, params, eps)
    bwd = ct.linearize(sys, x, u, params=params, eps=-eps)
    if angle_outputs is None:
        angle_outputs = [
            lab for lab in sys.output_labels if lab.startswith("psi[") and int(lab[4:-1]) % 2
        ]
    rows = [sys.output_labels.index(lab) for lab in angle_outputs]
    if rows:
        for lin, step in ((fwd, eps), (bwd, -eps)):
            for m in (lin.C, lin.D):
                m[rows] = wrap_angle(m[rows] * step) / step
    mats = [
        (a + b) / 2.0 for a, b in zip((fwd.A, fwd.B, fwd.C, fwd.D), (bwd.A, bwd.B, bwd.C, bwd.D))
    ]
    return ct.ss(
        *mats,
        fwd.dt,
        inputs=sys.input_labels,
        outputs=sys.output_labels,
        states=sys.state_labels,
        name=f"{sys.name}_lin",
    )


# ---------------------------------------------------------------------------
# subspaces and ranks
# ---------------------------------------------------------------------------
def _basis(mat: np.ndarray, tol: float = _RANK_TOL):
    """Orthonormal bases of the column space of ``mat`` and of its complement."""
    n = mat.shape[0]
    if mat.size == 0:
        return np.zeros((n, 0)), np.eye(n), np.zeros(0)
    u, s, _ = np.linalg.svd(mat, full_matrices=True)
    r = int(np.sum(s > tol * s[0])) if s.size and s[0] > 0 else 0
    return u[:, :r], u[:, r:], s


def _krylov(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``[b, a b, ..., a^(n-1) b]`` with ``a`` scaled to unit norm (same span, no overflow)."""
    n = a.shape[0]
    scale = np.linalg.norm(a, 2)
    an = a / scale if scale > 0 else a
    blocks_ = [b / max(np.linalg.norm(b, 2), 1e-300)] if b.size else [np.zeros((n, 0))]
    for _ in range(n - 1):
        blocks_.append(an @ blocks_[-1])
    return np.hstack(blocks_)


def _shifted(a: np.ndarray, dt) -> np.ndarray:
    # Krylov subspaces are shift invariant; A - I puts the discrete poles near 1 at 0.
    return a - np.eye(a.shape[0]) if dt else a


def controllable_subspace(a, b, dt=0):
    """Orthonormal basis of the controllable subspace of (A, B), and its complement.

    Parameters
    ----------
    a : array_like (n, n)
        Dynamics matrix (continuous, or the discrete update).
    b : array_like (n, m)
        Input matrix.
    dt : float, optional
        Sample time, s (0 = continuous).
    """
    return _basis(_krylov(_shifted(np.asarray(a), dt), np.asarray(b)))[:2]


def unobservable_subspace(a, c, dt=0, tol: float = _RANK_TOL):
    """Orthonormal basis of the unobservable subspace of (A, C), and its complement.

    Parameters
    ----------
    a : array_like (n, n)
        Dynamics matrix (continuous, or the discrete update).
    c : array_like (p, n)
        Output matrix.
    dt : float, optional
        Sample time, s (0 = continuous).
    tol : float, optional
        Relative to the largest singular value of the scaled observability
        matrix (central differences leave ~1e-12 in truly unobservable
        directions).
    """
    obs, unobs, _ = _basis(_krylov(_shifted(np.asarray(a), dt).T, np.asarray(c).T), tol)
    return unobs, obs


def ctrb_rank(a, b, dt=0) -> int:
    """Controllability rank of (A, B), from a scaled Krylov matrix.

    Parameters
    ----------
    a : array_like (n, n)
        Dynamics matrix.
    b : array_like (n, m)
        Input matrix.
    dt : float, optional
        Sample time, s (0 = continuous).
    """
    return controllable_subspace(a, b, dt)[0].shape[1]


def obsv_rank(a, c, dt=0) -> int:
    """Observability rank of (A, C), from a scaled Krylov matrix.

    Parameters
    ----------
    a : array_like (n, n)
        Dynamics matrix.
    c : array_like (p, n)
        Output matrix.
    dt : float, optional
        Sample time, s (0 = continuous).
    """
    return np.asarray(a).shape[0] - unobservable_subspace(a, c, dt)[0].shape[1]


def common_mode_vectors(robot: Robot) -> np.ndarray:
    """Unit vectors of the uniform change of one segment's tendons, shape (n m, n).

    Parameters
    ----------
    robot : Robot
        Gives the number of segments n and tendons per segment m.
    """
    m = robot.tendons_per_segment
    out = np.zeros((robot.n_tendons, robot.n_segments))
    for k in range(robot.n_segments):
        out[k * m : (k + 1) * m, k] = 1.0 / math.sqrt(m)
    return out


def output_rows(lin, name: str, n: int) -> list[int]:
    """Row indices of the vector output ``name[0]`` to ``name[n-1]`` of a system.

    Parameters
    ----------
    lin : control.InputOutputSystem
        A system with output labels.
    name : str
        Signal name (e.g. ``"psi"``).
    n : int
        Its size.
    """
    return [lin.output_labels.index(f"{name}[{i}]") for i in range(n)]


def loop_ranks(lin, dt, nc: int) -> dict:
    """Controllability (if it has inputs) and observability ranks from p, psi and both.

    Parameters
    ----------
    lin : control.StateSpace
        Linearized system with outputs ``p`` (3) and ``psi`` (``nc``).
    dt : float
        Sample time, s (0 = continuous).
    nc : int
        Size of ``psi``.
    """
    cp = lin.C[output_rows(lin, "p", 3)]
    cpsi = lin.C[output_rows(lin, "psi", nc)]
    out = {"states": int(lin.nstates)}
    if lin.ninputs:
        out["controllability"] = ctrb_rank(lin.A, lin.B, dt)
    out["observability_p"] = obsv_rank(lin.A, cp, dt)
    out["observability_psi"] = obsv_rank(lin.A, cpsi, dt)
    out["observability_p_psi"] = obsv_rank(lin.A, np.vstack([cp, cpsi]), dt)
    return out


# ---------------------------------------------------------------------------
# modes
# ---------------------------------------------------------------------------
@dataclass
class Mode:
    """One eigenvalue of the linearized loop with its meaning.

    Attributes
    ----------
    eigenvalue : complex
        Of A (continuous: 1/s; discrete: z, dimensionless).
    kind : str
        ``"task"``, ``"null"`` or ``"common"``.
    s : complex
        Continuous-time equivalent, 1/s (``ln(z)/dt`` for the discrete loop).
    damping : float or None
        Damping ratio ``-Re s/|s|`` (None for s = 0).
    natural_frequency : float
        ``|s|``, rad/s.
    time_constant : float or None
        ``-1/Re s``, s (None where Re s >= 0).
    meaning : str
        One line for people.
    """

    eigenvalue: complex
    kind: str
    s: complex
    damping: float | None
    natural_frequency: float
    time_constant: float | None
    meaning: str = ""

    def to_dict(self) -> dict:
        """JSON-ready (complex numbers as ``[re, im]``)."""
        return {
            "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
            "kind": self.kind,
            "s": [self.s.real, self.s.imag],
            "damping": self.damping,
            "natural_frequency_rad_s": self.natural_frequency,
            "time_constant_s": self.time_constant,
            "meaning": self.meaning,
        }


def complex_pairs(values) -> list:
    """Complex numbers as ``[re, im]`` pairs (JSON-ready).

    Parameters
    ----------
    values : iterable of complex
        E.g. eigenvalues.
    """
    return [[z.real, z.imag] for z in values]


_MEANING = {
    "task": "tip error e, observable in p (e_dot = -Kp e)",
    "orientation": "tip orientation error e_o, seen in rot, not in p (e_o_dot = -Ko e_o)",
    "null": "self-motion on P(psi) = P_d: moves psi, not the tip",
    "common": "uniform length change of one segment's 3 tendons: invisible in p and psi",
}


def _mode(lam: complex, kind: str, dt: float, zero_tol: float) -> Mode:
    if dt:
        s = complex(np.log(complex(lam))) / dt if abs(lam) > 0 else complex(-np.inf)
    else:
        s = complex(lam)
    mag = abs(s)
    if mag <= zero_tol:
        s_clean = 0j
        damping, tau = None, None
    else:
        s_clean = s
        damping = float(-s.real / mag)
        tau = float(-1.0 / s.real) if s.real < 0 else None
    return Mode(complex(lam), kind, s_clean, damping, float(abs(s_clean)), tau, _MEANING[kind])


@dataclass
class ModeGroups:
    """Result of :func:`classify_modes`.

    Attributes
    ----------
    modes : list of Mode
        Sorted by kind (task, null, common), then by eigenvalue.
    eigenvalues : ndarray
        All eigenvalues of A (complex), in numpy's order.
    counts : dict
        Number of modes per kind.
    common_mode_angle : float or None
        Largest principal angle, rad, between the found common-mode
        subspace and the uniform-tendon vectors (None without a robot or
        when the dimensions differ).
    bases : dict
        Orthonormal bases (columns) of the ``common``, ``null`` and ``task``
        subspaces.
    """

    modes: list
    eigenvalues: np.ndarray
    counts: dict
    common_mode_angle: float | None
    bases: dict

    def of_kind(self, kind: str) -> list:
        """The eigenvalues of the modes of one kind, in mode order.

        Parameters
        ----------
        kind : str
            ``"task"``, ``"null"`` or ``"common"``.
        """
        return [m.eigenvalue for m in self.modes if m.kind == kind]


def _subspaces(a, c_p, c_psi, dt, tol):
    """Bases of the common-mode, null-space and task subspaces of (A, C)."""
    u_cm, _ = unobservable_subspace(a, np.vstack([c_p, c_psi]), dt, tol)
    u_pu, v_task = unobservable_subspace(a, c_p, dt, tol)
    # Null-space part: the p-unobservable subspace minus the common mode.
    proj = u_pu - u_cm @ (u_cm.T @ u_pu) if u_cm.shape[1] else u_pu
    w_null, _, _ = _basis(proj, 1e-3)
    w_null = w_null[:, : u_pu.shape[1] - u_cm.shape[1]]
    return {"common": u_cm, "null": w_null, "task": v_task}


def _kinds(a, bases) -> tuple[np.ndarray, list]:
    """Eigenvalues of A and the kind of each (by the group eigenvalues nearest to them)."""
    from scipy.optimize import linear_sum_assignment

    groups = []
    for kind in ("common", "null", "task"):
        basis = bases[kind]
        if basis.shape[1]:
            groups += [(kind, lam) for lam in np.linalg.eigvals(basis.T @ a @ basis)]
    eig = np.linalg.eigvals(a)
    # Attach each eigenvalue of the full A to the nearest group eigenvalue
    # (an assignment, so repeated values across groups keep the counts).
    cost = np.abs(eig[:, None] - np.array([g[1] for g in groups])[None, :])
    rows, cols = linear_sum_assignment(cost)
    kinds = [None] * a.shape[0]
    for r, cidx in zip(rows, cols):
        kinds[r] = groups[cidx][0]
    return eig, kinds


def _common_mode_angle(robot, u_cm):
    if robot is None or not u_cm.shape[1]:
        return None
    cmv = common_mode_vectors(robot)
    if u_cm.shape[1] != cmv.shape[1]:
        return None
    cosines = np.linalg.svd(u_cm.T @ cmv, compute_uv=False)
    return float(np.arccos(np.clip(np.min(cosines), -1.0, 1.0)))


def classify_modes(
    a, c_p, c_psi, dt: float = 0.0, robot: Robot | None = None, tol: float = _CLASS_TOL
) -> ModeGroups:
    """Eigenvalues of A grouped by invariant subspaces: task, null space, common mode.

    The subspace unobservable from ``(p, psi)`` holds the common-mode
    modes; the subspace unobservable from ``p`` holds common mode and
    null space; both are A-invariant, so in an orthonormal basis adapted to
    them A is block triangular and each block's eigenvalues are one group.

    Parameters
    ----------
    a : ndarray (n, n)
        Linearized loop dynamics (continuous, or the discrete update).
    c_p, c_psi : ndarray
        Output rows of ``p`` (mm/mm) and ``psi`` (rad/mm).
    dt : float, optional
        Sample time, s (0 = continuous).
    robot : Robot, optional
        Gives the geometric common-mode vectors (to check the common mode).
    tol : float, optional
        Relative observability below which a direction counts as unseen.
        The default 1e-3 also keeps the null-space modes of damped least
        squares (which move the tip by ~1e-5 of their motion for lambda =
        1 mm) in the null-space group; the ranks use 1e-6.

    Returns
    -------
    ModeGroups
    """
    a = np.asarray(a, dtype=float)
    n = a.shape[0]
    bases = _subspaces(a, c_p, c_psi, dt, tol)
    eig, kinds = _kinds(a, bases)
    scale = max(1.0, float(np.max(np.abs(eig)))) if dt == 0 else 1.0 / dt
    zero_tol = 1e-7 * scale
    order = sorted(
        range(n),
        key=lambda i: (KINDS.index(kinds[i]), eig[i].real, eig[i].imag),
    )
    modes = [_mode(eig[i], kinds[i], dt, zero_tol) for i in order]
    counts = {k: sum(1 for m in modes if m.kind == k) for k in KINDS}
    return ModeGroups(modes, eig, counts, _common_mode_angle(robot, bases["common"]), bases)


# ---------------------------------------------------------------------------
# the actuated plant (loop cut at the controller output) and margins
# ---------------------------------------------------------------------------
def actuated_plant(loop):
    """The closed loop's own blocks, cut between controller and IK.

    The IK's input ``v_cmd`` becomes the external input ``v_in`` (mm/s);
    every other connection is the loop's.  Outputs: ``p`` (mm), ``psi``
    (rad) and the controller's output ``v_fb`` (= Kp e, mm/s), so that the
    loop transfer cut at ``v_cmd`` is ``L = -d v_fb / d v_in``.

    Parameters
    ----------
    loop : ClosedLoop
        From :func:`tdcr_sys.loop.closed_loop`.

    Returns
    -------
    ClosedLoop
        The cut loop, with the loop's context.
    """
    nc = loop.robot.n_config
    return loop.cut(
        {f"ik.v_cmd[{i}]": f"v_in[{i}]" for i in range(3)},
        blocks.signal("plant.p", 3)
        + blocks.signal("plant.psi", nc)
        + [(f"controller.v_cmd[{i}]", f"v_fb[{i}]") for i in range(3)],
        "actuated_plant",
    )


def minimal_siso_matrices(a, b, c, d, dt):
    """``(A, b, c, d)`` of the controllable and observable part of a SISO realization.

    By orthogonal projections; the units stay those of the input.

    Parameters
    ----------
    a, b, c, d : ndarray
        State-space matrices (n, n), (n, 1), (1, n), (1, 1); the states in
        mm (tendon lengths), the input and output in the channel's unit.
    dt : float
        Sample time, s (0 = continuous).
    """
    vc, _ = controllable_subspace(a, b, dt)
    a1, b1, c1 = vc.T @ a @ vc, vc.T @ b, c @ vc
    _, obs = unobservable_subspace(a1, c1, dt)
    return obs.T @ a1 @ obs, obs.T @ b1, c1 @ obs, d


def frequency_response_matrices(a, b, c, d, omega, dt) -> np.ndarray:
    """Frequency response ``C (x I - A)^-1 B + D`` at ``x = j omega`` or ``exp(j omega dt)``.

    Parameters
    ----------
    a, b, c, d : array_like
        State-space matrices (n, n), (n, m), (p, n), (p, m).
    omega : float or array_like
        Frequencies, rad/s (discrete: at most ``pi/dt``).
    dt : float
        Sample time, s (0 = continuous).

    Returns
    -------
    ndarray (n_omega, p, m), complex
        In the output's unit per input unit.
    """
    a, b, c, d = (np.asarray(v, dtype=float) for v in (a, b, c, d))
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    x = np.exp(1j * omega * dt) if dt else 1j * omega
    n = a.shape[0]
    if n == 0:
        return np.repeat(d.astype(complex)[None], omega.size, axis=0)
    # One batched solve for all frequencies (the same LAPACK solve per point).
    lhs = x[:, None, None] * np.eye(n) - a
    return c @ np.linalg.solve(lhs, np.broadcast_to(b, (omega.size, *b.shape))) + d


def _phase_margin(resp, grid, logmag):
    """Smallest phase margin (deg) and its gain crossover (rad/s), or (None, None)."""
    from scipy.optimize import brentq

    pms = []
    for i in np.nonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:]))[0]:
        wc = brentq(lambda w: math.log(abs(resp(w))), grid[i], grid[i + 1], xtol=1e-12)
        pm = 180.0 + math.degrees(np.angle(resp(wc)))
        pm = (pm + 180.0) % 360.0 - 180.0
        pms.append((pm, wc))
    if not pms:
        return None, None
    pm, wc = min(pms)
    return float(pm), float(wc)


def _gain_margin(resp, grid, vals, dt):
    """Smallest gain margin (factor) and its phase crossover (rad/s), or (None, None)."""
    from scipy.optimize import brentq

    gms = []
    im = vals.imag
    for i in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
        wp = brentq(lambda w: resp(w).imag, grid[i], grid[i + 1], xtol=1e-12)
        val = resp(wp)
        if val.real < 0:
            gms.append((1.0 / abs(val), wp))
    end = vals[-1]
    if dt and end.real < 0 and abs(end.imag) <= 1e-6 * abs(end):
        # At the Nyquist frequency z = -1 the response is real.
        gms.append((1.0 / abs(end), grid[-1]))
    if not gms:
        return None, None
    gm, wp = min(gms)
    return float(gm), float(wp)


def siso_grid_margins(a, b, c, d, dt, w_lo, w_hi) -> dict:
    """Gain and phase margins of one loop channel from its frequency response.

    python-control's ``stability_margins`` mis-reads the loop's integrator
    (a pole at ``1 + 1e-10`` from finite differences puts a phase
    crossover at omega = 0); this searches the response on a grid from
    ``w_lo`` to ``w_hi`` (the Nyquist frequency for discrete loops) and
    refines crossings with Brent's method.

    Parameters
    ----------
    a, b, c, d : ndarray
        SISO loop transfer (negative-feedback convention), e.g. from
        :func:`minimal_siso_matrices`.
    dt : float
        Sample time, s (0 = continuous).
    w_lo, w_hi : float
        Frequency range searched, rad/s, ``0 < w_lo < w_hi``.

    Returns
    -------
    dict
        ``gain_margin`` (factor; None = no phase crossover),
        ``gain_margin_db``, ``phase_crossover_rad_s``, ``phase_margin_deg``
        and ``gain_crossover_rad_s`` (None = no gain crossover).
    """

    def resp(w):
        return complex(frequency_response_matrices(a, b, c, d, w, dt)[0].squeeze())

    grid = np.logspace(math.log10(w_lo), math.log10(w_hi), 1500)
    vals = frequency_response_matrices(a, b, c, d, grid, dt)[:, 0, 0]
    logmag = np.log(np.abs(vals) + 1e-300)
    pm, wc = _phase_margin(resp, grid, logmag)
    gm, wp = _gain_margin(resp, grid, vals, dt)
    return {
        "gain_margin": gm,
        "gain_margin_db": None if gm is None else float(20.0 * math.log10(gm)),
        "phase_crossover_rad_s": wp,
        "phase_margin_deg": pm,
        "gain_crossover_rad_s": wc,
    }


def loop_margins(lin_open: ct.StateSpace, dt: float, kp: float) -> dict:
    """Stability margins of the loop cut at the controller output ``v_cmd``.

    ``L(s) = -G(s)`` with ``G`` the linearized map ``v_in -> v_fb`` of
    :func:`actuated_plant`.  Margins are loop-at-a-time per task axis
    (after reducing each channel to its minimal realization), plus the
    coupling (largest ``|L_ij|/|L_ii|``) and ``min_w sigma_min(I + L)``,
    a MIMO robustness measure (1/it bounds the sensitivity).

    Parameters
    ----------
    lin_open : control.StateSpace
        Linearized actuated plant (outputs ``p``, ``psi``, ``v_fb``).
    dt : float
        Sample time, s (0 = continuous).
    kp : float
        Kp, 1/s (sets the frequency grid).

    Returns
    -------
    dict
        ``channels`` (list of per-axis margins: ``gain_margin`` (factor;
        None = infinite), ``gain_margin_db``, ``phase_margin_deg``,
        ``gain_crossover_rad_s``, ``phase_crossover_rad_s``, ``order`` of
        the minimal channel), ``coupling``, ``min_sigma_I_plus_L``.
    """
    idx = output_rows(lin_open, "v_fb", 3)
    a = lin_open.A
    b = lin_open.B
    c = -lin_open.C[idx]
    d = -lin_open.D[idx]
    w_hi = math.pi / dt if dt else 1e3 * max(kp, 1.0)
    w_lo = 1e-4 * min(max(kp, 1e-3), w_hi)
    channels = []
    for i in range(3):
        ar, br, cr, dr = minimal_siso_matrices(a, b[:, [i]], c[[i]], d[[i]][:, [i]], dt)
        m = siso_grid_margins(ar, br, cr, dr, dt, w_lo, w_hi)
        m["order"] = int(ar.shape[0])
        channels.append(m)
    grid = np.logspace(math.log10(w_lo), math.log10(w_hi), 400)
    resp = frequency_response_matrices(a, b, c, d, grid, dt)
    diag = np.abs(np.einsum("kii->ki", resp))
    off = np.abs(resp - np.einsum("kii,ij->kij", resp, np.eye(3)))
    coupling = float(np.max(off / np.maximum(diag[:, :, None], 1e-300)))
    sig = [np.linalg.svd(np.eye(3) + r, compute_uv=False)[-1] for r in resp]
    return {
        "cut": "controller output v_cmd (loop transfer L = Kp C (sI - A)^-1 B), per task axis",
        "channels": channels,
        "coupling": coupling,
        "min_sigma_I_plus_L": float(np.min(sig)),
    }


# ---------------------------------------------------------------------------
# the linear region
# ---------------------------------------------------------------------------
def saturation_error(robot: Robot, psi, kp: float, rate_limit: float) -> dict:
    """Tip errors at which the linear loop's commanded tendon rates reach the motor limit.

    In the linear regime ``q_dot_cmd = J_q J# Kp e``; motor ``i``
    saturates once ``|row_i(J_q J#) Kp e| > r omega_max``.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like (6,)
        Operating configuration, rad.
    kp : float
        Kp, 1/s.
    rate_limit : float
        ``r omega_max``, mm/s.

    Returns
    -------
    dict
        ``worst_direction_mm`` (smallest ``|e|`` that saturates some motor),
        ``best_direction_mm`` (largest ``|e|`` before saturation in the best
        direction), ``worst_direction`` (unit 3-vector of e), ``rate_limit_mm_s``,
        ``gain_singular_values`` (of ``J_q J#``, tendon mm/s per tip mm/s).
    """
    g = robot.tendon_jacobian(psi) @ jacobian_pinv(robot.task_jacobian(psi))
    rows = np.linalg.norm(g, axis=1)
    i = int(np.argmax(rows))
    sv = np.linalg.svd(g, compute_uv=False)
    # Worst direction: max over unit e of max_i |g_i e| is max_i |g_i|, at
    # e = g_i/|g_i|.  Best direction: the unit e with the smallest max_i |g_i e|.
    best = rate_limit / (kp * max(np.max(np.abs(g @ _best_direction(g))), 1e-300))
    return {
        "worst_direction_mm": float(rate_limit / (kp * rows[i])),
        "best_direction_mm": float(best),
        "worst_direction": (g[i] / rows[i]).tolist(),
        "rate_limit_mm_s": float(rate_limit),
        "gain_singular_values": sv.tolist(),
    }


def _best_direction(g: np.ndarray) -> np.ndarray:
    """Unit e minimising max_i |g_i e| (sampled on the sphere, then polished)."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(0)
    cand = rng.normal(size=(400, 3))
    cand /= np.linalg.norm(cand, axis=1, keepdims=True)
    vals = np.max(np.abs(cand @ g.T), axis=1)
    x0 = cand[int(np.argmin(vals))]
    res = minimize(lambda v: np.max(np.abs(g @ (v / np.linalg.norm(v)))), x0, method="Nelder-Mead")
    v = res.x / np.linalg.norm(res.x)
    return v
