"""Solving the shooting system: Newton steps, load continuation, the unloaded start.

* :func:`unloaded_start` -- the exact equilibrium without tip loads and
  gravity: every segment of the continuous model is then an arc of
  constant strain, known in closed form from the tensions; with given
  displacements the tensions solve a linear complementarity problem
  (slack tendons carry nothing), a convex quadratic programme solved by
  SciPy's non-negative least squares.
* :func:`newton` -- damped Newton steps (backtracking line search on the
  squared residual) with the forward-difference Jacobian, either fresh at
  every point (``fresh=True``) or reused from an earlier point and
  refreshed when a step does not shrink the residual enough (a chord
  method: warm-started solves of nearby loads need no new Jacobian).
* :func:`continuation` -- from a converged state, the loads are moved
  towards the target in steps that halve on failure and double on
  success, so the equilibrium returned is the one connected to the start
  (the unloaded robot for a cold solve).

Deterministic: the same inputs give the same iterations, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from tdcr_sys.errors import ConvergenceError
from tdcr_sys.rod.shooting import G_REF, Evaluation, Loads, System

__all__ = [
    "State",
    "unloaded_start",
    "newton",
    "continuation",
    "solve",
    "predict",
    "pose_chain",
    "tip_of",
    "on_branch",
]

_ARMIJO = 1e-4
_BACKTRACKS = 8
# a chord step that leaves more than this fraction of the residual asks for a new Jacobian
_SLOW = 0.25
# A solve stays on its branch of equilibria if its prediction (the first
# Newton step: the tangent) puts the tip within this many lengths of the
# predicted tip motion of where it converges, or within _BRANCH_ABS of the
# robot's length: a jump to another equilibrium moves the tip far more than
# a short load step does; the absolute allowance covers the corners of the
# branch where a tendon turns slack or taut.
_BRANCH = 2.5
_BRANCH_ABS = 0.01
# ... and no step may move the tip by more than this fraction of the length:
# a large load step can land on another branch that the tip test accepts
_MAX_TIP_STEP = 0.05
# Newton steps a load step may take: a step that needs more is halved
_STEP_ITER = 12
# a warm start that cannot continue 1/64 of the way from the last solution
# gives up on it and starts from the unloaded robot
_WARM_MIN_STEP = 2.0**-6


def tip_of(system: System, ev: Evaluation) -> np.ndarray:
    """The tip position (mm) of an evaluation, computed once.

    Parameters
    ----------
    system : System
        The shooting system.
    ev : Evaluation
        An evaluation (its base rows).
    """
    if ev.tip is None:
        ev.tip = pose_chain(system, ev)[1][-1]
    return ev.tip


def on_branch(system: System, end: Evaluation, pred: Evaluation, start: Evaluation) -> bool:
    """Whether a solve that went from ``start`` via ``pred`` to ``end`` kept its branch.

    The tip must land near its predicted place and move at most 5 % of the
    robot's length: larger steps are left to the continuation.

    Parameters
    ----------
    system : System
        The shooting system.
    end, pred, start : Evaluation
        The converged point, the prediction, the previous solution.
    """
    tip_end, tip_pred, tip_start = (tip_of(system, e) for e in (end, pred, start))
    length = system.model.total_length
    miss = np.linalg.norm(tip_end - tip_pred)
    allowed = max(_BRANCH * np.linalg.norm(tip_pred - tip_start), _BRANCH_ABS * length)
    moved = np.linalg.norm(tip_end - tip_start)
    return bool(miss <= allowed and moved <= _MAX_TIP_STEP * length)


@dataclass
class State:
    """A point of the shooting system with what was computed there.

    Attributes
    ----------
    x : ndarray
        Scaled unknowns.
    ev : Evaluation
        The base evaluation at ``x`` under ``loads``.
    loads : Loads
        The loads of ``ev``.
    jac : dict or None
        Jacobian pieces (:meth:`System.jacobian`), perhaps of an earlier point.
    residual : float
        Largest scaled residual at ``x``.
    converged : bool
        Whether ``residual`` is within the tolerance.
    x_refined : ndarray or None
        ``x`` after one more (unverified) chord step: a better point for
        extrapolating to the next solve (None: ``x``).
    start_ev, first_ev : Evaluation or None
        The base evaluations at Newton's start and after its first step (for
        :func:`on_branch`).
    """

    x: np.ndarray
    ev: Evaluation
    loads: Loads
    jac: dict | None
    residual: float
    converged: bool
    x_refined: np.ndarray | None = None
    start_ev: Evaluation | None = None
    first_ev: Evaluation | None = None


# ---------------------------------------------------------------- start
def _arc_strains(system: System, tau: np.ndarray) -> np.ndarray:
    """Interval strains of the tendon-only equilibrium (constant per segment), shape (M, 6).

    With no external load the wrench of rod plus tendons vanishes; with
    every tendon parallel to the backbone, ``K_se (v - e3) = -sum T e3``
    and ``K_bt u = -sum T r x e3``.
    """
    tab = system.tab
    pres = system.mask * tau  # (M, T)
    xi = np.zeros((system.n_int, 6))
    xi[:, 2] = 1.0 - pres.sum(axis=1) / tab.kse[2]
    rxe3 = np.stack([tab.holes[:, 1], -tab.holes[:, 0], np.zeros(system.n_tendons)], axis=1)
    xi[:, 3:] = -(pres @ rxe3) / tab.kbt
    return xi


def _lcp_tensions(system: System, lengths: np.ndarray) -> np.ndarray:
    """Tensions of the tendon-only equilibrium with commanded free lengths, N.

    On the arcs of :func:`_arc_strains` the path lengths are affine in the
    tensions, ``L = L_straight - A T``, so the slack ``l (1 + T/EA_t) - L``
    is ``q + B T`` with ``B`` symmetric positive definite: the complementarity
    problem is the convex programme min ``T.B.T/2 + q.T`` over ``T >= 0``.
    """
    model = system.model
    tab = system.tab
    seg_of = model.tendon_segments()
    lengths_seg = model.segment_lengths
    both = np.minimum(seg_of[:, None], seg_of[None, :])
    cum = np.cumsum(lengths_seg)
    per_pair = 1.0 / tab.kse[2] + (tab.holes @ tab.holes.T) / tab.kbt[0]
    mat = cum[both] * per_pair
    mat[np.diag_indices_from(mat)] += lengths / model.tendon_stiffness
    q = lengths - system.lstraight
    # scale to O(1) before the factorisation: tensions by T_ref, slack by d;
    # more than three holes per segment make B only semidefinite (tensions
    # that cancel), which a ridge far below round-off of the slack resolves
    scaled = mat * (system.tau_ref / system.len_ref)
    scaled[np.diag_indices_from(scaled)] += 1e-12 * np.max(np.diag(scaled))
    chol = scipy.linalg.cholesky(scaled, lower=False)
    rhs = scipy.linalg.solve_triangular(chol, -q / system.len_ref, trans="T")
    sol, _ = scipy.optimize.nnls(chol, rhs, maxiter=50 * len(q))
    return sol * system.tau_ref


def _interval_rotations(system: System, ev: Evaluation) -> np.ndarray:
    """Rotation of every interval's start in the base frame, shape (M, 3, 3)."""
    rots = [np.eye(3)]
    for j in range(system.n_int - 1):
        rots.append(rots[-1] @ ev.rows["rot"][j])
    return np.array(rots)


