"""Gain study of the discrete loop: eigenvalues over Kp and k0, the boundary and its check.

:func:`gain_study` sweeps the gains, finds the boundary ``Kp dt = 2``
numerically (:func:`find_kp_boundary`) and confirms it by nonlinear
simulation (:func:`confirm_boundary`).  This module also holds the
nonlinear runs from a displaced start that the saturation study shares.
The other studies are :mod:`tdcr_sys.stability.path` and
:mod:`tdcr_sys.stability.saturation`; each study returns a result object
with ``.to_dict()`` (JSON-ready) and ``.plot(path)`` (a PNG from
:mod:`tdcr_sys.plotting.stability`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import BLOCK_PARAMS
from tdcr_sys.protocol import Result
from tdcr_sys.redundancy import jacobian_pinv
from tdcr_sys.robot import Robot
from tdcr_sys.stability.analysis import classify
from tdcr_sys.stability.equilibrium import Equilibrium, check_target
from tdcr_sys.stability.limits import (
    KP_MAX,
    SWEEP_POINTS_MAX,
    SWEEP_POINTS_MIN,
    check_dt,
    check_eps,
    check_gains,
    check_sim_steps,
)
from tdcr_sys.stability.linear import complex_pairs, linearize_system
from tdcr_sys.stability.report import fmt_vec
from tdcr_sys.validation import check_bool, check_integer, check_number

__all__ = [
    "GainStudy",
    "BoundaryRun",
    "BoundaryConfirmation",
    "spectrum",
    "config_with_tip",
    "simulate_error",
    "first_below",
    "find_kp_boundary",
    "gain_study",
    "confirm_boundary",
]


def spectrum(sys, x, dt, robot: Robot, params, eps) -> dict:
    """Grouped eigenvalues of ``sys`` linearized at ``x`` with parameter overrides.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        A fixed-target loop.
    x : array_like
        Its equilibrium state, mm.
    dt : float
        Sample time, s (0 = continuous).
    robot : Robot
        Kinematics (for the mode grouping).
    params : dict or None
        Parameter overrides for ``ct.linearize`` (e.g. ``{"kp": 10}``).
    eps : float
        Linearization step, mm.

    Returns
    -------
    dict
        ``task``, ``null``, ``common`` (complex eigenvalues) and ``radius``
        (largest ``|z|``, or largest real part when continuous, of the task
        and null-space modes).
    """
    cls = classify(linearize_system(sys, x, params=params, eps=eps), dt, robot)
    out = {k: cls.of_kind(k) for k in ("task", "null", "common")}
    live = out["task"] + out["null"]
    out["radius"] = float(max(abs(z) for z in live)) if dt else float(max(z.real for z in live))
    return out


# Envelope growth over the last quarter of a boundary run above which the
# error still grows when the run ends (a linear run at Kp dt = 2.02 grows
# x2.7 per 50 steps; a saturated one stays within 1e-5).
_STILL_GROWING = 1.05


def _json_spectrum(sp: dict) -> dict:
    return {k: (complex_pairs(v) if isinstance(v, list) else v) for k, v in sp.items()}


def find_kp_boundary(eq: Equilibrium, dt: float, lo: float, hi: float, eps: float = 1e-4):
    """Kp (1/s) where the discrete loop's spectral radius (task and null modes) crosses 1.

    Parameters
    ----------
    eq : Equilibrium
        Operating point (the equilibrium set does not depend on Kp).
    dt : float
        Sample time, s.
    lo, hi : float
        A bracket, 1/s: radius < 1 at ``lo`` and > 1 at ``hi``.
    eps : float, optional
        Linearization step, mm.
    """
    from scipy.optimize import brentq

    sys_d, x = eq.discrete(dt)

    def excess(k):
        return spectrum(sys_d, x, dt, eq.robot, {"kp": k}, eps)["radius"] - 1.0

    return float(brentq(excess, lo, hi, xtol=1e-9 * hi, rtol=1e-12))


def _boundary_from_sweep(values, radii, func):
    for i in range(len(values) - 1):
        if radii[i] < 1.0 <= radii[i + 1]:
            return func(values[i], values[i + 1])
    return None


# ---------------------------------------------------------------------------
# nonlinear runs from a displaced start
# ---------------------------------------------------------------------------
def config_with_tip(
    robot: Robot, psi, tip, iters: int = 50, step_mm: float = 0.25, step_rad: float = 0.05
) -> np.ndarray:
    """Configuration near ``psi`` (rad) whose tip is ``tip`` (mm).

    Minimum-norm Newton steps (at most ``step_rad`` each) towards
    intermediate tips at most ``step_mm`` apart on the line from the
    current tip: plain Newton to a tip a few mm away overshoots (bending
    angles through 0 and past pi) and can end hundreds of mm off target.
    Negative bending angles are folded back to ``theta >= 0`` (same pose).

    Parameters
    ----------
    robot : Robot
        Kinematics.
    psi : array_like (6,)
        Configuration to start from, rad.
    tip : array_like (3,)
        Wanted tip position, mm.
    iters : int, optional
        Newton steps per intermediate tip.
    step_mm : float, optional
        Largest distance between intermediate tips, mm.
    step_rad : float, optional
        Largest Newton step, rad.

    Raises
    ------
    UnreachableError
        When ``tip`` is beyond the robot's reach (before any step).
    ParameterError
        When ``tip`` is not reached to 1e-9 mm within the tendon limits.
    """
    psi = np.array(psi, dtype=float)
    tip = check_target(robot, "tip", tip)
    start = robot.tip(psi)
    n = max(1, int(math.ceil(np.linalg.norm(tip - start) / step_mm)))
    for k in range(1, n + 1):
        goal = start + (tip - start) * (k / n)
        for _ in range(iters):
            p, jac = robot.tip_and_jacobian(psi)
            r = goal - p
            if np.linalg.norm(r) < 1e-12:
                break
            d = jacobian_pinv(jac) @ r
            psi = psi + d * min(1.0, step_rad / max(float(np.linalg.norm(d)), 1e-300))
    # (theta, phi) and (-theta, phi + pi) are the same pose and tendon lengths.
    psi = robot.config_from_tendons(robot.tendon_lengths(psi))
    q = robot.tendon_lengths(psi)
    lo, hi = robot.tendon_limits()
    miss = float(np.linalg.norm(tip - robot.tip(psi)))
    if not miss <= 1e-9 or np.any(q < lo) or np.any(q > hi):
        raise ParameterError(
            f"no configuration near psi = {fmt_vec(psi, 3)} rad puts the tip at "
            f"{fmt_vec(tip)} mm within the tendon limits (missed by {miss:.2g} mm)",
            name="tip",
            value=tip.tolist(),
        )
    return psi


def simulate_error(eq: Equilibrium, psi_s, dt, steps, kp, **params):
    """Simulate the discrete loop at ``eq``'s target from ``psi_s``; the result, e and ``|e|``.

    Parameters
    ----------
    eq : Equilibrium
        Gives the target, k0, psi0 and block parameters.
    psi_s : array_like (6,)
        Start configuration, rad.
    dt : float
        Sample time, s.
    steps : int
        Steps to simulate.
    kp : float
        Proportional gain, 1/s.
    **params
        Block parameters overriding the equilibrium's (e.g. ``omega_max``).

    Returns
    -------
    (SimulationResult, ndarray, ndarray)
        The run, the tip error e (3, steps + 1) in mm and its norm (mm).
    """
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


def first_below(t, values, level, stay: bool = False):
    """First time (s) the values are <= level (and, with stay, remain so); None if never.

    Parameters
    ----------
    t : array_like
        Times, s.
    values : array_like
        Values at those times.
    level : float
        The threshold (unit of ``values``).
    stay : bool, optional
        Require the values to stay at or below ``level`` to the end.
    """
    below = np.asarray(values) <= level
    if stay:
        above = np.nonzero(~below)[0]
        if above.size == 0:
            return float(t[0])
        return None if above[-1] == below.size - 1 else float(t[above[-1] + 1])
    idx = np.nonzero(below)[0]
    return float(t[idx[0]]) if idx.size else None


# ---------------------------------------------------------------------------
# the boundary check
# ---------------------------------------------------------------------------
@dataclass
class BoundaryRun:
    """One nonlinear run of :func:`confirm_boundary`.

    Attributes
    ----------
    kp, kp_dt : float
        Gain (1/s) and Kp dt.
    omega_max : float
        Motor speed limit of the run, rad/s.
    steps : int
        Steps simulated.
    initial_error_mm, final_error_mm, max_error_mm : float
        ``|e|`` at the start, at the end and its largest value, mm.
    predicted_factor : float
        ``|1 - Kp dt|``, the per-step error factor of the task modes.
    measured_factor : float
        Per-step factor fitted to the first ``steps`` steps of the run.
    alternating : bool
        The error flips sign every step (oscillation at the Nyquist frequency).
    growth_at_end : float
        ``max |e|`` over the last quarter of the run divided by ``max |e|``
        over the quarter before it: above 1 the error still grows when the
        run ends, near 1 its envelope has stopped changing.
    tail_amplitude_mm : float
        ``max |e|`` over the last quarter of the run, mm.
    converges : bool
        ``|e|`` ends below 0.1 times its start.
    diverges : bool
        ``|e|`` ends above 10 times its start *and* still grows at the end
        (``growth_at_end > 1.05``): growth measured to the end of the run.
    bounded : bool
        ``|e|`` ends above 10 times its start but its envelope has stopped
        growing (``growth_at_end <= 1.05``): a bounded oscillation of
        ``tail_amplitude_mm`` (e.g. the growth caught by motor saturation).
    max_motor_speed_rad_s : float
        Largest motor speed, rad/s.
    saturation_fraction : float
        Fraction of the steps with a saturated motor.
    step : ndarray
        Step numbers of the trace.
    error_mm : ndarray
        ``|e|`` at each step, mm.
    """

    kp: float
    kp_dt: float
    omega_max: float
    steps: int
    initial_error_mm: float
    predicted_factor: float
    measured_factor: float
    final_error_mm: float
    max_error_mm: float
    alternating: bool
    converges: bool
    diverges: bool
    max_motor_speed_rad_s: float
    saturation_fraction: float
    growth_at_end: float = 1.0
    tail_amplitude_mm: float = 0.0
    bounded: bool = False
    step: np.ndarray = field(repr=False, default=None)
    error_mm: np.ndarray = field(repr=False, default=None)

    def to_dict(self) -> dict:
        """JSON-ready summary (without the trace)."""
        names = (
            "kp",
            "kp_dt",
            "omega_max",
            "steps",
            "initial_error_mm",
            "predicted_factor",
            "measured_factor",
            "final_error_mm",
            "max_error_mm",
            "alternating",
            "converges",
            "diverges",
            "bounded",
            "growth_at_end",
            "tail_amplitude_mm",
            "behaviour",
            "max_motor_speed_rad_s",
            "saturation_fraction",
        )
        return {name: getattr(self, name) for name in names}

    @property
    def behaviour(self) -> str:
        """What the run shows, in measured words (no "diverges" for a bounded oscillation)."""
        if self.converges:
            return f"converges (|e| x{self.final_error_mm / self.initial_error_mm:.2g})"
        if self.diverges:
            return f"grows to the end of the run (x{self.growth_at_end:.3g} over its last quarter)"
        if self.bounded:
            return (
                f"grows, then stays a bounded oscillation of {self.tail_amplitude_mm:.3g} mm "
                f"(envelope x{self.growth_at_end:.4f} over the last quarter)"
            )
        return f"stays near its start (|e| x{self.final_error_mm / self.initial_error_mm:.2g})"


@dataclass
class BoundaryConfirmation(Result):
    """Result of :func:`confirm_boundary`: runs just inside and just outside the boundary.

    Attributes
    ----------
    inside : BoundaryRun
        At ``(1 - offset) Kp*`` with raised motor limits.
    outside : BoundaryRun
        At ``(1 + offset) Kp*`` with raised motor limits.
    outside_paper_motors : BoundaryRun
        At ``(1 + offset) Kp*`` with the paper's motor limit, five times longer.
    """

    inside: BoundaryRun
    outside: BoundaryRun
    outside_paper_motors: BoundaryRun

    @property
    def runs(self) -> dict:
        """The runs by name, in the order above."""
        return {
            "inside": self.inside,
            "outside": self.outside,
            "outside_paper_motors": self.outside_paper_motors,
        }

    def to_dict(self) -> dict:
        """JSON-ready: each run's summary by name."""
        return {name: run.to_dict() for name, run in self.runs.items()}

    def report(self) -> str:
        """The runs in words (see :func:`tdcr_sys.stability.report.format_boundary`).

        Returns
        -------
        str
        """
        from tdcr_sys.stability.report import format_boundary

        return format_boundary(self)

    def figures(self) -> dict:
        """``|e|`` of the runs over the steps: ``stability_boundary``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            See :func:`tdcr_sys.plotting.stability.boundary_figure`.
        """
        from tdcr_sys.plotting.stability import boundary_figure

        return {"stability_boundary": boundary_figure(self)}

    def plot(self, path):
        """Deprecated (use :meth:`save`): write the figure to one file.

        Parameters
        ----------
        path : str or Path
            File to write (``.png``, ``.pdf`` or ``.svg``).

        Returns
        -------
        Path
        """
        from tdcr_sys.plotting.style import save_figure

        return save_figure(self.figures()["stability_boundary"], path)


