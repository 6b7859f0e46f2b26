"""ctypes mirrors of the C structs of ``fmu/blocks.h`` and ``fmu/model.h``, filled from Python.

Each :class:`ctypes.Structure` here has the fields of its C struct in the
same order and types; ``tests/unit/compiled/test_build.py`` compares their
sizes and offsets with those the C compiler reports (``blocks_api.c``).
The converters take the objects of the Python loop, a
:class:`~tdcr_sys.robot.Robot`, the validated parameter dict of
:func:`tdcr_sys.loop.closed_loop` (``sys.params``) and a trajectory of
:mod:`tdcr_sys.scenarios`, and copy the very numbers the Python blocks
use (``Robot.hole_directions``, ``Robot.inverse_rows``, ``Robot.tendon_limits()``,
scipy's spline coefficients), so that the C blocks compute with the same
inputs bit for bit.

The compiled code runs the paper's layout of 3 segments of 3 tendons and
the built-in trajectories (circle, spiral, fixed point, waypoints; for the
orientation tasks also their desired orientations of
:mod:`tdcr_sys.orientation_paths`, but not quaternion waypoints); anything
else raises :class:`~tdcr_sys.errors.ParameterError` pointing to
``engine="fast"``.
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np

from tdcr_sys.csources import check_layout
from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import (
    IK_OBJECTIVES,
    SATURATIONS,
    TASKS,
    loop_parameters,
    task_parameters,
    validate_params,
    validate_task_params,
)
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle, Spiral, StaticPoint, WaypointTrajectory

__all__ = [
    "NSEG",
    "M",
    "NQ",
    "NPSI",
    "TRAJ_CIRCLE",
    "TRAJ_SPIRAL",
    "TRAJ_POINT",
    "TRAJ_SPLINE",
    "TdcrTrajectory",
    "TdcrGeometry",
    "TdcrControllerParams",
    "TdcrIkParams",
    "TdcrMotorParams",
    "TdcrParams",
    "TdcrModel",
    "TdcrOrientation",
    "TdcrTaskParams",
    "STRUCTS",
    "COMPILED_TRAJECTORIES",
    "geometry",
    "controller_params",
    "ik_params",
    "motor_params",
    "trajectory",
    "plant_params",
    "plant_model",
    "orientation",
    "task_params",
]

# model.h
NSEG = 3
M = 3
NQ = 9
NPSI = 6
# blocks.h
TRAJ_CIRCLE, TRAJ_SPIRAL, TRAJ_POINT, TRAJ_SPLINE = 0, 1, 2, 3
OBJECTIVES = {name: i for i, name in enumerate(IK_OBJECTIVES)}  # TDCR_OBJ_PAPER, _MIN_BENDING
SAT = {name: i for i, name in enumerate(SATURATIONS)}  # TDCR_SAT_CLIP, TDCR_SAT_SCALE
# orientation.h
TASK_CODES = {name: i for i, name in enumerate(TASKS)}  # TDCR_TASK_POSITION, _POINTING, _POSE
ORIENT_NONE, ORIENT_POINT_AT, ORIENT_TURNING, ORIENT_DIRECTIONS = 0, 1, 2, 3

_D = ctypes.c_double
_I = ctypes.c_int
_DP = ctypes.POINTER(ctypes.c_double)


class TdcrTrajectory(ctypes.Structure):
    """``TdcrTrajectory`` of blocks.h: a circle, spiral, point or cubic spline (mm, s)."""

    _fields_ = [
        ("kind", _I),
        ("radius", _D),
        ("period", _D),
        ("z", _D),
        ("drop", _D),
        ("point", _D * 3),
        ("n_knots", _I),
        ("knots", _DP),
        ("coefs", _DP),
        ("first", _D * 3),
        ("last", _D * 3),
        ("hold_end", _I),
    ]


class TdcrGeometry(ctypes.Structure):
    """``TdcrGeometry`` of blocks.h: the controller's kinematic model (mm, cos/sin of rad)."""

    _fields_ = [
        ("S", _D * NSEG),
        ("d", _D),
        ("hole_cos", _D * NQ),
        ("hole_sin", _D * NQ),
    ]


class TdcrControllerParams(ctypes.Structure):
    """``TdcrControllerParams`` of blocks.h: Kp, 1/s (scalar or row-major 3x3)."""

    _fields_ = [("kp_scalar", _I), ("kp", _D * 9)]


class TdcrIkParams(ctypes.Structure):
    """``TdcrIkParams`` of blocks.h: k0 (1/s), psi0 (rad), damping (mm), objective."""

    _fields_ = [
        ("k0", _D),
        ("psi0", _D * NPSI),
        ("damping", _D),
        ("objective", _I),
    ]