def gravity_predictor(system: System, x: np.ndarray, ev: Evaluation, gravity) -> np.ndarray:
    """``x`` with its gravity unknowns set from the current shape: ``R_j^T g``.

    Parameters
    ----------
    system : System
        The shooting system.
    x : ndarray
        Scaled unknowns of ``ev``.
    ev : Evaluation
        The evaluation at ``x`` (its interval rotations).
    gravity : ndarray, shape (3,)
        The gravity to predict for, m/s^2.
    """
    if not system.gravity:
        return x
    rots = _interval_rotations(system, ev)[1:]
    out = x.copy()
    out[system.i_grav : system.i_tau] = (np.einsum("jik,i->jk", rots, gravity) / G_REF).ravel()
    return out


def unloaded_start(system: System, loads: Loads) -> np.ndarray:
    """Scaled unknowns of the equilibrium of ``loads``' actuation alone.

    Exact for the continuous tendon model (arcs of constant strain); a
    close start for the discrete one.

    Parameters
    ----------
    system : System
        The shooting system.
    loads : Loads
        Its actuation is used; tip loads and gravity are left out.
    """
    if system.n_tau:
        tau = _lcp_tensions(system, loads.lengths)
    else:
        tau = loads.tensions
    x = np.zeros(system.n_x)
    x[: system.i_grav] = system.strain_unknowns(_arc_strains(system, tau))
    if system.n_tau:
        x[system.i_tau :] = tau / system.tau_ref
    return x


