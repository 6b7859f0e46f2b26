"""Desired tip orientations along a path, and the orientation tasks' scenarios.

An orientation trajectory is a position trajectory (:mod:`tdcr_sys.scenarios`)
that also says how the tip should be turned: ``orientation`` is
``"direction"`` or ``"rotation"``, and it has

* ``direction(t) -> (3,)``: the desired unit tip direction ``d_d``;
* ``angular_velocity(t) -> (3,)``: the desired angular velocity ``w_d``,
  rad/s, in base coordinates (for a direction: ``d_d' = w_d x d_d``, with
  no spin about ``d_d``);
* for ``"rotation"`` also ``rotation(t) -> 3x3``: the desired tip frame
  ``R_d`` (``R_d' = hat(w_d) R_d``; its third column is ``d_d``).

Built in: :class:`PointAt` (the tip points at a fixed target point),
:class:`TurningPose` (a tip frame turning about the base z axis) and
:class:`OrientedWaypoints` (CSV waypoints with direction or quaternion
columns).  Each wraps a position path and passes its ``position`` and
``velocity`` through.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.paths import WaypointTrajectory
from tdcr_sys.so3 import _cross, _rotation, swing_rotation
from tdcr_sys.validation import check_array, check_number

__all__ = [
    "DEFAULT_POINTING_TARGET",
    "PointAt",
    "TurningPose",
    "OrientedWaypoints",
    "read_trajectory_csv",
    "position_path",
]

# The pointing-circle's target, mm: on the base axis, 160 mm above the circle.
DEFAULT_POINTING_TARGET = (0.0, 0.0, 250.0)

# CSV column sets of a desired orientation (besides t, x, y, z).
DIRECTION_COLUMNS = ("dx", "dy", "dz")
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")


def _check_path(path):
    if not (hasattr(path, "position") and hasattr(path, "velocity")):
        raise ParameterError(
            f"path must be a trajectory with position(t) and velocity(t), got {path!r}",
            name="path",
            value=path,
        )
    return path


class _OnPath:
    """The position and velocity of an orientation trajectory: its ``path``'s."""

    def position(self, t: float):
        """The path's position, mm.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self.path.position(t)

    def velocity(self, t: float):
        """The path's velocity, mm/s.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self.path.velocity(t)