class TdcrMotorParams(ctypes.Structure):
    """``TdcrMotorParams`` of blocks.h: motor limits, disturbance, hold, saturation."""

    _fields_ = [
        ("omega_max", _D),
        ("pulley_radius", _D),
        ("has_disturbance", _I),
        ("dist_amplitude", _D * NSEG),
        ("dist_weights", _D * NQ),
        ("dist_frequency", _D),
        ("dist_phase", _D),
        ("compensation", _D),
        ("hold", _I),
        ("saturation", _I),
        ("lo", _D * NQ),
        ("hi", _D * NQ),
    ]


class TdcrParams(ctypes.Structure):
    """``TdcrParams`` of model.h: the plant's robot constants (mm, rad)."""

    _fields_ = [
        ("S", _D * NSEG),
        ("d", _D),
        ("gamma", _D * NQ),
        ("theta_max", _D),
        ("psi_s", _D * NPSI),
    ]


class TdcrModel(ctypes.Structure):
    """``TdcrModel`` of model.h: the plant's parameters, solve rows, limits and state."""

    _fields_ = [
        ("par", TdcrParams),
        ("solve", ((_D * M) * 2) * NSEG),
        ("lo", _D * NQ),
        ("hi", _D * NQ),
        ("q", _D * NQ),
        ("q_dot", _D * NQ),
        ("p", _D * 3),
        ("psi", _D * NPSI),
        ("past_limit", _I),
    ]


class TdcrOrientation(ctypes.Structure):
    """``TdcrOrientation`` of orientation.h: a desired orientation along a path."""

    _fields_ = [
        ("kind", _I),
        ("target", _D * 3),
        ("rotation0", _D * 9),
        ("rate", _D),
        ("directions", TdcrTrajectory),
    ]


class TdcrTaskParams(ctypes.Structure):
    """``TdcrTaskParams`` of orientation.h: task, Ko (1/s), weight (mm/rad), damping (mm)."""

    _fields_ = [
        ("task", _I),
        ("ko_scalar", _I),
        ("ko", _D * 9),
        ("orientation_weight", _D),
        ("adaptive_damping", _D),
    ]


# Every mirrored struct by its C name (the layout test walks this).
STRUCTS = {
    cls.__name__: cls
    for cls in (
        TdcrTrajectory,
        TdcrGeometry,
        TdcrControllerParams,
        TdcrIkParams,
        TdcrMotorParams,
        TdcrParams,
        TdcrModel,
        TdcrOrientation,
        TdcrTaskParams,
    )
}

# What runs the C code, for the messages of check_layout.
ENGINE = "the compiled code (engine='compiled')"

# The trajectory types the C code runs (exactly these types, no subclasses).
COMPILED_TRAJECTORIES = (Circle, Spiral, StaticPoint, WaypointTrajectory)


@functools.cache
def _paper_robot() -> Robot:
    return Robot()


def _params(params: dict, robot: Robot | None = None) -> dict:
    """``params`` with the defaults filled in, checked as :func:`validate_params` does."""
    full = {**loop_parameters(), **params}
    return validate_params(full, robot if robot is not None else _paper_robot())


def geometry(robot: Robot) -> TdcrGeometry:
    """The controller's kinematic model of ``robot`` (the loop's ``model_robot``).

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons.

    Returns
    -------
    TdcrGeometry
        Arc lengths (mm), hole radius (mm) and ``Robot.hole_directions`` (the very
        cosines and sines the Python tendon map uses).
    """
    check_layout(robot, needs=ENGINE)
    g = TdcrGeometry()
    g.S[:] = robot.segment_lengths
    g.d = robot.d
    cs = [pair for row in robot.hole_directions for pair in row]
    g.hole_cos[:] = [c for c, _ in cs]
    g.hole_sin[:] = [s for _, s in cs]
    return g


def controller_params(params: dict) -> TdcrControllerParams:
    """Kp of a loop's parameters (``kp``: a float or a 3x3 matrix, 1/s).

    Parameters
    ----------
    params : dict
        The loop's parameters (``sys.params``); missing names take their defaults.

    Returns
    -------
    TdcrControllerParams
    """
    kp = np.asarray(_params({"kp": params.get("kp", loop_parameters()["kp"])})["kp"], float)
    c = TdcrControllerParams()
    if kp.ndim == 0:
        c.kp_scalar = 1
        c.kp[0] = float(kp)
    else:
        c.kp_scalar = 0
        c.kp[:] = kp.reshape(9).tolist()
    return c


