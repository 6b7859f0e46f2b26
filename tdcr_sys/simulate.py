"""Simulation of the closed loop, its metrics, and results on disk.

:func:`simulate` runs the interconnected python-control model of
:func:`tdcr_sys.loop.closed_loop`:

* ``solver="fixed"`` (default): the discrete loop at ``dt`` (the paper's
  1 ms), stepped by :class:`~tdcr_sys.loop.LoopEvaluator`, which gives the
  same numbers as ``ct.input_output_response`` on the same system
  (``engine="control"`` runs that one instead, ~10x slower);
* ``solver="adaptive"``: the continuous loop integrated by scipy's LSODA
  (rtol 1e-6, atol 1e-8: the defaults of ``solve_ivp`` are far too loose
  for this loop), outputs reported on the ``dt`` grid.

Time is always ``t_i = i * dt`` (never accumulated), because the loop is
sensitive to 1e-14 s changes of t where a bending angle passes near zero.
"""

from __future__ import annotations

import hashlib
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np

from tdcr_sys.errors import ParameterError, ResultsExistError, SolverError
from tdcr_sys.files import atomic_write_set, jsonable, to_json
from tdcr_sys.loop import LoopEvaluator, closed_loop, initial_state
from tdcr_sys.progress import progress_bar
from tdcr_sys.scenarios import check_reachable, get_scenario
from tdcr_sys.validation import check_array, check_choice, check_number

__all__ = [
    "simulate",
    "SimulationResult",
    "compute_metrics",
    "write_results",
    "SUMMARY_KEYS",
    "MAX_STEPS",
]

# Longest run, in steps (just over an hour at the paper's 1 ms): the results
# are held in memory, about 1.5 kB per step.
MAX_STEPS = 4_000_000

SUMMARY_KEYS = (
    "settling_time_s",
    "max_error_after_settling_mm",
    "rms_error_after_settling_mm",
    "max_tendon_limit_violation_mm",
    "max_motor_speed_rad_s",
    "saturation_fraction",
    "hold_events",
    "wall_time_s",
    "steps",
)


class Signals(dict):
    """Named outputs: ``sig['p[0]']`` is one signal, ``sig['p']`` the stacked vector (k, N)."""

    def __missing__(self, key):
        rows = [self[f"{key}[{i}]"] for i in range(self._count(key))]
        if not rows:
            raise KeyError(f"no signal {key!r}; signals: {sorted(self.vectors())}")
        return np.vstack(rows)

    def _count(self, key):
        n = 0
        while f"{key}[{n}]" in self.keys():
            n += 1
        return n

    def vectors(self) -> list[str]:
        """Names of the vector signals (``p``, ``psi``, ...)."""
        seen = []
        for k in self.keys():
            base = k.split("[")[0]
            if base not in seen:
                seen.append(base)
        return seen


@dataclass
class SimulationResult:
    """Result of :func:`simulate`.

    Attributes
    ----------
    response : control.TimeResponseData
        python-control's named response (outputs, states).
    time : ndarray
        Sample times, s.
    outputs : Signals
        Named outputs (``outputs['p[0]']``, ``outputs['q']``), mm, rad, s.
    states : ndarray
        Plant states (tendon lengths, mm), shape (n_states, N).
    metrics : dict
        See :func:`compute_metrics`.
    params : dict
        Scenario, disturbance, dt, solver and all block parameters.
    system : control.InterconnectedSystem
        The simulated loop (``system.robot``, ``system.params``).
    """

    response: object
    time: np.ndarray
    outputs: Signals
    states: np.ndarray
    metrics: dict
    params: dict = field(default_factory=dict)
    system: object = None

    def plot(self, companion=None):
        """The paper-style 2x2 figure of this run (Fig. 4/5): a matplotlib Figure.

        Parameters
        ----------
        companion : SimulationResult, optional
            The run with the other disturbance setting, for the second tendon
            panel (c without / d with disturbance).
        """
        from tdcr_sys.plotting.simulation import paper_figure

        return paper_figure(self, companion)

    def write(self, out_dir, force: bool = False) -> dict:
        """Write ``result.csv`` and ``summary.json`` into ``out_dir`` (see :func:`write_results`).

        Parameters
        ----------
        out_dir : str or Path
            Output folder (created if missing).
        force : bool, optional
            Overwrite existing results.
        """
        return write_results(self, out_dir, force=force)