# ---------------------------------------------------------------- Newton
def _norm(r: np.ndarray) -> float:
    return float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else np.inf


def _trial(system, x, loads, full):
    """Evaluation, residual and its largest entry at ``x`` (infinite if not finite)."""
    with np.errstate(all="ignore"):
        try:
            ev = system.evaluate(x, loads, full=full)
        except np.linalg.LinAlgError:
            return None, None, np.inf
        r = system.residual(ev, loads)
    return ev, r, _norm(r)


def _merit(r) -> float:
    with np.errstate(over="ignore", invalid="ignore"):
        return float(r @ r)


def _refresh(system, x, loads):
    """``(jac, ev, r, norm)`` of a full evaluation at ``x``, or None where it is singular.

    A singular forward-difference column ends the iterations at the last
    point, whose evaluation and residual stay (the C twin stops there too).
    """
    ev, r, norm = _trial(system, x, loads, True)
    if ev is None:
        return None
    return system.jacobian(ev), ev, r, norm


def newton(system, x, loads, tol, max_iter, *, jac=None, ev=None, fresh=True):
    """Damped Newton iterations from ``x``; returns ``(State, iterations)``.

    Parameters
    ----------
    system : System
        The shooting system.
    x : ndarray
        Start (scaled unknowns).
    loads : Loads
        Actuation and external loads.
    tol : float
        Largest scaled residual accepted.
    max_iter : int
        Most Newton steps.
    jac : dict, optional
        Jacobian pieces to start from (a chord step; refreshed when needed).
    ev : Evaluation, optional
        The base evaluation at ``x`` under ``loads``, if already known.
    fresh : bool, optional
        A new Jacobian at every point (robust) rather than reusing ``jac``.
    """
    need_jac = fresh or jac is None
    if ev is None or need_jac:
        ev, r, norm = _trial(system, x, loads, need_jac)
        if ev is None:
            return State(x, ev, loads, jac, np.inf, False), 0
        if need_jac:
            jac = system.jacobian(ev)
    else:
        r = system.residual(ev, loads)
        norm = _norm(r)
    current = need_jac  # the Jacobian belongs to x
    it = 0
    start_ev = first_ev = ev
    while norm > tol and it < max_iter and np.isfinite(norm):
        try:
            dx = np.linalg.solve(system.newton_matrix(jac, ev, loads), -r)
        except np.linalg.LinAlgError:
            dx = None
        accepted, alpha = False, 1.0
        if dx is not None and np.all(np.isfinite(dx)):
            merit = _merit(r)
            for _ in range(_BACKTRACKS):
                ev_t, r_t, norm_t = _trial(system, x + alpha * dx, loads, fresh)
                if np.isfinite(norm_t) and _merit(r_t) <= (1.0 - 2.0 * _ARMIJO * alpha) * merit:
                    accepted = True
                    break
                alpha *= 0.5
        if not accepted:
            if current:
                break
            refreshed = _refresh(system, x, loads)
            if refreshed is None:
                break
            jac, ev, r, norm = refreshed
            current = True
            continue
        it += 1
        slow = norm_t > _SLOW * norm or alpha < 1.0
        x, ev, r, norm = x + alpha * dx, ev_t, r_t, norm_t
        if it == 1:
            first_ev = ev
        if fresh:
            jac, current = system.jacobian(ev), True
        elif slow and norm > tol:
            refreshed = _refresh(system, x, loads)
            if refreshed is None:
                break
            jac, ev, r, norm = refreshed
            current = True
        else:
            current = False
    if ev is not None and ev.cont.shape[0] > 1:
        ev = _base_of(ev)
    state = State(x, ev, loads, jac, norm, bool(norm <= tol))
    state.start_ev, state.first_ev = start_ev, first_ev
    return state, it