def ik_params(params: dict, robot: Robot) -> TdcrIkParams:
    """The IK's parameters: k0 (1/s), psi0 (rad; None = straight), damping (mm), objective.

    Parameters
    ----------
    params : dict
        The loop's parameters (``sys.params``); missing names take their defaults.
    robot : Robot
        The controller's model (sizes psi0).

    Returns
    -------
    TdcrIkParams
    """
    check_layout(robot, "model_robot", ENGINE)
    p = _params(params, robot)
    ik = TdcrIkParams()
    ik.k0 = p["k0"]
    ik.psi0[:] = [0.0] * NPSI if p["psi0"] is None else [float(x) for x in p["psi0"]]
    ik.damping = p["damping"]
    ik.objective = OBJECTIVES[p["objective"]]
    return ik


def motor_params(params: dict, robot: Robot) -> TdcrMotorParams:
    """The motor's parameters, with the length limits of the plant's ``robot`` (eq. 16).

    Parameters
    ----------
    params : dict
        The loop's parameters (``sys.params``); missing names take their defaults.
        ``dist_amplitude`` None is no disturbance, ``dist_weights`` None all 1.
    robot : Robot
        The plant's robot (its ``tendon_limits()``, mm).

    Returns
    -------
    TdcrMotorParams
    """
    check_layout(robot, needs=ENGINE)
    p = _params(params, robot)
    mp = TdcrMotorParams()
    mp.omega_max = p["omega_max"]
    mp.pulley_radius = p["pulley_radius"]
    amp = p["dist_amplitude"]
    mp.has_disturbance = 0 if amp is None else 1
    mp.dist_amplitude[:] = [0.0] * NSEG if amp is None else [float(a) for a in amp]
    w = p["dist_weights"]
    mp.dist_weights[:] = [1.0] * NQ if w is None else [float(x) for row in w for x in row]
    mp.dist_frequency = p["dist_frequency"]
    mp.dist_phase = p["dist_phase"]
    mp.compensation = p["compensation"]
    mp.hold = 1 if p["hold"] else 0
    mp.saturation = SAT[p["saturation"]]
    lo, hi = robot.tendon_limits()
    mp.lo[:] = lo.tolist()
    mp.hi[:] = hi.tolist()
    return mp


def trajectory(traj) -> TdcrTrajectory:
    """The C form of a built-in trajectory.

    For a :class:`~tdcr_sys.scenarios.WaypointTrajectory` the struct points
    into arrays of knots and scipy's spline coefficients that it keeps
    alive itself (attribute ``arrays``): hold on to the struct while C
    uses it.

    Parameters
    ----------
    traj : Circle, Spiral, StaticPoint or WaypointTrajectory
        The path (mm, s).

    Returns
    -------
    TdcrTrajectory

    Raises
    ------
    ParameterError
        For any other trajectory (a Python callable, a user class).
    """
    tr = TdcrTrajectory()
    kind = type(traj)
    if kind is Circle:
        tr.kind = TRAJ_CIRCLE
        tr.radius, tr.period, tr.z = traj.radius, traj.period, traj.z
    elif kind is Spiral:
        tr.kind = TRAJ_SPIRAL
        tr.radius, tr.period, tr.z, tr.drop = traj.radius, traj.period, traj.z0, traj.drop
    elif kind is StaticPoint:
        tr.kind = TRAJ_POINT
        tr.point[:] = [float(x) for x in traj.point]
    elif kind is WaypointTrajectory:
        spline = traj._spline
        knots = np.ascontiguousarray(spline.x, dtype=np.float64)
        coefs = np.ascontiguousarray(spline.c, dtype=np.float64)
        if coefs.shape != (4, knots.size - 1, 3):
            raise ParameterError(
                f"waypoint spline has coefficients of shape {coefs.shape}, "
                f"expected (4, {knots.size - 1}, 3)",
                name="trajectory",
                value=traj,
            )
        tr.kind = TRAJ_SPLINE
        tr.n_knots = knots.size
        tr.knots = knots.ctypes.data_as(_DP)
        tr.coefs = coefs.ctypes.data_as(_DP)
        tr.first[:] = [float(x) for x in traj.points[0]]
        tr.last[:] = [float(x) for x in traj.points[-1]]
        tr.hold_end = 1 if traj.end == "hold" else 0
        tr.arrays = (knots, coefs)  # the struct points into them
    else:
        names = ", ".join(t.__name__ for t in COMPILED_TRAJECTORIES)
        raise ParameterError(
            f"the compiled code runs the built-in trajectories ({names}); "
            f"this {kind.__name__} (e.g. a Python callable) needs engine='fast'",
            name="trajectory",
            value=traj,
            allowed=names,
        )
    return tr


