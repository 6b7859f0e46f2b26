"""The paper's scenario presets, the orientation scenarios and the disturbance presets.

A trajectory is any object with ``position(t) -> (x, y, z)`` in mm and
``velocity(t) -> (vx, vy, vz)`` in mm/s: the built-in paths are
:mod:`tdcr_sys.paths` (re-exported here), the orientation tasks' desired
orientations :mod:`tdcr_sys.orientation_paths`.

A scenario bundles a trajectory, its duration and the time profile of the
paper's disturbance; a disturbance preset sets amplitude, per-tendon
weights and compensation (docs/model.md, "Disturbance and compensation").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdcr_sys.errors import ParameterError, UnreachableError
from tdcr_sys.orientation_paths import DEFAULT_POINTING_TARGET, PointAt, TurningPose
from tdcr_sys.paths import (
    TRAJECTORY_ENDS,
    Circle,
    FunctionTrajectory,
    Spiral,
    StaticPoint,
    WaypointTrajectory,
)
from tdcr_sys.robot import beyond_reach
from tdcr_sys.validation import distance_text

__all__ = [
    "Circle",
    "Spiral",
    "StaticPoint",
    "FunctionTrajectory",
    "WaypointTrajectory",
    "Scenario",
    "SCENARIOS",
    "ORIENTATION_SCENARIOS",
    "DISTURBANCES",
    "get_scenario",
    "disturbance_params",
    "check_reachable",
    "trajectory_name",
    "TRAJECTORY_ENDS",
]


@dataclass(frozen=True)
class Scenario:
    """A named experiment: trajectory, duration and disturbance time profile.

    Parameters
    ----------
    name : str
        Scenario name.
    trajectory : object
        Trajectory (``position(t)``, ``velocity(t)``).
    duration : float
        Run length, s.
    dist_frequency : float
        Angular frequency of the paper's disturbance ``sin(w t)``, rad/s.
    settle_by : float or None
        The paper's settling time, s (``|e|`` < 1 mm from then on).
    description : str
        One line for ``tdcr-sys scenarios``.
    pointing_target_mm : tuple or None
        The point the tip points at, mm, for a scenario of the orientation
        tasks (:mod:`tdcr_sys.orientation_paths`); None otherwise.
    """

    name: str
    trajectory: object
    duration: float
    dist_frequency: float
    settle_by: float | None = None
    description: str = ""
    pointing_target_mm: tuple | None = None


SCENARIOS = {
    "circle": Scenario(
        "circle",
        Circle(),
        30.0,
        2.0 * math.pi / 30.0,
        3.6,
        "eq. 14: R = 50 mm circle at z = 90 mm, T = 30 s; disturbance k sin(2 pi t/T)",
    ),
    "spiral": Scenario(
        "spiral",
        Spiral(),
        50.0,
        1.0,
        3.0,
        "eq. 17: R = 50 mm, z = 120 - 5 (4 pi t/T), T = 50 s; disturbance k sin(t)",
    ),
}


def _orientation_scenarios() -> dict:
    circle = Circle()
    rate = 2.0 * math.pi / circle.period
    target = DEFAULT_POINTING_TARGET
    return {
        "pointing-circle": Scenario(
            "pointing-circle",
            PointAt(circle, target),
            30.0,
            rate,
            None,
            "the circle of eq. 14 with the tip pointing at (0, 0, 250) mm",
            pointing_target_mm=target,
        ),
        "pose-circle": Scenario(
            "pose-circle",
            TurningPose.pointing_at(circle, target, rate),
            30.0,
            rate,
            None,
            "the pointing circle with the whole tip frame: R0 carried around the base axis",
            pointing_target_mm=target,
        ),
    }


# The orientation tasks' scenarios (docs/model.md, "Orientation tasks"); the
# target is reachable along the whole circle (workspace.pointing_target).
ORIENTATION_SCENARIOS = _orientation_scenarios()


# Disturbance presets (docs/model.md, "Disturbance and compensation"): amplitude per segment is the
# segment number k; "differential" bends the robot and is not compensated.
DISTURBANCES = {
    "none": {"dist_amplitude": None, "dist_weights": None, "compensation": 1.0},
    "paper": {"dist_amplitude": "segment", "dist_weights": (1.0, 1.0, 1.0), "compensation": 1.0},
    "differential": {
        "dist_amplitude": "segment",
        "dist_weights": (1.0, 0.0, 0.0),
        "compensation": 0.0,
    },
}


def get_scenario(name) -> Scenario:
    """Look up a scenario preset by name (a :class:`Scenario` is returned as it is).

    Parameters
    ----------
    name : str or Scenario
        One of :data:`SCENARIOS`, or a scenario object.
    """
    if isinstance(name, Scenario):
        return name
    if isinstance(name, str) and name in SCENARIOS:
        return SCENARIOS[name]
    try:
        return ORIENTATION_SCENARIOS[name]
    except (KeyError, TypeError):
        allowed = sorted(SCENARIOS) + sorted(ORIENTATION_SCENARIOS)
        raise ParameterError(
            f"unknown scenario {name!r}; allowed: {', '.join(allowed)} "
            "(or a tdcr_sys.scenarios.Scenario)",
            name="scenario",
            value=name,
            allowed=allowed,
        ) from None


def disturbance_params(name: str, n_segments: int, tendons_per_segment: int) -> dict:
    """Motor parameters of a disturbance preset.

    Parameters
    ----------
    name : str
        One of :data:`DISTURBANCES`.
    n_segments, tendons_per_segment : int
        Robot sizes (amplitude k on segment k; weights per tendon).
    """
    try:
        preset = DISTURBANCES[name]
    except (KeyError, TypeError):
        raise ParameterError(
            f"unknown disturbance {name!r}; allowed: {', '.join(DISTURBANCES)}"
        ) from None
    out = dict(preset)
    if out["dist_amplitude"] == "segment":
        out["dist_amplitude"] = tuple(float(k + 1) for k in range(n_segments))
        w = list(out["dist_weights"])
        # A uniform preset stays uniform on any tendon count (padding "paper"
        # with 0 would make it bend the robot); a patterned one acts on its
        # listed tendons only.
        fill = w[0] if len(set(w)) == 1 else 0.0
        w = (w + [fill] * tendons_per_segment)[:tendons_per_segment]
        out["dist_weights"] = tuple(tuple(w) for _ in range(n_segments))
    return out


def trajectory_name(trajectory, scenario) -> str:
    """The name a run's trajectory goes by in results, printouts and file names.

    Parameters
    ----------
    trajectory : object or None
        The run's trajectory (``None``: the scenario's own).
    scenario : str or Scenario
        The run's scenario.

    Returns
    -------
    str
        The scenario's name for its own path; the trajectory's ``name``
        (``"circle"``, ``"spiral"``, ``"point"``, a CSV file's stem);
        ``"custom"`` for a callable or any object without a name.
    """
    if trajectory is None:
        return get_scenario(scenario).name
    name = getattr(trajectory, "name", None)
    return name if isinstance(name, str) and name else "custom"


def _mm(x: float) -> str:
    """A coordinate for a message, mm: 3 decimals, or 6 digits for a huge one."""
    return f"{x:.3f}" if abs(x) < 1e6 else f"{x:.6g}"


def check_reachable(trajectory, times, reach: float) -> None:
    """Raise ``UnreachableError`` at the first trajectory point beyond ``reach`` from the base.

    Parameters
    ----------
    trajectory : object
        Trajectory with ``position(t)``.
    times : array_like
        Times to check, s.
    reach : float
        Largest tip distance from the base, mm.
    """
    for t in np.asarray(times, dtype=float):
        p = np.asarray(trajectory.position(float(t)), dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ParameterError(f"trajectory position at t = {t:g} s is not 3 finite numbers: {p}")
        beyond = beyond_reach(p, reach)
        if beyond is not None:
            far = distance_text(*beyond)
            raise UnreachableError(
                f"trajectory point unreachable at t = {t:g} s: p_d = "
                f"({', '.join(_mm(x) for x in p)}) mm is {far} mm from the base, "
                f"the robot reaches at most {reach:.3f} mm",
                name="trajectory",
                value=tuple(p.tolist()),
                allowed=reach,
            )