@dataclass(frozen=True)
class PointAt(_OnPath):
    """A path along which the tip points at a fixed target: ``d_d = (c - p_d)/|c - p_d|``.

    ``w_d = (v_d x d_d) / |c - p_d|`` (the turn that keeps pointing at
    ``c`` while the tip moves at ``v_d``).

    Parameters
    ----------
    path : object
        Position trajectory (``position(t)`` mm, ``velocity(t)`` mm/s).
    target : sequence of 3 float, optional
        The point ``c`` the tip points at, mm (default (0, 0, 250)).
    """

    name: ClassVar[str] = "pointing"
    orientation: ClassVar[str] = "direction"
    path: object
    target: tuple = DEFAULT_POINTING_TARGET

    def __post_init__(self):
        _check_path(self.path)
        c = check_array("target", self.target, (3,), what="3 finite numbers, mm")
        object.__setattr__(self, "target", tuple(c.tolist()))

    def _towards(self, t: float) -> tuple:
        """The unit direction to the target and the distance, mm."""
        c = self.target
        p = self.path.position(t)
        u0, u1, u2 = c[0] - p[0], c[1] - p[1], c[2] - p[2]
        n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if not n > 1e-9 * max(1.0, abs(c[0]), abs(c[1]), abs(c[2])):
            raise ParameterError(
                f"the path reaches the pointing target {c} mm at t = {t:g} s: no direction there",
                name="target",
                value=c,
            )
        return (u0 / n, u1 / n, u2 / n), n

    def direction(self, t: float):
        """Desired tip direction, unit.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self._towards(t)[0]

    def angular_velocity(self, t: float):
        """Desired angular velocity, rad/s (perpendicular to the direction).

        Parameters
        ----------
        t : float
            Time, s.
        """
        d, n = self._towards(t)
        w = _cross(self.path.velocity(t), d)
        return (w[0] / n, w[1] / n, w[2] / n)


@dataclass(frozen=True)
class TurningPose(_OnPath):
    """A tip frame carried around the base z axis: ``R_d(t) = Rz(a) R0 Rz(a)^T``, ``a = rate t``.

    The robot's own symmetry: turning every bending plane by ``a``
    (``phi_k + a``) turns its tip frame so, and
    ``w_d = rate (e_z - R_d e_z)``.  (``Rz(a) R0`` alone would also roll the
    tip by ``a`` about its own axis, a whole turn of roll over a circle.)
    With the paper's circle, ``rate = 2 pi/T`` and a frame ``R0`` whose z
    axis points at a target on the base axis, the frame keeps pointing at
    it (:meth:`pointing_at`).

    Parameters
    ----------
    path : object
        Position trajectory (``position(t)`` mm, ``velocity(t)`` mm/s).
    rotation0 : array_like, shape (3, 3)
        The tip frame at t = 0 (a rotation matrix).
    rate : float
        Turning rate about the base z axis, rad/s.
    """

    name: ClassVar[str] = "turning-pose"
    orientation: ClassVar[str] = "rotation"
    path: object
    rotation0: tuple
    rate: float

    def __post_init__(self):
        _check_path(self.path)
        object.__setattr__(self, "rotation0", _rotation("rotation0", self.rotation0))
        object.__setattr__(self, "rate", check_number("rate", self.rate, unit="rad/s"))

    @classmethod
    def pointing_at(cls, path, target=DEFAULT_POINTING_TARGET, rate: float = 0.0) -> TurningPose:
        """The frame without roll (:func:`~tdcr_sys.so3.swing_rotation`) at ``target``, at t = 0.

        Parameters
        ----------
        path : object
            Position trajectory.
        target : sequence of 3 float, optional
            Point the tip frame's z axis points at from ``path.position(0)``, mm.
        rate : float, optional
            Turning rate about the base z axis, rad/s.
        """
        direction = PointAt(path, target).direction(0.0)
        return cls(path, swing_rotation(direction), rate)

    def rotation(self, t: float):
        """Desired tip frame ``Rz(a) R0 Rz(a)^T`` (3x3 nested tuples).

        Parameters
        ----------
        t : float
            Time, s.
        """
        a = self.rate * t
        cz, sz = math.cos(a), math.sin(a)
        r0, r1, r2 = self.rotation0
        # m = Rz(a) R0, then m Rz(a)^T
        m = (
            (cz * r0[0] - sz * r1[0], cz * r0[1] - sz * r1[1], cz * r0[2] - sz * r1[2]),
            (sz * r0[0] + cz * r1[0], sz * r0[1] + cz * r1[1], sz * r0[2] + cz * r1[2]),
            r2,
        )
        return tuple((cz * r[0] - sz * r[1], sz * r[0] + cz * r[1], r[2]) for r in m)

    def direction(self, t: float):
        """Desired tip direction: the third column of :meth:`rotation`.

        Parameters
        ----------
        t : float
            Time, s.
        """
        r = self.rotation(t)
        return (r[0][2], r[1][2], r[2][2])

    def angular_velocity(self, t: float):
        """``rate (e_z - R_d e_z)``, rad/s.

        Parameters
        ----------
        t : float
            Time, s.
        """
        d = self.direction(t)
        w = self.rate
        return (-w * d[0], -w * d[1], w * (1.0 - d[2]))


@dataclass(frozen=True)
class OrientedWaypoints(_OnPath):
    """Waypoints with a desired direction or rotation at each (one of the two).

    Directions are normalised and interpolated by the waypoints' C2 cubic
    spline (:class:`~tdcr_sys.scenarios.WaypointTrajectory` of the unit
    directions), then normalised again: ``d_d = s/|s|``,
    ``w_d = d_d x s'/|s|``; consecutive directions must be less than 90 deg
    apart, so that ``s`` stays away from 0.  Quaternions ``(w, x, y, z)``
    are interpolated by scipy's ``RotationSpline`` (C2 in the rotation).
    Outside the waypoint span the first or last orientation is held with
    zero angular velocity, as the positions are.

    Parameters
    ----------
    path : WaypointTrajectory
        The positions and times.
    directions : array_like, shape (N, 3), optional
        Tip direction at each waypoint (not zero).
    quaternions : array_like, shape (N, 4), optional
        Tip frame at each waypoint, scalar first (not zero).
    """

    path: WaypointTrajectory
    directions: tuple | None = None
    quaternions: tuple | None = None
    _spline: object = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.path, WaypointTrajectory):
            raise ParameterError(
                f"path must be a WaypointTrajectory, got {self.path!r}", name="path"
            )
        if (self.directions is None) == (self.quaternions is None):
            raise ParameterError(
                "give either directions or quaternions for the waypoints (one of the two)",
                name="orientation",
            )
        n = len(self.path.times)
        if self.directions is not None:
            dirs = self._unit("directions", self.directions, (n, 3))
            angles = np.degrees(np.arccos(np.clip(np.sum(dirs[1:] * dirs[:-1], axis=1), -1, 1)))
            if np.any(angles >= 90.0):
                i = int(np.argmax(angles >= 90.0))
                raise ParameterError(
                    f"waypoint directions {i + 1} and {i + 2} are {angles[i]:.1f} deg apart; "
                    "consecutive directions must be less than 90 deg apart (add waypoints)",
                    name="directions",
                    value=angles[i],
                    allowed="< 90 deg",
                )
            object.__setattr__(self, "directions", tuple(map(tuple, dirs.tolist())))
            spline = WaypointTrajectory(self.path.times, dirs, self.path.name, self.path.end)
        else:
            from scipy.spatial.transform import Rotation, RotationSpline

            quat = self._unit("quaternions", self.quaternions, (n, 4))
            object.__setattr__(self, "quaternions", tuple(map(tuple, quat.tolist())))
            rots = Rotation.from_quat(quat, scalar_first=True)
            spline = (RotationSpline(self.path.times, rots), rots[0], rots[-1])
        object.__setattr__(self, "_spline", spline)

    @staticmethod
    def _unit(name, value, shape) -> np.ndarray:
        arr = check_array(f"waypoint {name}", value, shape, what="one row per waypoint")
        norm = np.linalg.norm(arr, axis=1)
        if np.any(~(norm > 1e-12)):
            i = int(np.argmax(~(norm > 1e-12)))
            raise ParameterError(f"waypoint {i + 1} has a zero {name[:-1]}", name=name)
        return arr / norm[:, None]

    @property
    def orientation(self) -> str:
        """``"direction"`` or ``"rotation"``: what the waypoints give."""
        return "direction" if self.directions is not None else "rotation"

    @property
    def name(self) -> str:
        """The path's name (a CSV file's stem)."""
        return self.path.name

    @property
    def duration(self) -> float:
        """Last waypoint time, s."""
        return self.path.duration

    def covers(self, t: float) -> bool:
        """Whether the path is defined at t (s) (:meth:`WaypointTrajectory.covers`).

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self.path.covers(t)

    def _rotation_at(self, t: float):
        spline, first, last = self._spline
        self.path._check_time(t)
        times = self.path.times
        if t >= times[-1]:
            return last, False
        if t <= times[0]:
            return first, False
        return spline(t), True

    def rotation(self, t: float):
        """Desired tip frame (3x3 nested tuples); only for quaternion waypoints.

        Parameters
        ----------
        t : float
            Time, s.
        """
        if self.directions is not None:
            raise ParameterError(
                f"waypoints {self.name!r} give directions, not rotations: a pose needs "
                f"quaternion columns {', '.join(QUATERNION_COLUMNS)}",
                name="trajectory",
            )
        return tuple(map(tuple, self._rotation_at(t)[0].as_matrix().tolist()))

    def direction(self, t: float):
        """Desired unit tip direction.

        Parameters
        ----------
        t : float
            Time, s.
        """
        if self.directions is None:
            r = self.rotation(t)
            return (r[0][2], r[1][2], r[2][2])
        s = self._spline.position(t)
        n = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        return (s[0] / n, s[1] / n, s[2] / n)

    def angular_velocity(self, t: float):
        """Desired angular velocity, rad/s; zero outside the waypoint span.

        Parameters
        ----------
        t : float
            Time, s.
        """
        if self.directions is None:
            rot, inside = self._rotation_at(t)
            if not inside:
                return (0.0, 0.0, 0.0)
            # RotationSpline's rate is in the tip frame: w = R w_body
            return tuple((rot.as_matrix() @ self._spline[0](t, 1)).tolist())
        s = self._spline.position(t)
        n = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        d = (s[0] / n, s[1] / n, s[2] / n)
        w = _cross(d, self._spline.velocity(t))
        return (w[0] / n, w[1] / n, w[2] / n)


