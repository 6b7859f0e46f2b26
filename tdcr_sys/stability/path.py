"""Path study: the loop linearized at frozen targets along the paper's circle and spiral.

Each point's equilibrium is continued from its neighbour.  Along the
circle a branch of equilibria ends in a fold (the slowest null-space
eigenvalue goes to 0, e.g. near t = 16.1 s when continued from the
start); the mirrored branch exists there, so every circle point has a
stable equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tdcr_sys.errors import NoEquilibriumError
from tdcr_sys.protocol import Result
from tdcr_sys.robot import Robot
from tdcr_sys.stability.analysis import analyze
from tdcr_sys.stability.equilibrium import (
    check_search_time,
    check_stability_params,
    find_equilibrium,
)
from tdcr_sys.stability.limits import (
    PATH_POINTS_MAX,
    check_config,
    check_dt,
    check_k0,
    check_kp,
)
from tdcr_sys.stability.linear import complex_pairs
from tdcr_sys.validation import check_integer

__all__ = ["PathStudy", "PathStudies", "path_study"]


# ---------------------------------------------------------------------------
@dataclass
class PathStudy(Result):
    """Result of :func:`path_study`.

    Attributes
    ----------
    scenario : str
        ``"circle"`` or ``"spiral"``.
    dt : float
        0 (continuous) or the sample time of the analysed loop, s.
    kp, k0 : float
        Gains, 1/s.
    points : list of dict
        Per frozen target: ``t`` (s), ``target`` (mm) and either
        ``equilibrium: true`` with ``start``, ``psi`` (rad), ``min_theta``
        (rad), ``sigma_min_J`` (mm/rad), ``task`` and ``null`` eigenvalues
        of the analysed loop (``[re, im]``: s in 1/s, or z),
        ``null_continuous`` (1/s) and ``stable``, or ``equilibrium: false``
        with the ``reason`` and ``stable: false``.
    all_stable : bool
        There are equilibria and all are stable.
    equilibria_found : int
        Points with a clean equilibrium.
    null_range_continuous : list or None
        Least and most negative continuous null-space real part, 1/s.
    """

    scenario: str
    dt: float
    kp: float
    k0: float
    points: list
    all_stable: bool
    equilibria_found: int
    null_range_continuous: list | None

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {
            "scenario": self.scenario,
            "dt": self.dt,
            "kp": self.kp,
            "k0": self.k0,
            "points": self.points,
            "all_stable": self.all_stable,
            "equilibria_found": self.equilibria_found,
            "null_range_continuous": self.null_range_continuous,
        }

    def report(self) -> str:
        """The summary (see :func:`tdcr_sys.stability.report.format_path_study`).

        Returns
        -------
        str
        """
        from tdcr_sys.stability.report import format_path_study

        return format_path_study(self)

    def figures(self) -> dict:
        """Eigenvalues along the path: ``stability_path``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            See :func:`tdcr_sys.plotting.stability.path_figure`.
        """
        return PathStudies([self]).figures()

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

        return save_figure(self.figures()["stability_path"], path)


@dataclass
class PathStudies(Result):
    """Path studies side by side (``tdcr-sys stability --study path``: circle and spiral).

    Attributes
    ----------
    studies : list of PathStudy
        One per path, in the order of the figure's columns.
    """

    studies: list

    def to_dict(self) -> dict:
        """JSON-ready: ``paths``, each study's :meth:`PathStudy.to_dict`.

        Returns
        -------
        dict
        """
        return {"paths": [ps.to_dict() for ps in self.studies]}

    def report(self) -> str:
        """Each study's summary, a blank line between them.

        Returns
        -------
        str
        """
        return "\n\n".join(ps.report() for ps in self.studies)

    def figures(self) -> dict:
        """The eigenvalues along every path, one column each: ``stability_path``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            See :func:`tdcr_sys.plotting.stability.path_figure`.
        """
        from tdcr_sys.plotting.stability import path_figure

        return {"stability_path": path_figure(self.studies)}


def _path_equilibria(targets, psi0, kp, k0, robot, t_max, params):
    """Equilibria along the targets by continuation, how each was reached, why others failed."""
    eqs = [None] * len(targets)
    labels = [None] * len(targets)
    reasons = [[] for _ in targets]

    def attempt(i, label, start):
        try:
            eqs[i] = find_equilibrium(targets[i], psi0, kp, k0, robot, start, t_max, **params)
            labels[i] = label
        except NoEquilibriumError as exc:
            reasons[i].append(f"from {label}: {exc}")

    # Forward continuation (the branch the robot is on); where a branch
    # ends (a fold: the slowest null-space eigenvalue reaches 0) restart
    # from the straight pose as the experiment does.
    for i in range(len(targets)):
        if i and eqs[i - 1] is not None:
            attempt(i, "continuation", eqs[i - 1].psi)
        if eqs[i] is None:
            attempt(i, "straight", None)
    # Backward continuation into the gaps, from the next point that has one
    # (the other branch usually exists there).
    for i in range(len(targets) - 2, -1, -1):
        if eqs[i] is None and eqs[i + 1] is not None:
            attempt(i, "backward continuation", eqs[i + 1].psi)
    return eqs, labels, reasons


def _path_point(t, target, eq, label, reasons, dt) -> dict:
    row = {"t": float(t), "target": target.tolist()}
    if eq is None:
        row.update({"equilibrium": False, "reason": " | ".join(reasons), "stable": False})
        return row
    an = analyze(equilibrium=eq, dt=dt)
    row.update(
        {
            "equilibrium": True,
            "start": label,
            "psi": eq.psi.tolist(),
            "min_theta": eq.min_theta,
            "sigma_min_J": float(eq.jacobian_singular_values[-1]),
            "task": complex_pairs(an.eigenvalues_of("task")),
            "null": complex_pairs(an.eigenvalues_of("null")),
            "null_continuous": complex_pairs(an.eigenvalues_of("null", continuous=True)),
            "stable": an.stable,
        }
    )
    return row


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
) -> PathStudy:
    """Linearize at frozen points of the paper's circle or spiral.

    Each point's equilibrium is searched from the previous one
    (continuation along the path; the first from the straight pose, like
    the experiment), then analysed as in :func:`tdcr_sys.stability.analyze`.

    Parameters
    ----------
    scenario : {"circle", "spiral"}
        The path (the paper's experiments, see :mod:`tdcr_sys.scenarios`).
    n_points : int, optional
        Points along the path, 1 to 1000 (the circle's are spread over one
        period; each point is one equilibrium search, about a second).
    kp, k0 : float, optional
        Gains, 1/s: kp in (0, 1e6], k0 in [0, 1000].
    dt : float, optional
        0 (continuous) or the sample time, s, in [1e-5, 1].
    psi0 : array_like (6,), optional
        Null-space target, rad (angles within +-2 pi).
    robot : Robot, optional
        Robot.
    t_max : float, optional
        Longest search per point, s (at most 1e6 Euler steps, see
        :func:`tdcr_sys.stability.equilibrium.check_search_time`).
    **params
        As for :func:`tdcr_sys.stability.analyze`.

    Returns
    -------
    PathStudy

    Raises
    ------
    ParameterError
        For a value out of range, before any search.
    """
    from tdcr_sys.scenarios import get_scenario

    scen = get_scenario(scenario)
    n_points = check_integer("n_points", n_points, 1, PATH_POINTS_MAX)
    kp, k0, dt = check_kp(kp), check_k0(k0), check_dt(dt)
    check_search_time(t_max, kp, k0)
    check_stability_params(params)
    robot = Robot() if robot is None else robot
    if psi0 is not None:
        check_config(psi0, "psi0", robot.n_config)
    times = np.linspace(0.0, scen.duration, n_points, endpoint=(scenario != "circle"))
    targets = [np.array(scen.trajectory.position(float(t))) for t in times]
    eqs, labels, reasons = _path_equilibria(targets, psi0, kp, k0, robot, t_max, params)
    points = [
        _path_point(t, targets[i], eqs[i], labels[i], reasons[i], dt) for i, t in enumerate(times)
    ]
    found = [p for p in points if p["equilibrium"]]
    null_re = [z[0] for p in found for z in p["null_continuous"]]
    return PathStudy(
        scenario=scenario,
        dt=dt,
        kp=kp,
        k0=k0,
        points=points,
        all_stable=bool(found) and all(p["stable"] for p in found),
        equilibria_found=len(found),
        null_range_continuous=[max(null_re), min(null_re)] if null_re else None,
    )