def _check_dt_duration(dt, duration, solver, source=""):
    dt = check_number("dt", dt, 0.0, lo_open=True, unit="s")
    try:
        duration = check_number("duration", duration, 0.0, lo_open=True, unit="s")
    except ParameterError as exc:
        raise ParameterError(f"{exc}{source}", name="duration", value=duration) from None
    ratio = duration / dt
    if not ratio <= MAX_STEPS:
        raise ParameterError(
            f"duration / dt = {duration:g} s / {dt:g} s = {ratio:.3g} steps; at most "
            f"{MAX_STEPS:,} steps are allowed in one run (memory grows with the steps: "
            f"{MAX_STEPS * dt:g} s at this dt); use a larger dt, or split the run into "
            "shorter runs, each started from the last one's configuration (psi_s)",
            name="duration",
            value=duration,
            allowed=f"duration / dt <= {MAX_STEPS}",
        )
    steps = round(ratio)
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(
            f"duration must be a whole multiple of dt: {duration} s / {dt} s = {duration / dt}"
            f"{source}",
            name="duration",
            value=duration,
        )
    check_choice("solver", solver, ("fixed", "adaptive"))
    return steps


def simulate(
    scenario="circle",
    disturbance: str = "none",
    dt: float = 1e-3,
    duration: float | None = None,
    solver: str = "fixed",
    trajectory=None,
    robot=None,
    plant=None,
    psi_s=None,
    engine: str = "fast",
    progress: bool = False,
    **params,
) -> SimulationResult:
    """Simulate the closed loop of Fig. 3 (the paper's experiments, docs/model.md).

    Parameters
    ----------
    scenario : str, optional
        ``"circle"`` or ``"spiral"``.
    disturbance : {"none", "paper", "differential"}, optional
        Disturbance preset.
    dt : float, optional
        Step (fixed solver) or output grid (adaptive solver), s (> 0).
    duration : float, optional
        Run length, s; default the scenario's (30 s circle, 50 s spiral).
        Must be a whole multiple of ``dt``.
    solver : {"fixed", "adaptive"}, optional
        Discrete loop at ``dt``, or continuous loop with LSODA.
    trajectory : object, optional
        Replaces the scenario's trajectory (see :mod:`tdcr_sys.scenarios`).
    robot : Robot, optional
        Robot geometry (default the paper's).
    plant : control.InputOutputSystem, optional
        Replaces the FK plant (same signals).
    psi_s : array_like, optional
        Start configuration, rad (default straight, ``P_s = [0, 0, 150]``).
    engine : {"fast", "control"}, optional
        Fixed solver only: the signal-flow evaluator, or python-control's
        ``input_output_response`` (reference, slow).
    progress : bool, optional
        Show a progress bar.
    **params
        Block parameters and robot fields, see
        :func:`tdcr_sys.loop.closed_loop`.

    Returns
    -------
    SimulationResult
    """
    scen = get_scenario(scenario)
    steps, dt, duration = _run_length(scen, trajectory, dt, duration, solver)
    check_choice("engine", engine, ("fast", "control"))
    if engine == "control" and solver != "fixed":
        raise ParameterError(
            "engine='control' needs solver='fixed' (the adaptive solver has one engine)",
            name="engine",
            value=engine,
        )
    _check_plant_timebase(plant, dt if solver == "fixed" else 0)
    sys = closed_loop(
        scen,
        disturbance,
        dt=dt if solver == "fixed" else 0,
        robot=robot,
        trajectory=trajectory,
        plant=plant,
        **params,
    )
    times = np.arange(steps + 1) * dt
    check_reachable(sys.trajectory, times, sys.robot.reach())
    psi_start, x0 = _start_state(sys, psi_s)
    start = _time.perf_counter()
    if solver == "fixed" and engine == "control":
        resp = ct.input_output_response(sys, times, 0, x0)
        y, x = resp.outputs, resp.states
    elif solver == "fixed":
        y, x = _run_fixed(sys, times, x0, progress)
    else:
        y, x = _run_adaptive(sys, times, x0, progress)
    wall = _time.perf_counter() - start
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(x))):
        raise SolverError("the simulation produced non-finite values")
    record = {
        "scenario": scen.name,
        "disturbance": disturbance,
        "dt": dt,
        "duration": duration,
        "solver": solver,
        "engine": engine,
        "trajectory": type(sys.trajectory).__name__,
        "robot": sys.robot.as_dict(),
        "psi_s": psi_start,
        **{k: jsonable(v) for k, v in sys.params.items()},
    }
    return _result(sys, record, times, y, x, wall)