def _base_of(ev: Evaluation) -> Evaluation:
    """Column 0 of a full evaluation (what a later residual needs)."""
    return Evaluation(
        x=ev.x,
        cont=ev.cont[:1],
        w_tip=ev.w_tip[:1],
        rot_tip=ev.rot_tip[:1],
        lengths=ev.lengths[:1],
        rows=ev.rows,
        steps=ev.steps,
        tip=ev.tip,
    )


# ---------------------------------------------------------------- paths
def continuation(system, start: State, target: Loads, tol, max_iter, min_step):
    """Move the loads from ``start.loads`` to ``target`` in adaptive steps.

    Parameters
    ----------
    system : System
        The shooting system.
    start : State
        A converged state.
    target : Loads
        The loads to reach.
    tol : float
        Largest scaled residual accepted.
    max_iter : int
        Most Newton steps per load step.
    min_step : float
        Smallest load step (fraction of the way) before giving up.

    Returns
    -------
    (State, int)
        The converged state at ``target`` and the Newton steps taken.

    Raises
    ------
    ConvergenceError
        When the load step falls below ``min_step``.
    """
    lam, step, total = 0.0, 1.0, 0
    state, before = start, None  # the last two converged points: (lam, x)
    while lam < 1.0:
        nxt = min(1.0, lam + step)
        loads = start.loads.blend(target, nxt)
        if before is None:
            x0 = gravity_predictor(system, state.x, state.ev, loads.gravity)
        else:  # secant along the path of the last two points
            x0 = state.x + (nxt - lam) / (lam - before[0]) * (state.x - before[1])
        # chord steps first (cheap); a new Jacobian at every point if they fail
        # (e.g. from tendons at the edge of slack, where the old one misleads)
        for fresh in (False, True):
            trial, it = newton(
                system, x0, loads, tol, min(max_iter, _STEP_ITER), jac=state.jac, fresh=fresh
            )
            total += it
            pred = trial.first_ev if before is None else trial.start_ev
            accept = trial.converged and on_branch(system, trial.ev, pred, state.ev)
            if accept:
                break
        if accept:
            before = (lam, state.x)
            lam, state = nxt, trial
            step = min(2.0 * step, 1.0)
            continue
        step *= 0.5
        if step < min_step:
            raise ConvergenceError(
                f"the rod statics did not converge: the load continuation stalled at "
                f"{100.0 * lam:.4g} % of the way to the loads (the equilibrium branch may end "
                f"there: the robot would snap through, or the loads are too large); largest "
                f"scaled residual {trial.residual:.3g}",
                residual=state.residual if lam > 0 else trial.residual,
                iterations=total,
                fraction=lam,
            )
    return state, total


