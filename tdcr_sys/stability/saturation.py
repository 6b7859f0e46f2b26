"""Saturation study: where the linear prediction stops holding because the motors saturate.

From the equilibrium the tip is displaced along the direction that
saturates a motor first, by growing multiples of the predicted saturation
error, and the simulator's discrete loop is compared with the linear
prediction ``e_k = e0 (1 - Kp dt)^k``.  The initial errors where the
deviation crosses 1 % and 5 % are found by bisection between the grid
points that bracket them (a grid point is not a crossing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.protocol import Result
from tdcr_sys.stability.equilibrium import Equilibrium
from tdcr_sys.stability.limits import SIM_STEPS_MAX, check_dt, check_sim_steps
from tdcr_sys.stability.linear import motor_rate_limit, saturation_error
from tdcr_sys.stability.studies import config_with_tip, first_below, simulate_error
from tdcr_sys.validation import check_array, check_bool, check_number

__all__ = ["SaturationRun", "SaturationStudy", "saturation_study", "saturation_steps"]

DEFAULT_FACTORS = (0.25, 0.5, 0.9, 1.1, 2.0, 5.0, 10.0, 20.0)
# Loop time of the run from the straight pose, s.
_HOME_DURATION = 8.0
# Deviations whose crossing is bisected: "linear within 1 %" and "off by 5 %".
LEVELS = (0.01, 0.05)
# Bisection halvings per crossing (the grid bracket shrinks 256 times),
# fewer where the step budget left after the grid runs allows fewer.
BISECTION_STEPS = 8


# ---------------------------------------------------------------------------
@dataclass
class SaturationRun:
    """One run of :func:`saturation_study`.

    Attributes
    ----------
    factor : float
        Initial error relative to the predicted saturation error.
    e0_mm : float
        Initial error, mm.
    saturated : bool
        Some motor saturated during the run.
    saturation_fraction : float
        Fraction of the steps with a saturated motor.
    max_motor_speed_rad_s : float
        Largest motor speed, rad/s.
    max_deviation : float
        ``max |e_sim - e_lin| / e0``.
    t_95_sim_s, t_95_lin_s : float or None
        Time to remove 95 % of the error, simulated and linear, s.
    time : ndarray
        Times of the trace, s.
    error_mm : ndarray
        Simulated ``|e|``, mm.
    linear_mm : ndarray
        Linear prediction ``e0 |1 - Kp dt|^k``, mm.
    """

    factor: float
    e0_mm: float
    saturated: bool
    saturation_fraction: float
    max_motor_speed_rad_s: float
    max_deviation: float
    t_95_sim_s: float | None
    t_95_lin_s: float | None
    time: np.ndarray = field(repr=False, default=None)
    error_mm: np.ndarray = field(repr=False, default=None)
    linear_mm: np.ndarray = field(repr=False, default=None)

    def to_dict(self) -> dict:
        """JSON-ready summary (without the traces)."""
        names = (
            "factor",
            "e0_mm",
            "saturated",
            "saturation_fraction",
            "max_motor_speed_rad_s",
            "max_deviation",
            "t_95_sim_s",
            "t_95_lin_s",
        )
        return {name: getattr(self, name) for name in names}


@dataclass
class SaturationStudy(Result):
    """Result of :func:`saturation_study`.

    Attributes
    ----------
    dt : float
        Sample time, s.
    e_sat_mm : float
        Predicted saturation error in the worst direction, mm.
    e_sat_best_direction_mm : float
        Predicted saturation error in the best direction, mm.
    direction : list
        Unit 3-vector of the initial errors.
    runs : list of SaturationRun
        One per initial error size.
    linear_up_to_mm : float or None
        e0 where the deviation crosses 1 % (bisected; the midpoint of the
        final bracket), mm; None where no pair of grid points brackets it.
    nonlinear_from_mm : float or None
        e0 where the deviation crosses 5 % (bisected), mm; None likewise.
    crossings : list of dict
        Per level (0.01, 0.05): ``level``, ``e0_mm`` (as above),
        ``bracket_mm`` (``[below, above]``: deviation below and at or above
        the level), ``grid_bracket_mm`` (the grid points it started from),
        ``bisection_runs`` and ``deviations`` (``[e0_mm, deviation]`` of
        each bisection run).
    from_home : dict or None
        The paper's start (straight pose to the target): ``initial_error_mm``,
        ``t_below_1mm_sim_s``, ``t_below_1mm_lin_s``, ``saturation_fraction``,
        ``hold_events``.
    """

    dt: float
    e_sat_mm: float
    e_sat_best_direction_mm: float
    direction: list
    runs: list
    linear_up_to_mm: float | None
    nonlinear_from_mm: float | None
    from_home: dict | None = None
    crossings: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-ready (``from_home`` only where it was run)."""
        out = {
            "dt": self.dt,
            "e_sat_mm": self.e_sat_mm,
            "e_sat_best_direction_mm": self.e_sat_best_direction_mm,
            "direction": self.direction,
            "runs": [r.to_dict() for r in self.runs],
            "linear_up_to_mm": self.linear_up_to_mm,
            "nonlinear_from_mm": self.nonlinear_from_mm,
            "crossings": self.crossings,
        }
        if self.from_home is not None:
            out["from_home"] = self.from_home
        return out

    def report(self) -> str:
        """The summary (see :func:`tdcr_sys.stability.report.format_saturation_study`).

        Returns
        -------
        str
        """
        from tdcr_sys.stability.report import format_saturation_study

        return format_saturation_study(self)

    def figures(self) -> dict:
        """Error decay against the linear prediction: ``stability_saturation``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            See :func:`tdcr_sys.plotting.stability.saturation_figure`.
        """
        from tdcr_sys.plotting.stability import saturation_figure

        return {"stability_saturation": saturation_figure(self)}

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

        return save_figure(self.figures()["stability_saturation"], path)


