"""The desired paths of the loop's trajectory block: position (mm) and velocity (mm/s) of t (s).

A path is any object with ``position(t) -> (x, y, z)`` in mm and
``velocity(t) -> (vx, vy, vz)`` in mm/s.  Built in: the paper's circle
(eq. 14) and spiral (eq. 17), a fixed point (for equilibria), a Python
callable, and CSV waypoints interpolated by a C2 cubic spline.  The
scenarios that use them are :mod:`tdcr_sys.scenarios`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.validation import check_array, check_choice, check_number, check_run_name

__all__ = [
    "Circle",
    "Spiral",
    "StaticPoint",
    "FunctionTrajectory",
    "WaypointTrajectory",
    "TRAJECTORY_ENDS",
]

# What a waypoint path does when a run lasts longer than its last waypoint.
TRAJECTORY_ENDS = ("error", "hold")


@dataclass(frozen=True)
class Circle:
    """Horizontal circle of eq. (14): ``x = R cos(2 pi t/T)``, ``y = R sin(2 pi t/T)``, ``z``.

    Parameters
    ----------
    radius : float
        R, mm (> 0).
    period : float
        T, s (> 0).
    z : float
        Height, mm.
    """

    name: ClassVar[str] = "circle"
    radius: float = 50.0
    period: float = 30.0
    z: float = 90.0

    def __post_init__(self):
        object.__setattr__(self, "radius", check_number("radius", self.radius, 0.0, lo_open=True))
        object.__setattr__(self, "period", check_number("period", self.period, 0.0, lo_open=True))
        object.__setattr__(self, "z", check_number("z", self.z))

    def position(self, t: float):
        """Desired tip position at time t (s), mm.

        Parameters
        ----------
        t : float
            Time, s.
        """
        w = 2.0 * math.pi / self.period
        return (self.radius * math.cos(w * t), self.radius * math.sin(w * t), self.z)

    def velocity(self, t: float):
        """Desired tip velocity at time t (s), mm/s.

        Parameters
        ----------
        t : float
            Time, s.
        """
        w = 2.0 * math.pi / self.period
        return (-self.radius * w * math.sin(w * t), self.radius * w * math.cos(w * t), 0.0)


@dataclass(frozen=True)
class Spiral:
    """Descending spiral of eq. (17): the circle's x, y and ``z = z0 - 5 (4 pi t/T)``.

    Parameters
    ----------
    radius : float
        R, mm (> 0).
    period : float
        T, s (> 0).
    z0 : float
        Start height, mm.
    drop : float
        Factor of the height term, mm per rad (the paper's 5).
    """

    name: ClassVar[str] = "spiral"
    radius: float = 50.0
    period: float = 50.0
    z0: float = 120.0
    drop: float = 5.0

    def __post_init__(self):
        object.__setattr__(self, "radius", check_number("radius", self.radius, 0.0, lo_open=True))
        object.__setattr__(self, "period", check_number("period", self.period, 0.0, lo_open=True))
        object.__setattr__(self, "z0", check_number("z0", self.z0))
        object.__setattr__(self, "drop", check_number("drop", self.drop))

    def position(self, t: float):
        """Desired tip position at time t (s), mm.

        Parameters
        ----------
        t : float
            Time, s.
        """
        w = 2.0 * math.pi / self.period
        return (
            self.radius * math.cos(w * t),
            self.radius * math.sin(w * t),
            self.z0 - self.drop * (4.0 * math.pi / self.period) * t,
        )

    def velocity(self, t: float):
        """Desired tip velocity at time t (s), mm/s.

        Parameters
        ----------
        t : float
            Time, s.
        """
        w = 2.0 * math.pi / self.period
        return (
            -self.radius * w * math.sin(w * t),
            self.radius * w * math.cos(w * t),
            -self.drop * 4.0 * math.pi / self.period,
        )


@dataclass(frozen=True)
class StaticPoint:
    """A fixed target (velocity zero): the trajectory frozen at a point, mm.

    Parameters
    ----------
    point : sequence of 3 float, optional
        The target, mm (default the circle's start point (50, 0, 90)).
    """

    name: ClassVar[str] = "point"
    point: tuple = (50.0, 0.0, 90.0)

    def __post_init__(self):
        p = check_array("point", self.point, (3,), what="3 finite numbers, mm")
        object.__setattr__(self, "point", tuple(p.tolist()))

    def position(self, t: float):
        """The fixed target, mm.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self.point

    def velocity(self, t: float):
        """Zero, mm/s.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class FunctionTrajectory:
    """A user trajectory from a Python callable.

    Parameters
    ----------
    func : callable
        ``func(t) -> (x, y, z)`` in mm.
    derivative : callable, optional
        ``derivative(t) -> (vx, vy, vz)`` in mm/s.  Without it the velocity
        is a central difference of ``func`` with step ``h`` (one-sided,
        second order, for ``t < h``: ``func`` is never asked for a time
        before 0).
    h : float, optional
        Difference step, s.
    """

    name: ClassVar[str] = "custom"
    func: object
    derivative: object = None
    h: float = 1e-5

    def __post_init__(self):
        if not callable(self.func):
            raise ParameterError(f"func must be callable t -> (x, y, z), got {self.func!r}")
        if self.derivative is not None and not callable(self.derivative):
            raise ParameterError(f"derivative must be callable or None, got {self.derivative!r}")
        check_number("h", self.h, 0.0, lo_open=True)

    @staticmethod
    def _vec(name, value, t):
        what = "it must return 3 finite numbers, mm"
        return tuple(check_array(f"trajectory {name}({t})", value, (3,), what=what).tolist())

    def position(self, t: float):
        """``func(t)``, mm.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self._vec("position", self.func(t), t)

    def velocity(self, t: float):
        """``derivative(t)`` or a central difference of ``func``, mm/s.

        Parameters
        ----------
        t : float
            Time, s.
        """
        if self.derivative is not None:
            return self._vec("velocity", self.derivative(t), t)
        h = self.h
        if t < h:
            # Runs start at t = 0, and a path may be undefined before its start.
            f0, f1, f2 = (np.asarray(self.func(t + k * h), dtype=float) for k in range(3))
            return self._vec("velocity", (-3.0 * f0 + 4.0 * f1 - f2) / (2.0 * h), t)
        a = np.asarray(self.func(t + h), dtype=float)
        b = np.asarray(self.func(t - h), dtype=float)
        return self._vec("velocity", (a - b) / (2.0 * h), t)


def _spline(t, p, bc):
    """The C2 cubic spline through the waypoints, refused where it is not finite.

    Times closer than the float range resolves (``1e-310`` s apart) or
    coordinates near it (``1e308`` mm) give infinite slopes or
    coefficients: the message names the rows of the first such interval.
    """
    from scipy.interpolate import CubicSpline

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        h = np.diff(t)
        slopes = np.diff(p, axis=0) / h[:, None]
        finite = np.all(np.isfinite(slopes), axis=1)
        spline = None
        if finite.all():
            try:
                spline = CubicSpline(t, p, axis=0, bc_type=bc)
            except ValueError:  # SciPy's "`dydx` must contain only finite values"
                finite[:] = True
            else:
                c = spline.c
                # the value at each interval's end from its start: overflow shows here too
                ends = ((c[0] * h[:, None] + c[1]) * h[:, None] + c[2]) * h[:, None] + c[3]
                finite = np.all(np.isfinite(c), axis=(0, 2)) & np.all(np.isfinite(ends), axis=1)
    if spline is None or not finite.all():
        # the first interval that overflows, else (SciPy's solve failed) the steepest
        i = int(np.argmax(~finite)) if not finite.all() else int(np.argmax(np.abs(slopes).max(1)))
        raise ParameterError(
            f"waypoint rows {i + 1} and {i + 2} (t = {float(t[i])!r} s and "
            f"{float(t[i + 1])!r} s) give a path that is not finite: the points are too far "
            "apart, or the times too close together, for a float (the spline through them "
            "overflows)",
            name="waypoints",
            value=[float(t[i]), float(t[i + 1])],
        )
    return spline


@dataclass(frozen=True)
class WaypointTrajectory:
    """Waypoints ``(t, x, y, z)`` interpolated by a C2 cubic spline (scipy).

    Before ``t_0`` the first point is held with zero velocity.  After
    ``t_end`` the path either ends (``end="error"``, the default: asking for
    a later time is a :class:`~tdcr_sys.errors.ParameterError`, and
    :func:`tdcr_sys.simulate.simulate` refuses a longer run before it
    starts) or holds its last point with zero velocity (``end="hold"``).

    Parameters
    ----------
    times : array_like, shape (N,)
        Strictly increasing times, s (N >= 2).
    points : array_like, shape (N, 3)
        Tip positions, mm.
    name : str, optional
        Name of the path in results, printouts and file names (``from_csv``:
        the file's stem); no path separators.
    end : {"error", "hold"}, optional
        What the path does after its last waypoint (see above).
    """

    times: tuple
    points: tuple
    name: str = "custom"
    end: str = "error"
    _spline: object = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        check_choice("end", self.end, TRAJECTORY_ENDS)
        check_run_name(self.name)

        t = check_array("waypoint times", self.times, what="s", finite=False)
        if t.ndim != 1 or t.size < 2:
            raise ParameterError(
                f"waypoints need at least 2 times, got {t.size}", name="times", value=self.times
            )
        p = check_array(
            "waypoint points", self.points, (t.size, 3), what="tip positions, mm", finite=False
        )
        # rows are counted from 1, as in the CSV file without its header
        bad = ~np.isfinite(t) | ~np.all(np.isfinite(p), axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise ParameterError(
                f"waypoint row {i + 1} is not finite: t = {float(t[i])!r} s, (x, y, z) = "
                f"({', '.join(repr(float(v)) for v in p[i])}) mm",
                name="waypoints",
                value=[float(t[i]), *map(float, p[i])],
                allowed="finite numbers",
            )
        steps = np.diff(t)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            raise ParameterError(
                "waypoint times must be strictly increasing (no duplicates); "
                f"row {i + 2} has t = {t[i + 1]} after t = {t[i]}"
            )
        bc = "natural" if t.size > 2 else "not-a-knot"
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "points", tuple(map(tuple, p.tolist())))
        object.__setattr__(self, "_spline", _spline(t, p, bc))

    @classmethod
    def from_csv(cls, path, end: str = "error") -> WaypointTrajectory:
        """Read a CSV with header columns ``t, x, y, z`` (s, mm); other columns are ignored.

        The file is UTF-8 (a leading byte order mark is allowed); each of
        ``t, x, y, z`` must appear once in the header.  The path is named
        after the file's stem (``figure8.csv`` -> ``"figure8"``).

        Parameters
        ----------
        path : str or Path
            The CSV file.
        end : {"error", "hold"}, optional
            What the path does after its last waypoint (see the class).
        """
        check_choice("end", end, TRAJECTORY_ENDS)
        path = Path(path)
        if path.exists() and not path.is_file():
            raise ParameterError(f"trajectory file {str(path)!r} is not a file (a folder?)")
        if not path.is_file():
            raise FileNotFoundError(f"trajectory file {str(path)!r} does not exist")
        try:
            # utf-8-sig: spreadsheet exports start with a BOM, which would
            # otherwise become part of the first column's name
            with path.open(newline="", encoding="utf-8-sig") as fh:
                reader = csv.DictReader(fh)
                header = [h.strip() for h in (reader.fieldnames or [])]
                missing = [c for c in ("t", "x", "y", "z") if c not in header]
                if missing:
                    raise ParameterError(
                        f"trajectory CSV {path.name!r} lacks column(s) {missing}; "
                        f"needs a header with t, x, y, z (got {header})"
                    )
                # DictReader keeps the last of two equal names: refuse the ambiguity
                repeated = [c for c in ("t", "x", "y", "z") if header.count(c) > 1]
                if repeated:
                    raise ParameterError(
                        f"trajectory CSV {path.name!r} has column(s) more than once: {repeated}; "
                        f"needs each of t, x, y, z once (got {header})"
                    )
                rows = []
                for row in reader:
                    row = {(k or "").strip(): v for k, v in row.items()}
                    try:
                        rows.append([float(row[c]) for c in ("t", "x", "y", "z")])
                    except (TypeError, ValueError):
                        got = [row.get(c) for c in ("t", "x", "y", "z")]
                        # line_num, not a row count: blank lines are skipped by the reader
                        raise ParameterError(
                            f"trajectory CSV {path.name!r} line {reader.line_num}: "
                            f"t, x, y, z must be numbers, got {got}"
                        ) from None
        except UnicodeDecodeError:
            raise ParameterError(f"trajectory CSV {path.name!r} is not a text file") from None
        except csv.Error as exc:
            raise ParameterError(f"trajectory CSV {path.name!r} is malformed: {exc}") from None
        if len(rows) < 2:
            raise ParameterError(
                f"trajectory CSV {path.name!r} needs at least 2 rows, got {len(rows)}"
            )
        arr = np.array(rows)
        try:
            return cls(arr[:, 0], arr[:, 1:], name=path.stem or "custom", end=end)
        except ParameterError as exc:
            # rows are the file's data rows, counted from 1 below the header
            raise ParameterError(
                f"trajectory CSV {path.name!r}: {exc}", name=exc.name, value=exc.value
            ) from None

    def covers(self, t: float) -> bool:
        """Whether the path is defined at t (s): always with ``end="hold"``.

        ``t = i * dt`` may pass the last waypoint time by a rounding error
        (``300 * 0.001 > 0.3``); that is still the last point.

        Parameters
        ----------
        t : float
            Time, s.
        """
        t_end = self.times[-1]
        return self.end == "hold" or t <= t_end + 1e-9 * max(1.0, abs(t_end))

    def _check_time(self, t):
        if not self.covers(t):
            raise ParameterError(
                f"trajectory {self.name!r} ends at t = {self.times[-1]:g} s (end='error'); "
                f"asked for t = {t:g} s: shorten the run or use end='hold' "
                "(--trajectory-end hold) to hold its last point",
                name="trajectory",
                value=t,
                allowed=f"t <= {self.times[-1]:g} s",
            )

    def position(self, t: float):
        """Interpolated position at t (s), mm.

        Parameters
        ----------
        t : float
            Time, s.
        """
        self._check_time(t)
        # held points are the waypoints themselves, not the spline's rounding of them
        if t >= self.times[-1]:
            return self.points[-1]
        if t <= self.times[0]:
            return self.points[0]
        return tuple(self._spline(t).tolist())

    def velocity(self, t: float):
        """Spline derivative at t (s), mm/s; zero outside the waypoint span.

        Parameters
        ----------
        t : float
            Time, s.
        """
        self._check_time(t)
        if t < self.times[0] or t > self.times[-1]:
            return (0.0, 0.0, 0.0)
        return tuple(self._spline(t, 1).tolist())

    @property
    def duration(self) -> float:
        """Last waypoint time, s."""
        return self.times[-1]