def solve(system, loads: Loads, tol, max_iter, min_step, history=()):
    """The equilibrium of ``loads``, from the last of ``history`` or from the unloaded robot.

    With a history: its prediction, then continuation from its last state,
    then (if that stalls) the cold path: continuation from the exact
    equilibrium of the actuation alone.

    Parameters
    ----------
    system : System
        The shooting system.
    loads : Loads
        Actuation and external loads.
    tol : float
        Largest scaled residual accepted.
    max_iter : int
        Most Newton steps per attempt.
    min_step : float
        Smallest continuation step.
    history : sequence of State, optional
        Converged states of the same system, oldest first (e.g. the last
        calls' of a control loop); empty for a cold start.

    Returns
    -------
    (State, int)
        The converged state and the Newton steps taken.
    """
    if history and _on_edge(system, history[-1], tol):
        # a tendon exactly at the edge of slack (the straight start: all of
        # them), where Newton has no good direction: the cold path is exact
        history = ()
    if history:
        state, total = _warm(system, loads, tol, max_iter, history)
        if state.converged:
            return state, total
        try:
            state, it = continuation(
                system, history[-1], loads, tol, max_iter, max(min_step, _WARM_MIN_STEP)
            )
            return state, total + it
        except ConvergenceError as exc:
            # e.g. from a robot whose tendons are all just taut and slack at
            # once (the straight start), where Newton has no good direction:
            # start again from the unloaded robot
            total += exc.iterations
    else:
        total = 0
    return _cold(system, loads, tol, max_iter, min_step, total)


def _on_edge(system: System, state: State, tol: float) -> bool:
    """Whether a tendon of ``state`` is both unloaded and exactly at its length."""
    if not system.n_tau:
        return False
    a = state.x[system.i_tau :]
    b = system.gaps(state.ev, state.x, state.loads) / system.len_ref
    return bool(np.any((np.abs(a) <= tol) & (np.abs(b) <= tol)))


def _cold(system, loads: Loads, tol, max_iter, min_step, total):
    """From the exact equilibrium of the actuation alone, continue to ``loads``."""
    base = loads.external_scaled(0.0)
    x0 = unloaded_start(system, loads)
    start, it = newton(system, x0, base, tol, max_iter, fresh=True)
    total += it
    if not start.converged:
        raise ConvergenceError(
            "the rod statics did not converge for the actuation alone "
            f"(largest scaled residual {start.residual:.3g})",
            residual=start.residual,
            iterations=total,
            fraction=0.0,
        )
    try:
        state, it = continuation(system, start, loads, tol, max_iter, min_step)
    except ConvergenceError as exc:
        exc.iterations += total
        raise
    return state, total + it


def _combine(items, coeffs):
    """``sum c_i item_i`` of unknown vectors or of Loads (same mode)."""
    if isinstance(items[0], np.ndarray):
        return sum(c * a for c, a in zip(coeffs, items))
    fields = ("tensions", "lengths", "force", "moment", "gravity")
    out = {}
    for f in fields:
        vals = [getattr(a, f) for a in items]
        out[f] = None if vals[0] is None else sum(c * v for c, v in zip(coeffs, vals))
    return Loads(**out)


# extrapolation to the next point from the last one, two or three (oldest first)
_EXTRAPOLATIONS = ((1.0,), (-1.0, 2.0), (1.0, -3.0, 3.0))
_TIE = 1e-9  # load distances (scaled units) closer than this are equal


def _load_distance(system: System, a: Loads, b: Loads) -> float:
    """Largest difference of two loads in the scaled units of the residual."""
    parts = [
        (a.force - b.force) / system.f_ref,
        (a.moment - b.moment) / system.m_ref,
        (a.gravity - b.gravity) / G_REF,
    ]
    if a.lengths is not None:
        parts.append((a.lengths - b.lengths) / system.len_ref)
    else:
        parts.append((a.tensions - b.tensions) / system.tau_ref)
    return float(np.max(np.abs(np.concatenate(parts))))


