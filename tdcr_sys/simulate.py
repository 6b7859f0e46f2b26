"""Simulation of the closed loop, its metrics, and results on disk.

:func:`simulate` builds the loop of :func:`tdcr_sys.loop.closed_loop`
and runs it through the one runner, :func:`tdcr_sys.loop.runner.run`:

* ``solver="fixed"`` (default): the discrete loop at ``dt`` (the paper's
  1 ms), stepped by :class:`~tdcr_sys.loop.LoopEvaluator`, which gives the
  same numbers as ``ct.input_output_response`` on the same system
  (``engine="control"`` runs that one instead, several times slower;
  ``engine="compiled"`` the same loop in C, :mod:`tdcr_sys.compiled.engine`,
  far faster, with the same result to 1e-9 mm; docs/guide/compiled.md
  gives the ratios measured when the docs were built);
* ``solver="adaptive"``: the continuous loop integrated by scipy's LSODA
  at the runner's one set of tolerances
  (:data:`tdcr_sys.loop.runner.TOLERANCES`), outputs reported on the
  ``dt`` grid.

Time is always ``t_i = i * dt`` (never accumulated), because the loop is
sensitive to 1e-14 s changes of t where a bending angle passes near zero.

The steps go through a :class:`tdcr_sys.recording.Recorder` in chunks: the
metrics are computed from every step as the run goes, a result file can be
streamed to disk meanwhile (``stream=``), and the result holds one copy of
the data, of every step or of at most ``max_points`` steps.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import control as ct
import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.files import jsonable
from tdcr_sys.loop import closed_loop
from tdcr_sys.loop.runner import ENGINES, run
from tdcr_sys.parameters import MAX_STEPS, MAX_STEPS_IN_MEMORY, check_run_length
from tdcr_sys.protocol import Result
from tdcr_sys.recording import Keeper, Recorder, RunningMetrics, Signals
from tdcr_sys.results import result_file_names, summary_dict, write_results
from tdcr_sys.scenarios import check_reachable, get_scenario, trajectory_name
from tdcr_sys.validation import check_array, check_choice, check_integer

__all__ = [
    "simulate",
    "SimulationResult",
    "compute_metrics",
    "write_results",
    "summary_dict",
    "result_file_names",
    "SUMMARY_KEYS",
    "MAX_STEPS",
    "MAX_STEPS_IN_MEMORY",
    "KEEP_POINTS",
    "ENGINES",
]

# The bounded copy of a long run for its figures (the CLI's max_points):
# a 50 s run at 1 ms is kept whole, a longer one evenly thinned.
KEEP_POINTS = 50_001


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


@dataclass
class SimulationResult(Result):
    """Result of :func:`simulate`: one copy of the run's data.

    Attributes
    ----------
    time : ndarray
        Sample times of the kept steps, s (``t = i * dt``).
    outputs : Signals
        Named outputs (``outputs['p[0]']``, ``outputs['q']``), mm, rad, s;
        rows are views of one array.
    states : ndarray
        Plant states (tendon lengths, mm), shape (n_states, N).
    metrics : dict
        See :func:`compute_metrics`; always from every step of the run.
    params : dict
        Name, scenario, trajectory, disturbance, dt, solver and all block
        parameters.
    system : control.InterconnectedSystem
        The simulated loop (``system.robot``, ``system.params``).
    name : str
        The run's name: its trajectory's (the scenario's own path, a CSV
        file's stem, ``custom`` for a callable); figure and file names
        start with it.
    stride : int
        The kept steps are ``0, stride, 2 stride, ...`` and the last one (1:
        every step; more when ``max_points`` thinned a long run).
    result_file : dict or None
        What was streamed to disk during the run (see
        :class:`tdcr_sys.recording.ResultStream`), else None.
    companion : SimulationResult or None
        The same run with the other disturbance setting (``tdcr-sys
        simulate`` sets it from its companion run; set it yourself to get
        the comparison of panels (b) and (d) in :meth:`figures`).
    """

    time: np.ndarray
    outputs: Signals
    states: np.ndarray
    metrics: dict
    params: dict = field(default_factory=dict)
    system: object = None
    name: str = "run"
    stride: int = 1
    result_file: dict | None = None
    companion: SimulationResult | None = field(default=None, repr=False, compare=False)

    @property
    def response(self):
        """python-control's named response of the kept steps (built on each access)."""
        labels = list(self.outputs.keys())
        return ct.TimeResponseData(
            self.time,
            np.vstack([self.outputs[k] for k in labels]),
            self.states,
            np.zeros((0, self.time.size)),
            output_labels=labels,
            state_labels=list(getattr(self.system, "state_labels", [])) or None,
            input_labels=[],
            sysname=getattr(self.system, "name", None),
            title=f"tdcr_sys {self.name} / {self.params.get('disturbance')}",
            issiso=False,
        )

    def to_dict(self) -> dict:
        """What ``summary.json`` holds: name, parameters, metrics, the companion's, the file.

        Returns
        -------
        dict
            See :func:`tdcr_sys.results.summary_dict`, as JSON types.
        """
        return jsonable(summary_dict(self, self.result_file, self.companion))

    def report(self) -> str:
        """The run's header line and metrics, as ``tdcr-sys simulate`` prints them.

        Returns
        -------
        str
            See :func:`tdcr_sys.run_report.format_run`.
        """
        from tdcr_sys.run_report import format_run

        return format_run(self)

    def traces(self, backbones: int = 4):
        """This run's signals and the numbers its figures draw beside them.

        Parameters
        ----------
        backbones : int, optional
            Number of robot shapes along the run (>= 0).

        Returns
        -------
        tdcr_sys.traces.RunTraces
        """
        from tdcr_sys.traces import run_traces

        return run_traces(self, backbones)

    def figure_data(self, companion=None):
        """This run and its companion as the figures draw them.

        Parameters
        ----------
        companion : SimulationResult, optional
            The run with the other disturbance setting (default
            :attr:`companion`).

        Returns
        -------
        tdcr_sys.traces.FigureRuns

        Raises
        ------
        ParameterError
            For a companion with the same disturbance setting.
        """
        from tdcr_sys.traces import figure_runs

        return figure_runs(self, companion if companion is not None else self.companion)

    def figures(self) -> dict:
        """The paper-style 2x2 figure (Fig. 4/5) and each of its panels on its own.

        With :attr:`companion` set, panel (b) shows both runs' errors and
        panel (d) what the disturbance changes in the tendon lengths.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            ``{name}_figure``, ``{name}_a_tracking``, ``{name}_b_error``,
            ``{name}_c_tendons`` and, with a disturbed run,
            ``{name}_d_disturbance`` (see
            :func:`tdcr_sys.plotting.simulation.simulation_figures`).
        """
        from tdcr_sys.plotting.simulation import simulation_figures

        return simulation_figures(self.figure_data())

    def plot(self, companion=None):
        """Deprecated (use :meth:`figures`): the paper-style 2x2 figure of this run.

        Parameters
        ----------
        companion : SimulationResult, optional
            The run with the other disturbance setting (default
            :attr:`companion`).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from tdcr_sys.plotting.simulation import paper_figure

        return paper_figure(self.figure_data(companion))

    def write(self, out_dir, force: bool = False, **kwargs) -> dict:
        """Write the result file and ``summary.json`` into ``out_dir`` (see :func:`write_results`).

        Parameters
        ----------
        out_dir : str or Path
            Output folder (created if missing).
        force : bool, optional
            Overwrite existing results.
        **kwargs
            ``fmt``, ``record_every``, ``companion`` of :func:`write_results`.
        """
        return write_results(self, out_dir, force=force, **kwargs)

    def to_payload(self) -> dict:
        """Plain data of the run (arrays, dicts) to send to another process (no system).

        Returns
        -------
        dict
            Everything but ``system``; see :meth:`from_payload`.
        """
        labels = list(self.outputs.keys())
        return {
            "time": self.time,
            "labels": labels,
            "y": np.vstack([self.outputs[k] for k in labels]),
            "states": self.states,
            "metrics": self.metrics,
            "params": self.params,
            "name": self.name,
            "stride": self.stride,
        }

    @classmethod
    def from_payload(cls, payload: dict, system=None) -> SimulationResult:
        """The run again from :meth:`to_payload`'s data.

        Parameters
        ----------
        payload : dict
            As returned by :meth:`to_payload`.
        system : control.InterconnectedSystem, optional
            The loop (systems cannot be pickled: rebuild it where it is needed).
        """
        y = payload["y"]
        return cls(
            payload["time"],
            Signals(zip(payload["labels"], y)),
            payload["states"],
            payload["metrics"],
            payload["params"],
            system,
            payload["name"],
            payload["stride"],
        )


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
    stream=None,
    max_points: int | None = None,
    **params,
) -> SimulationResult:
    """Simulate the closed loop of Fig. 3 (the paper's experiments, docs/model.md).

    Parameters
    ----------
    scenario : str, optional
        ``"circle"`` or ``"spiral"``: the trajectory (unless ``trajectory``
        is given) and the disturbance frequency.
    disturbance : {"none", "paper", "differential"}, optional
        Disturbance preset.
    dt : float, optional
        Step (fixed solver) or output grid (adaptive solver), s (> 0).
    duration : float, optional
        Run length, s; default the trajectory's (a waypoint path's last
        time) or the scenario's (30 s circle, 50 s spiral).  Must be a whole
        multiple of ``dt``.
    solver : {"fixed", "adaptive"}, optional
        Discrete loop at ``dt``, or continuous loop with LSODA.
    trajectory : object, optional
        Replaces the scenario's trajectory (see :mod:`tdcr_sys.scenarios`);
        the run is named after it (:func:`tdcr_sys.scenarios.trajectory_name`).
    robot : Robot, optional
        Robot geometry (default the paper's).
    plant : Plant, str, dict or control.InputOutputSystem, optional
        Replaces the FK plant (same signals): a plant, a kind (``"cosserat"``),
        a spec (``{"kind": "cosserat", "tip_force": [0, 0.5, 0]}``) or a
        block, as :func:`tdcr_sys.plants.as_plant` takes it.
    psi_s : array_like, optional
        Start configuration, rad (default straight, ``P_s = [0, 0, 150]``).
    engine : {"fast", "control", "compiled"}, optional
        The signal-flow evaluator, python-control's ``input_output_response``
        (reference, slow; fixed solver only), or the same loop in C
        (:mod:`tdcr_sys.compiled.engine`, built on first use; the built-in
        plant and trajectories only, and the plant as a co-simulation master
        couples it, :class:`tdcr_sys.cosim.JacobiPlantBlock`; both solvers).
    progress : bool, optional
        Show a progress bar.
    stream : tdcr_sys.recording.ResultStream, optional
        A result file the steps are written to while the run goes on; it is
        finished (not placed) when the run ends, and removed if the run
        fails.  Place it with :func:`write_results` (``stream=``).
    max_points : int, optional
        Keep at most this many evenly spaced steps (and the last) in memory
        (>= 2); default every step.  The metrics are always computed from
        every step.
    **params
        Block parameters and robot fields, see
        :func:`tdcr_sys.loop.closed_loop`.

    Returns
    -------
    SimulationResult
    """
    args = (scenario, disturbance, dt, duration, solver, trajectory, robot, plant, psi_s)
    try:
        return _simulate(*args, engine, progress, stream, max_points, params)
    except BaseException:
        # also a run refused before its first step: its staged file goes
        if stream is not None:
            stream.discard()
        raise


def _simulate(
    scenario,
    disturbance,
    dt,
    duration,
    solver,
    trajectory,
    robot,
    plant,
    psi_s,
    engine,
    progress,
    stream,
    max_points,
    params,
):
    """:func:`simulate` once its arguments are named."""
    scen = get_scenario(scenario)
    if max_points is not None:
        max_points = check_integer("max_points", max_points, 2)
    check_choice("engine", engine, ENGINES)
    whole = max_points is None or solver != "fixed" or engine == "control"
    limit = MAX_STEPS_IN_MEMORY if whole else MAX_STEPS
    steps, dt, duration = _run_length(scen, trajectory, dt, duration, solver, limit)
    if engine == "control" and solver != "fixed":
        raise ParameterError(
            "engine='control' needs solver='fixed' (the adaptive solver runs with "
            "engine='fast' or 'compiled')",
            name="engine",
            value=engine,
        )
    sys = closed_loop(
        scen,
        disturbance,
        dt=dt if solver == "fixed" else 0,
        robot=robot,
        trajectory=trajectory,
        plant=plant,
        **params,
    )
    _check_path_covers(sys.trajectory, steps * dt, duration)
    if engine == "compiled":
        from tdcr_sys.compiled.engine import compiled_reachable

        # the same check from the C trajectory: the Python one is most of a short run
        # (it refuses, first, a loop the C code has no twin of)
        compiled_reachable(sys, steps, dt)
    else:
        for a in range(0, steps + 1, 100_000):
            # in blocks: the times of a long run are never all in memory
            block = np.arange(a, min(steps + 1, a + 100_000)) * dt
            check_reachable(sys.trajectory, block, sys.robot.reach())
    psi_start, x0 = _start_state(sys, psi_s)
    name = trajectory_name(None if trajectory is None else sys.trajectory, scen)
    record = {
        "name": name,
        "scenario": scen.name,
        "trajectory": name,
        **_task_record(sys, trajectory is None),
        **dict(disturbance=disturbance, dt=dt, duration=duration, solver=solver, engine=engine),
    }
    return _record_run(sys, record, psi_start, steps, x0, progress, stream, max_points)


def _task_record(sys, own_path: bool) -> dict:
    """What a run records of its task and target.

    Nothing for the position task (its records stay the paper loop's), else
    ``task``; on an orientation scenario's own path the target the tip
    points at (``pointing_target_mm``, this robot's:
    :func:`tdcr_sys.workspace.orientation_scenario`).
    """
    out = {} if sys.task == "position" else {"task": sys.task}
    target = sys.scenario.pointing_target_mm
    if own_path and target is not None:
        out["pointing_target_mm"] = [float(x) for x in target]
    return out


def _record_run(sys, record, psi_start, steps, x0, progress, stream, max_points):
    """Run the loop through a recorder; the result of its kept steps and metrics."""
    dt, solver, engine = record["dt"], record["solver"], record["engine"]
    record = {
        **record,
        "trajectory_type": type(sys.trajectory).__name__,
        "trajectory_end": getattr(sys.trajectory, "end", None),
        "robot": sys.robot.as_dict(),
        "psi_s": psi_start,
        **{k: jsonable(v) for k, v in sys.params.items()},
        **jsonable(sys.plant.record()),
    }
    keeper = Keeper(steps + 1, sys.noutputs, sys.nstates, max_points)
    metrics = RunningMetrics(sys.output_labels, sys.robot, sys.params, settle_tol=1.0)
    plant_metrics = sys.plant.metrics(sys.output_labels, engine)
    try:
        rec = Recorder(sys.output_labels, metrics, keeper, stream, plant_metrics)
        start = _time.perf_counter()
        run(
            sys,
            x0,
            steps,
            rec,
            dt=dt,
            solver=solver,
            engine=engine,
            progress=progress,
        )
        wall = _time.perf_counter() - start
        info = stream.close() if stream is not None else None
    except BaseException:
        if stream is not None:
            stream.discard()
        raise
    m = metrics.result(dt)
    if plant_metrics is not None:
        m.update(plant_metrics.result())
    m["wall_time_s"] = wall
    m["steps"] = int(steps)
    outputs = Signals(zip(sys.output_labels, keeper.y))
    return SimulationResult(
        keeper.index * dt, outputs, keeper.x, m, record, sys, record["name"], keeper.stride, info
    )


def _check_path_covers(trajectory, t_last, duration):
    """Refuse, before the run, a run longer than a path that ends (``end="error"``)."""
    covers = getattr(trajectory, "covers", None)
    if covers is None or covers(t_last):
        return
    end = trajectory.times[-1]
    raise ParameterError(
        f"the run lasts {duration:g} s but trajectory {trajectory.name!r} ends at "
        f"{end:g} s; give --duration {end:g} (duration={end:g}) or less, or hold its "
        "last point with --trajectory-end hold (end='hold')",
        name="duration",
        value=duration,
        allowed=f"<= {end:g} s",
    )


def _run_length(scen, trajectory, dt, duration, solver, limit=MAX_STEPS):
    """``(steps, dt, duration)`` of a run; the duration defaults to the path's own."""
    source = ""
    if duration is None:
        own = getattr(trajectory, "duration", None)
        duration = own or scen.duration
        if own:
            # the user gave no duration: say where this one came from
            source = " (the trajectory's last waypoint time; give a duration that is)"
    steps = check_run_length(dt, duration, solver, source, limit)
    return steps, float(dt), float(duration)


def _start_state(sys, psi_s):
    """The start configuration as a list (rad) and the loop's initial state (mm)."""
    robot = sys.robot
    if psi_s is None:
        psi_start = [0.0] * robot.n_config
    else:
        what = "start configuration, rad"
        psi_start = check_array("psi_s", psi_s, (robot.n_config,), what=what).tolist()
    x0 = sys.initial_state(psi_s)
    lo, hi = robot.tendon_limits()
    q0 = x0[: robot.n_tendons]
    if np.any(q0 < lo) or np.any(q0 > hi):
        raise ParameterError(
            "psi_s puts tendons outside their length limits (|theta| > theta_max = "
            f"{robot.theta_max:g} rad)",
            name="psi_s",
            value=psi_s,
        )
    return psi_start, x0


def compute_metrics(
    times, outputs, robot, params, settle_tol: float = 1.0, angle_tol: float = 1.0
) -> dict:
    """Tracking, constraint and actuator metrics of a run held in memory.

    :func:`simulate` computes the same metrics while the run goes on
    (:class:`tdcr_sys.recording.RunningMetrics`, equal to this function
    exactly); this one takes a whole run's arrays.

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
    angle_tol : float, optional
        Orientation error bound for settling, deg (orientation tasks).

    Returns
    -------
    dict
        In the order they are printed: ``settling_time_s`` (first time after
        which ``|e|`` < settle_tol for the rest of the run; None if never),
        ``max_error_after_5s_mm``, ``max_error_mm``, ``final_error_mm``,
        ``max/rms_error_after_settling_mm`` (< settle_tol by definition; the
        mean square as the correctly rounded sum, :func:`math.fsum`, over the
        count); for an orientation task (outputs ``rot`` and ``dir_d`` or
        ``rot_d``) the same six of the orientation error in degrees
        (``orientation_settling_time_s``, ``max_orientation_error_after_5s_deg``,
        ... :func:`tdcr_sys.recording.settling_keys`; the angle between the
        measured and the desired direction or frame,
        :func:`tdcr_sys.so3.orientation_angles`);
        ``max_tendon_limit_violation_mm``, ``tendon_min_mm``,
        ``tendon_max_mm``, ``tendon_margin_mm`` (per tendon, min distance to
        its limits; negative = outside), ``max_motor_speed_rad_s``,
        ``saturation_fraction`` (steps with any motor at its speed limit),
        ``saturation_fraction_per_motor``, ``hold_events`` (0 -> 1 switches
        of the hold flags), ``hold_steps``.
    """
    from tdcr_sys.recording import orientation_signals, settling_keys
    from tdcr_sys.so3 import orientation_angles

    times = np.asarray(times)
    err = np.linalg.norm(outputs["e"], axis=0)
    m = _settling(times, err, settle_tol, settling_keys())
    oriented = orientation_signals(outputs.keys())
    if oriented:
        angle = np.degrees(orientation_angles(outputs[oriented[0]], outputs[oriented[1]]))
        m.update(_settling(times, angle, angle_tol, settling_keys("orientation", "deg")))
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


def _settling(times, err, tol: float, keys: tuple) -> dict:
    """The six settling metrics of the error ``err`` of a whole run, under ``keys``."""
    settle, late_key, top, final, tail_key, rms = keys
    above = np.nonzero(err >= tol)[0]
    if above.size == 0:
        k_settle = 0
    elif above[-1] == err.size - 1:
        k_settle = None
    else:
        k_settle = int(above[-1] + 1)
    m = {settle: None if k_settle is None else float(times[k_settle])}
    late = err[times >= 5.0]
    m[late_key] = float(late.max()) if late.size else None
    m[top] = float(err.max())
    m[final] = float(err[-1])
    if k_settle is None:
        m[tail_key] = None
        m[rms] = None
    else:
        tail = err[k_settle:]
        m[tail_key] = float(tail.max())
        m[rms] = float(np.sqrt(math.fsum(tail**2) / tail.size))
    return m