def read_trajectory_csv(path, end: str = "error"):
    """A CSV trajectory: ``t, x, y, z`` and, optionally, ``dx, dy, dz`` or ``qw, qx, qy, qz``.

    Parameters
    ----------
    path : str or Path
        The CSV file (:meth:`WaypointTrajectory.from_csv` for its format).
    end : {"error", "hold"}, optional
        What the path does after its last waypoint.

    Returns
    -------
    WaypointTrajectory or OrientedWaypoints
        The positions alone when the file has no orientation columns.
    """
    positions = WaypointTrajectory.from_csv(path, end=end)
    path = Path(path)
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        found = [
            cols for cols in (DIRECTION_COLUMNS, QUATERNION_COLUMNS) if set(cols) & set(header)
        ]
        if not found:
            return positions
        if len(found) > 1:
            raise ParameterError(
                f"trajectory CSV {path.name!r} has both direction ({', '.join(DIRECTION_COLUMNS)}) "
                f"and quaternion ({', '.join(QUATERNION_COLUMNS)}) columns: give one set"
            )
        cols = found[0]
        bad = [c for c in cols if header.count(c) != 1]
        if bad:
            raise ParameterError(
                f"trajectory CSV {path.name!r} needs each of {', '.join(cols)} once; "
                f"missing or repeated: {bad} (got {header})"
            )
        rows = []
        for row in reader:
            row = {(k or "").strip(): v for k, v in row.items()}
            try:
                rows.append([float(row[c]) for c in cols])
            except (TypeError, ValueError):
                raise ParameterError(
                    f"trajectory CSV {path.name!r} line {reader.line_num}: "
                    f"{', '.join(cols)} must be numbers, got {[row.get(c) for c in cols]}"
                ) from None
    key = "directions" if cols == DIRECTION_COLUMNS else "quaternions"
    return OrientedWaypoints(positions, **{key: rows})


def position_path(path):
    """The position path of a trajectory: an orientation trajectory's own ``path``, else itself.

    The desired positions of :class:`PointAt`, :class:`TurningPose` and
    :class:`OrientedWaypoints` are those of the path they wrap, which is
    what the C trajectory of the compiled engine and the controller FMU runs.

    Parameters
    ----------
    path : object
        A loop's desired path.
    """
    if type(path) in (PointAt, TurningPose, OrientedWaypoints):
        return path.path
    return path