def _saturation_run(eq, f, e_sat, u, dt, steps, rho) -> SaturationRun:
    e0 = f * e_sat
    # e = p_d - p = e0 u at the start
    psi_s = config_with_tip(eq.robot, eq.psi, eq.target - e0 * u)
    res, _, en = simulate_error(eq, psi_s, dt, steps, eq.kp)
    k = np.arange(en.size)
    lin = en[0] * np.abs(rho) ** k
    return SaturationRun(
        factor=float(f),
        e0_mm=float(en[0]),
        saturated=bool(res.metrics["saturation_fraction"] > 0),
        saturation_fraction=res.metrics["saturation_fraction"],
        max_motor_speed_rad_s=res.metrics["max_motor_speed_rad_s"],
        max_deviation=float(np.max(np.abs(en - lin)) / en[0]),
        t_95_sim_s=first_below(res.time, en, 0.05 * en[0]),
        t_95_lin_s=first_below(res.time, lin, 0.05 * en[0]),
        time=res.time,
        error_mm=en,
        linear_mm=lin,
    )


def _crossing(level, runs, deviation, halvings) -> dict:
    """e0 (mm) where ``deviation(e0)`` crosses ``level``: bisection inside the grid's bracket."""
    pts = sorted((r.e0_mm, r.max_deviation) for r in runs)
    out = {"level": level, "e0_mm": None, "bracket_mm": None, "grid_bracket_mm": None}
    out.update(bisection_runs=0, deviations=[])
    pair = next(((a, b) for (a, da), (b, db) in zip(pts, pts[1:]) if da < level <= db), None)
    if pair is None:
        return out
    lo, hi = pair
    out["grid_bracket_mm"] = [lo, hi]
    for _ in range(halvings):
        mid = 0.5 * (lo + hi)
        dev = deviation(mid)
        out["deviations"].append([mid, dev])
        if dev < level:
            lo = mid
        else:
            hi = mid
    out.update(e0_mm=0.5 * (lo + hi), bracket_mm=[lo, hi], bisection_runs=halvings)
    return out


def saturation_steps(
    dt, n_runs: int = len(DEFAULT_FACTORS), duration=1.5, from_home=True, name: str = "dt"
) -> int:
    """Loop steps a saturation study simulates in all; ``ParameterError`` beyond the limit.

    Counted before anything runs: ``n_runs`` runs of ``duration`` and, with
    ``from_home``, one of 8 s; at most
    :data:`~tdcr_sys.stability.limits.SIM_STEPS_MAX` steps together.

    Parameters
    ----------
    dt : float
        Sample time, s, in [1e-5, 1].
    n_runs : int, optional
        Displaced starts (the number of factors).
    duration : float, optional
        Simulated time per displaced run, s (> 0, at least one step).
    from_home : bool, optional
        Whether the run from the straight pose is included.
    name : str, optional
        The name of the sample time in the message (e.g. ``"--dt"``).
    """
    dt = check_dt(dt, name, continuous=False)
    duration = check_number("duration", duration, dt, 1e6 * dt, unit="s")
    steps = int(round(duration / dt))
    home = int(round(_HOME_DURATION / dt)) if from_home else 0
    what = f"{n_runs} runs of {duration:g} s" + (" and one of 8 s" if from_home else "")
    return check_sim_steps(name, n_runs * steps + home, f"{what} at dt = {dt:g} s")