def _result(sys, record, times, y, x, wall):
    """The run as a :class:`SimulationResult`: named response and metrics."""
    resp = ct.TimeResponseData(
        times,
        y,
        x,
        np.zeros((0, times.size)),
        output_labels=sys.output_labels,
        state_labels=sys.state_labels,
        input_labels=[],
        sysname=sys.name,
        title=f"tdcr_sys {record['scenario']} / {record['disturbance']}",
        issiso=False,
    )
    outputs = Signals(zip(sys.output_labels, y))
    metrics = compute_metrics(times, outputs, sys.robot, sys.params, settle_tol=1.0)
    metrics["wall_time_s"] = wall
    metrics["steps"] = int(times.size - 1)
    return SimulationResult(resp, times, outputs, x, metrics, record, sys)


def _run_length(scen, trajectory, dt, duration, solver):
    """``(steps, dt, duration)`` of a run; the duration defaults to the path's own."""
    source = ""
    if duration is None:
        own = getattr(trajectory, "duration", None)
        duration = own or scen.duration
        if own:
            # the user gave no duration: say where this one came from
            source = " (the trajectory's last waypoint time; give a duration that is)"
    steps = _check_dt_duration(dt, duration, solver, source)
    return steps, float(dt), float(duration)


def _start_state(sys, psi_s):
    """The start configuration as a list (rad) and the loop's initial state (mm)."""
    robot = sys.robot
    if psi_s is None:
        psi_start = [0.0] * robot.n_config
    else:
        what = "start configuration, rad"
        psi_start = check_array("psi_s", psi_s, (robot.n_config,), what=what).tolist()
    x0 = initial_state(sys, psi_s)
    lo, hi = robot.tendon_limits()
    if np.any(x0 < lo) or np.any(x0 > hi):
        raise ParameterError(
            "psi_s puts tendons outside their length limits (|theta| > theta_max = "
            f"{robot.theta_max:g} rad)",
            name="psi_s",
            value=psi_s,
        )
    return psi_start, x0


def _check_plant_timebase(plant, loop_dt):
    """Refuse a replacement plant whose sample time the loop cannot take.

    python-control would only say "Systems have incompatible timebases".
    """
    pdt = getattr(plant, "dt", None)
    if plant is None or pdt is None or pdt == loop_dt or (pdt is True and loop_dt > 0):
        return
    if loop_dt == 0:
        raise ParameterError(
            f"a discrete-time plant (dt = {pdt} s, e.g. the FMU) needs solver='fixed'; "
            "the adaptive solver integrates the continuous-time loop"
        )
    if pdt == 0:
        raise ParameterError(
            f"a continuous-time plant needs solver='adaptive'; solver='fixed' steps at "
            f"dt = {loop_dt} s"
        )
    raise ParameterError(
        f"the plant's sample time dt = {pdt} s differs from the loop's dt = {loop_dt} s; "
        "build the plant with the same dt"
    )


def _run_fixed(sys, times, x0, progress):
    ev = LoopEvaluator(sys)
    n = times.size
    y = np.empty((sys.noutputs, n))
    x = np.empty((sys.nstates, n))
    xk = np.array(x0, dtype=float)
    bar = progress_bar(n, progress, "step")
    for i in range(n):
        x[:, i] = xk
        yk, xk = ev.step(times[i], xk)
        y[:, i] = yk
        if bar is not None and i % 500 == 0:
            bar.update(500 if i else 1)
    if bar is not None:
        bar.close()
    return y, x


def _run_adaptive(sys, times, x0, progress):
    from scipy.integrate import solve_ivp

    ev = LoopEvaluator(sys)
    bar = progress_bar(int(round(times[-1] * 100)), progress, "cs")
    last = [0]

    def rhs(t, x):
        if bar is not None and int(t * 100) > last[0]:
            bar.update(int(t * 100) - last[0])
            last[0] = int(t * 100)
        return ev.rhs(t, x)

    sol = solve_ivp(
        rhs, (times[0], times[-1]), x0, method="LSODA", t_eval=times, rtol=1e-6, atol=1e-8
    )
    if bar is not None:
        bar.close()
    if not sol.success:
        raise SolverError(f"adaptive solver failed: {sol.message}")
    x = sol.y
    y = np.empty((sys.noutputs, times.size))
    for i, t in enumerate(times):
        y[:, i] = ev.output(t, x[:, i])
    return y, x


