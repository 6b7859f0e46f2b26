"""Nonlinear runs under a disturbance beside the linear model's prediction.

:func:`disturbance_run` steps the fixed-target loop (the simulator's
blocks, the disturbance inside the motor block) from the equilibrium and
runs ``ct.forced_response`` of the linearized model
(:mod:`tdcr_sys.stability.disturbance_linear`) on the same input.
:func:`scenario_run` runs one of the paper's experiments with the
disturbance.  Used by :mod:`tdcr_sys.stability.disturbance`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np

from tdcr_sys.loop.runner import run
from tdcr_sys.recording import Trace
from tdcr_sys.stability.disturbance_linear import CASES, disturbance_model, segment_means
from tdcr_sys.stability.equilibrium import Equilibrium
from tdcr_sys.stability.linear import output_rows

__all__ = ["DisturbanceRun", "disturbance_run", "scenario_run"]


@dataclass
class DisturbanceRun:
    """One fixed-target run from the equilibrium under a disturbance, beside the linear model.

    Drift is each segment's mean tendon length minus its start, mm.

    Attributes
    ----------
    case : str
        ``"circle"``, ``"spiral"`` or ``"constant"`` (see :data:`CASES`).
    omega_rad_s, phase_rad : float
        ``delta = shape sin(omega t + phase)``.
    compensation : float
        c.
    dt, duration_s : float
        Step and length of the run, s.
    peak_drift_sim_mm, peak_drift_lin_mm : list of float
        Largest ``|drift|`` per segment, simulated and linear, mm.
    drift_rate_sim_mm_s, drift_rate_lin_mm_s : list of float
        Largest ``|d drift / dt|`` per segment, mm/s.
    time_to_limit_sim_s, time_to_limit_lin_s : float or None
        First time a tendon is at or beyond a length limit, s (None: not in the run).
    limit_tendon_sim, limit_tendon_lin : int or None
        That tendon (0-based).
    hold_fraction : float
        Fraction of the simulated steps with a motor holding a tendon at a limit.
    max_error_sim_mm, max_error_lin_mm : float
        Largest ``|e|``, mm.
    max_error_before_limit_sim_mm : float
        Largest simulated ``|e|`` before the first tendon reaches a limit, mm.
    min_margin_sim_mm, min_margin_lin_mm : float
        Smallest distance of a tendon to its limits over the run, mm (negative: beyond).
    time : ndarray
        Times of the traces, s.
    drift_sim_mm, drift_lin_mm : ndarray (n, N)
        Drift per segment, mm.
    margin_sim_mm, margin_lin_mm : ndarray (N,)
        Smallest tendon margin at each time, mm.
    """

    case: str
    omega_rad_s: float
    phase_rad: float
    compensation: float
    dt: float
    duration_s: float
    peak_drift_sim_mm: list
    peak_drift_lin_mm: list
    drift_rate_sim_mm_s: list
    drift_rate_lin_mm_s: list
    time_to_limit_sim_s: float | None
    time_to_limit_lin_s: float | None
    limit_tendon_sim: int | None
    limit_tendon_lin: int | None
    hold_fraction: float
    max_error_sim_mm: float
    max_error_lin_mm: float
    max_error_before_limit_sim_mm: float
    min_margin_sim_mm: float
    min_margin_lin_mm: float
    time: np.ndarray = field(repr=False, default=None)
    drift_sim_mm: np.ndarray = field(repr=False, default=None)
    drift_lin_mm: np.ndarray = field(repr=False, default=None)
    margin_sim_mm: np.ndarray = field(repr=False, default=None)
    margin_lin_mm: np.ndarray = field(repr=False, default=None)

    def to_dict(self) -> dict:
        """JSON-ready summary (without the traces)."""
        skip = {"time", "drift_sim_mm", "drift_lin_mm", "margin_sim_mm", "margin_lin_mm"}
        return {k: v for k, v in self.__dict__.items() if k not in skip}


def _margins(q, lo, hi) -> np.ndarray:
    """Distance of each tendon to its nearer limit (9, N), mm; negative beyond it."""
    return np.minimum(q - lo[:, None], hi[:, None] - q)


def _first_at_limit(time, margin) -> tuple:
    """(time s, tendon) of the first tendon at or beyond a limit; (None, None) if none."""
    hit = np.nonzero(np.any(margin <= 0.0, axis=0))[0]
    if hit.size == 0:
        return None, None
    k = int(hit[0])
    return float(time[k]), int(np.argmin(margin[:, k]))


def _simulate(eq, dt, steps, x0, dist: dict):
    """The fixed-target loop with the disturbance inside the motor block, run from x0."""
    sys = eq.loop(dt)
    nt = eq.robot.n_tendons
    labels = sys.output_labels
    rows = [labels.index(f"e[{i}]") for i in range(3)]
    rows += [labels.index(f"q[{i}]") for i in range(nt)]
    rows += [labels.index(f"hold[{i}]") for i in range(nt)]
    trace = Trace(rows)
    run(sys, x0, steps, trace, params=dist)
    out = trace.y
    return out[:3], out[3 : 3 + nt], out[3 + nt :] > 0.5


def _drift_stats(drift, dt) -> tuple[list, list]:
    peak = np.max(np.abs(drift - drift[:, :1]), axis=1)
    rate = np.max(np.abs(np.diff(drift, axis=1)), axis=1) / dt if drift.shape[1] > 1 else peak * 0
    return peak.tolist(), rate.tolist()


def disturbance_run(
    eq: Equilibrium,
    case: str,
    compensation: float,
    dt: float,
    duration: float,
    shape,
    lin=None,
    x_eq=None,
) -> DisturbanceRun:
    """Simulate one disturbance case from the equilibrium and predict it with the linear model.

    Parameters
    ----------
    eq : Equilibrium
        Operating point (fixed target).
    case : str
        A key of :data:`CASES`.
    compensation : float
        c in [0, 1].
    dt : float
        Step, s (the discrete loop).
    duration : float
        Length of the run, s.
    shape : array_like (9,)
        Disturbance amplitude per tendon, mm/s (:func:`disturbance_shape`).
    lin, x_eq : optional
        The discrete :func:`disturbance_model` at ``dt`` and ``compensation``
        and its state (computed when not given).
    """
    robot = eq.robot
    n, m = robot.n_segments, robot.tendons_per_segment
    omega, phase = CASES[case]
    if lin is None:
        lin, x_eq = disturbance_model(eq, dt, compensation)
    steps = int(round(duration / dt))
    time = np.arange(steps + 1) * dt
    shape = np.asarray(shape, dtype=float)
    dist = {
        "dist_amplitude": [1.0] * n,
        "dist_weights": shape.reshape(n, m).tolist(),
        "dist_frequency": omega,
        "dist_phase": phase,
        "compensation": compensation,
    }
    e_sim, q_sim, hold = _simulate(eq, dt, steps, x_eq, dist)
    delta = shape[:, None] * np.sin(omega * time + phase)[None, :]
    resp = ct.forced_response(lin, time, delta)
    y = np.asarray(resp.outputs)
    e_lin = y[output_rows(lin, "e", 3)]
    q_lin = np.asarray(x_eq)[:, None] + y[output_rows(lin, "q", robot.n_tendons)]
    lo, hi = robot.tendon_limits()
    means = segment_means(robot)
    m_sim, m_lin = _margins(q_sim, lo, hi), _margins(q_lin, lo, hi)
    t_sim, k_sim = _first_at_limit(time, m_sim)
    t_lin, k_lin = _first_at_limit(time, m_lin)
    d_sim, d_lin = means @ q_sim, means @ q_lin
    d_sim, d_lin = d_sim - d_sim[:, :1], d_lin - d_lin[:, :1]
    (ps, rs), (pl, rl) = _drift_stats(d_sim, dt), _drift_stats(d_lin, dt)
    en = np.linalg.norm(e_sim, axis=0)
    before = en if t_sim is None else en[: int(round(t_sim / dt)) + 1]
    return DisturbanceRun(
        case=case,
        omega_rad_s=float(omega),
        phase_rad=float(phase),
        compensation=float(compensation),
        dt=float(dt),
        duration_s=float(steps * dt),
        peak_drift_sim_mm=ps,
        peak_drift_lin_mm=pl,
        drift_rate_sim_mm_s=rs,
        drift_rate_lin_mm_s=rl,
        time_to_limit_sim_s=t_sim,
        time_to_limit_lin_s=t_lin,
        limit_tendon_sim=k_sim,
        limit_tendon_lin=k_lin,
        hold_fraction=float(np.mean(np.any(hold, axis=0))),
        max_error_sim_mm=float(en.max()),
        max_error_lin_mm=float(np.linalg.norm(e_lin, axis=0).max()),
        max_error_before_limit_sim_mm=float(before.max()),
        min_margin_sim_mm=float(m_sim.min()),
        min_margin_lin_mm=float(m_lin.min()),
        time=time,
        drift_sim_mm=d_sim,
        drift_lin_mm=d_lin,
        margin_sim_mm=m_sim.min(axis=0),
        margin_lin_mm=m_lin.min(axis=0),
    )


def scenario_run(eq: Equilibrium, scenario: str, compensation: float, dt: float, shape) -> dict:
    """One of the paper's runs (straight start) with the disturbance, beside the integrator.

    Parameters
    ----------
    eq : Equilibrium
        Gives the robot, the block parameters (objective, damping) and the
        plant (the equilibrium's, e.g. the Cosserat rod; default the CC
        model).
    scenario : str
        ``"circle"`` or ``"spiral"``.
    compensation : float
        c in [0, 1].
    dt : float
        Step, s.
    shape : array_like (9,)
        Disturbance amplitude per tendon, mm/s.

    Returns
    -------
    dict
        ``common_mode_range_sim_mm`` (peak-to-peak of each segment's mean
        tendon length), ``common_mode_range_integrator_mm`` (the same of
        ``-(1 - c) sum delta dt``), ``hold_fraction``, ``first_hold_s``,
        ``min_tendon_margin_mm``, ``max_error_after_5s_mm`` and the run's
        ``scenario``, ``compensation``, ``dt``, ``duration_s``.
    """
    from tdcr_sys.scenarios import get_scenario
    from tdcr_sys.simulate import simulate

    robot = eq.robot
    n, m = robot.n_segments, robot.tendons_per_segment
    scen = get_scenario(scenario)
    res = simulate(
        scenario,
        "none",
        dt=dt,
        robot=robot,
        dist_amplitude=[1.0] * n,
        dist_weights=np.reshape(shape, (n, m)).tolist(),
        dist_frequency=scen.dist_frequency,
        dist_phase=0.0,
        compensation=compensation,
        plant=eq.plant,
        **eq.params,
    )
    means = segment_means(robot)
    cm = means @ res.outputs["q"]
    # The integrator alone: every plant's state is the commanded q, which the
    # Euler step moves by (1 - c) delta dt exactly.
    prof = np.sin(scen.dist_frequency * res.time)
    drift = -(1.0 - compensation) * (means @ shape)[:, None] * np.cumsum(prof) * dt
    hold = res.outputs["hold"] > 0.5
    held = np.nonzero(np.any(hold, axis=0))[0]
    return {
        "scenario": scenario,
        "compensation": float(compensation),
        "dt": float(dt),
        "duration_s": float(res.time[-1]),
        "common_mode_range_sim_mm": np.ptp(cm, axis=1).tolist(),
        "common_mode_range_integrator_mm": np.ptp(drift, axis=1).tolist(),
        "hold_fraction": float(np.mean(np.any(hold, axis=0))),
        "first_hold_s": float(res.time[held[0]]) if held.size else None,
        "min_tendon_margin_mm": float(min(res.metrics["tendon_margin_mm"])),
        "max_error_after_5s_mm": res.metrics["max_error_after_5s_mm"],
    }