def predict(system: System, history, loads: Loads):
    """Start of a warm solve: the history extrapolated to the point nearest ``loads``.

    The last one, two or three solutions give a constant, linear or
    quadratic extrapolation (calls of a control loop are equally spaced in
    time); the one whose equally extrapolated loads come closest to
    ``loads`` is used, the higher order of equally close ones.

    Parameters
    ----------
    system : System
        The shooting system.
    history : sequence of State
        Converged states, oldest first.
    loads : Loads
        The loads to solve for.

    Returns
    -------
    (ndarray, Loads)
        The extrapolated unknowns and the loads they extrapolate to.
    """
    cands = []
    for coeffs in _EXTRAPOLATIONS[: len(history)]:
        used = history[len(history) - len(coeffs) :]
        cand = _combine([s.loads for s in used], coeffs)
        cands.append((_load_distance(system, cand, loads), coeffs, used, cand))
    nearest = min(c[0] for c in cands)
    # loads that follow a straight line are extrapolated exactly by all but
    # the constant: round-off must not decide, the highest order does
    best = [c for c in cands if c[0] <= nearest + _TIE][-1]
    xs = [s.x if s.x_refined is None else s.x_refined for s in best[2]]
    best = (best[0], _combine(xs, best[1]), best[3])
    return best[1], best[2]


def _warm(system, loads, tol, max_iter, history):
    """Newton (chord) steps from the history's prediction; ``(State, iterations)``."""
    last = history[-1]
    x_c, loads_c = predict(system, history, loads)
    if not _same_integration(system, last.loads, loads):
        x0 = gravity_predictor(system, x_c, last.ev, loads.gravity)
        state, it = newton(system, x0, loads, tol, max_iter, jac=last.jac, fresh=False)
        if state.converged and not on_branch(system, state.ev, state.start_ev, last.ev):
            state.converged = False
        return state, it
    # the integration at the last solution serves any tip load and commanded
    # lengths: one linearised step corrects the prediction for the loads'
    # departure from its extrapolated loads, before anything is integrated
    diff = system.residual(last.ev, loads) - system.residual(last.ev, loads_c)
    try:
        dx = np.linalg.solve(system.newton_matrix(last.jac, last.ev, loads), -diff)
    except np.linalg.LinAlgError:
        dx = np.zeros_like(x_c)
    x_pred = x_c + dx
    state, it = newton(system, x_pred, loads, tol, max_iter, jac=last.jac, fresh=False)
    if state.converged and not on_branch(system, state.ev, state.start_ev, last.ev):
        state.converged = False  # it left the branch: continue from the last solution
    if state.converged:
        state.x_refined = refine(system, state)
    return state, it + 1


def refine(system: System, state: State) -> np.ndarray:
    """One chord step from a solved state, without integrating: its unknowns, refined.

    A solution is only known to within the tolerance; extrapolating from
    such points multiplies their errors (by up to 7 for three points), so
    the extrapolation uses this cheaper, more accurate estimate instead.

    Parameters
    ----------
    system : System
        The shooting system.
    state : State
        A converged state with a Jacobian.
    """
    r = system.residual(state.ev, state.loads)
    try:
        return state.x - np.linalg.solve(system.newton_matrix(state.jac, state.ev, state.loads), r)
    except np.linalg.LinAlgError:
        return state.x


def _same_integration(system: System, a: Loads, b: Loads) -> bool:
    """Whether two loads integrate alike (same given tensions and gravity)."""
    if not np.array_equal(a.gravity, b.gravity):
        return False
    return system.n_tau > 0 or np.array_equal(a.tensions, b.tensions)


def pose_chain(system: System, ev: Evaluation):
    """Rotation and position of every interval's start and of the tip, base frame.

    Parameters
    ----------
    system : System
        The shooting system.
    ev : Evaluation
        An evaluation (its base rows).

    Returns
    -------
    (ndarray, ndarray)
        Rotations (M + 1, 3, 3) and positions (M + 1, 3), mm.
    """
    rots, poss = [np.eye(3)], [np.zeros(3)]
    for j in range(system.n_int):
        poss.append(poss[-1] + rots[-1] @ ev.rows["pos"][j])
        rots.append(rots[-1] @ ev.rows["rot"][j])
    return np.array(rots), np.array(poss)
