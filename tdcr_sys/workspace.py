"""Which tip directions the robot can take at a point, and a pointing target it can keep.

The directions at a tip position form a region of the sphere of
directions: the robot has six configuration variables, the position takes
three, a direction two (the spin about it is free).  A direction is
reachable at a point when a configuration within the bending limits
(``0 <= theta_k <= theta_max``; the tendon length limits follow from them)
puts the tip there with that direction: :func:`reach_direction` solves for
it with scipy's bounded least squares on the forward kinematics, from the
caller's guesses and then from seeded random starts.  "Not reachable"
therefore means "no configuration found from these starts".

:func:`direction_workspace` maps the reachable directions over a grid of
polar angle (from the base's +z axis) and azimuth; :func:`pointing_target`
finds the target a path's tip can point at along the whole path, and
:func:`orientation_scenario` an orientation scenario's target for a robot.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from tdcr_sys.errors import ParameterError, UnreachableError
from tdcr_sys.orientation import pose_chain
from tdcr_sys.orientation_paths import PointAt, TurningPose
from tdcr_sys.protocol import Result
from tdcr_sys.robot import Robot, beyond_reach
from tdcr_sys.scenarios import Scenario
from tdcr_sys.validation import check_array, check_integer, check_number

__all__ = [
    "reach_direction",
    "direction_workspace",
    "DirectionWorkspace",
    "pointing_target",
    "orientation_scenario",
    "TARGET_CHECK_POINTS",
]

# Points of an orientation scenario's path (evenly over its duration) at which
# its target must be reachable pointing there.
TARGET_CHECK_POINTS = 24

# Agreement a solution must reach: tip position, mm, and direction, rad.
POSITION_TOL = 1e-6
DIRECTION_TOL = 1e-6


def _unit(name: str, value) -> np.ndarray:
    v = check_array(name, value, (3,), what="3 finite numbers")
    n = float(np.linalg.norm(v))
    if not n > 0.0:
        raise ParameterError(f"{name} must not be zero", name=name, value=v.tolist())
    return v / n


def reach_direction(robot: Robot, point, direction, guesses=(), starts: int = 6, seed: int = 0):
    """A configuration that puts the tip at ``point`` with tip direction ``direction``, or None.

    Minimises ``|P(psi) - point|^2 / L^2 + |d(psi) - direction|^2`` (``L``
    the robot's length) over ``0 <= theta_k <= theta_max`` with scipy's
    ``least_squares`` and the analytic Jacobians, from the straight pose,
    each guess, then ``starts`` seeded random configurations, until one
    agrees to 1e-6 mm and 1e-6 rad.

    Parameters
    ----------
    robot : Robot
        Kinematics and bending limit.
    point : array_like, shape (3,)
        Tip position, mm.
    direction : array_like, shape (3,)
        Tip direction (normalised here).
    guesses : sequence of array_like, optional
        Configurations to start from first, rad.
    starts : int, optional
        Random starts after the guesses (>= 0).
    seed : int, optional
        Seed of the random starts.

    Returns
    -------
    ndarray, shape (2n,) or None
        The configuration, rad (``theta >= 0``), or None when none was found.
    """
    from scipy.optimize import least_squares

    p = check_array("point", point, (3,), what="tip position, mm")
    d = _unit("direction", direction)
    check_integer("starts", starts, 0)
    scale = robot.total_length
    nc = robot.n_config
    lo = np.tile([0.0, -np.inf], robot.n_segments)
    hi = np.tile([robot.theta_max, np.inf], robot.n_segments)

    def residual(x):
        rot, tip, _, _ = pose_chain(robot, x.tolist())
        return np.concatenate([(np.array(tip) - p) / scale, np.array(rot)[:, 2] - d])

    def jacobian(x):
        rot, _, cols, wcols = pose_chain(robot, x.tolist())
        dcol = np.array(rot)[:, 2]
        jd = np.cross(np.array(wcols), dcol).T
        return np.vstack([np.array(cols).T / scale, jd])

    rng = np.random.default_rng(seed)
    # the straight pose first: the only one at full reach, which a start inside the
    # bounds approaches only slowly (the Jacobian loses rank there)
    candidates = [np.zeros(nc)] + [np.asarray(g, dtype=float) for g in guesses]
    for _ in range(starts):
        x = rng.uniform(-math.pi, math.pi, nc)
        x[0::2] = rng.uniform(0.0, robot.theta_max, robot.n_segments)
        candidates.append(x)

    def reached(x) -> bool:
        rot, tip, _, _ = pose_chain(robot, x.tolist())
        tangent = np.array(rot)[:, 2]
        err_d = math.atan2(float(np.linalg.norm(np.cross(tangent, d))), float(tangent @ d))
        return float(np.linalg.norm(np.array(tip) - p)) <= POSITION_TOL and err_d <= DIRECTION_TOL

    for x0 in candidates:
        x0 = x0.copy()
        # (theta, phi) and (-theta, phi + pi) are the same pose
        x0[1::2] += np.where(x0[0::2] < 0.0, math.pi, 0.0)
        x0[0::2] = np.clip(np.abs(x0[0::2]), 0.0, robot.theta_max)
        if reached(x0):
            return x0
        sol = least_squares(residual, x0, jac=jacobian, bounds=(lo, hi), xtol=1e-15, ftol=1e-15)
        if reached(sol.x):
            return sol.x
    return None


def _sphere_direction(polar: float, azimuth: float) -> np.ndarray:
    """Unit vector at ``polar`` from +z and ``azimuth`` from +x, rad."""
    s = math.sin(polar)
    return np.array([s * math.cos(azimuth), s * math.sin(azimuth), math.cos(polar)])


@dataclass(frozen=True)
class DirectionWorkspace(Result):
    """The tip directions reachable at one point, on a grid of polar angle and azimuth.

    Parameters
    ----------
    point : tuple
        The tip position, mm.
    polar_deg : ndarray, shape (P,)
        Polar angles of the grid cells' centres, deg from the base's +z axis.
    azimuth_deg : ndarray, shape (A,)
        Azimuths of the cells' centres, deg from +x towards +y.
    reachable : ndarray of bool, shape (P, A)
        Whether the cell's centre direction was reached.
    configurations : ndarray, shape (P, A, 2n)
        A configuration that reaches it, rad (NaN where none was found).
    marks : tuple
        ``(label, direction)`` pairs drawn on the figure (e.g. the direction
        towards a pointing target).
    """

    point: tuple
    polar_deg: np.ndarray
    azimuth_deg: np.ndarray
    reachable: np.ndarray
    configurations: np.ndarray
    marks: tuple = ()

    @property
    def fraction(self) -> float:
        """The reachable share of the sphere of directions (cells weighted by their area)."""
        weight = np.sin(np.radians(self.polar_deg))[:, None] * np.ones_like(self.reachable, float)
        return float((weight * self.reachable).sum() / weight.sum())

    def to_dict(self) -> dict:
        """The grid and the reachable cells as JSON types.

        Returns
        -------
        dict
        """
        return {
            "point_mm": list(self.point),
            "polar_deg": self.polar_deg.tolist(),
            "azimuth_deg": self.azimuth_deg.tolist(),
            "reachable": self.reachable.tolist(),
            "reachable_fraction": self.fraction,
            "marks": [{"label": m, "direction": list(map(float, d))} for m, d in self.marks],
        }

    def report(self) -> str:
        """A short text: the point, the grid and the reachable share.

        Returns
        -------
        str
        """
        polar = self.polar_deg[self.reachable.any(axis=1)]
        span = f"{polar.min():g}-{polar.max():g} deg from +z" if polar.size else "none"
        return (
            f"tip directions at ({', '.join(f'{x:g}' for x in self.point)}) mm: "
            f"{int(self.reachable.sum())} of {self.reachable.size} grid directions reached "
            f"({100.0 * self.fraction:.1f} % of the sphere); polar angles {span}"
        )

    def figures(self) -> dict:
        """``{"direction_workspace": Figure}`` (:mod:`tdcr_sys.plotting.workspace`).

        Returns
        -------
        dict
        """
        from tdcr_sys.plotting.workspace import direction_figure

        marks = []
        for label, d in self.marks:
            polar = math.degrees(math.acos(max(-1.0, min(1.0, float(d[2])))))
            marks.append((label, math.degrees(math.atan2(float(d[1]), float(d[0]))), polar))
        fig = direction_figure(
            self.polar_deg, self.azimuth_deg, self.reachable, self.point, tuple(marks)
        )
        return {"direction_workspace": fig}


def direction_workspace(
    robot: Robot, point, step_deg: float = 10.0, starts: int = 4, seed: int = 0, marks=()
) -> DirectionWorkspace:
    """The tip directions the robot can take with its tip at ``point``.

    Cells of ``step_deg`` in polar angle and azimuth; each cell's centre
    direction is tried with :func:`reach_direction`, from the solutions of
    its already solved neighbours first (the region is connected where the
    kinematics are smooth), then from random starts.

    Parameters
    ----------
    robot : Robot
        Kinematics and bending limit.
    point : array_like, shape (3,)
        Tip position, mm (within the robot's reach).
    step_deg : float, optional
        Grid step, deg; 180 and 360 must be whole multiples of it.
    starts : int, optional
        Random starts per cell after the neighbours' solutions.
    seed : int, optional
        Seed of the random starts.
    marks : sequence of (str, array_like), optional
        Labelled directions to draw on the figure.

    Returns
    -------
    DirectionWorkspace
    """
    p = check_array("point", point, (3,), what="tip position, mm")
    far = beyond_reach(p, robot.reach())
    if far is not None:
        raise UnreachableError(
            f"point {p.tolist()} mm is beyond the robot's reach of {robot.reach():g} mm",
            name="point",
            value=p.tolist(),
            allowed=robot.reach(),
        )
    step = check_number("step_deg", step_deg, 0.0, 90.0, lo_open=True, unit="deg")
    if abs(180.0 / step - round(180.0 / step)) > 1e-9:
        raise ParameterError(
            f"step_deg must divide 180 deg, got {step_deg!r}", name="step_deg", value=step_deg
        )
    polar = np.arange(step / 2.0, 180.0, step)
    azimuth = np.arange(-180.0 + step / 2.0, 180.0, step)
    reach = np.zeros((polar.size, azimuth.size), dtype=bool)
    configs = np.full((polar.size, azimuth.size, robot.n_config), np.nan)
    for i, pol in enumerate(polar):
        for j, az in enumerate(azimuth):
            near = [(i - 1, j), (i, j - 1), (i, (j + 1) % azimuth.size)]
            if j == azimuth.size - 1:
                near.append((i, 0))
            guesses = [configs[a, b] for a, b in near if a >= 0 and reach[a, b]]
            d = _sphere_direction(math.radians(pol), math.radians(az))
            sol = reach_direction(robot, p, d, guesses, starts, seed + i * azimuth.size + j)
            if sol is not None:
                reach[i, j] = True
                configs[i, j] = sol
    checked = tuple((str(m), tuple(_unit("mark direction", d).tolist())) for m, d in marks)
    return DirectionWorkspace(tuple(p.tolist()), polar, azimuth, reach, configs, checked)


def _works(robot: Robot, path, times, target, guesses: list, starts: int) -> bool:
    """Whether the tip can point at ``target`` at every time of ``times`` (updates guesses)."""
    for k, t in enumerate(times):
        p = np.asarray(path.position(float(t)), dtype=float)
        u = np.asarray(target, dtype=float) - p
        if not np.linalg.norm(u) > 1e-9:
            return False
        sol = reach_direction(robot, p, u, [g for g in guesses[k : k + 1] if g is not None], starts)
        if sol is None:
            return False
        guesses[k] = sol
    return True


def pointing_target(
    robot: Robot,
    path,
    target,
    times,
    step: float = 10.0,
    resolution: float = 0.5,
    max_distance: float = 1000.0,
    starts: int = 4,
) -> tuple:
    """The target nearest to ``target`` that the tip can point at along the whole path.

    ``target`` itself if the tip can point at it at every time of
    ``times``; else the nearest on the vertical through it: candidates
    ``target +- k step e_z`` (k = 1, 2, ...; above first), the first that
    works refined by bisection towards the last one that did not, to
    ``resolution``.

    Parameters
    ----------
    robot : Robot
        Kinematics and bending limit.
    path : object
        Position trajectory (``position(t)``, mm).
    target : array_like, shape (3,)
        The requested target, mm.
    times : array_like
        Times at which the path is checked, s.
    step : float, optional
        Search step along the vertical, mm.
    resolution : float, optional
        Bisection tolerance, mm.
    max_distance : float, optional
        How far from ``target`` to search, mm.
    starts : int, optional
        Random starts per point (:func:`reach_direction`).

    Returns
    -------
    tuple of 3 float
        The target, mm.

    Raises
    ------
    UnreachableError
        If no target within ``max_distance`` on the vertical works.
    """
    c = check_array("target", target, (3,), what="target point, mm")
    ts = check_array("times", times, what="s")
    step = check_number("step", step, 0.0, lo_open=True, unit="mm")
    resolution = check_number("resolution", resolution, 0.0, lo_open=True, unit="mm")
    guesses = [None] * ts.size
    if _works(robot, path, ts, c, guesses, starts):
        return tuple(c.tolist())
    ez = np.array([0.0, 0.0, 1.0])
    for k in range(1, int(max_distance / step) + 1):
        for sign in (1.0, -1.0):
            cand = c + sign * k * step * ez
            if _works(robot, path, ts, cand, list(guesses), starts):
                bad, good = c + sign * (k - 1) * step * ez, cand
                while np.linalg.norm(good - bad) > resolution:
                    mid = 0.5 * (good + bad)
                    if _works(robot, path, ts, mid, list(guesses), starts):
                        good = mid
                    else:
                        bad = mid
                return tuple(good.tolist())
    raise UnreachableError(
        f"no pointing target within {max_distance:g} mm of {c.tolist()} mm on its vertical "
        "can be pointed at along the whole path",
        name="target",
        value=c.tolist(),
    )


def orientation_scenario(scenario: Scenario, robot: Robot) -> Scenario:
    """An orientation scenario with the target ``robot`` can point at along its whole path.

    The scenario's own ``pointing_target_mm`` if the robot can point at it
    from :data:`TARGET_CHECK_POINTS` points of the path (evenly over the
    scenario's duration), else the nearest target on its vertical that
    works there (:func:`pointing_target`), the trajectory rebuilt on it.
    For the paper's robot the preset's target works (a test holds it) and
    no search runs; a search's result is kept per scenario and robot.

    Parameters
    ----------
    scenario : Scenario
        A scenario; one without ``pointing_target_mm`` is returned as it is.
    robot : Robot
        The robot that runs it.

    Returns
    -------
    Scenario

    Raises
    ------
    UnreachableError
        When no target on the vertical works (see :func:`pointing_target`).
    """
    if scenario.pointing_target_mm is None or robot == Robot():
        return scenario
    return _retargeted(scenario, robot)


@functools.lru_cache(maxsize=16)
def _retargeted(scenario: Scenario, robot: Robot) -> Scenario:
    traj = scenario.trajectory
    target = tuple(float(x) for x in scenario.pointing_target_mm)
    times = np.linspace(0.0, scenario.duration, TARGET_CHECK_POINTS, endpoint=False)
    found = pointing_target(robot, traj.path, target, times)
    if found == target:
        return scenario
    if isinstance(traj, TurningPose):
        moved = TurningPose.pointing_at(traj.path, found, traj.rate)
    elif isinstance(traj, PointAt):
        moved = PointAt(traj.path, found)
    else:
        raise ParameterError(
            f"scenario {scenario.name!r} points at {target} mm with a "
            f"{type(traj).__name__}, which cannot be moved to another target",
            name="scenario",
            value=scenario.name,
        )
    where = ", ".join(f"{x:g}" for x in found)
    return replace(
        scenario,
        trajectory=moved,
        pointing_target_mm=found,
        description=f"{scenario.description} (this robot: pointing at ({where}) mm)",
    )