def _factors(factors) -> np.ndarray:
    """The factors as a 1-D array of positive numbers (their count is bounded by the steps)."""
    arr = check_array("factors", factors, what="initial error / saturation error")
    if arr.ndim != 1 or arr.size == 0:
        raise ParameterError(
            f"factors must be a non-empty sequence of numbers, got shape {arr.shape}",
            name="factors",
            value=factors,
            allowed="a non-empty 1-D sequence",
        )
    for i, f in enumerate(arr):
        check_number(f"factors[{i}]", float(f), 0.0, lo_open=True)
    return arr


def _from_home(eq: Equilibrium, dt: float) -> dict:
    steps = int(round(_HOME_DURATION / dt))
    res, _, en = simulate_error(eq, eq.robot.home(), dt, steps, eq.kp)
    return {
        "initial_error_mm": float(en[0]),
        "t_below_1mm_sim_s": first_below(res.time, en, 1.0, stay=True),
        "t_below_1mm_lin_s": float(math.log(en[0]) / eq.kp) if en[0] > 1 else 0.0,
        "saturation_fraction": res.metrics["saturation_fraction"],
        "hold_events": res.metrics["hold_events"],
    }


def saturation_study(
    eq: Equilibrium,
    dt: float = 1e-3,
    factors=DEFAULT_FACTORS,
    duration: float = 1.5,
    from_home: bool = True,
) -> SaturationStudy:
    """Where the linear prediction stops holding: initial errors against the motor limit.

    From the equilibrium, the tip is displaced by ``e0`` along the
    direction that saturates a motor first
    (:func:`tdcr_sys.stability.linear.saturation_error`; of its two signs
    the one towards the base), for ``e0 = factor * e_sat``; the discrete
    loop (the simulator) then runs for ``duration``.  The linear prediction
    is ``e_k = e0 (1 - Kp dt)^k``.  Where two neighbouring factors bracket
    a deviation of 1 % (or 5 %), up to :data:`BISECTION_STEPS` more runs
    bisect the bracket (as many as the step budget left after the grid
    allows: none at the shortest dt).

    Parameters
    ----------
    eq : Equilibrium
        Operating point.
    dt : float, optional
        Sample time, s, in [1e-5, 1].
    factors : sequence of float, optional
        Initial error sizes relative to the predicted saturation error
        (> 0; the displaced tip must stay within the reach).
    duration : float, optional
        Simulated time per run, s (at least one step).
    from_home : bool, optional
        Also run the paper's start (straight pose to the target, 8 s).

    Returns
    -------
    SaturationStudy

    Raises
    ------
    ParameterError
        For a value out of range or more than 1e6 simulated steps in all
        (:func:`saturation_steps`), before any run; or when no
        configuration puts the tip at a displaced start.
    """
    dt = check_dt(dt, continuous=False)
    factors = _factors(factors)
    from_home = check_bool("from_home", from_home)
    saturation_steps(dt, factors.size, duration, from_home)
    sat = saturation_error(eq.robot, eq.psi, eq.kp, motor_rate_limit(eq.params))
    u = np.asarray(sat["worst_direction"])
    # +-u saturate alike; the sign whose start tip lies towards the base keeps
    # large offsets inside the workspace (outwards they leave it near its edge).
    if u @ eq.target < 0:
        u = -u
    steps = int(round(duration / dt))
    rho = 1.0 - eq.kp * dt
    e_sat = sat["worst_direction_mm"]
    runs = [_saturation_run(eq, f, e_sat, u, dt, steps, rho) for f in factors]

    seen = {}

    def deviation(e0):
        # both levels usually start from the same grid bracket: share its runs
        if e0 not in seen:
            seen[e0] = _saturation_run(eq, e0 / e_sat, e_sat, u, dt, steps, rho).max_deviation
        return seen[e0]

    # The bisection runs share the study's step budget with the grid runs.
    spare = SIM_STEPS_MAX - saturation_steps(dt, factors.size, duration, from_home)
    halvings = min(BISECTION_STEPS, spare // (len(LEVELS) * steps))
    crossings = [_crossing(lev, runs, deviation, halvings) for lev in LEVELS]
    return SaturationStudy(
        dt=dt,
        e_sat_mm=e_sat,
        e_sat_best_direction_mm=sat["best_direction_mm"],
        direction=u.tolist(),
        runs=runs,
        linear_up_to_mm=crossings[0]["e0_mm"],
        nonlinear_from_mm=crossings[1]["e0_mm"],
        from_home=_from_home(eq, dt) if from_home else None,
        crossings=crossings,
    )
