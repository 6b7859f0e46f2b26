"""The numbers a simulation's figures draw: one run's traces, and two runs side by side.

:meth:`tdcr_sys.simulate.SimulationResult.figures` hands these to
:mod:`tdcr_sys.plotting.simulation`, which only draws them.  What needs
the model is computed here, once per figure set: the robot's shapes along
the run (forward kinematics), the tendon limits, the disturbance delta(t)
from the motor block's own formula, and the tendon lengths of the disturbed
run minus those of the clean one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.plotting.style import stride
from tdcr_sys.validation import check_integer

__all__ = ["RunTraces", "FigureRuns", "run_traces", "figure_runs", "run_name"]


def run_name(result) -> str:
    """The name a run is shown and saved under.

    Its ``name`` if it has one (other than the placeholder ``"run"``),
    else its scenario, but ``"custom"`` when the trajectory is not the
    scenario's own: a custom path is never shown as the scenario's.

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    str
    """
    params = result.params
    name = getattr(result, "name", None) or params.get("name")
    if name and name != "run":
        return str(name)
    scenario = params.get("scenario") or "run"
    try:
        from tdcr_sys.scenarios import get_scenario

        own = type(get_scenario(scenario).trajectory).__name__
    except (ParameterError, KeyError, TypeError):
        return str(scenario)
    traj = params.get("trajectory")
    return str(scenario) if traj in (None, own) else "custom"


@dataclass(frozen=True)
class RunTraces:
    """One run's signals and what its figures draw beside them.

    Attributes
    ----------
    name : str
        The run's name (:func:`run_name`).
    disturbance : str
        The disturbance preset (``"none"``: no disturbance).
    compensation : float
        Share c of the disturbance the motors cancel.
    kp : float or array_like
        The gain, 1/s.
    time : ndarray
        Sample times of the kept steps, s.
    p, p_d, e : ndarray
        Tip position, desired position and error, mm, shape (3, N).
    q : ndarray
        Tendon lengths, mm, shape (n_tendons, N).
    settling_time_s : float or None
        Settling time of the run (from every step), s.
    shapes : tuple of (float, ndarray)
        Robot backbones at a few times along the run: (time in s, points
        in mm of shape (3, n)).
    limits : tuple of ndarray
        Shortest and longest length of each tendon, mm.
    tendons_per_segment, n_segments : int
        The robot's layout.
    delta_time, delta : ndarray or None
        The disturbance delta(t) on each tendon, mm/s, at the drawn times
        (None for an undisturbed run).
    """

    name: str
    disturbance: str
    compensation: float
    kp: object
    time: np.ndarray
    p: np.ndarray
    p_d: np.ndarray
    e: np.ndarray
    q: np.ndarray
    settling_time_s: float | None
    shapes: tuple
    limits: tuple
    tendons_per_segment: int
    n_segments: int
    delta_time: np.ndarray | None = None
    delta: np.ndarray | None = None

    @property
    def disturbed(self) -> bool:
        """The run has a disturbance."""
        return self.disturbance != "none"


def _disturbance_signal(result, robot):
    """Times and delta(t) per tendon of a run (mm/s), from the motor block's own formula."""
    from tdcr_sys.blocks import disturbance_vector

    t = result.time[stride(result.time.size)]
    delta = np.array([disturbance_vector(robot, result.params, float(ti)) for ti in t]).T
    return t, delta


