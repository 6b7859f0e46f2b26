"""Multivariable frequency-domain measures of a square loop transfer ``L``.

Pure numerics on python-control ``StateSpace`` objects, independent of the
robot: frequency grids, peaks of singular values (``||S||inf``,
``min sigma(I + L)``), the structured singular value's upper bound for
diagonal complex perturbations (the quantity ``ct.disk_margins`` asks
slycot's ``ab13md`` for), disk margins and their gain and phase ranges,
loop-at-a-time margins and delay margins.

Why not only python-control's own functions:

* ``ct.disk_margins`` needs slycot for a MIMO loop; :func:`mu_upper_bound`
  computes the same D-scaled upper bound with scipy (the bound is convex in
  the logarithms of the scalings), so the disk margins here are the same
  guaranteed lower bounds.
* ``ct.norm(S, p="inf")`` returns infinity for a realization with poles on
  the imaginary axis (or the unit circle) even when they are neither
  controllable nor observable, as the loop's three common modes are;
  :func:`peak_gain` searches the frequency response instead.
* ``ct.stability_margins`` reads the gain margin of ``a/(z - 1)`` as
  infinite although its phase crossover sits exactly at the Nyquist
  frequency, and can report a stability margin above the Nyquist
  frequency; :func:`siso_margins` evaluates the response on a grid up to
  ``pi/dt`` and checks the Nyquist point itself.

Frequencies are in rad/s throughout; a discrete system is evaluated at
``z = exp(j omega dt)`` for ``0 < omega <= pi/dt``.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from tdcr_sys.stability.linear import (
    frequency_response_matrices,
    minimal_siso_matrices,
    siso_grid_margins,
)

__all__ = [
    "evaluate",
    "response",
    "frequency_grid",
    "peak_gain",
    "min_return_difference",
    "mu_upper_bound",
    "disk_margin",
    "disk_gain_phase",
    "sensitivity_margins",
    "minimal_siso",
    "siso_margins",
    "loop_at_a_time",
    "simultaneous_delay_margin",
]

# Points of the default frequency grid, and the golden-section refinement's
# relative tolerance on omega.
GRID_POINTS = 600
_REFINE_XTOL = 1e-10


def evaluate(sys, omega: float) -> np.ndarray:
    """The frequency response matrix of ``sys`` at one frequency.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete system.
    omega : float
        Frequency, rad/s (at most ``pi/dt`` for a discrete system).

    Returns
    -------
    ndarray (p, m), complex
    """
    return response(sys, omega)[0]


def response(sys, omega) -> np.ndarray:
    """The frequency response matrices of ``sys`` on a grid, shape (n_omega, p, m).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete system.
    omega : array_like
        Frequencies, rad/s.
    """
    dt = sys.dt if sys.isdtime(strict=True) else 0.0
    return frequency_response_matrices(sys.A, sys.B, sys.C, sys.D, omega, dt)


def frequency_grid(poles, dt: float, n: int = GRID_POINTS) -> np.ndarray:
    """A logarithmic grid two decades around the loop's nonzero poles, rad/s.

    Parameters
    ----------
    poles : array_like of complex
        Closed-loop poles (continuous: s, 1/s; discrete: z).
    dt : float
        Sample time, s (0 = continuous); a discrete grid ends at ``pi/dt``.
    n : int, optional
        Number of points.
    """
    p = np.asarray(poles, dtype=complex)
    s = np.log(p[np.abs(p) > 0]) / dt if dt else p
    mag = np.abs(s)
    mag = mag[mag > 1e-6 * max(float(np.max(mag, initial=0.0)), 1e-300)]
    lo, hi = (float(mag.min()), float(mag.max())) if mag.size else (1.0, 1.0)
    w_lo = 1e-2 * lo
    w_hi = math.pi / dt if dt else 1e2 * hi
    return np.logspace(math.log10(w_lo), math.log10(max(w_hi, 10 * w_lo)), n)


def _refine(func, omega, values, largest: bool, w_max: float):
    """Polish the grid's extreme of ``func``: a dense local grid, then a bounded search.

    The extreme of a singular value can sit on a kink (two singular values
    crossing), where a bounded search alone may stop short; the local grid
    brackets it first.
    """
    from scipy.optimize import minimize_scalar

    sign = -1.0 if largest else 1.0
    i = int(np.argmax(values) if largest else np.argmin(values))
    lo = math.log(omega[max(i - 1, 0)])
    hi = math.log(min(omega[min(i + 1, len(omega) - 1)], w_max))
    best_w, best = float(omega[i]), float(values[i])
    if hi <= lo:
        return best, best_w
    local = np.linspace(lo, hi, 41)
    vals = np.array([sign * func(math.exp(x)) for x in local])
    j = int(np.argmin(vals))
    if vals[j] < sign * best:
        best_w, best = math.exp(float(local[j])), float(sign * vals[j])
    bounds = (float(local[max(j - 1, 0)]), float(local[min(j + 1, len(local) - 1)]))
    res = minimize_scalar(
        lambda x: sign * func(math.exp(x)),
        bounds=bounds,
        method="bounded",
        options={"xatol": _REFINE_XTOL},
    )
    if res.fun < sign * best:
        best_w, best = math.exp(float(res.x)), float(sign * res.fun)
    return best, best_w


def _w_max(sys, omega) -> float:
    return math.pi / sys.dt if sys.isdtime(strict=True) else float(omega[-1])


def peak_gain(sys, omega) -> tuple[float, float]:
    """Largest singular value over frequency (the H-infinity norm on the grid, refined).

    Parameters
    ----------
    sys : control.StateSpace
        E.g. the sensitivity ``S``.
    omega : array_like
        Frequency grid, rad/s.

    Returns
    -------
    (float, float)
        The peak (factor) and its frequency, rad/s.
    """
    omega = np.asarray(omega, dtype=float)

    def sigma_max(w):
        return float(np.linalg.svd(evaluate(sys, w), compute_uv=False)[0])

    vals = np.linalg.svd(response(sys, omega), compute_uv=False)[:, 0]
    return _refine(sigma_max, omega, vals, True, _w_max(sys, omega))


def min_return_difference(loop, omega) -> tuple[float, float]:
    """``min over omega of sigma_min(I + L(j omega))`` and its frequency.

    Equal to ``1 / ||S||inf``; computed from ``L`` itself as a second route.

    Parameters
    ----------
    loop : control.StateSpace
        Square loop transfer L.
    omega : array_like
        Frequency grid, rad/s.
    """
    omega = np.asarray(omega, dtype=float)
    eye = np.eye(loop.ninputs)

    def sigma_min(w):
        return float(np.linalg.svd(eye + evaluate(loop, w), compute_uv=False)[-1])

    vals = np.linalg.svd(eye + response(loop, omega), compute_uv=False)[:, -1]
    return _refine(sigma_min, omega, vals, False, _w_max(loop, omega))


def mu_upper_bound(m) -> float:
    """Upper bound of the structured singular value of ``m`` for complex scalar blocks.

    ``mu(M) <= min over positive diagonal D of sigma_max(D M D^-1)``; the
    minimum is taken over ``log D`` (a convex problem), started from
    Osborne's balancing of ``|M|``.  Exact for diagonal and rank-one ``M``
    and for up to three blocks.

    Parameters
    ----------
    m : array_like (n, n), complex
        The matrix (e.g. ``S - I/2`` at one frequency).
    """
    return _mu_scaled(np.asarray(m, dtype=complex), None)[0]


def _mu_scaled(m: np.ndarray, x0):
    """The D-scaled bound and its log-scalings; ``x0`` warm-starts the search."""
    from scipy.optimize import minimize

    n = m.shape[0]
    top = float(np.linalg.svd(m, compute_uv=False)[0])
    if n == 1 or top == 0.0:
        return top, np.zeros(max(n - 1, 0))

    def f(x):
        # log sigma_max(D M D^-1) and its gradient |u_i|^2 - |v_i|^2 in log d_i
        # (the top singular vectors u, v of the scaled matrix).
        d = np.exp(np.concatenate([[0.0], x]))
        u, s, vh = np.linalg.svd((d[:, None] * m) / d[None, :])
        grad = np.abs(u[:, 0]) ** 2 - np.abs(vh[0]) ** 2
        return math.log(max(s[0], 1e-300)), grad[1:]

    x_best = _osborne(np.abs(m)) if x0 is None else np.asarray(x0)
    res = minimize(f, x_best, jac=True, method="BFGS", options={"gtol": 1e-7, "maxiter": 200})
    if res.fun < f(x_best)[0]:
        x_best = res.x
    return float(min(top, math.exp(f(x_best)[0]))), x_best


def _osborne(a: np.ndarray, sweeps: int = 20) -> np.ndarray:
    """Log-scalings (relative to the first) that balance row and column norms of ``a``."""
    n = a.shape[0]
    off = (a + 1e-14 * max(float(a.max()), 1e-300)) * (1.0 - np.eye(n))
    logd = np.zeros(n)
    for _ in range(sweeps):
        d = np.exp(logd)
        scaled = (d[:, None] * off) / d[None, :]
        row = np.linalg.norm(scaled, axis=1)
        col = np.linalg.norm(scaled, axis=0)
        logd += 0.25 * np.log(col / row)
    return logd[1:] - logd[0]


def disk_gain_phase(alpha: float, skew: float = 0.0) -> dict:
    """Gain range and phase margin guaranteed by a disk margin ``alpha`` with skew ``sigma``.

    The disk ``{(1 + (1 - sigma) delta/2) / (1 - (1 + sigma) delta/2) : |delta| < alpha}``
    (python-control's ``disk_margins`` convention): skew 0 is the balanced
    disk, skew 1 the sensitivity-based one (``alpha = 1/||S||inf``).

    Parameters
    ----------
    alpha : float
        Disk margin (size of the disk), >= 0.
    skew : float, optional
        Skew sigma in [-1, 1].

    Returns
    -------
    dict
        ``gain_min``, ``gain_max`` (factors; None = unbounded),
        ``gain_margin_db`` (the smaller of the two distances from 1, dB;
        None = unbounded), ``phase_margin_deg``.
    """
    if math.isinf(alpha):
        return {
            "gain_min": 0.0,
            "gain_max": None,
            "gain_margin_db": None,
            "phase_margin_deg": 180.0,
        }
    lo = (1 - 0.5 * alpha * (1 - skew)) / (1 + 0.5 * alpha * (1 + skew))
    den = 1 - 0.5 * alpha * (1 + skew)
    if den == 0:
        # The disk is a half plane: the phase margin is the limit hi -> inf.
        c = lo
    else:
        hi_raw = (1 + 0.5 * alpha * (1 - skew)) / den
        c = (1 + lo * hi_raw) / (lo + hi_raw)
    # Where the disk's boundary crosses the unit circle (beyond -1: every phase).
    pm = math.degrees(math.acos(min(max(c, -1.0), 1.0)))
    hi = (1 + 0.5 * alpha * (1 - skew)) / den if den > 0 else math.inf
    lo = max(lo, 0.0)
    gm = min(1 / lo if lo > 0 else math.inf, hi)
    return {
        "gain_min": lo,
        "gain_max": None if math.isinf(hi) else hi,
        "gain_margin_db": None if math.isinf(gm) else 20 * math.log10(gm),
        "phase_margin_deg": pm,
    }


def disk_margin(sens, omega, skew: float = 0.0, structured: bool = True) -> dict:
    """Disk margin of a loop from its sensitivity ``S``: simultaneous, in every channel.

    ``alpha = 1 / max over omega of mu(S + (skew - 1)/2 I)`` with ``mu`` the
    upper bound of :func:`mu_upper_bound` for independent perturbations of
    each channel (``structured``), or the largest singular value for any
    coupled perturbation (full block, more conservative).  The loop stays
    stable for every simultaneous gain and phase change inside the disk.

    Parameters
    ----------
    sens : control.StateSpace
        Sensitivity S = (I + L)^-1.
    omega : array_like
        Frequency grid, rad/s.
    skew : float, optional
        Skew sigma (0 = balanced).
    structured : bool, optional
        Diagonal (independent per channel) or full-block perturbations.

    Returns
    -------
    dict
        ``alpha``, ``at_rad_s`` (the worst frequency), ``skew``,
        ``structure``, and the ranges of :func:`disk_gain_phase`.
    """
    omega = np.asarray(omega, dtype=float)
    shift = 0.5 * (skew - 1.0) * np.eye(sens.ninputs)

    warm = [None]

    def size(w):
        m = evaluate(sens, w) + shift
        if not structured:
            return float(np.linalg.svd(m, compute_uv=False)[0])
        # Neighbouring frequencies have nearly the same best scalings.
        val, warm[0] = _mu_scaled(m, warm[0])
        return val

    # The bound is cheap per point but not free: a coarser grid, then the refinement.
    step = max(1, len(omega) // 80)
    vals = np.array([size(w) for w in omega[::step]])
    # Every grid point around the coarse peak, then the bounded search.
    i = int(np.argmax(vals)) * step
    fine = omega[max(i - step, 0) : i + step + 1]
    peak, w_peak = _refine(size, fine, np.array([size(w) for w in fine]), True, _w_max(sens, omega))
    alpha = 1.0 / peak if peak > 0 else math.inf
    return {
        "alpha": alpha,
        "at_rad_s": w_peak,
        "skew": skew,
        "structure": "diagonal (each channel on its own)" if structured else "full block",
        **disk_gain_phase(alpha, skew),
    }


def sensitivity_margins(sens, comp, loop, omega) -> dict:
    """``||S||inf``, ``||T||inf``, ``min sigma(I + L)`` and the margins they guarantee.

    From ``a = min sigma(I + L)``: simultaneous gain changes in
    ``[1/(1 + a), 1/(1 - a)]`` and phase changes of ``+-2 asin(a/2)`` in
    all channels keep the loop stable.

    Parameters
    ----------
    sens, comp : control.StateSpace
        Sensitivity S and complementary sensitivity T.
    loop : control.StateSpace
        Loop transfer L.
    omega : array_like
        Frequency grid, rad/s.
    """
    s_inf, w_s = peak_gain(sens, omega)
    t_inf, w_t = peak_gain(comp, omega)
    a, w_a = min_return_difference(loop, omega)
    return {
        "S_inf": s_inf,
        "S_peak_rad_s": w_s,
        "T_inf": t_inf,
        "T_peak_rad_s": w_t,
        "min_sigma_I_plus_L": a,
        "min_sigma_at_rad_s": w_a,
        "guaranteed_from_min_sigma": {
            "gain_min": 1.0 / (1.0 + a),
            "gain_max": None if a >= 1 else 1.0 / (1.0 - a),
            "phase_margin_deg": math.degrees(2 * math.asin(min(a / 2, 1.0))),
        },
    }


def minimal_siso(sys) -> ct.StateSpace:
    """The controllable and observable part of a SISO system (orthogonal projections).

    Parameters
    ----------
    sys : control.StateSpace
        SISO system, continuous or discrete.
    """
    dt = sys.dt if sys.isdtime(strict=True) else 0.0
    a, b, c, d = minimal_siso_matrices(sys.A, sys.B, sys.C, sys.D, dt)
    return ct.ss(a, b, c, d, dt if dt else 0)


def siso_margins(sys, w_lo: float, w_hi: float) -> dict:
    """Gain, phase and delay margins of a SISO loop, and what ``ct.stability_margins`` says.

    The channel is first reduced to its controllable and observable part
    (:mod:`tdcr_sys.stability.linear`'s projections); the margins come
    from its frequency response on a grid refined by Brent's method
    (``tdcr_sys.stability.linear`` does the same for the ``v_cmd`` cut).
    The delay margin is ``phase margin / gain crossover``.

    Parameters
    ----------
    sys : control.StateSpace
        SISO loop transfer.
    w_lo, w_hi : float
        Frequency range searched, rad/s (a discrete loop: ``w_hi = pi/dt``).

    Returns
    -------
    dict
        ``gain_margin`` (factor, None = infinite), ``gain_margin_db``,
        ``phase_crossover_rad_s``, ``phase_margin_deg``,
        ``gain_crossover_rad_s``, ``delay_margin_s``, ``delay_margin_samples``
        (None for a continuous loop), ``order`` (of the minimal
        realization) and ``python_control`` (``ct.stability_margins`` of the
        minimal realization: gm, pm, wcg, wcp).
    """
    dt = sys.dt if sys.isdtime(strict=True) else 0.0
    a, b, c, d = minimal_siso_matrices(sys.A, sys.B, sys.C, sys.D, dt)
    out = siso_grid_margins(a, b, c, d, dt, w_lo, w_hi)
    pm, wc = out["phase_margin_deg"], out["gain_crossover_rad_s"]
    delay = None if pm is None or not wc else math.radians(pm) / wc
    out["delay_margin_s"] = delay
    out["delay_margin_samples"] = None if delay is None or not dt else delay / dt
    out["order"] = int(a.shape[0])
    out["python_control"] = _ct_margins(ct.ss(a, b, c, d, dt if dt else 0))
    return out


def _ct_margins(sys) -> dict:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = ct.stability_margins(sys)
    return {
        "gain_margin": None if not np.isfinite(gm) else float(gm),
        "phase_margin_deg": None if not np.isfinite(pm) else float(pm),
        "phase_crossover_rad_s": None if not np.isfinite(wpc) else float(wpc),
        "gain_crossover_rad_s": None if not np.isfinite(wgc) else float(wgc),
    }


def loop_at_a_time(loop, i: int):
    """Channel ``i`` of ``L`` with every other channel's loop closed (``ct.feedback``).

    The transfer seen when only channel ``i`` is broken:
    ``[L (I + K L)^-1]_ii`` with ``K`` the identity except ``K_ii = 0``.
    It equals ``1/S_ii - 1``.

    Parameters
    ----------
    loop : control.StateSpace
        Square loop transfer L.
    i : int
        Channel, 0-based.
    """
    k = np.eye(loop.ninputs)
    k[i, i] = 0.0
    closed = ct.feedback(loop, ct.ss([], [], [], k), sign=-1)
    return closed[i, i]


def simultaneous_delay_margin(loop, omega) -> tuple[float | None, float | None]:
    """Smallest equal delay in all channels that destabilizes the loop, s, and its frequency.

    ``I + exp(-j omega tau) L`` is singular where an eigenvalue of
    ``L(j omega)`` has modulus 1 and ``exp(j omega tau) = -lambda``.  The
    frequencies where the number of eigenvalues outside the unit circle
    changes are bracketed on the grid and bisected.

    Parameters
    ----------
    loop : control.StateSpace
        Square loop transfer L.
    omega : array_like
        Frequency grid, rad/s.

    Returns
    -------
    (float or None, float or None)
        Delay, s, and the crossover frequency, rad/s (None without a crossing).
    """
    omega = np.asarray(omega, dtype=float)

    def outside(w):
        return int(np.sum(np.abs(np.linalg.eigvals(evaluate(loop, w))) > 1.0))

    counts = np.sum(np.abs(np.linalg.eigvals(response(loop, omega))) > 1.0, axis=1)
    best = (None, None)
    for j in np.nonzero(np.diff(counts))[0]:
        lo, hi = float(omega[j]), float(omega[j + 1])
        n_lo = counts[j]
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            if outside(mid) == n_lo:
                lo = mid
            else:
                hi = mid
        w = math.sqrt(lo * hi)
        lam = np.linalg.eigvals(evaluate(loop, w))
        k = int(np.argmin(np.abs(np.abs(lam) - 1.0)))
        tau = (float(np.angle(-lam[k])) % (2 * math.pi)) / w
        if best[0] is None or tau < best[0]:
            best = (tau, w)
    return best