def _boundary_run(eq, psi_s, dt, kp, wmax, n, steps, direction) -> BoundaryRun:
    res, e, en = simulate_error(eq, psi_s, dt, n, kp, omega_max=wmax)
    k = np.arange(en.size)
    ok = en > 1e-12
    fit_n = min(en.size, steps + 1)
    slope = np.polyfit(k[:fit_n][ok[:fit_n]], np.log(en[:fit_n][ok[:fit_n]]), 1)[0]
    along = direction @ e
    flips = np.mean(np.sign(along[1:fit_n]) != np.sign(along[: fit_n - 1]))
    quarter = max(1, en.size // 4)
    tail = float(en[-quarter:].max())
    growth = tail / max(float(en[-2 * quarter : -quarter].max()), 1e-300)
    grown = bool(en[-1] > 10.0 * en[0])
    return BoundaryRun(
        kp=kp,
        kp_dt=kp * dt,
        omega_max=wmax,
        steps=int(n),
        initial_error_mm=float(en[0]),
        predicted_factor=abs(1.0 - kp * dt),
        measured_factor=float(math.exp(slope)),
        final_error_mm=float(en[-1]),
        max_error_mm=float(en.max()),
        alternating=bool(flips > 0.9),
        converges=bool(en[-1] < 0.1 * en[0]),
        diverges=grown and growth > _STILL_GROWING,
        bounded=grown and growth <= _STILL_GROWING,
        growth_at_end=growth,
        tail_amplitude_mm=tail,
        max_motor_speed_rad_s=res.metrics["max_motor_speed_rad_s"],
        saturation_fraction=res.metrics["saturation_fraction"],
        step=k,
        error_mm=en,
    )


def confirm_boundary(
    eq: Equilibrium,
    dt: float,
    kp_boundary: float,
    offset: float = 0.01,
    e0: float = 1e-4,
    steps: int = 200,
    omega_max: float = 50.0,
) -> BoundaryConfirmation:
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
    BoundaryConfirmation

    Raises
    ------
    ParameterError
        For values out of range (``dt`` in [1e-5, 1] s, ``kp_boundary``
        with ``(1 + offset) kp_boundary`` in (0, 1e6] 1/s, ``offset`` in
        (0, 1), ``e0`` > 0 mm and within the reach, ``steps`` >= 2 with
        ``7 steps`` at most 1e6, ``omega_max`` > 0), before any run.
    """
    dt = check_dt(dt, continuous=False)
    offset = check_number("offset", offset, 0.0, 1.0, lo_open=True, hi_open=True)
    hi = KP_MAX / (1.0 + offset)
    kp_boundary = check_number("kp_boundary", kp_boundary, 0.0, hi, lo_open=True, unit="1/s")
    e0 = check_number("e0", e0, 0.0, eq.robot.reach(), lo_open=True, unit="mm")
    steps = check_integer("steps", steps, 2)
    check_sim_steps("steps", 7 * steps, f"3 runs of {steps}, {steps} and {5 * steps} steps")
    omega_max = check_number("omega_max", omega_max, 0.0, lo_open=True, unit="rad/s")
    direction = np.array([1.0, 0.0, 0.0])
    psi_s = config_with_tip(eq.robot, eq.psi, eq.target - e0 * direction)
    paper = float(BLOCK_PARAMS["motor"]["omega_max"])
    cases = {
        "inside": (1.0 - offset, omega_max, steps),
        "outside": (1.0 + offset, omega_max, steps),
        "outside_paper_motors": (1.0 + offset, paper, 5 * steps),
    }
    runs = {
        name: _boundary_run(eq, psi_s, dt, kp_boundary * f, wmax, n, steps, direction)
        for name, (f, wmax, n) in cases.items()
    }
    return BoundaryConfirmation(**runs)


# ---------------------------------------------------------------------------
# the gain study
# ---------------------------------------------------------------------------
@dataclass
class GainStudy(Result):
    """Result of :func:`gain_study`.

    Attributes
    ----------
    dt : float
        Sample time, s.
    kp_sweep : list of dict
        Per Kp: ``kp`` (1/s), ``kp_dt``, grouped eigenvalues ``task``,
        ``null``, ``common`` (``[re, im]`` pairs of z) and ``radius``.
    kp_boundary, kp_boundary_dt : float or None
        Kp* (1/s) where the spectral radius crosses 1, and Kp* dt.
    k0_sweep : list of dict
        As ``kp_sweep``, over k0 (``k0``, ``k0_dt``); empty for k0 = 0.
    k0_boundary : float or None
        k0 (1/s) where the spectral radius crosses 1.
    k0_boundary_predicted : float or None
        The k0 boundary predicted from the continuous null-space modes,
        1/s (None for k0 = 0).
    confirmation : BoundaryConfirmation or None
        Nonlinear check of the Kp boundary.
    """

    dt: float
    kp_sweep: list
    kp_boundary: float | None
    kp_boundary_dt: float | None
    k0_sweep: list = field(default_factory=list)
    k0_boundary: float | None = None
    k0_boundary_predicted: float | None = None
    confirmation: BoundaryConfirmation | None = None

    def to_dict(self) -> dict:
        """JSON-ready (the prediction and confirmation only where they were computed)."""
        out = {
            "dt": self.dt,
            "kp_sweep": self.kp_sweep,
            "kp_boundary": self.kp_boundary,
            "kp_boundary_dt": self.kp_boundary_dt,
            "k0_sweep": self.k0_sweep,
            "k0_boundary": self.k0_boundary,
        }
        if self.k0_boundary_predicted is not None:
            out["k0_boundary_predicted"] = self.k0_boundary_predicted
        if self.confirmation is not None:
            out["confirmation"] = self.confirmation.to_dict()
        return out

    def report(self) -> str:
        """The summary (see :func:`tdcr_sys.stability.report.format_gain_study`).

        Returns
        -------
        str
        """
        from tdcr_sys.stability.report import format_gain_study

        return format_gain_study(self)

    def figures(self) -> dict:
        """The root-locus style figure: ``stability_gains``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            See :func:`tdcr_sys.plotting.stability.gains_figure`.
        """
        from tdcr_sys.plotting.stability import gains_figure

        return {"stability_gains": gains_figure(self)}

    def plot(self, path):
        """Deprecated (use :meth:`save`): write the figure to one file.

        Parameters
        ----------
        path : str or Path
            File to write (``.png``, ``.pdf`` or ``.svg``).

        Returns
        -------
        Path
        """
        from tdcr_sys.plotting.style import save_figure

        return save_figure(self.figures()["stability_gains"], path)


def _k0_sweep(eq, sys_d, x, dt, k0_values, n, eps):
    """The k0 sweep, its boundary and the boundary predicted from the continuous modes."""
    from scipy.optimize import brentq

    robot = eq.robot
    lam = spectrum(eq.loop(0), eq.q, 0, robot, None, eps)["null"]
    per_k0 = max(abs(z.real) for z in lam) / eq.k0
    k0_pred = 2.0 / (dt * per_k0)
    if k0_values is None:
        k0_values = np.linspace(0.0, 1.25, n)[1:] * k0_pred
    k0_values = np.asarray(k0_values, dtype=float)
    rows = []
    for k in k0_values:
        sp = spectrum(sys_d, x, dt, robot, {"k0": float(k)}, eps)
        rows.append({"k0": float(k), "k0_dt": float(k * dt), **sp})
    radii = [r["radius"] for r in rows]

    def k0_excess(k):
        return spectrum(sys_d, x, dt, robot, {"k0": k}, eps)["radius"] - 1.0

    boundary = _boundary_from_sweep(
        k0_values, radii, lambda a, b: float(brentq(k0_excess, a, b, xtol=1e-9 * b))
    )
    return [_json_spectrum(r) for r in rows], boundary, k0_pred


def gain_study(
    eq: Equilibrium,
    dt: float = 1e-3,
    kp_values=None,
    k0_values=None,
    n: int = 41,
    confirm: bool = True,
    eps: float = 1e-4,
) -> GainStudy:
    """Eigenvalues of the discrete loop over Kp and k0; the stability boundary; its check.

    The loop is linearized with ``ct.linearize(..., params={"kp": K})`` at
    one equilibrium (the equilibria do not depend on Kp, nor on k0 > 0).

    Parameters
    ----------
    eq : Equilibrium
        Operating point.
    dt : float, optional
        Sample time, s, in [1e-5, 1] (:mod:`tdcr_sys.stability.limits`).
    kp_values, k0_values : array_like, optional
        Gains to sweep, 1/s: 1 to 1000 values in (0, 1e6].  Default
        ``Kp dt`` from 0.05 to 2.5, and k0 up to 1.25 times the k0
        boundary predicted from the continuous null-space eigenvalues.
    n : int, optional
        Points per default sweep, 3 to 1000 (each point is one
        linearization, a fraction of a second).
    confirm : bool, optional
        Confirm the Kp boundary by nonlinear simulation (:func:`confirm_boundary`).
    eps : float, optional
        Linearization step, mm, in [1e-7, 1].

    Returns
    -------
    GainStudy

    Raises
    ------
    ParameterError
        For a value out of range, before anything is linearized.
    """
    dt = check_dt(dt, continuous=False)
    n = check_integer("n", n, SWEEP_POINTS_MIN, SWEEP_POINTS_MAX)
    if kp_values is not None:
        kp_values = check_gains(kp_values, "kp_values")
    if k0_values is not None:
        k0_values = check_gains(k0_values, "k0_values")
    confirm = check_bool("confirm", confirm)
    eps = check_eps(eps)
    robot = eq.robot
    sys_d, x = eq.discrete(dt)
    if kp_values is None:
        kp_values = np.linspace(0.05, 2.5, n) / dt
    kp_values = np.asarray(kp_values, dtype=float)
    kp_rows = []
    for k in kp_values:
        sp = spectrum(sys_d, x, dt, robot, {"kp": float(k)}, eps)
        kp_rows.append({"kp": float(k), "kp_dt": float(k * dt), **sp})
    radii = [r["radius"] for r in kp_rows]
    kp_b = _boundary_from_sweep(
        kp_values, radii, lambda a, b: find_kp_boundary(eq, dt, float(a), float(b), eps)
    )
    out = GainStudy(
        dt=dt,
        kp_sweep=[_json_spectrum(r) for r in kp_rows],
        kp_boundary=kp_b,
        kp_boundary_dt=None if kp_b is None else kp_b * dt,
    )
    if eq.k0 > 0:
        out.k0_sweep, out.k0_boundary, out.k0_boundary_predicted = _k0_sweep(
            eq, sys_d, x, dt, k0_values, n, eps
        )
    if confirm and kp_b is not None:
        out.confirmation = confirm_boundary(eq, dt, kp_b)
    return out