def run_traces(result, backbones: int = 4) -> RunTraces:
    """The traces of one run for its figures.

    Parameters
    ----------
    result : SimulationResult
        The run.
    backbones : int, optional
        Number of robot shapes along the run (>= 0).

    Returns
    -------
    RunTraces
    """
    backbones = check_integer("backbones", backbones, 0)
    robot = result.system.robot
    psi, t = result.outputs["psi"], result.time
    # evenly spread kept samples, rounded to the nearest (0.667 s, not 0.666 s, of 2 s)
    picks = np.rint(np.linspace(0, psi.shape[1] - 1, backbones)).astype(int)
    shapes = tuple((t[k], robot.backbone(psi[:, k], 10).T) for k in picks)
    disturbance = result.params.get("disturbance", "none")
    delta_time = delta = None
    if disturbance != "none":
        delta_time, delta = _disturbance_signal(result, robot)
    return RunTraces(
        name=run_name(result),
        disturbance=disturbance,
        compensation=result.params.get("compensation", 1.0),
        kp=result.params.get("kp"),
        time=t,
        p=result.outputs["p"],
        p_d=result.outputs["p_d"],
        e=result.outputs["e"],
        q=result.outputs["q"],
        settling_time_s=result.metrics.get("settling_time_s"),
        shapes=shapes,
        limits=robot.tendon_limits(),
        tendons_per_segment=robot.tendons_per_segment,
        n_segments=robot.n_segments,
        delta_time=delta_time,
        delta=delta,
    )


def _difference(disturbed: RunTraces, clean: RunTraces):
    """Times and tendon lengths of ``disturbed`` minus those of ``clean``, mm.

    Runs kept on different grids (another step or record stride) are
    compared at the disturbed run's samples within the clean run's span.
    """
    t, q = disturbed.time, disturbed.q
    tc, qc = clean.time, clean.q
    if t.shape == tc.shape and np.array_equal(t, tc):
        return t, q - qc
    keep = (t >= tc[0]) & (t <= tc[-1])
    if not keep.any():
        raise ParameterError(
            "companion: the two runs do not overlap in time; their tendon lengths cannot be "
            "compared",
            name="companion",
        )
    t = t[keep]
    return t, q[:, keep] - np.array([np.interp(t, tc, row) for row in qc])


def _dist_label(run: RunTraces) -> str:
    return f"{run.disturbance} disturbance" if run.disturbed else "no disturbance"


@dataclass(frozen=True)
class FigureRuns:
    """A run and its companion (the other disturbance setting) as the figures draw them.

    Attributes
    ----------
    main : RunTraces
        The run the figures are of.
    companion : RunTraces or None
        The run with the other disturbance setting.
    difference : tuple of ndarray or None
        Times (s) and tendon lengths of the disturbed run minus those of the
        clean one (mm, shape (n_tendons, N)); None without two runs.
    """

    main: RunTraces
    companion: RunTraces | None = None
    difference: tuple | None = None

    @property
    def clean(self) -> RunTraces | None:
        """The undisturbed run of the two (None if there is none)."""
        return next((r for r in self._runs() if not r.disturbed), None)

    @property
    def disturbed(self) -> RunTraces | None:
        """The disturbed run of the two (None if there is none)."""
        return next((r for r in self._runs() if r.disturbed), None)

    def _runs(self) -> list:
        return [self.main] + ([self.companion] if self.companion is not None else [])

    @property
    def panels(self) -> list[str]:
        """The panels the runs fill: (a)-(c), and (d) when one run is disturbed."""
        return ["a", "b", "c"] + (["d"] if self.disturbed is not None else [])


def figure_runs(result, companion=None, backbones: int = 4) -> FigureRuns:
    """A run and its companion as :class:`FigureRuns`.

    Parameters
    ----------
    result : SimulationResult
        The run the figures are of.
    companion : SimulationResult, optional
        The run with the other disturbance setting.
    backbones : int, optional
        Number of robot shapes in the tip-path panel.

    Returns
    -------
    FigureRuns

    Raises
    ------
    ParameterError
        For a companion with the same disturbance setting, or one that
        does not overlap the run in time.
    """
    main = run_traces(result, backbones)
    if companion is None:
        return FigureRuns(main)
    other = run_traces(companion, backbones)
    if other.disturbed == main.disturbed:
        raise ParameterError(
            "companion: give the run with the other disturbance setting; both runs have "
            f"{_dist_label(main)!r}",
            name="companion",
            value=other.disturbance,
        )
    dist, clean = (main, other) if main.disturbed else (other, main)
    return FigureRuns(main, other, _difference(dist, clean))
