"""Linearized stability analysis of the real interconnected closed loop (SPEC section 9).

Everything here starts from :func:`tdcr_sys.loop.closed_loop` with a fixed
target, i.e. the same six blocks the simulator runs, and linearizes that
interconnect with ``ct.linearize``; no matrix is written by hand.

Steps of one analysis (:func:`analyze`):

1. **Operating point** (:func:`find_equilibrium`).  ``ct.find_operating_point``
   only converges from near an equilibrium (SPEC section 12), so the
   equilibrium is first *reached by simulation*: the continuous loop with
   the target frozen is stepped with explicit Euler steps (which is the
   discrete loop at a step ``h``) from the start configuration (default:
   straight, as in the paper's experiments) until the tendon rates are
   below ``1e-6`` mm/s, then refined with ``ct.find_operating_point``
   (Levenberg-Marquardt: the Jacobian is singular in the three common-mode
   directions).  An equilibrium needs ``e = 0`` *and* a zero null-space term
   ``(I - J# J)(psi0 - psi) = 0``; both are checked with plain numpy, as are
   the conditions for the linearization to mean anything: no straight
   segment (where ``phi`` is undefined and ``psi(q)`` is not
   differentiable), a full-rank task Jacobian and no tendon at a length
   limit.  Where these fail, :class:`NoEquilibriumError` says why.
2. **Linearization**: ``ct.linearize`` of the interconnect (continuous time,
   or the discrete loop at ``dt``), as the average of a forward
   (``eps``) and a backward (``-eps``) difference, i.e. a central
   difference (python-control differences forward only; the forward
   error at its default ``eps = 1e-6`` is ~5e-7 on the -Kp modes, the
   central one at ``eps = 1e-4`` mm below 1e-8).
3. **Modes** (:func:`classify_modes`): by invariant subspaces, not by
   guesswork on eigenvalues: the subspace unobservable from ``(p, psi)``
   is the common mode (uniform change of one segment's three tendons,
   checked against those vectors); the subspace unobservable from ``p``
   but not from ``psi`` carries the null-space (self-motion) modes; the
   rest are the task-space modes, observable in ``p``.
4. **Ranks and margins**: controllability/observability ranks of the FK
   plant block alone (input ``q_dot``, outputs ``p``, ``psi``), of the
   *actuated plant* (the same loop cut at the controller output:
   input ``v_cmd``, blocks ik, tendon_map, motor, plant) and observability
   of the closed loop; loop-at-a-time gain and phase margins of the loop
   transfer ``L = Kp C (sI - A)^-1 B`` cut at ``v_cmd``.

Studies (each also a ``tdcr-sys stability --study`` option, with PNG plots):
:func:`gain_study` (eigenvalues over Kp and k0 for the discrete loop, the
boundary ``Kp dt = 2`` found numerically and confirmed by nonlinear
simulation), :func:`path_study` (linearizations along the circle and the
spiral) and :func:`saturation_study` (where the linear prediction stops
holding because the motors saturate).

What the linearization does not capture: the motor speed limit
(``|r omega| <= 5`` mm/s: the loop is linear only while every commanded
tendon rate is inside it), the hold at the tendon length limits (a
different, switched system), and the jump of the paper's null-space term
where a ``phi`` difference crosses +-pi or a segment is straight.

Findings this module reproduces (see ``tests/test_stability.py``):

* At FK(psi0) the continuous loop has exactly -Kp (x3), -k0 (x3), 0 (x3);
  elsewhere -Kp (x3) stays exact while the null-space modes carry the
  curvature of P(psi) = P_d (at (50, 0, 90), psi0 = 0, Kp = 30:
  -2.789, -1.712, -0.524).  The discrete loop has 1 + dt lambda, so the
  boundary is Kp dt = 2 (and k0 dt |lambda_null(k0 = 1)| = 2).
* The equilibrium is a 3-parameter family in tendon space (any common
  mode); saturation on the way there shifts the common mode, so the
  reached tendon lengths differ from ``tendon_lengths(psi)`` by a uniform
  offset per segment.
* With the paper's null-space objective several targets have no clean
  equilibrium: the term drives a bending angle to 0, where it jumps, and
  the loop keeps the tip on target while the tendons chatter (e.g.
  (30, 0, 135) and the spiral's start (50, 0, 120)).  Along the circle a
  branch of equilibria ends in a fold (the slowest null-space eigenvalue
  goes to 0, e.g. near t = 16.1 s when continued from the start); the
  mirrored branch exists there, so every circle point has a stable
  equilibrium.
* Damped least squares (``damping > 0``) moves the equilibrium off target
  by ``(k0/Kp) lambda^2 (J J^T)^-1 J z`` and perturbs the -Kp modes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys as _sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.loop import LoopEvaluator, closed_loop
from tdcr_sys.parameters import BLOCK_PARAMS, IK_OBJECTIVES, loop_parameters
from tdcr_sys.robot import Robot, wrap_angle
from tdcr_sys.validation import check_number

__all__ = [
    "NoEquilibriumError",
    "Equilibrium",
    "Mode",
    "StabilityAnalysis",
    "find_equilibrium",
    "linearize_system",
    "classify_modes",
    "actuated_plant",
    "loop_margins",
    "analyze",
    "gain_study",
    "find_kp_boundary",
    "confirm_boundary",
    "path_study",
    "saturation_study",
    "saturation_error",
    "nullspace_term",
    "format_report",
    "plot_point",
    "plot_gains",
    "plot_path",
    "plot_saturation",
    "public",
    "add_cli",
    "main",
    "DEFAULT_TARGET",
]

# The circle's start point (eq. 14 at t = 0), mm: SPEC section 11 default.
DEFAULT_TARGET = (50.0, 0.0, 90.0)

# Equilibrium tests.  Rates in mm/s, errors in mm, null-space term in rad.
_SWITCH_RATE = 1e-6  # Euler search hands over to find_operating_point below this |q_dot|
_RATE_TOL = 1e-9  # |q_dot| accepted at the refined equilibrium
_ERROR_TOL = 1e-8  # |e| accepted
_NULL_TOL = 1e-8  # |(I - J#J)(psi0 - psi)| accepted
# Below this bending angle (rad) a segment counts as straight: phi is then
# ill-defined and theta = hypot(u, v) is not differentiable in the tendon
# lengths, so there is no smooth linearization.
_STRAIGHT_THETA = 1e-3
# Largest gain used while *reaching* the equilibrium (1/s).  The set of
# equilibria (e = 0, null-space term 0) does not depend on Kp, and a
# moderate gain keeps the Euler search stable with large steps.
_SEARCH_KP_MAX = 50.0
# Relative singular-value threshold for subspace ranks (central-difference
# noise in truly unobservable directions is ~1e-12).
_RANK_TOL = 1e-6
# Threshold for grouping modes (see classify_modes).
_CLASS_TOL = 1e-3

# Parameters accepted besides kp, k0, psi0 (validated again by closed_loop).
_ALLOWED_PARAMS = ("damping", "objective", "omega_max", "pulley_radius", "hold")


def _rate_limit(params: dict) -> float:
    """Motor limit ``pulley_radius * omega_max`` (mm/s) of loop parameters (block defaults)."""
    motor = BLOCK_PARAMS["motor"]
    return float(params.get("pulley_radius", motor["pulley_radius"])) * float(
        params.get("omega_max", motor["omega_max"])
    )


class NoEquilibriumError(ValueError):
    """No clean equilibrium exists (or was reached) for the requested operating point.

    Parameters
    ----------
    message : str
        One line: target, psi0 and why.
    diagnostics : dict, optional
        What the search saw (last configuration, rates, smallest bending angle).

    Attributes
    ----------
    diagnostics : dict
        As given.
    """

    def __init__(self, message: str, diagnostics: dict | None = None):
        super().__init__(message)
        self.diagnostics = diagnostics or {}


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------
def _vector(name: str, value, n: int, unit: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers ({unit}), got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(f"{name} must be {n} numbers ({unit}), got {arr.size}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite numbers ({unit}), got {arr.tolist()}")
    return arr


def _check_params(params: dict) -> dict:
    unknown = sorted(set(params) - set(_ALLOWED_PARAMS))
    if unknown:
        raise ValueError(
            f"unknown or unsupported parameter(s) {unknown} for the stability analysis "
            f"(it linearizes about an undisturbed equilibrium); allowed: "
            f"kp, k0, psi0, {', '.join(_ALLOWED_PARAMS)}"
        )
    return dict(params)


def _resolve_target(robot: Robot, target, psi0) -> np.ndarray:
    """Target tip position, mm: given, else FK(psi0), else the circle's start point."""
    if target is None:
        target = robot.tip(psi0) if psi0 is not None else np.array(DEFAULT_TARGET)
    p = _vector("target", target, 3, "mm")
    dist = float(np.linalg.norm(p))
    if dist > robot.reach() * (1.0 + 1e-12):
        raise ValueError(
            f"target ({p[0]:g}, {p[1]:g}, {p[2]:g}) mm is unreachable: it is {dist:.3f} mm "
            f"from the base, the robot reaches at most {robot.reach():.3f} mm"
        )
    return p


# ---------------------------------------------------------------------------
# operating point
# ---------------------------------------------------------------------------
def _pinv(jac: np.ndarray) -> np.ndarray:
    return np.linalg.pinv(jac, rcond=1e-12)


def nullspace_term(robot: Robot, psi, psi0, objective: str = "paper") -> np.ndarray:
    """The null-space term ``(I - J# J) z`` of eq. 11 (rad), written with plain numpy.

    ``z = wrap(psi0 - psi)`` (the paper) or the bending-angle part only
    (``"min-bending"``).  Independent of the IK block's arithmetic, so it
    checks the equilibrium rather than restating the block.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi, psi0 : array_like, shape (2n,)
        Configuration and null-space target, rad.
    objective : {"paper", "min-bending"}
        Null-space objective (SPEC section 4).
    """
    psi = np.asarray(psi, dtype=float)
    z = np.asarray(psi0, dtype=float) - psi
    z[1::2] = wrap_angle(z[1::2]) if objective == "paper" else 0.0
    jac = robot.task_jacobian(psi)
    return z - _pinv(jac) @ (jac @ z)


@dataclass
class Equilibrium:
    """An equilibrium of the closed loop with a fixed target.

    Attributes
    ----------
    target : ndarray (3,)
        Fixed target P_d, mm.
    q : ndarray (9,)
        Tendon lengths (the loop state), mm.
    psi : ndarray (6,)
        Configuration, rad (theta >= 0, phi in (-pi, pi]).
    p : ndarray (3,)
        Tip position, mm.
    psi0 : ndarray (6,)
        Null-space target, rad.
    kp, k0 : float
        Gains, 1/s.
    error_mm : float
        ``|P_d - P|``, mm.
    nullspace_residual : float
        ``|(I - J#J)(psi0 - psi)|``, rad.
    rate_residual : float
        ``|q_dot|`` of the continuous loop at ``q``, mm/s.
    min_theta : float
        Smallest bending angle, rad.
    jacobian_singular_values : ndarray (3,)
        Singular values of the task Jacobian J, mm/rad.
    tendon_margin_mm : float
        Smallest distance of a tendon to its length limits (eq. 16), mm.
    search : dict
        How it was found: start configuration, loop time simulated (s),
        Euler step (s), steps, the find_operating_point message.
    params : dict
        Extra block parameters (objective, damping, motor).
    robot : Robot
        The robot the equilibrium belongs to.
    """

    target: np.ndarray
    q: np.ndarray
    psi: np.ndarray
    p: np.ndarray
    psi0: np.ndarray
    kp: float
    k0: float
    error_mm: float
    nullspace_residual: float
    rate_residual: float
    min_theta: float
    jacobian_singular_values: np.ndarray
    tendon_margin_mm: float
    search: dict
    params: dict = field(default_factory=dict)
    robot: Robot = field(default_factory=Robot, repr=False)

    def to_dict(self) -> dict:
        """JSON-ready description (SPEC section 11 ``operating_point``)."""
        return {
            "psi": self.psi.tolist(),
            "p": self.p.tolist(),
            "q": self.q.tolist(),
            "target": self.target.tolist(),
            "psi0": self.psi0.tolist(),
            "error_mm": self.error_mm,
            "nullspace_residual_rad": self.nullspace_residual,
            "rate_residual_mm_s": self.rate_residual,
            "min_theta_rad": self.min_theta,
            "jacobian_singular_values": self.jacobian_singular_values.tolist(),
            "tendon_margin_mm": self.tendon_margin_mm,
            "search": self.search,
        }