def compute_metrics(times, outputs, robot, params, settle_tol: float = 1.0) -> dict:
    """Tracking, constraint and actuator metrics of a run.

    Parameters
    ----------
    times : ndarray
        Sample times, s.
    outputs : Signals
        Named outputs of the loop.
    robot : Robot
        Gives the tendon limits.
    params : dict
        Loop parameters (``omega_max``).
    settle_tol : float, optional
        Error bound for settling, mm.

    Returns
    -------
    dict
        ``settling_time_s`` (first time after which ``|e|`` < settle_tol for
        the rest of the run; None if never), ``max/rms_error_after_settling_mm``,
        ``max_error_after_5s_mm``, ``max_error_mm``, ``final_error_mm``,
        ``max_tendon_limit_violation_mm``, ``tendon_min_mm``,
        ``tendon_max_mm``, ``tendon_margin_mm`` (per tendon, min distance to
        its limits; negative = outside), ``max_motor_speed_rad_s``,
        ``saturation_fraction`` (steps with any motor at its speed limit),
        ``saturation_fraction_per_motor``, ``hold_events`` (0 -> 1 switches
        of the hold flags), ``hold_steps``.
    """
    err = np.linalg.norm(outputs["e"], axis=0)
    above = np.nonzero(err >= settle_tol)[0]
    if above.size == 0:
        k_settle = 0
    elif above[-1] == err.size - 1:
        k_settle = None
    else:
        k_settle = int(above[-1] + 1)
    m = {}
    if k_settle is None:
        m["settling_time_s"] = None
        m["max_error_after_settling_mm"] = None
        m["rms_error_after_settling_mm"] = None
    else:
        tail = err[k_settle:]
        m["settling_time_s"] = float(times[k_settle])
        m["max_error_after_settling_mm"] = float(tail.max())
        m["rms_error_after_settling_mm"] = float(np.sqrt(np.mean(tail**2)))
    late = err[times >= 5.0]
    m["max_error_after_5s_mm"] = float(late.max()) if late.size else None
    m["max_error_mm"] = float(err.max())
    m["final_error_mm"] = float(err[-1])
    q = outputs["q"]
    lo, hi = robot.tendon_limits()
    violation = np.maximum(lo[:, None] - q, q - hi[:, None])
    m["max_tendon_limit_violation_mm"] = float(max(0.0, violation.max()))
    m["tendon_min_mm"] = q.min(axis=1).tolist()
    m["tendon_max_mm"] = q.max(axis=1).tolist()
    m["tendon_margin_mm"] = (-violation.max(axis=1)).tolist()
    omega = np.abs(outputs["omega"])
    wmax = float(params["omega_max"])
    m["max_motor_speed_rad_s"] = float(omega.max())
    sat = omega >= wmax * (1.0 - 1e-12)
    m["saturation_fraction"] = float(np.mean(np.any(sat, axis=0)))
    m["saturation_fraction_per_motor"] = np.mean(sat, axis=1).tolist()
    hold = outputs["hold"] > 0.5
    m["hold_events"] = int(np.sum(hold[:, 1:] & ~hold[:, :-1]) + np.sum(hold[:, 0]))
    m["hold_steps"] = int(np.sum(np.any(hold, axis=0)))
    return m


def write_results(result: SimulationResult, out_dir, force: bool = False) -> dict:
    """Write ``result.csv`` and ``summary.json`` atomically into ``out_dir``, as a pair.

    Both files are written in full to temporary files first; then the old
    ``summary.json`` (the pair's seal, which records the SHA-256 and size of
    the ``result.csv`` it describes) is removed, the new ``result.csv`` is
    renamed into place and the new ``summary.json`` last (see
    :func:`tdcr_sys.files.atomic_write_set`).  So whatever happens (an
    error, SIGKILL), a folder never shows one run's ``result.csv`` beside
    another run's ``summary.json``; a ``result.csv`` without a
    ``summary.json`` is an incomplete run.

    Parameters
    ----------
    result : SimulationResult
        The run.
    out_dir : str or Path
        Output folder (created if missing).
    force : bool, optional
        Overwrite existing results in ``out_dir``.

    Returns
    -------
    dict
        Paths written, by kind.
    """
    out = Path(out_dir)
    csv_path, json_path = out / "result.csv", out / "summary.json"
    if not force and (csv_path.exists() or json_path.exists()):
        raise ResultsExistError(
            f"output folder {str(out)!r} already holds results; use --force to overwrite"
        )
    out.mkdir(parents=True, exist_ok=True)
    labels = list(result.outputs.keys())
    data = np.vstack([result.time] + [result.outputs[k] for k in labels]).T
    header = ",".join(["time"] + labels)
    lines = [header]
    lines += [",".join(f"{v:.12g}" for v in row) for row in data]
    text = ("\n".join(lines) + "\n").encode("utf-8")
    summary = {"params": result.params, "metrics": result.metrics, **result.metrics}
    summary["result_csv"] = {"sha256": hashlib.sha256(text).hexdigest(), "bytes": len(text)}
    atomic_write_set({csv_path: text, json_path: to_json(summary) + "\n"}, seal=json_path)
    return {"csv": csv_path, "json": json_path}