def plant_params(robot: Robot, psi_s=None) -> TdcrParams:
    """The plant's ``TdcrParams`` of ``robot`` (as the plant FMU's parameters).

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons.
    psi_s : array_like, shape (6,), optional
        Initial configuration, rad (default straight).
    """
    check_layout(robot, needs=ENGINE)
    par = TdcrParams()
    par.S[:] = robot.segment_lengths
    par.d = robot.d
    par.gamma[:] = robot.gamma.ravel().tolist()
    par.theta_max = robot.theta_max
    par.psi_s[:] = [0.0] * NPSI if psi_s is None else [float(x) for x in psi_s]
    return par


def plant_model(robot: Robot, psi_s=None) -> TdcrModel:
    """The plant's ``TdcrModel`` of ``robot`` with Python's numbers, at ``psi_s``.

    The solve rows are ``Robot.inverse_rows`` (numpy's pinv, the numbers
    :meth:`Robot.config_from_tendons_list` uses), the limits
    ``Robot.tendon_limits()``; the state ``q`` is the tendon map of
    ``psi_s`` and ``p``, ``psi`` its outputs (all by the Python code).

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons.
    psi_s : array_like, shape (6,), optional
        Initial configuration, rad (default straight).
    """
    m = TdcrModel()
    m.par = plant_params(robot, psi_s)
    for k, rows in enumerate(robot.inverse_rows):
        for r, row in enumerate(rows):
            m.solve[k][r][:] = list(row)
    lo, hi = robot.tendon_limits()
    m.lo[:] = lo.tolist()
    m.hi[:] = hi.tolist()
    q = robot.tendon_lengths(list(m.par.psi_s)).tolist()
    psi = robot.config_from_tendons_list(q)
    m.q[:] = q
    m.psi[:] = psi
    m.p[:] = robot.tip(psi).tolist()
    m.past_limit = 0
    return m


def orientation(traj) -> TdcrOrientation:
    """The C form of an orientation trajectory's desired orientation (its path: :func:`trajectory`).

    For waypoint directions the struct holds the spline of the unit
    directions (:func:`trajectory` of it; attribute ``arrays`` keeps its
    arrays alive).

    Parameters
    ----------
    traj : PointAt, TurningPose or OrientedWaypoints with directions
        The orientation trajectory (:mod:`tdcr_sys.orientation_paths`).

    Returns
    -------
    TdcrOrientation

    Raises
    ------
    ParameterError
        For any other trajectory (quaternion waypoints, a user class).
    """
    from tdcr_sys.orientation_paths import OrientedWaypoints, PointAt, TurningPose

    o = TdcrOrientation()
    kind = type(traj)
    if kind is PointAt:
        o.kind = ORIENT_POINT_AT
        o.target[:] = [float(x) for x in traj.target]
    elif kind is TurningPose:
        o.kind = ORIENT_TURNING
        o.rotation0[:] = [float(x) for row in traj.rotation0 for x in row]
        o.rate = traj.rate
    elif kind is OrientedWaypoints and traj.directions is not None:
        o.kind = ORIENT_DIRECTIONS
        spline = trajectory(traj._spline)
        o.directions = spline  # (a copy of the struct: ctypes copies nested structs)
        o.arrays = spline.arrays  # the copy points into them
    else:
        raise ParameterError(
            "the compiled code runs the orientations PointAt, TurningPose and waypoint "
            f"directions; this {kind.__name__} (e.g. quaternion waypoints) needs engine='fast'",
            name="trajectory",
            value=traj,
        )
    return o


def task_params(params: dict, task: str, robot: Robot) -> TdcrTaskParams:
    """The orientation tasks' parameters: task, Ko (1/s), weight (mm/rad), adaptive damping (mm).

    Parameters
    ----------
    params : dict
        Task parameters (:data:`tdcr_sys.parameters.TASK_PARAMS`); missing
        names take their defaults, other names are ignored.
    task : str
        One of :data:`tdcr_sys.parameters.TASKS`.
    robot : Robot
        The controller's model (its total length is the weight's default).

    Returns
    -------
    TdcrTaskParams
    """
    check_layout(robot, "model_robot", ENGINE)
    names = task_parameters()
    p = validate_task_params({**names, **{k: v for k, v in params.items() if k in names}})
    p = validate_task_params({**p, "task": task})
    tp = TdcrTaskParams()
    tp.task = TASK_CODES[task]
    ko = np.asarray(p["ko"], dtype=float)
    tp.ko_scalar = 1 if ko.ndim == 0 else 0
    tp.ko[:] = [float(ko)] + [0.0] * 8 if ko.ndim == 0 else ko.reshape(9).tolist()
    weight = p["orientation_weight"]
    tp.orientation_weight = robot.total_length if weight is None else weight
    tp.adaptive_damping = p["adaptive_damping"]
    return tp