def _loop(robot, target, dt, kp, k0, psi0, params):
    return closed_loop(
        "circle",
        "none",
        dt=dt,
        robot=robot,
        trajectory=tuple(float(v) for v in target),
        kp=kp,
        k0=k0,
        psi0=None if psi0 is None else list(map(float, psi0)),
        **params,
    )


def _fmt_vec(v, digits=4) -> str:
    # Round-off (|x| < 1e-9) prints as 0, not as 6.4e-14.
    vals = [0.0 if abs(x) < 1e-9 else float(x) for x in np.asarray(v, dtype=float)]
    return "(" + ", ".join(f"{x:.{digits}g}" for x in vals) + ")"


def find_equilibrium(
    target=None,
    psi0=None,
    kp: float = 30.0,
    k0: float = 1.0,
    robot: Robot | None = None,
    psi_start=None,
    t_max: float = 200.0,
    **params,
) -> Equilibrium:
    """Reach the equilibrium of the loop with a fixed target by simulation, then refine it.

    Parameters
    ----------
    target : array_like (3,), optional
        Fixed target P_d, mm.  Default FK(psi0) if ``psi0`` is given, else
        the circle's start point (50, 0, 90).
    psi0 : array_like (6,), optional
        Null-space target configuration, rad (default straight).
    kp : float, optional
        Proportional gain Kp, 1/s (> 0).  The search itself runs at
        ``min(kp, 50)``: the equilibria do not depend on Kp.
    k0 : float, optional
        Null-space gain, 1/s (>= 0; 0 leaves a whole family of equilibria).
    robot : Robot, optional
        Robot (default the paper's).
    psi_start : array_like (6,), optional
        Start configuration of the search, rad (default straight, as in
        the paper's experiments).
    t_max : float, optional
        Longest loop time simulated while searching, s.
    **params
        ``damping``, ``objective``, ``omega_max``, ``pulley_radius``, ``hold``.

    Returns
    -------
    Equilibrium

    Raises
    ------
    NoEquilibriumError
        When the search does not settle within ``t_max`` or settles where
        the linearization is undefined (a straight segment, a
        rank-deficient J, a tendon at its length limit).
    ValueError
        For invalid input.
    """
    robot = Robot() if robot is None else robot
    params = _check_params(params)
    kp = check_number("kp", kp, 0.0, lo_open=True)
    k0 = check_number("k0", k0, 0.0)
    t_max = check_number("t_max", t_max, 0.0, lo_open=True)
    psi0_arr = (
        np.zeros(robot.n_config)
        if psi0 is None
        else _vector("psi0", psi0, robot.n_config, "rad: theta_1 phi_1 ... phi_3")
    )
    p_d = _resolve_target(robot, target, None if psi0 is None else psi0_arr)
    start = (
        robot.home()
        if psi_start is None
        else _vector("psi_start", psi_start, robot.n_config, "rad")
    )
    objective = params.get("objective", "paper")

    kp_search = min(kp, _SEARCH_KP_MAX)
    # Explicit Euler is stable for h*|lambda| < 2; 0.2/rate keeps it well
    # inside for the task (-Kp) and null-space (~ -k0 times curvature) modes.
    h = min(0.01, 0.2 / max(kp_search, k0, 1e-9))
    sys_c = _loop(robot, p_d, 0, kp_search, k0, psi0_arr, params)
    ev = LoopEvaluator(sys_c)
    x = robot.tendon_lengths(start)
    n_max = int(math.ceil(t_max / h))
    chunk = max(1, int(round(0.5 / h)))
    window = 20  # chunks = 10 s of loop time
    rate = math.inf
    steps = 0
    hist = []  # per chunk: (|q_dot|, smallest theta, which segment, |e|)
    chatter = False
    while steps < n_max:
        for _ in range(chunk):
            f = ev.rhs(0.0, x)
            x = x + h * f
        steps += chunk
        rate = float(np.linalg.norm(f))
        psi_now = robot.config_from_tendons(x)
        thetas = psi_now[0::2]
        err_now = float(np.linalg.norm(p_d - robot.tip(psi_now)))
        hist.append((rate, float(np.min(thetas)), int(np.argmin(thetas)) + 1, err_now))
        if rate < _SWITCH_RATE:
            break
        if len(hist) >= 3 * window:
            # Give up early on the chatter SPEC section 12 describes: the tip
            # is on target, a segment hovers near straight and the rates do
            # not decay (a decaying approach halves them well within 10 s).
            last = hist[-window:]
            before = hist[-2 * window : -window]
            if (
                max(r[3] for r in last) < 1e-3
                and min(r[1] for r in last) < 0.05
                and max(r[0] for r in last) > 0.5 * max(r[0] for r in before)
            ):
                chatter = True
                break
    psi_now = robot.config_from_tendons(x)
    last = hist[-window:]
    low = min(last, key=lambda r: r[1]) if last else None
    diag = {
        "psi": psi_now.tolist(),
        "p": robot.tip(psi_now).tolist(),
        "rate_mm_s": rate,
        "t_simulated_s": steps * h,
        "min_theta_rad_last_10s": None if low is None else low[1],
        "chatter": chatter,
    }
    where = f"target {_fmt_vec(p_d)} mm, psi0 = {_fmt_vec(psi0_arr, 3)} rad"
    if rate >= _SWITCH_RATE:
        err = float(np.linalg.norm(p_d - robot.tip(psi_now)))
        if err < 1e-3 and low is not None and low[1] < 0.05:
            k = low[2]
            why = (
                f"the tip is on target (|e| = {err:.1e} mm) but the null-space term keeps "
                f"moving the robot (|q_dot| up to {max(r[0] for r in last):.2g} mm/s after "
                f"{steps * h:.0f} s): it drives theta_{k} towards 0 (down to {low[1]:.1e} rad), "
                f"where phi_{k} is undefined and the paper's term jumps; the loop chatters "
                f"there instead of settling, so no equilibrium with e = 0 and "
                f"(I - J#J)(psi0 - psi) = 0 is reached from this start (try another start, "
                f"psi0 or objective min-bending)"
            )
        else:
            why = (
                f"the loop did not settle within {t_max:g} s of simulated time "
                f"(|e| = {err:.2g} mm, |q_dot| = {rate:.2g} mm/s); raise t_max if it is "
                f"only slow"
            )
        raise NoEquilibriumError(f"no clean equilibrium for {where}: {why}", diag)

    # Refine on the continuous loop with the requested gains.
    sys_a = _loop(robot, p_d, 0, kp, k0, psi0_arr, params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        op = ct.find_operating_point(
            sys_a,
            x,
            np.zeros(0),
            return_result=True,
            root_method="lm",
            root_kwargs={"options": {"xtol": 1e-14, "ftol": 1e-14}},
        )
    xr = np.asarray(op.states if op.states is not None else op.result.x, dtype=float)
    ev_a = LoopEvaluator(sys_a)
    rate_r = float(np.linalg.norm(ev_a.rhs(0.0, xr)))
    if not (np.all(np.isfinite(xr)) and rate_r <= max(rate, _RATE_TOL)):
        # find_operating_point made it worse: keep the simulated point.
        xr, rate_r = x, float(np.linalg.norm(ev_a.rhs(0.0, x)))
    psi = robot.config_from_tendons(xr)
    p = robot.tip(psi)
    err = float(np.linalg.norm(p_d - p))
    null = float(np.linalg.norm(nullspace_term(robot, psi, psi0_arr, objective)))
    sv = np.linalg.svd(robot.task_jacobian(psi), compute_uv=False)
    lo, hi = robot.tendon_limits()
    margin = float(np.min(np.minimum(xr - lo, hi - xr)))
    eq = Equilibrium(
        target=p_d,
        q=xr,
        psi=psi,
        p=p,
        psi0=psi0_arr,
        kp=kp,
        k0=k0,
        error_mm=err,
        nullspace_residual=null,
        rate_residual=rate_r,
        min_theta=float(np.min(psi[0::2])),
        jacobian_singular_values=sv,
        tendon_margin_mm=margin,
        search={
            "start_psi": start.tolist(),
            "euler_step_s": h,
            "search_kp": kp_search,
            "t_simulated_s": steps * h,
            "steps": steps,
            "rate_before_refine_mm_s": rate,
            "find_operating_point": str(op.result.message),
        },
        params=params,
        robot=robot,
    )
    diag.update(eq.to_dict())
    problems = []
    # With damped least squares the loop settles with a small steady error
    # (e = -(k0/Kp) lambda^2 (J J^T)^-1 J z): an equilibrium, not e = 0.
    exact_ik = float(params.get("damping", 0.0)) == 0.0
    if exact_ik and err > _ERROR_TOL:
        problems.append(f"|e| = {err:.2g} mm is not 0")
    if exact_ik and k0 > 0 and null > _NULL_TOL:
        problems.append(f"the null-space term |(I - J#J)(psi0 - psi)| = {null:.2g} rad is not 0")
    if rate_r > 1e3 * _RATE_TOL:
        problems.append(f"the tendons still move (|q_dot| = {rate_r:.2g} mm/s)")
    if err > _ERROR_TOL and rate < _SWITCH_RATE and sv[-1] < 1e-6 * sv[0]:
        # Stopped, not settled: at a rank-deficient J (e.g. the straight start
        # with an error along the axis) J# e is 0 and the loop never moves.
        problems.append(
            f"the search stopped at psi = {_fmt_vec(psi, 3)} rad, where the task Jacobian "
            f"is rank-deficient (singular values {_fmt_vec(sv)} mm/rad) and J# e cannot "
            f"remove the error; start the search from a bent configuration (psi_start, "
            f"--start)"
        )
    if problems:
        raise NoEquilibriumError(f"no clean equilibrium for {where}: " + "; ".join(problems), diag)
    if eq.min_theta < _STRAIGHT_THETA:
        straight = [k + 1 for k in range(robot.n_segments) if psi[2 * k] < _STRAIGHT_THETA]
        k = straight[0]
        raise NoEquilibriumError(
            f"no clean equilibrium for {where}: the loop settles with segment(s) "
            f"{', '.join(map(str, straight))} straight (theta_{k} = {psi[2 * k - 2]:.2e} rad), "
            f"where phi is undefined and psi(q) is not differentiable; the linearization "
            f"is undefined there",
            diag,
        )
    if sv[-1] < 1e-6 * sv[0]:
        raise NoEquilibriumError(
            f"no clean equilibrium for {where}: the task Jacobian is rank-deficient there "
            f"(singular values {_fmt_vec(sv)} mm/rad)",
            diag,
        )
    if margin <= 0.0:
        raise NoEquilibriumError(
            f"no clean equilibrium for {where}: a tendon sits at its length limit "
            f"(margin {margin:.3g} mm), where the motors hold (a switched regime the "
            f"linearization does not describe)",
            diag,
        )
    return eq


# ---------------------------------------------------------------------------
# linearization and modes
# ---------------------------------------------------------------------------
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
    cmd = [i for i, lab in enumerate(sys.output_labels) if lab.startswith("q_dot_cmd[")]
    merged = {**getattr(sys, "params", {}), **(params or {})}
    if cmd and "omega_max" in merged and "pulley_radius" in merged:
        # A step whose commanded tendon rates reach the motor limit measures
        # the clipped slope, not the linear one (from Kp ~ 1e5 1/s at eps =
        # 1e-4 mm): shrink it so they stay at half the limit.  The rows of
        # q_dot_cmd themselves are exact: the clipping is downstream of them.
        limit = _rate_limit(merged)
        peak = abs(eps) * float(np.max(np.abs(np.hstack([fwd.C[cmd], fwd.D[cmd]]))))
        if peak > 0.5 * limit:
            eps = eps * 0.5 * limit / peak
            fwd = ct.linearize(sys, x, u, params=params, eps=eps)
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
    """Orthonormal basis of the controllable subspace of (A, B), and its complement."""
    return _basis(_krylov(_shifted(np.asarray(a), dt), np.asarray(b)))[:2]


def unobservable_subspace(a, c, dt=0, tol: float = _RANK_TOL):
    """Orthonormal basis of the unobservable subspace of (A, C), and its complement.

    ``tol`` is relative to the largest singular value of the scaled
    observability matrix (central differences leave ~1e-12 in truly
    unobservable directions).
    """
    obs, unobs, _ = _basis(_krylov(_shifted(np.asarray(a), dt).T, np.asarray(c).T), tol)
    return unobs, obs


def ctrb_rank(a, b, dt=0) -> int:
    """Controllability rank of (A, B), from a scaled Krylov matrix."""
    return controllable_subspace(a, b, dt)[0].shape[1]


def obsv_rank(a, c, dt=0) -> int:
    """Observability rank of (A, C), from a scaled Krylov matrix."""
    return np.asarray(a).shape[0] - unobservable_subspace(a, c, dt)[0].shape[1]


def common_mode_vectors(robot: Robot) -> np.ndarray:
    """Unit vectors of the uniform change of one segment's tendons, shape (n m, n)."""
    m = robot.tendons_per_segment
    out = np.zeros((robot.n_tendons, robot.n_segments))
    for k in range(robot.n_segments):
        out[k * m : (k + 1) * m, k] = 1.0 / math.sqrt(m)
    return out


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
        """JSON-ready."""
        return {
            "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
            "kind": self.kind,
            "s": [self.s.real, self.s.imag],
            "damping": self.damping,
            "natural_frequency_rad_s": self.natural_frequency,
            "time_constant_s": self.time_constant,
            "meaning": self.meaning,
        }


_MEANING = {
    "task": "tip error e, observable in p (e_dot = -Kp e)",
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


def classify_modes(
    a, c_p, c_psi, dt: float = 0.0, robot: Robot | None = None, tol: float = _CLASS_TOL
) -> dict:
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
    dict
        ``modes`` (list of :class:`Mode`, sorted by kind then eigenvalue),
        ``eigenvalues`` (all eigenvalues of A, complex), ``counts`` (per kind),
        ``common_mode_angle`` (largest principal angle, rad, between the
        found common-mode subspace and the uniform-tendon vectors).
    """
    a = np.asarray(a, dtype=float)
    n = a.shape[0]
    u_cm, _ = unobservable_subspace(a, np.vstack([c_p, c_psi]), dt, tol)
    u_pu, v_task = unobservable_subspace(a, c_p, dt, tol)
    # Null-space part: the p-unobservable subspace minus the common mode.
    proj = u_pu - u_cm @ (u_cm.T @ u_pu) if u_cm.shape[1] else u_pu
    w_null, _, _ = _basis(proj, 1e-3)
    w_null = w_null[:, : u_pu.shape[1] - u_cm.shape[1]]
    groups = []
    for kind, basis in (("common", u_cm), ("null", w_null), ("task", v_task)):
        if basis.shape[1]:
            groups += [(kind, lam) for lam in np.linalg.eigvals(basis.T @ a @ basis)]
    eig = np.linalg.eigvals(a)
    # Attach each eigenvalue of the full A to the nearest group eigenvalue
    # (an assignment, so repeated values across groups keep the counts).
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(eig[:, None] - np.array([g[1] for g in groups])[None, :])
    rows, cols = linear_sum_assignment(cost)
    kinds = [None] * n
    for r, cidx in zip(rows, cols):
        kinds[r] = groups[cidx][0]
    scale = max(1.0, float(np.max(np.abs(eig)))) if dt == 0 else 1.0 / dt
    zero_tol = 1e-7 * scale
    angle = None
    if robot is not None and u_cm.shape[1]:
        cmv = common_mode_vectors(robot)
        if u_cm.shape[1] == cmv.shape[1]:
            cosines = np.linalg.svd(u_cm.T @ cmv, compute_uv=False)
            angle = float(np.arccos(np.clip(np.min(cosines), -1.0, 1.0)))
    order = sorted(
        range(n),
        key=lambda i: (("task", "null", "common").index(kinds[i]), eig[i].real, eig[i].imag),
    )
    modes = [_mode(eig[i], kinds[i], dt, zero_tol) for i in order]
    counts = {k: sum(1 for m in modes if m.kind == k) for k in ("task", "null", "common")}
    return {
        "modes": modes,
        "eigenvalues": eig,
        "counts": counts,
        "common_mode_angle": angle,
        "bases": {"common": u_cm, "null": w_null, "task": v_task},
    }


# ---------------------------------------------------------------------------
# the actuated plant (loop cut at the controller output) and margins
# ---------------------------------------------------------------------------
def actuated_plant(loop) -> ct.InterconnectedSystem:
    """The closed loop's own blocks, cut between controller and IK.

    The IK's input ``v_cmd`` becomes the external input ``v_in`` (mm/s);
    every other connection is the loop's.  Outputs: ``p`` (mm), ``psi``
    (rad) and the controller's output ``v_fb`` (= Kp e, mm/s), so that the
    loop transfer cut at ``v_cmd`` is ``L = -d v_fb / d v_in``.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`tdcr_sys.loop.closed_loop`.
    """
    subs = loop.syslist
    owner = {}
    for s in subs:
        for lab in s.output_labels:
            owner.setdefault(lab, s.name)
    conns = [
        [f"{s.name}.{lab}", f"{owner[lab]}.{lab}"]
        for s in subs
        for lab in s.input_labels
        if not (s.name == "ik" and lab.startswith("v_cmd["))
    ]
    nc = loop.robot.n_config
    with warnings.catch_warnings():
        # The cut loop leaves e, omega and hold unused; that is intended.
        warnings.simplefilter("ignore")
        sys = ct.interconnect(
            subs,
            connections=conns,
            inplist=blocks.signal("ik.v_cmd", 3),
            inputs=blocks.signal("v_in", 3),
            outlist=blocks.signal("plant.p", 3)
            + blocks.signal("plant.psi", nc)
            + blocks.signal("controller.v_cmd", 3),
            outputs=blocks.signal("p", 3) + blocks.signal("psi", nc) + blocks.signal("v_fb", 3),
            params=loop.params,
            dt=loop.dt,
            name="actuated_plant",
        )
    sys.robot = loop.robot
    return sys


def _minimal_siso(a, b, c, d, dt):
    """Controllable-and-observable part of (A, b, c, d) by orthogonal projections."""
    vc, _ = controllable_subspace(a, b, dt)
    a1, b1, c1 = vc.T @ a @ vc, vc.T @ b, c @ vc
    _, obs = unobservable_subspace(a1, c1, dt)
    return obs.T @ a1 @ obs, obs.T @ b1, c1 @ obs, d


def _freq_resp(a, b, c, d, omega, dt):
    """Frequency response C (x I - A)^-1 B + D at x = j omega or exp(j omega dt)."""
    n = a.shape[0]
    out = []
    for w in np.atleast_1d(omega):
        x = np.exp(1j * w * dt) if dt else 1j * w
        out.append(c @ np.linalg.solve(x * np.eye(n) - a, b) + d if n else d.astype(complex))
    return np.array(out)


def _siso_margins(a, b, c, d, dt, w_lo, w_hi):
    """Gain and phase margins of one loop channel from its frequency response.

    python-control's ``stability_margins`` mis-reads the loop's integrator
    (a pole at ``1 + 1e-10`` from finite differences puts a phase
    crossover at omega = 0); this searches the response on a grid from
    ``w_lo`` to ``w_hi`` (the Nyquist frequency for discrete loops) and
    refines crossings with Brent's method.
    """
    from scipy.optimize import brentq

    def resp(w):
        return complex(_freq_resp(a, b, c, d, [w], dt)[0].squeeze())

    grid = np.logspace(math.log10(w_lo), math.log10(w_hi), 1500)
    vals = np.array([resp(w) for w in grid])
    logmag = np.log(np.abs(vals) + 1e-300)
    out = {
        "gain_margin": None,
        "gain_margin_db": None,
        "phase_crossover_rad_s": None,
        "phase_margin_deg": None,
        "gain_crossover_rad_s": None,
    }
    pms = []
    for i in np.nonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:]))[0]:
        wc = brentq(lambda w: math.log(abs(resp(w))), grid[i], grid[i + 1], xtol=1e-12)
        pm = 180.0 + math.degrees(np.angle(resp(wc)))
        pm = (pm + 180.0) % 360.0 - 180.0
        pms.append((pm, wc))
    if pms:
        pm, wc = min(pms)
        out["phase_margin_deg"], out["gain_crossover_rad_s"] = float(pm), float(wc)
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
    if gms:
        gm, wp = min(gms)
        out["gain_margin"] = float(gm)
        out["gain_margin_db"] = float(20.0 * math.log10(gm))
        out["phase_crossover_rad_s"] = float(wp)
    return out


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
    idx = [lin_open.output_labels.index(f"v_fb[{i}]") for i in range(3)]
    a = lin_open.A
    b = lin_open.B
    c = -lin_open.C[idx]
    d = -lin_open.D[idx]
    w_hi = math.pi / dt if dt else 1e3 * max(kp, 1.0)
    w_lo = 1e-4 * min(max(kp, 1e-3), w_hi)
    channels = []
    for i in range(3):
        ar, br, cr, dr = _minimal_siso(a, b[:, [i]], c[[i]], d[[i]][:, [i]], dt)
        m = _siso_margins(ar, br, cr, dr, dt, w_lo, w_hi)
        m["order"] = int(ar.shape[0])
        channels.append(m)
    grid = np.logspace(math.log10(w_lo), math.log10(w_hi), 400)
    resp = _freq_resp(a, b, c, d, grid, dt)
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
# the analysis
# ---------------------------------------------------------------------------
def _output_rows(lin, name: str, n: int) -> list[int]:
    return [lin.output_labels.index(f"{name}[{i}]") for i in range(n)]


def _ranks(lin, dt, nc) -> dict:
    cp = lin.C[_output_rows(lin, "p", 3)]
    cpsi = lin.C[_output_rows(lin, "psi", nc)]
    out = {"states": int(lin.nstates)}
    if lin.ninputs:
        out["controllability"] = ctrb_rank(lin.A, lin.B, dt)
    out["observability_p"] = obsv_rank(lin.A, cp, dt)
    out["observability_psi"] = obsv_rank(lin.A, cpsi, dt)
    out["observability_p_psi"] = obsv_rank(lin.A, np.vstack([cp, cpsi]), dt)
    return out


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
        ``worst_direction_mm`` (smallest |e| that saturates some motor),
        ``best_direction_mm`` (largest |e| before saturation in the best
        direction), ``worst_direction`` (unit 3-vector of e), ``rate_limit_mm_s``,
        ``gain_singular_values`` (of ``J_q J#``, tendon mm/s per tip mm/s).
    """
    g = robot.tendon_jacobian(psi) @ _pinv(robot.task_jacobian(psi))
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


@dataclass
class StabilityAnalysis:
    """Result of :func:`analyze`.

    Attributes
    ----------
    equilibrium : Equilibrium
        The operating point.
    dt : float
        Sample time of the analysed loop, s (0 = continuous).
    modes : list of Mode
        Modes of the analysed loop (discrete when ``dt > 0``).
    modes_continuous : list of Mode
        Modes of the continuous loop.
    ranks : dict
        Controllability/observability ranks (plant, actuated plant, closed loop).
    margins : dict
        See :func:`loop_margins`.
    saturation : dict
        See :func:`saturation_error`.
    stable : bool
        All task-space and null-space modes asymptotically stable (the three
        common modes are marginal and neither controllable nor observable).
    verdict : str
        One paragraph.
    checks : dict
        Internal consistency numbers (discrete vs ``1 + dt lambda``,
        common-mode subspace angle, forward vs central difference).
    a_matrix : ndarray
        Linearized A of the analysed loop.
    """

    equilibrium: Equilibrium
    dt: float
    modes: list
    modes_continuous: list
    ranks: dict
    margins: dict
    saturation: dict
    stable: bool
    verdict: str
    checks: dict
    a_matrix: np.ndarray = field(repr=False, default=None)

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the analysed loop (complex), in mode order."""
        return np.array([m.eigenvalue for m in self.modes])

    def eigenvalues_of(self, kind: str, continuous: bool = False) -> np.ndarray:
        """Eigenvalues of one kind (``task``, ``null``, ``common``), sorted by real part."""
        modes = self.modes_continuous if continuous else self.modes
        return np.array(sorted((m.eigenvalue for m in modes if m.kind == kind), key=_key))

    def to_dict(self) -> dict:
        """JSON-ready (SPEC section 11 keys ``eigenvalues``, ``operating_point``, ``stable``)."""
        eq = self.equilibrium
        return {
            "eigenvalues": [[m.eigenvalue.real, m.eigenvalue.imag] for m in self.modes],
            "time_domain": "discrete" if self.dt else "continuous",
            "dt": self.dt,
            "eigenvalues_continuous": [
                [m.eigenvalue.real, m.eigenvalue.imag] for m in self.modes_continuous
            ],
            "modes": [m.to_dict() for m in self.modes],
            "operating_point": eq.to_dict(),
            "equilibrium_found": True,
            "stable": bool(self.stable),
            "verdict": self.verdict,
            "params": {"kp": eq.kp, "k0": eq.k0, "psi0": eq.psi0.tolist(), **eq.params},
            "ranks": self.ranks,
            "margins": self.margins,
            "linear_region": self.saturation,
            "checks": self.checks,
        }


def _key(z):
    return (round(complex(z).real, 9), complex(z).imag)


def _not_decaying(modes, dt, tol=1e-9) -> list:
    """Modes (task, null) that are not asymptotically stable."""
    bad = []
    for m in modes:
        if m.kind == "common":
            continue
        if (abs(m.eigenvalue) >= 1.0 - tol) if dt else (m.eigenvalue.real >= -tol):
            bad.append(m)
    return bad


def _fmt_eig(z: complex, digits=6) -> str:
    z = complex(z)
    re = 0.0 if abs(z.real) < 10 ** -(digits + 3) else z.real
    if abs(z.imag) < 10 ** -(digits + 3):
        return f"{re:.{digits}g}"
    return f"{re:.{digits}g}{z.imag:+.{digits}g}j"


def _group_summary(modes, kind) -> str:
    vals = sorted((m.eigenvalue for m in modes if m.kind == kind), key=_key)
    out = []
    for v in vals:
        text = _fmt_eig(v, 4)
        if out and out[-1][0] == text:
            out[-1][1] += 1
        else:
            out.append([text, 1])
    return ", ".join(t if n == 1 else f"{t} (x{n})" for t, n in out)


def _verdict(modes, dt, eq, sat, ranks) -> tuple[bool, str]:
    bad = _not_decaying(modes, dt)
    dom = "z" if dt else "s"
    counts = {k: sum(1 for m in modes if m.kind == k) for k in ("task", "null", "common")}
    n = ranks["closed_loop"]["states"]
    cm = (
        f"The {counts['common']} common-mode modes ({_group_summary(modes, 'common')}) are "
        f"marginal but neither controllable nor observable (ranks: actuated plant "
        f"controllability {ranks['actuated_plant'].get('controllability')}/{n}, closed-loop "
        f"observability from (p, psi) {ranks['closed_loop']['observability_p_psi']}/{n}): "
        f"uniform tendon offsets the loop neither sees nor changes."
    )
    valid = (
        f"Valid while no motor saturates (|e| below {sat['worst_direction_mm']:.3g} mm in the "
        f"worst direction) and no tendon reaches a limit (margin {eq.tendon_margin_mm:.2f} mm)."
    )
    if not bad:
        slow = max(
            (m for m in modes if m.kind != "common" and m.time_constant),
            key=lambda m: m.time_constant,
            default=None,
        )
        slow_txt = (
            f" Slowest: {slow.kind} mode, time constant {slow.time_constant:.3g} s." if slow else ""
        )
        groups = " and ".join(
            f"{name} modes at {dom} = {_group_summary(modes, kind)}"
            for kind, name in (("task", "task-space"), ("null", "null-space"))
            if counts[kind]
        )
        steady = (
            f" With damped least squares the tip settles {eq.error_mm:.2g} mm off target."
            if eq.error_mm > _ERROR_TOL
            else ""
        )
        text = f"STABLE: {groups} all decay.{slow_txt}{steady} {cm} {valid}"
        return True, text
    kinds = sorted({m.kind for m in bad})
    marginal = all(
        (abs(abs(m.eigenvalue) - 1.0) < 1e-7) if dt else abs(m.eigenvalue.real) < 1e-7 for m in bad
    )
    what = "; ".join(f"{k} modes at {dom} = {_group_summary(bad, k)}" for k in kinds)
    if marginal:
        extra = (
            " With k0 = 0 every configuration on P(psi) = P_d is an equilibrium."
            if "null" in kinds and eq.k0 == 0
            else ""
        )
        return False, f"MARGINALLY STABLE (not asymptotically): {what}.{extra} {cm}"
    hint = ""
    if dt and "task" in kinds:
        hint = f" Kp dt = {eq.kp * dt:.4g}: the discrete loop needs 0 < Kp dt < 2."
    return False, f"UNSTABLE: {what}.{hint}"


def analyze(
    target=None,
    psi0=None,
    kp: float | None = None,
    k0: float | None = None,
    dt: float = 0.0,
    robot: Robot | None = None,
    psi_start=None,
    t_max: float = 200.0,
    eps: float = 1e-4,
    equilibrium: Equilibrium | None = None,
    **params,
) -> StabilityAnalysis:
    """Linearized stability of the closed loop at an operating point.

    Parameters
    ----------
    target : array_like (3,), optional
        Fixed target, mm (default FK(psi0) or (50, 0, 90)).
    psi0 : array_like (6,), optional
        Null-space target, rad (default straight).
    kp, k0 : float, optional
        Gains, 1/s (default 30 and 1, or those of ``equilibrium``).
    dt : float, optional
        0 analyses the continuous loop; > 0 the discrete loop at dt (s).
    robot : Robot, optional
        Robot (default the paper's).
    psi_start : array_like (6,), optional
        Start configuration of the equilibrium search, rad.
    t_max : float, optional
        Longest simulated search, s.
    eps : float, optional
        Difference step of the linearization, mm.
    equilibrium : Equilibrium, optional
        Reuse an equilibrium found before (its target, psi0, k0 and
        parameters are used; ``kp`` may differ, since the equilibrium set
        does not depend on Kp).  A ``target``, ``psi0``, ``k0`` or
        parameter given with it must equal the equilibrium's.
    **params
        ``damping``, ``objective``, ``omega_max``, ``pulley_radius``, ``hold``.

    Returns
    -------
    StabilityAnalysis

    Raises
    ------
    NoEquilibriumError
        Where there is no clean equilibrium.
    ValueError
        For invalid input.
    """
    robot = Robot() if robot is None else robot
    dt = check_number("dt", dt, 0.0)
    eps = check_number("eps", eps, 0.0, lo_open=True)
    if equilibrium is None:
        kp = 30.0 if kp is None else kp
        k0 = 1.0 if k0 is None else k0
        eq = find_equilibrium(target, psi0, kp, k0, robot, psi_start, t_max, **params)
    else:
        eq = equilibrium
        robot = eq.robot
        # The equilibrium fixes target, psi0 and the block parameters; other
        # values would be ignored without a word, so they are refused.
        defaults = loop_parameters()
        for name, value in _check_params(params).items():
            if value != eq.params.get(name, defaults[name]):
                raise ValueError(
                    f"{name} = {value!r} differs from the equilibrium's "
                    f"{eq.params.get(name, defaults[name])!r}; search again (analyze "
                    f"without equilibrium=)"
                )
        for name, value, mine, unit in (
            ("target", target, eq.target, "mm"),
            ("psi0", psi0, eq.psi0, "rad"),
        ):
            if value is not None and not np.array_equal(
                _vector(name, value, mine.size, unit), mine
            ):
                raise ValueError(
                    f"{name} {_fmt_vec(value)} {unit} differs from the equilibrium's "
                    f"{_fmt_vec(mine)}; search again (analyze without equilibrium=)"
                )
        if k0 is not None and check_number("k0", k0, 0.0) != eq.k0:
            raise ValueError(
                f"k0 = {k0} differs from the equilibrium's k0 = {eq.k0}; search again "
                f"(the equilibrium can depend on k0)"
            )
        if kp is not None and check_number("kp", kp, 0.0, lo_open=True) != eq.kp:
            eq = _with_kp(eq, kp)
    nc = robot.n_config
    sys_c = _loop(robot, eq.target, 0, eq.kp, eq.k0, eq.psi0, eq.params)
    lin_c = linearize_system(sys_c, eq.q, eps=eps)
    cls_c = classify_modes(
        lin_c.A,
        lin_c.C[_output_rows(lin_c, "p", 3)],
        lin_c.C[_output_rows(lin_c, "psi", nc)],
        0,
        robot,
    )
    fwd = ct.linearize(sys_c, eq.q, np.zeros(0), eps=1e-6).A
    checks = {
        "common_mode_subspace_angle_rad": cls_c["common_mode_angle"],
        "forward_vs_central_difference": float(
            np.max(np.abs(fwd - lin_c.A)) / max(np.max(np.abs(lin_c.A)), 1e-300)
        ),
    }
    lin, cls, sys_a, x_a = lin_c, cls_c, sys_c, eq.q
    if dt > 0:
        sys_d = _loop(robot, eq.target, dt, eq.kp, eq.k0, eq.psi0, eq.params)
        x_a = _refine_discrete(sys_d, eq.q)
        lin = linearize_system(sys_d, x_a, eps=eps)
        cls = classify_modes(
            lin.A, lin.C[_output_rows(lin, "p", 3)], lin.C[_output_rows(lin, "psi", nc)], dt, robot
        )
        sys_a = sys_d
        pred = 1.0 + dt * cls_c["eigenvalues"]
        from scipy.optimize import linear_sum_assignment

        cost = np.abs(cls["eigenvalues"][:, None] - pred[None, :])
        r, c = linear_sum_assignment(cost)
        checks["discrete_vs_1_plus_dt_lambda"] = float(np.max(cost[r, c]))
    plant = blocks.plant_block(robot, dt)
    lin_plant = linearize_system(plant, x_a, np.zeros(robot.n_tendons), eps=eps)
    open_sys = actuated_plant(sys_a)
    lin_open = linearize_system(open_sys, x_a, np.zeros(3), eps=eps)
    vc, _ = controllable_subspace(lin_open.A, lin_open.B, dt)
    checks["common_mode_in_controllable_subspace"] = float(
        np.max(np.abs(vc.T @ common_mode_vectors(robot))) if vc.size else 0.0
    )
    ranks = {
        "plant": {"input": "q_dot (9)", **_ranks(lin_plant, dt, nc)},
        "actuated_plant": {"input": "v_cmd (3)", **_ranks(lin_open, dt, nc)},
        "closed_loop": {"input": "none", **_ranks(lin, dt, nc)},
    }
    margins = loop_margins(lin_open, dt, eq.kp)
    sat = saturation_error(robot, eq.psi, eq.kp, _rate_limit(sys_c.params))
    stable, verdict = _verdict(cls["modes"], dt, eq, sat, ranks)
    return StabilityAnalysis(
        equilibrium=eq,
        dt=dt,
        modes=cls["modes"],
        modes_continuous=cls_c["modes"],
        ranks=ranks,
        margins=margins,
        saturation=sat,
        stable=stable,
        verdict=verdict,
        checks=checks,
        a_matrix=lin.A,
    )


def _with_kp(eq: Equilibrium, kp: float) -> Equilibrium:
    """The same equilibrium under another Kp (the equilibrium set does not depend on Kp)."""
    from dataclasses import replace

    return replace(eq, kp=float(kp))


def _refine_discrete(sys_d, x) -> np.ndarray:
    """find_operating_point on the discrete loop (x = x + dt f(x)) from a continuous equilibrium."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        op = ct.find_operating_point(
            sys_d,
            x,
            np.zeros(0),
            return_result=True,
            root_method="lm",
            root_kwargs={"options": {"xtol": 1e-14, "ftol": 1e-14}},
        )
    xr = np.asarray(op.states if op.states is not None else op.result.x, dtype=float)
    ev = LoopEvaluator(sys_d)
    if np.all(np.isfinite(xr)) and np.linalg.norm(ev.rhs(0.0, xr) - xr) <= np.linalg.norm(
        ev.rhs(0.0, x) - x
    ):
        return xr
    return np.asarray(x, dtype=float)


# ---------------------------------------------------------------------------
# studies
# ---------------------------------------------------------------------------
def _discrete_loop_at(eq: Equilibrium, dt: float):
    sys_d = _loop(eq.robot, eq.target, dt, eq.kp, eq.k0, eq.psi0, eq.params)
    return sys_d, _refine_discrete(sys_d, eq.q)


def _spectrum(sys, x, dt, robot, params, eps) -> dict:
    """Grouped eigenvalues of ``sys`` linearized at x with parameter overrides."""
    lin = linearize_system(sys, x, params=params, eps=eps)
    nc = robot.n_config
    cls = classify_modes(
        lin.A, lin.C[_output_rows(lin, "p", 3)], lin.C[_output_rows(lin, "psi", nc)], dt, robot
    )
    out = {k: [] for k in ("task", "null", "common")}
    for m in cls["modes"]:
        out[m.kind].append(m.eigenvalue)
    live = out["task"] + out["null"]
    out["radius"] = float(max(abs(z) for z in live)) if dt else float(max(z.real for z in live))
    return out


def _jsonable_spectrum(sp: dict) -> dict:
    return {k: ([[z.real, z.imag] for z in v] if isinstance(v, list) else v) for k, v in sp.items()}


def find_kp_boundary(eq: Equilibrium, dt: float, lo: float, hi: float, eps: float = 1e-4):
    """Kp (1/s) where the discrete loop's spectral radius (task and null modes) crosses 1.

    Parameters
    ----------
    eq : Equilibrium
        Operating point (the equilibrium set does not depend on Kp).
    dt : float
        Sample time, s.
    lo, hi : float
        A bracket: radius < 1 at ``lo`` and > 1 at ``hi``.
    eps : float, optional
        Linearization step, mm.
    """
    from scipy.optimize import brentq

    sys_d, x = _discrete_loop_at(eq, dt)

    def excess(k):
        return _spectrum(sys_d, x, dt, eq.robot, {"kp": k}, eps)["radius"] - 1.0

    return float(brentq(excess, lo, hi, xtol=1e-9 * hi, rtol=1e-12))


def _boundary_from_sweep(values, radii, func):
    for i in range(len(values) - 1):
        if radii[i] < 1.0 <= radii[i + 1]:
            return func(values[i], values[i + 1])
    return None


def gain_study(
    eq: Equilibrium,
    dt: float = 1e-3,
    kp_values=None,
    k0_values=None,
    n: int = 41,
    confirm: bool = True,
    eps: float = 1e-4,
) -> dict:
    """Eigenvalues of the discrete loop over Kp and k0; the stability boundary; its check.

    The loop is linearized with ``ct.linearize(..., params={"kp": K})`` at
    one equilibrium (the equilibria do not depend on Kp, nor on k0 > 0).

    Parameters
    ----------
    eq : Equilibrium
        Operating point.
    dt : float, optional
        Sample time, s (> 0).
    kp_values, k0_values : array_like, optional
        Gains to sweep, 1/s.  Default ``Kp dt`` from 0.05 to 2.5, and k0
        up to 1.25 times the k0 boundary predicted from the continuous
        null-space eigenvalues.
    n : int, optional
        Points per default sweep.
    confirm : bool, optional
        Confirm the Kp boundary by nonlinear simulation (:func:`confirm_boundary`).
    eps : float, optional
        Linearization step, mm.

    Returns
    -------
    dict
        ``kp_sweep`` / ``k0_sweep`` (lists of grouped eigenvalues with the
        spectral radius), ``kp_boundary`` and ``kp_boundary_dt`` (Kp* and
        Kp* dt), ``k0_boundary``, ``confirmation``.
    """
    dt = check_number("dt", dt, 0.0, lo_open=True)
    robot = eq.robot
    sys_d, x = _discrete_loop_at(eq, dt)
    if kp_values is None:
        kp_values = np.linspace(0.05, 2.5, n) / dt
    kp_values = np.asarray(kp_values, dtype=float)
    kp_rows = []
    for k in kp_values:
        sp = _spectrum(sys_d, x, dt, robot, {"kp": float(k)}, eps)
        kp_rows.append({"kp": float(k), "kp_dt": float(k * dt), **sp})
    radii = [r["radius"] for r in kp_rows]
    kp_b = _boundary_from_sweep(
        kp_values, radii, lambda a, b: find_kp_boundary(eq, dt, float(a), float(b), eps)
    )
    out = {
        "dt": dt,
        "kp_sweep": [_jsonable_spectrum(r) for r in kp_rows],
        "kp_boundary": kp_b,
        "kp_boundary_dt": None if kp_b is None else kp_b * dt,
        "k0_sweep": [],
        "k0_boundary": None,
    }
    if eq.k0 > 0:
        from scipy.optimize import brentq

        lam = _spectrum(*_continuous_at(eq), 0, robot, None, eps)["null"]
        per_k0 = max(abs(z.real) for z in lam) / eq.k0
        k0_pred = 2.0 / (dt * per_k0)
        if k0_values is None:
            k0_values = np.linspace(0.0, 1.25, n)[1:] * k0_pred
        k0_values = np.asarray(k0_values, dtype=float)
        k0_rows = []
        for k in k0_values:
            sp = _spectrum(sys_d, x, dt, robot, {"k0": float(k)}, eps)
            k0_rows.append({"k0": float(k), "k0_dt": float(k * dt), **sp})
        radii0 = [r["radius"] for r in k0_rows]

        def k0_excess(k):
            return _spectrum(sys_d, x, dt, robot, {"k0": k}, eps)["radius"] - 1.0

        out["k0_sweep"] = [_jsonable_spectrum(r) for r in k0_rows]
        out["k0_boundary"] = _boundary_from_sweep(
            k0_values, radii0, lambda a, b: float(brentq(k0_excess, a, b, xtol=1e-9 * b))
        )
        out["k0_boundary_predicted"] = k0_pred
    if confirm and kp_b is not None:
        out["confirmation"] = confirm_boundary(eq, dt, kp_b)
    return out


def _continuous_at(eq: Equilibrium):
    return _loop(eq.robot, eq.target, 0, eq.kp, eq.k0, eq.psi0, eq.params), eq.q


def _config_with_tip(
    robot: Robot, psi, tip, iters: int = 50, step_mm: float = 0.25, step_rad: float = 0.05
) -> np.ndarray:
    """Configuration near ``psi`` (rad) whose tip is ``tip`` (mm).

    Minimum-norm Newton steps (at most ``step_rad`` each) towards
    intermediate tips at most ``step_mm`` apart on the line from the
    current tip: plain Newton to a tip a few mm away overshoots (bending
    angles through 0 and past pi) and can end hundreds of mm off target.
    Negative bending angles are folded back to ``theta >= 0`` (same pose).

    Raises
    ------
    ValueError
        When ``tip`` is not reached to 1e-9 mm within the tendon limits.
    """
    psi = np.array(psi, dtype=float)
    tip = np.asarray(tip, dtype=float)
    start = robot.tip(psi)
    n = max(1, int(math.ceil(np.linalg.norm(tip - start) / step_mm)))
    for k in range(1, n + 1):
        goal = start + (tip - start) * (k / n)
        for _ in range(iters):
            p, jac = robot.tip_and_jacobian(psi)
            r = goal - p
            if np.linalg.norm(r) < 1e-12:
                break
            d = _pinv(jac) @ r
            psi = psi + d * min(1.0, step_rad / max(float(np.linalg.norm(d)), 1e-300))
    # (theta, phi) and (-theta, phi + pi) are the same pose and tendon lengths.
    psi = robot.config_from_tendons(robot.tendon_lengths(psi))
    q = robot.tendon_lengths(psi)
    lo, hi = robot.tendon_limits()
    miss = float(np.linalg.norm(tip - robot.tip(psi)))
    if not miss <= 1e-9 or np.any(q < lo) or np.any(q > hi):
        raise ValueError(
            f"no configuration near psi = {_fmt_vec(psi, 3)} rad puts the tip at "
            f"{_fmt_vec(tip)} mm within the tendon limits (missed by {miss:.2g} mm)"
        )
    return psi


def _sim_error(eq: Equilibrium, psi_s, dt, steps, kp, **params):
    from tdcr_sys.simulate import simulate

    merged = {**eq.params, **params}
    res = simulate(
        "circle",
        "none",
        dt=dt,
        duration=steps * dt,
        trajectory=tuple(eq.target.tolist()),
        psi_s=psi_s,
        kp=kp,
        k0=eq.k0,
        psi0=eq.psi0.tolist(),
        **merged,
    )
    e = res.outputs["e"]
    return res, e, np.linalg.norm(e, axis=0)


def confirm_boundary(
    eq: Equilibrium,
    dt: float,
    kp_boundary: float,
    offset: float = 0.01,
    e0: float = 1e-4,
    steps: int = 200,
    omega_max: float = 50.0,
) -> dict:
    """Nonlinear simulation just inside and just outside the Kp boundary.

    Starts the discrete loop (the simulator's, :func:`tdcr_sys.simulate.simulate`)
    at the equilibrium with a small tip error ``e0`` and runs ``steps``
    steps at ``Kp = (1 -+ offset) Kp*``.  ``omega_max`` is raised (default
    50 rad/s, 500 mm/s) so the motors stay linear while the outside case
    grows; one more outside run with the paper's 0.5 rad/s shows what the
    saturation makes of the instability.

    Parameters
    ----------
    eq : Equilibrium
        Operating point.
    dt : float
        Sample time, s.
    kp_boundary : float
        Kp*, 1/s.
    offset : float, optional
        Relative distance from the boundary.
    e0 : float, optional
        Initial tip error, mm.
    steps : int, optional
        Steps simulated.
    omega_max : float, optional
        Motor speed limit for the check, rad/s.

    Returns
    -------
    dict
        Per run: ``kp``, ``kp_dt``, ``predicted_factor`` (|1 - Kp dt|, the
        per-step error factor of the task modes), ``measured_factor``,
        ``final_error_mm``, ``alternating`` (the error flips sign every
        step: oscillation at the Nyquist frequency), ``converges``,
        ``diverges``, ``max_motor_speed_rad_s``.
    """
    direction = np.array([1.0, 0.0, 0.0])
    psi_s = _config_with_tip(eq.robot, eq.psi, eq.target - e0 * direction)
    runs = {}
    cases = (
        ("inside", 1.0 - offset, omega_max, steps),
        ("outside", 1.0 + offset, omega_max, steps),
        (
            "outside_paper_motors",
            1.0 + offset,
            float(BLOCK_PARAMS["motor"]["omega_max"]),
            5 * steps,
        ),
    )
    for name, factor, wmax, n in cases:
        kp = kp_boundary * factor
        res, e, en = _sim_error(eq, psi_s, dt, n, kp, omega_max=wmax)
        k = np.arange(en.size)
        ok = en > 1e-12
        fit_n = min(en.size, steps + 1)
        slope = np.polyfit(k[:fit_n][ok[:fit_n]], np.log(en[:fit_n][ok[:fit_n]]), 1)[0]
        along = direction @ e
        flips = np.mean(np.sign(along[1:fit_n]) != np.sign(along[: fit_n - 1]))
        runs[name] = {
            "kp": kp,
            "kp_dt": kp * dt,
            "omega_max": wmax,
            "steps": int(n),
            "initial_error_mm": float(en[0]),
            "predicted_factor": abs(1.0 - kp * dt),
            "measured_factor": float(math.exp(slope)),
            "final_error_mm": float(en[-1]),
            "max_error_mm": float(en.max()),
            "alternating": bool(flips > 0.9),
            "converges": bool(en[-1] < 0.1 * en[0]),
            "diverges": bool(en[-1] > 10.0 * en[0]),
            "max_motor_speed_rad_s": res.metrics["max_motor_speed_rad_s"],
            "saturation_fraction": res.metrics["saturation_fraction"],
            "_trace": (k, en),
        }
    return runs


def path_study(
    scenario: str = "circle",
    n_points: int = 12,
    kp: float = 30.0,
    k0: float = 1.0,
    dt: float = 0.0,
    psi0=None,
    robot: Robot | None = None,
    t_max: float = 200.0,
    **params,
) -> dict:
    """Linearize at frozen points of the paper's circle or spiral.

    Each point's equilibrium is searched from the previous one
    (continuation along the path; the first from the straight pose, like
    the experiment), then analysed as in :func:`analyze`.

    Parameters
    ----------
    scenario : {"circle", "spiral"}
        The path (SPEC section 8).
    n_points : int, optional
        Points along the path (the circle's are spread over one period).
    kp, k0 : float, optional
        Gains, 1/s.
    dt : float, optional
        0 (continuous) or the sample time, s.
    psi0 : array_like (6,), optional
        Null-space target, rad.
    robot : Robot, optional
        Robot.
    t_max : float, optional
        Longest search per point, s.
    **params
        As for :func:`analyze`.

    Returns
    -------
    dict
        ``scenario``, ``points`` (per point: ``t``, ``target``, ``psi``,
        ``min_theta``, ``sigma_min_J``, ``task``, ``null`` eigenvalues (of
        the analysed loop: s in 1/s, or z), ``null_continuous`` (1/s),
        ``stable``, or ``equilibrium: false`` with the ``reason``),
        ``all_stable``, ``equilibria_found``, ``null_range_continuous``
        (least and most negative continuous null-space real part, 1/s).
    """
    from tdcr_sys.scenarios import get_scenario

    n_points = int(check_number("n_points", n_points, 1.0))
    scen = get_scenario(scenario)
    robot = Robot() if robot is None else robot
    times = np.linspace(0.0, scen.duration, n_points, endpoint=(scenario != "circle"))
    targets = [np.array(scen.trajectory.position(float(t))) for t in times]
    eqs = [None] * len(times)
    labels = [None] * len(times)
    reasons = [[] for _ in times]

    def attempt(i, label, start):
        try:
            eqs[i] = find_equilibrium(targets[i], psi0, kp, k0, robot, start, t_max, **params)
            labels[i] = label
        except NoEquilibriumError as exc:
            reasons[i].append(f"from {label}: {exc}")

    # Forward continuation (the branch the robot is on); where a branch
    # ends (a fold: the slowest null-space eigenvalue reaches 0) restart
    # from the straight pose as the experiment does.
    for i in range(len(times)):
        if i and eqs[i - 1] is not None:
            attempt(i, "continuation", eqs[i - 1].psi)
        if eqs[i] is None:
            attempt(i, "straight", None)
    # Backward continuation into the gaps, from the next point that has one
    # (the other branch usually exists there).
    for i in range(len(times) - 2, -1, -1):
        if eqs[i] is None and eqs[i + 1] is not None:
            attempt(i, "backward continuation", eqs[i + 1].psi)
    points = []
    for i, t in enumerate(times):
        row = {"t": float(t), "target": targets[i].tolist()}
        eq = eqs[i]
        if eq is None:
            row.update({"equilibrium": False, "reason": " | ".join(reasons[i]), "stable": False})
            points.append(row)
            continue
        an = analyze(equilibrium=eq, dt=dt)
        row.update(
            {
                "equilibrium": True,
                "start": labels[i],
                "psi": eq.psi.tolist(),
                "min_theta": eq.min_theta,
                "sigma_min_J": float(eq.jacobian_singular_values[-1]),
                "task": [[z.real, z.imag] for z in an.eigenvalues_of("task")],
                "null": [[z.real, z.imag] for z in an.eigenvalues_of("null")],
                "null_continuous": [
                    [z.real, z.imag] for z in an.eigenvalues_of("null", continuous=True)
                ],
                "stable": an.stable,
            }
        )
        points.append(row)
    found = [p for p in points if p["equilibrium"]]
    null_re = [z[0] for p in found for z in p["null_continuous"]]
    return {
        "scenario": scenario,
        "dt": dt,
        "kp": kp,
        "k0": k0,
        "points": points,
        "all_stable": bool(found) and all(p["stable"] for p in found),
        "equilibria_found": len(found),
        "null_range_continuous": [max(null_re), min(null_re)] if null_re else None,
    }


def saturation_study(
    eq: Equilibrium,
    dt: float = 1e-3,
    factors=(0.25, 0.5, 0.9, 1.1, 2.0, 5.0, 10.0, 20.0),
    duration: float = 1.5,
    from_home: bool = True,
) -> dict:
    """Where the linear prediction stops holding: initial errors against the motor limit.

    From the equilibrium, the tip is displaced by ``e0`` along the
    direction that saturates a motor first (:func:`saturation_error`; of
    its two signs the one towards the base), for ``e0 = factor * e_sat``;
    the discrete loop (the simulator) then runs for ``duration``.  The
    linear prediction is ``e_k = e0 (1 - Kp dt)^k``.

    Parameters
    ----------
    eq : Equilibrium
        Operating point.
    dt : float, optional
        Sample time, s (> 0).
    factors : sequence of float, optional
        Initial error sizes relative to the predicted saturation error.
    duration : float, optional
        Simulated time per run, s.
    from_home : bool, optional
        Also run the paper's start (straight pose to the target).

    Returns
    -------
    dict
        ``e_sat_mm`` (predicted), ``runs`` (per size: ``e0_mm``,
        ``saturated``, ``saturation_fraction``, ``max_deviation``
        (max |e_sim - e_lin| / e0), ``t_95_sim_s``, ``t_95_lin_s`` (time
        to remove 95 % of the error)), ``linear_up_to_mm`` (largest e0 with
        deviation < 1 %), ``nonlinear_from_mm`` (smallest e0 with deviation >
        5 %), ``direction`` (unit 3-vector of the initial e), ``from_home``.

    Raises
    ------
    ValueError
        For ``dt <= 0``, or when no configuration puts the tip at a
        displaced start.
    """
    dt = check_number("dt", dt, 0.0, lo_open=True)
    robot = eq.robot
    sat = saturation_error(robot, eq.psi, eq.kp, _rate_limit(eq.params))
    u = np.asarray(sat["worst_direction"])
    # +-u saturate alike; the sign whose start tip lies towards the base keeps
    # large offsets inside the workspace (outwards they leave it near its edge).
    if u @ eq.target < 0:
        u = -u
    steps = int(round(duration / dt))
    rho = 1.0 - eq.kp * dt
    runs = []
    for f in factors:
        e0 = f * sat["worst_direction_mm"]
        # e = p_d - p = e0 u at the start
        psi_s = _config_with_tip(robot, eq.psi, eq.target - e0 * u)
        res, _, en = _sim_error(eq, psi_s, dt, steps, eq.kp)
        k = np.arange(en.size)
        lin = en[0] * np.abs(rho) ** k
        dev = float(np.max(np.abs(en - lin)) / en[0])
        t95s = _first_below(res.time, en, 0.05 * en[0])
        t95l = _first_below(res.time, lin, 0.05 * en[0])
        runs.append(
            {
                "factor": float(f),
                "e0_mm": float(en[0]),
                "saturated": bool(res.metrics["saturation_fraction"] > 0),
                "saturation_fraction": res.metrics["saturation_fraction"],
                "max_motor_speed_rad_s": res.metrics["max_motor_speed_rad_s"],
                "max_deviation": dev,
                "t_95_sim_s": t95s,
                "t_95_lin_s": t95l,
                "_trace": (res.time, en, lin),
            }
        )
    linear = [r["e0_mm"] for r in runs if r["max_deviation"] < 0.01]
    nonlin = [r["e0_mm"] for r in runs if r["max_deviation"] > 0.05]
    out = {
        "dt": dt,
        "e_sat_mm": sat["worst_direction_mm"],
        "e_sat_best_direction_mm": sat["best_direction_mm"],
        "direction": u.tolist(),
        "runs": runs,
        "linear_up_to_mm": max(linear) if linear else None,
        "nonlinear_from_mm": min(nonlin) if nonlin else None,
    }
    if from_home:
        res, _, en = _sim_error(eq, robot.home(), dt, int(round(8.0 / dt)), eq.kp)
        t1 = _first_below(res.time, en, 1.0, stay=True)
        out["from_home"] = {
            "initial_error_mm": float(en[0]),
            "t_below_1mm_sim_s": t1,
            "t_below_1mm_lin_s": float(math.log(en[0]) / eq.kp) if en[0] > 1 else 0.0,
            "saturation_fraction": res.metrics["saturation_fraction"],
            "hold_events": res.metrics["hold_events"],
        }
    return out


def _first_below(t, values, level, stay: bool = False):
    """First time (s) the values are <= level (and, with stay, remain so); None if never."""
    below = np.asarray(values) <= level
    if stay:
        above = np.nonzero(~below)[0]
        if above.size == 0:
            return float(t[0])
        return None if above[-1] == below.size - 1 else float(t[above[-1] + 1])
    idx = np.nonzero(below)[0]
    return float(t[idx[0]]) if idx.size else None


def public(obj):
    """Copy of a study result without the private ``_trace`` entries (for JSON).

    Parameters
    ----------
    obj : object
        Nested dicts, lists, numpy values; complex numbers become ``[re, im]``.
    """
    if isinstance(obj, dict):
        return {k: public(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, (list, tuple)):
        return [public(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj


# ---------------------------------------------------------------------------
# text
# ---------------------------------------------------------------------------
def _num(v, fmt="{:.4g}", none="-"):
    return none if v is None else fmt.format(v)


def format_report(an: StabilityAnalysis) -> str:
    """The readable table of one analysis.

    Parameters
    ----------
    an : StabilityAnalysis
        From :func:`analyze`.
    """
    eq = an.equilibrium
    lines = []
    dom = f"discrete loop, dt = {an.dt:g} s" if an.dt else "continuous loop"
    lines.append(f"Linearized stability of the closed loop ({dom})")
    lines.append(
        f"  Kp = {eq.kp:g} 1/s, k0 = {eq.k0:g} 1/s, psi0 = {_fmt_vec(eq.psi0, 4)} rad"
        + (f", {', '.join(f'{k} = {v}' for k, v in eq.params.items())}" if eq.params else "")
    )
    lines.append("")
    lines.append("operating point (reached by simulation, refined by ct.find_operating_point)")
    lines.append(f"  target p_d    {_fmt_vec(eq.target, 6)} mm")
    lines.append(f"  tip p         {_fmt_vec(eq.p, 6)} mm   |e| = {eq.error_mm:.1e} mm")
    lines.append(f"  psi           {_fmt_vec(eq.psi, 5)} rad")
    lines.append(
        f"  null-space    |(I - J#J)(psi0 - psi)| = {eq.nullspace_residual:.1e} rad, "
        f"|q_dot| = {eq.rate_residual:.1e} mm/s"
    )
    srch = eq.search
    lines.append(
        f"  search        from psi_s = {_fmt_vec(srch['start_psi'], 3)}, "
        f"{srch['t_simulated_s']:.1f} s of loop time (Euler h = {srch['euler_step_s']:.3g} s, "
        f"Kp = {srch['search_kp']:g})"
    )
    lines.append(
        f"  conditioning  min theta = {eq.min_theta:.4f} rad, singular values of J = "
        f"{_fmt_vec(eq.jacobian_singular_values, 4)} mm/rad, tendon margin "
        f"{eq.tendon_margin_mm:.2f} mm"
    )
    lines.append("")
    head = "eigenvalue z" if an.dt else "eigenvalue s [1/s]"
    lines.append("eigenvalues of A (states: the 9 tendon lengths)")
    cols = f"  {'#':>2}  {head:<24} {'|z|':>8}  " if an.dt else f"  {'#':>2}  {head:<24} "
    lines.append(cols + f"{'kind':<7} {'damping':>8} {'tau [s]':>9}  meaning")
    for i, m in enumerate(an.modes, 1):
        row = f"  {i:>2}  {_fmt_eig(m.eigenvalue, 8):<24} "
        if an.dt:
            row += f"{abs(m.eigenvalue):>8.6f}  "
        row += (
            f"{m.kind:<7} {_num(m.damping, '{:.3f}'):>8} "
            f"{_num(m.time_constant, '{:.4g}', 'inf'):>9}  {m.meaning}"
        )
        lines.append(row)
    if an.dt:
        lines.append(
            "  (continuous loop: "
            + "; ".join(
                f"{k} {_group_summary(an.modes_continuous, k)}" for k in ("task", "null", "common")
            )
            + f"; discrete = 1 + dt*lambda to {an.checks['discrete_vs_1_plus_dt_lambda']:.1e})"
        )
    lines.append("")
    lines.append("controllability / observability ranks (of 9 states)")
    lines.append(f"  {'system':<36} {'ctrb':>5} {'obsv p':>7} {'obsv psi':>9} {'obsv p,psi':>11}")
    names = {
        "plant": "FK plant block (input q_dot)",
        "actuated_plant": "actuated plant (loop cut at v_cmd)",
        "closed_loop": "closed loop",
    }
    for key, label in names.items():
        r = an.ranks[key]
        lines.append(
            f"  {label:<36} {str(r.get('controllability', '-')):>5} {r['observability_p']:>7} "
            f"{r['observability_psi']:>9} {r['observability_p_psi']:>11}"
        )
    lines.append("")
    mg = an.margins
    lines.append("stability margins, loop cut at v_cmd (loop-at-a-time, per task axis)")
    for i, ch in enumerate(mg["channels"]):
        gm = (
            "inf"
            if ch["gain_margin"] is None
            else f"{ch['gain_margin']:.4g} ({ch['gain_margin_db']:.2f} dB)"
        )
        wpc = (
            ""
            if ch["phase_crossover_rad_s"] is None
            else f" at {ch['phase_crossover_rad_s']:.5g} rad/s"
        )
        pm = "-" if ch["phase_margin_deg"] is None else f"{ch['phase_margin_deg']:.3f} deg"
        wgc = (
            ""
            if ch["gain_crossover_rad_s"] is None
            else f" at {ch['gain_crossover_rad_s']:.5g} rad/s"
        )
        lines.append(f"  axis {'xyz'[i]}: gain margin {gm}{wpc}; phase margin {pm}{wgc}")
    lines.append(
        f"  coupling max|L_ij|/|L_ii| = {mg['coupling']:.1e}; "
        f"min sigma(I + L) = {mg['min_sigma_I_plus_L']:.4f}"
    )
    sat = an.saturation
    lines.append("")
    lines.append(
        f"linear region: motors saturate (r omega_max = {sat['rate_limit_mm_s']:g} mm/s) from "
        f"|e| = {sat['worst_direction_mm']:.3g} mm (worst direction) to "
        f"{sat['best_direction_mm']:.3g} mm (best direction)"
    )
    lines.append("")
    lines.append("verdict: " + an.verdict)
    return "\n".join(lines)


def format_gain_study(g: dict) -> str:
    """Text summary of :func:`gain_study` (``g`` is its result)."""
    dt = g["dt"]
    lines = [f"gain study, discrete loop dt = {dt:g} s"]
    lines.append(
        f"  {'Kp dt':>7} {'Kp':>9}  {'task z':>12} {'null z (min..max)':>24} {'radius':>9}"
    )
    rows = g["kp_sweep"]
    step = max(1, len(rows) // 10)
    for r in rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else []):
        tz = r["task"][0][0]
        nz = [z[0] for z in r["null"]]
        lines.append(
            f"  {r['kp_dt']:>7.3f} {r['kp']:>9.2f}  {tz:>12.6f} "
            f"{min(nz):>11.6f}..{max(nz):<11.6f} {r['radius']:>9.6f}"
        )
    if g["kp_boundary"] is not None:
        lines.append(
            f"  stability boundary (spectral radius = 1): Kp = {g['kp_boundary']:.6g} 1/s, "
            f"Kp dt = {g['kp_boundary_dt']:.6f}"
        )
    if g.get("k0_boundary") is not None:
        lines.append(
            f"  k0 boundary: k0 = {g['k0_boundary']:.6g} 1/s (k0 dt = {g['k0_boundary'] * dt:.4f}; "
            f"predicted from the continuous null-space modes {g['k0_boundary_predicted']:.6g})"
        )
    conf = g.get("confirmation")
    if conf:
        lines.append("  nonlinear check (simulator, small initial error):")
        for name, r in conf.items():
            verdict = "converges" if r["converges"] else ("diverges" if r["diverges"] else "stays")
            lines.append(
                f"    {name:<22} Kp dt = {r['kp_dt']:.4f}, omega_max = {r['omega_max']:g}: "
                f"per-step error factor {r['measured_factor']:.5f} (linear "
                f"{r['predicted_factor']:.5f}), |e| {r['initial_error_mm']:.1e} -> "
                f"{r['final_error_mm']:.2e} mm in {r['steps']} steps, {verdict}"
                + (", alternating sign" if r["alternating"] else "")
                + (
                    f", saturated {100 * r['saturation_fraction']:.0f} %"
                    if r["saturation_fraction"]
                    else ""
                )
            )
    return "\n".join(lines)


def format_path_study(ps: dict) -> str:
    """Text summary of :func:`path_study` (``ps`` is its result)."""
    lines = [f"path study: {ps['scenario']} ({len(ps['points'])} frozen targets)"]
    lines.append(
        f"  {'t [s]':>6}  {'target [mm]':<24} {'start':<12} {'min theta':>9}  "
        f"{'null-space eigenvalues [1/s]':<30} stable"
    )
    for p in ps["points"]:
        tgt = _fmt_vec(p["target"], 4)
        if not p["equilibrium"]:
            # "from <start>: no clean equilibrium for <target>: <why>" -> <why>
            why = p["reason"].split(" | ")[0].split(" rad: ", 1)[-1]
            lines.append(f"  {p['t']:>6.2f}  {tgt:<24} no clean equilibrium ({why[:70]}...)")
            continue
        null = ", ".join(f"{z[0]:.4f}" for z in p["null_continuous"])
        start = {"continuation": "cont.", "straight": "straight"}.get(p["start"], "backward")
        lines.append(
            f"  {p['t']:>6.2f}  {tgt:<24} {start:<12} {p['min_theta']:>9.4f}  {null:<30} "
            f"{'yes' if p['stable'] else 'NO'}"
        )
    lines.append(
        f"  {ps['equilibria_found']} of {len(ps['points'])} points have a clean equilibrium; "
        f"all of those stable: {'yes' if ps['all_stable'] else 'no'}"
    )
    return "\n".join(lines)


def format_saturation_study(ss: dict) -> str:
    """Text summary of :func:`saturation_study` (``ss`` is its result)."""
    lines = [
        f"saturation study (discrete loop dt = {ss['dt']:g} s): predicted saturation at "
        f"|e| = {ss['e_sat_mm']:.3g} mm (worst direction)"
    ]
    lines.append(
        f"  {'e0 [mm]':>9} {'e0/e_sat':>8} {'saturated':>9} {'max |e - e_lin|/e0':>19} "
        f"{'t95 sim [s]':>11} {'t95 lin [s]':>11}"
    )
    for r in ss["runs"]:
        lines.append(
            f"  {r['e0_mm']:>9.4g} {r['factor']:>8.3g} {'yes' if r['saturated'] else 'no':>9} "
            f"{r['max_deviation']:>19.2e} {_num(r['t_95_sim_s'], '{:.3f}'):>11} "
            f"{_num(r['t_95_lin_s'], '{:.3f}'):>11}"
        )
    lines.append(
        f"  the linear prediction holds (deviation < 1 %) up to e0 = "
        f"{_num(ss['linear_up_to_mm'], '{:.3g}')} mm and fails (> 5 %) from "
        f"{_num(ss['nonlinear_from_mm'], '{:.3g}')} mm"
    )
    h = ss.get("from_home")
    if h:
        lines.append(
            f"  from the straight pose (|e0| = {h['initial_error_mm']:.1f} mm): |e| < 1 mm after "
            f"{_num(h['t_below_1mm_sim_s'], '{:.3f}')} s simulated vs "
            f"{h['t_below_1mm_lin_s']:.3f} s linear (motors saturated "
            f"{100 * h['saturation_fraction']:.0f} % of the steps)"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# plots (matplotlib's Agg canvas, no pyplot state)
# ---------------------------------------------------------------------------
_COLORS = {"task": "tab:blue", "null": "tab:orange", "common": "tab:gray"}


def _figure(w, h):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _unit_circle(ax):
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8)


def plot_point(an: StabilityAnalysis, path) -> Path:
    """Eigenvalue map of one analysis (PNG).

    Parameters
    ----------
    an : StabilityAnalysis
        From :func:`analyze`.
    path : str or Path
        PNG file to write.
    """
    fig = _figure(10, 4.2)
    axes = fig.subplots(1, 2)
    for ax, modes, title, disc in (
        (axes[0], an.modes_continuous, "continuous loop, s-plane", False),
        (axes[1], an.modes if an.dt else an.modes_continuous, "", bool(an.dt)),
    ):
        for kind in ("task", "null", "common"):
            z = np.array([m.eigenvalue for m in modes if m.kind == kind])
            if z.size:
                ax.plot(
                    z.real,
                    z.imag,
                    "o" if kind != "common" else "s",
                    color=_COLORS[kind],
                    ms=8,
                    mfc="none" if kind == "common" else _COLORS[kind],
                    label=kind,
                )
        ax.axhline(0, color="k", lw=0.5)
        ax.axvline(0 if not disc else 1, color="k", lw=0.5, ls=":")
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
        if disc:
            _unit_circle(ax)
            ax.set_title(f"discrete loop dt = {an.dt:g} s, z-plane")
            ax.set_xlabel("Re z")
            ax.set_ylabel("Im z")
            ax.set_aspect("equal", adjustable="datalim")
        elif title:
            ax.set_title(title)
            ax.set_xlabel("Re s [1/s]")
            ax.set_ylabel("Im s [1/s]")
        else:
            ax.set_title("null-space and common modes (zoom)")
            lo = min([m.eigenvalue.real for m in modes if m.kind != "task"] + [-1.0])
            ax.set_xlim(1.2 * lo, -0.2 * lo)
            ax.set_ylim(-0.5 * abs(lo), 0.5 * abs(lo))
            ax.set_xlabel("Re s [1/s]")
    eq = an.equilibrium
    fig.suptitle(
        f"target {_fmt_vec(eq.target, 4)} mm, Kp = {eq.kp:g}, k0 = {eq.k0:g}: "
        + ("stable" if an.stable else "not stable")
    )
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def plot_gains(g: dict, path) -> Path:
    """Root-locus style plot of :func:`gain_study` (PNG).

    Parameters
    ----------
    g : dict
        From :func:`gain_study`.
    path : str or Path
        PNG file to write.
    """
    from matplotlib import cm

    dt = g["dt"]
    fig = _figure(12, 9)
    axes = fig.subplots(2, 2)
    ax = axes[0, 0]
    kpdt = np.array([r["kp_dt"] for r in g["kp_sweep"]])
    norm = cm.colors.Normalize(kpdt.min(), kpdt.max())
    for kind, marker in (("task", "o"), ("null", "^")):
        for r in g["kp_sweep"]:
            z = np.array([complex(*v) for v in r[kind]])
            ax.scatter(
                z.real, z.imag, c=[cm.viridis(norm(r["kp_dt"]))] * z.size, marker=marker, s=18
            )
    _unit_circle(ax)
    ax.set_title("eigenvalues over Kp (o task, ^ null space), colour = Kp dt")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cm.viridis), ax=ax, label="Kp dt")
    ax = axes[0, 1]
    ax.plot(kpdt, [r["radius"] for r in g["kp_sweep"]], "b.-", label="spectral radius (task, null)")
    ax.axhline(1.0, color="k", lw=0.8)
    if g["kp_boundary_dt"] is not None:
        ax.axvline(
            g["kp_boundary_dt"],
            color="r",
            ls="--",
            label=f"boundary Kp dt = {g['kp_boundary_dt']:.5f}",
        )
    ax.set_xlabel("Kp dt")
    ax.set_ylabel("max |z|")
    ax.set_title("stability boundary over Kp")
    ax.grid(alpha=0.3)
    ax.legend()
    ax = axes[1, 0]
    if g["k0_sweep"]:
        k0dt = np.array([r["k0_dt"] for r in g["k0_sweep"]])
        for j in range(len(g["k0_sweep"][0]["null"])):
            ax.plot(
                k0dt,
                [sorted(v[0] for v in r["null"])[j] for r in g["k0_sweep"]],
                ".-",
                color=_COLORS["null"],
            )
        ax.plot(
            k0dt,
            [r["task"][0][0] for r in g["k0_sweep"]],
            "-",
            color=_COLORS["task"],
            label="task (Kp fixed)",
        )
        ax.axhline(-1.0, color="k", lw=0.8)
        if g["k0_boundary"] is not None:
            ax.axvline(
                g["k0_boundary"] * dt,
                color="r",
                ls="--",
                label=f"boundary k0 = {g['k0_boundary']:.4g} 1/s",
            )
        ax.set_xlabel("k0 dt")
        ax.set_ylabel("Re z (null-space modes)")
        ax.legend()
    ax.set_title("null-space eigenvalues over k0 (real)")
    ax.grid(alpha=0.3)
    ax = axes[1, 1]
    conf = g.get("confirmation") or {}
    for name, r in conf.items():
        k, en = r["_trace"]
        # The two outside runs coincide until the motors saturate: dash one.
        ax.semilogy(
            k,
            en,
            "--" if name == "outside" else "-",
            lw=2.5 if name == "outside" else 1.5,
            label=f"{name}: Kp dt = {r['kp_dt']:.3f}, omega_max = {r['omega_max']:g}",
            zorder=3 if name == "outside" else 2,
        )
    ax.set_xlabel("step")
    ax.set_ylabel("|e| [mm]")
    ax.set_title("nonlinear simulation at the boundary")
    ax.grid(alpha=0.3, which="both")
    if conf:
        ax.legend(fontsize=8)
    fig.suptitle(f"gain study, discrete loop dt = {dt:g} s")
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def plot_path(studies: list, path) -> Path:
    """Eigenvalues along the paths of :func:`path_study` (PNG).

    Parameters
    ----------
    studies : list of dict
        Results of :func:`path_study`, one column each.
    path : str or Path
        PNG file to write.
    """
    fig = _figure(6 * len(studies), 7)
    axes = np.array(fig.subplots(2, len(studies), squeeze=False))
    for j, ps in enumerate(studies):
        ax = axes[0, j]
        pts = ps["points"]
        t_all = np.array([p["t"] for p in pts])
        ok = np.array([p["equilibrium"] for p in pts])

        def column(fn, pts=pts):
            # NaN where there is no equilibrium, so the lines break at gaps.
            return np.array([fn(p) if p["equilibrium"] else np.nan for p in pts])

        if ok.any():
            n_null = len(next(p for p in pts if p["equilibrium"])["null_continuous"])
            for i in range(n_null):
                ax.plot(
                    t_all,
                    column(lambda p, i=i: sorted(z[0] for z in p["null_continuous"])[i]),
                    "^-",
                    color=_COLORS["null"],
                    label="null space" if i == 0 else None,
                )
            if ps["dt"]:
                task = column(lambda p, h=ps["dt"]: math.log(abs(p["task"][0][0])) / h)
            else:
                task = column(lambda p: p["task"][0][0])
            ax.plot(t_all, task, "o-", color=_COLORS["task"], label="task space")
        if (~ok).any():
            ax.plot(
                t_all[~ok], np.zeros(int((~ok).sum())), "rx", ms=9, label="no clean equilibrium"
            )
        ax.set_title(f"{ps['scenario']}: eigenvalues at frozen targets")
        ax.set_ylabel("Re s [1/s] (symlog)")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax = axes[1, j]
        if ok.any():
            ax.plot(t_all, column(lambda p: p["min_theta"]), "k.-", label="min theta_k [rad]")
            ax.plot(
                t_all,
                column(lambda p: p["sigma_min_J"] / 50.0),
                "g.-",
                label="sigma_min(J) / 50 mm",
            )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_xlabel("t on the path [s]")
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def plot_saturation(ss: dict, path) -> Path:
    """Error decay against the linear prediction for growing initial errors (PNG).

    Parameters
    ----------
    ss : dict
        From :func:`saturation_study`.
    path : str or Path
        PNG file to write.
    """
    fig = _figure(12, 4.5)
    ax0, ax1 = fig.subplots(1, 2)
    for r in ss["runs"]:
        t, en, lin = r["_trace"]
        ax0.semilogy(
            t, en / en[0], label=f"e0 = {r['e0_mm']:.3g} mm" + (" (sat.)" if r["saturated"] else "")
        )
    t, _, lin = ss["runs"][0]["_trace"]
    ax0.semilogy(t, lin / lin[0], "k--", lw=2, label="linear: (1 - Kp dt)^k")
    ax0.set_ylim(1e-6, 2)
    ax0.set_xlim(0, min(t[-1], 1.0))
    ax0.set_xlabel("t [s]")
    ax0.set_ylabel("|e| / e0")
    ax0.set_title("tip error after an initial offset")
    ax0.grid(alpha=0.3, which="both")
    ax0.legend(fontsize=7)
    e0 = [r["e0_mm"] for r in ss["runs"]]
    ax1.loglog(e0, [max(r["max_deviation"], 1e-9) for r in ss["runs"]], "bo-")
    ax1.axvline(
        ss["e_sat_mm"], color="r", ls="--", label=f"predicted saturation {ss['e_sat_mm']:.3g} mm"
    )
    ax1.axhline(0.01, color="k", lw=0.6)
    ax1.set_xlabel("initial error e0 [mm]")
    ax1.set_ylabel("max |e - e_lin| / e0")
    ax1.set_title("where the linear prediction stops holding")
    ax1.grid(alpha=0.3, which="both")
    ax1.legend()
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------
STUDIES = ("gains", "path", "saturation")


def add_cli(subparsers) -> argparse.ArgumentParser:
    """Add the ``stability`` sub-command to ``tdcr-sys``'s sub-parsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers()``.
    """
    p = subparsers.add_parser(
        "stability",
        help="linearized stability of the closed loop at an operating point",
        description=(
            "Linearize the interconnected closed loop (ct.linearize) at an equilibrium "
            "reached by simulation (fixed target) and print eigenvalues with their meaning, "
            "ranks, margins and a verdict. Exit status 0 = analysed, 1 = no clean "
            "equilibrium, 2 = bad input."
        ),
    )
    p.add_argument("--kp", type=float, default=30.0, help="proportional gain Kp, 1/s (> 0; 30)")
    p.add_argument("--k0", type=float, default=1.0, help="null-space gain k0, 1/s (>= 0; 1)")
    p.add_argument(
        "--psi0",
        type=float,
        nargs=6,
        metavar=("T1", "F1", "T2", "F2", "T3", "F3"),
        help="null-space target configuration, rad (default straight); the target "
        "defaults to FK(psi0)",
    )
    p.add_argument(
        "--target",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="fixed tip target, mm (default FK(psi0), else the circle's start 50 0 90)",
    )
    p.add_argument(
        "--dt",
        type=float,
        default=0.0,
        help="0 = continuous loop (default), > 0 = discrete loop, s",
    )
    p.add_argument(
        "--start",
        type=float,
        nargs=6,
        metavar=("T1", "F1", "T2", "F2", "T3", "F3"),
        help="start configuration of the equilibrium search, rad (default straight)",
    )
    p.add_argument(
        "--objective",
        choices=IK_OBJECTIVES,
        default="paper",
        help="null-space objective (paper: psi0 - psi; min-bending: bending angles only)",
    )
    p.add_argument("--damping", type=float, default=0.0, help="damped least squares lambda, mm")
    p.add_argument(
        "--t-max",
        type=float,
        default=200.0,
        help="longest loop time simulated while searching the equilibrium, s (200)",
    )
    p.add_argument(
        "--study",
        action="append",
        choices=STUDIES + ("all",),
        help="also run a study (repeatable): gains (Kp/k0 sweep of the discrete loop, "
        "boundary, nonlinear check), path (circle and spiral), saturation",
    )
    p.add_argument("--sweep-points", type=int, default=41, help="points per gain sweep (41)")
    p.add_argument("--path-points", type=int, default=12, help="points per path (12)")
    p.add_argument("--plot", metavar="DIR", help="write PNG plots into DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_stability)
    return p


def _cmd_stability(args) -> int:
    kp = check_number("--kp", args.kp, 0.0, lo_open=True)
    k0 = check_number("--k0", args.k0, 0.0)
    dt = check_number("--dt", args.dt, 0.0)
    damping = check_number("--damping", args.damping, 0.0)
    t_max = check_number("--t-max", args.t_max, 0.0, lo_open=True)
    for name in ("psi0", "target", "start"):
        val = getattr(args, name)
        if val is not None and not all(math.isfinite(v) for v in val):
            raise ValueError(f"--{name} values must be finite numbers, got {val}")
    sweep_n = int(check_number("--sweep-points", args.sweep_points, 3.0))
    path_n = int(check_number("--path-points", args.path_points, 1.0))
    studies = set(args.study or [])
    if "all" in studies:
        studies = set(STUDIES)
    params = {"objective": args.objective}
    if damping:
        params["damping"] = damping
    plot_dir = None
    if args.plot:
        plot_dir = Path(args.plot)
        if plot_dir.exists() and not plot_dir.is_dir():
            raise ValueError(f"--plot {args.plot!r} exists and is not a folder")
    try:
        an = analyze(
            target=args.target,
            psi0=args.psi0,
            kp=kp,
            k0=k0,
            dt=dt,
            psi_start=args.start,
            t_max=t_max,
            **params,
        )
    except NoEquilibriumError as exc:
        if args.json:
            print(
                json.dumps(
                    {
                        "equilibrium_found": False,
                        "stable": False,
                        "eigenvalues": [],
                        "operating_point": public(exc.diagnostics),
                        "verdict": f"NO CLEAN EQUILIBRIUM: {exc}",
                    },
                    indent=2,
                )
            )
        else:
            print(f"verdict: NO CLEAN EQUILIBRIUM: {exc}")
        return 1
    out = an.to_dict()
    texts = [format_report(an)]
    plots = []
    results = {}
    if plot_dir is not None:
        plot_dir.mkdir(parents=True, exist_ok=True)
        plots.append(plot_point(an, plot_dir / "stability_point.png"))
    if "gains" in studies:
        gdt = dt if dt > 0 else blocks_default_dt()
        g = gain_study(an.equilibrium, gdt, n=sweep_n)
        results["gains"] = g
        texts.append(format_gain_study(g))
        if plot_dir is not None:
            plots.append(plot_gains(g, plot_dir / "stability_gains.png"))
    if "path" in studies:
        paths = [
            path_study(sc, path_n, kp, k0, dt, args.psi0, t_max=t_max, **params)
            for sc in ("circle", "spiral")
        ]
        results["path"] = paths
        texts += [format_path_study(ps) for ps in paths]
        if plot_dir is not None:
            plots.append(plot_path(paths, plot_dir / "stability_path.png"))
    if "saturation" in studies:
        sdt = dt if dt > 0 else blocks_default_dt()
        ss = saturation_study(an.equilibrium, sdt)
        results["saturation"] = ss
        texts.append(format_saturation_study(ss))
        if plot_dir is not None:
            plots.append(plot_saturation(ss, plot_dir / "stability_saturation.png"))
    if results:
        out["studies"] = public(results)
    if plots:
        out["plots"] = [str(p) for p in plots]
        texts.append("plots: " + ", ".join(str(p) for p in plots))
    if args.json:
        print(json.dumps(public(out), indent=2))
    else:
        print("\n\n".join(texts))
    return 0


def blocks_default_dt() -> float:
    """The paper's sample time (1 ms), used by the studies when the analysis is continuous."""
    return 1e-3


def main(argv=None) -> int:
    """Run ``stability`` as ``tdcr-sys`` would (``argv`` starts with ``stability``).

    Returns the exit status: 0 analysed, 1 no clean equilibrium, 2 bad
    input (one line on stderr).  Argument syntax errors exit through
    argparse with status 2.
    """
    from tdcr_sys import cli

    parser = cli._Parser(prog="tdcr-sys")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=cli._Parser)
    add_cli(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (cli.CliError, ValueError, FileNotFoundError, FileExistsError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"tdcr-sys: error: {msg}", file=_sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    _sys.exit(main())
