"""The loop's parameters: their names, defaults, allowed values and the one check.

The blocks read these names from python-control's ``params``; the loop, the
stability analysis, the studies and the command line all accept exactly
these names, checked by :func:`validate_params` (python-control itself
silently ignores a misspelled key).  This module imports no python-control,
so that parsers and study files can be checked without loading it.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import ROBOT_FIELDS, Robot
from tdcr_sys.validation import check_array, check_bool, check_choice, check_names, check_number

__all__ = [
    "MAX_STEPS",
    "MAX_STEPS_IN_MEMORY",
    "check_run_length",
    "ENGINES",
    "SOLVERS",
    "BLOCK_PARAMS",
    "IK_OBJECTIVES",
    "SATURATIONS",
    "TASKS",
    "TASK_PARAMS",
    "loop_parameters",
    "task_parameters",
    "parameter_names",
    "orientation_task",
    "validate_params",
    "validate_task_params",
    "split_params",
    "MIN_DAMPING",
]

# How a run is stepped (tdcr_sys.loop.runner.run): the signal-flow evaluator,
# python-control's input_output_response (the reference), the loop in C;
# the loop's own fixed steps, or LSODA on the continuous loop.
ENGINES = ("fast", "control", "compiled")
SOLVERS = ("fixed", "adaptive")

# Longest run, in steps (about 11 h at the paper's 1 ms).  Memory no longer
# grows with the steps when the kept copy is bounded (max_points), so the
# bound is the computing time: about 0.5 ms a step, some 6 hours of it.
MAX_STEPS = 40_000_000

# Longest run that keeps every step in memory (about 560 B a step: 60
# outputs and 9 states as float64, ~2.2 GB at this bound); also the bound of
# the adaptive solver and of engine="control", which hold the whole run.
MAX_STEPS_IN_MEMORY = 4_000_000

# Defaults of every numeric parameter, per block (units: kp, k0 1/s; psi0 rad;
# damping mm; omega_max rad/s; pulley_radius mm; dist_amplitude mm/s;
# dist_frequency rad/s; dist_phase rad; compensation 0..1).
BLOCK_PARAMS = {
    "controller": {"kp": 30.0},
    "ik": {"k0": 1.0, "psi0": None, "damping": 0.0, "objective": "paper"},
    "motor": {
        "omega_max": 0.5,
        "pulley_radius": 10.0,
        "dist_amplitude": None,
        "dist_weights": None,
        "dist_frequency": 2.0 * math.pi / 30.0,
        "dist_phase": 0.0,
        "compensation": 1.0,
        "hold": True,
        "saturation": "clip",
    },
}

# Null-space objectives of the IK: the paper's (psi0 - psi), or the smooth
# pull on the bending angles only.
IK_OBJECTIVES = ("paper", "min-bending")
# Motor saturation: clip each motor (the paper), or scale all by one factor.
SATURATIONS = ("clip", "scale")

# What the loop controls (docs/model.md, "Orientation tasks"): the tip
# position (the paper's), position and tip direction, or the full tip pose.
TASKS = ("position", "pointing", "pose")

# Parameters of the orientation tasks, per block, with their defaults (units:
# ko 1/s; orientation_weight mm/rad, None = the controller model's total
# length; adaptive_damping mm).  The position task uses none of them: they
# are kept out of BLOCK_PARAMS, whose every name a position run records, so
# that a position run's parameters and results stay those of the paper's
# loop; a loop of an orientation task has them beside BLOCK_PARAMS'
# (loop_parameters(task)).
TASK_PARAMS = {
    "controller": {"ko": 30.0},
    "ik": {"orientation_weight": None, "adaptive_damping": 5.0},
}

# Smallest positive damping, mm.  The damped solve takes lambda^2: below
# 1e-100 mm it is below 1e-200, where a zero row of J (the straight pose)
# meets w / lambda^2 and the solve overflows (1e-162 .. 1e-155 mm) or
# divides by zero (lambda^2 = 0 below about 1e-162 mm).  No physical damping
# is that small; 0 is the undamped solve.  fmu/blocks.h holds the same bound.
MIN_DAMPING = 1e-100

# Scalar parameters: (lower bound, bound excluded, unit).
_SCALARS = {
    "k0": (0.0, False, "1/s"),
    "damping": (0.0, False, "mm"),
    "omega_max": (0.0, True, "rad/s"),
    "pulley_radius": (0.0, True, "mm"),
    "dist_frequency": (None, False, "rad/s"),
    "dist_phase": (None, False, "rad"),
}


def loop_parameters(task: str = TASKS[0]) -> dict:
    """The block parameters of a loop of ``task`` with their defaults.

    Parameters
    ----------
    task : str, optional
        One of :data:`TASKS`: ``"position"`` (default) has the names of
        ``BLOCK_PARAMS``; an orientation task has those of ``TASK_PARAMS``
        too (not ``task`` itself, which is the loop's structure).

    Returns
    -------
    dict
        A merged copy.
    """
    out = {}
    for values in BLOCK_PARAMS.values():
        out.update(values)
    if orientation_task(task):
        for values in TASK_PARAMS.values():
            out.update(values)
    return out


def orientation_task(task) -> bool:
    """Whether ``task`` (checked: one of :data:`TASKS`) controls an orientation.

    Parameters
    ----------
    task : str
        What the loop controls.
    """
    check_choice("task", task, TASKS)
    return task != TASKS[0]


def parameter_names() -> dict:
    """Every name the loop accepts as a parameter, with its default.

    The block parameters of every task and ``task`` itself (``"position"``):
    what a study file, the command line and :func:`validate_params` accept.
    """
    return {**loop_parameters(TASKS[1]), "task": TASKS[0]}


def task_parameters() -> dict:
    """The orientation tasks' parameter names with their defaults, and ``task`` (``"position"``)."""
    out = {"task": TASKS[0]}
    for values in TASK_PARAMS.values():
        out.update(values)
    return out


def _gain(value, name: str = "kp"):
    kp = check_array(name, value, shapes=((), (3, 3)), what="scalar or 3x3 gain, 1/s")
    if kp.ndim == 0:
        if kp < 0:
            raise ParameterError(
                f"{name} must be >= 0 (1/s), got {value!r}", name=name, value=value, allowed=">= 0"
            )
        return float(kp)
    # e' = -Kp e decays (or holds) only if x^T Kp x >= 0 for every x: the
    # symmetric part must be positive semidefinite
    sym = 0.5 * (kp + kp.T)
    lowest = float(np.linalg.eigvalsh(sym).min())
    if lowest < -1e-12 * max(1.0, float(np.abs(sym).max())):
        raise ParameterError(
            f"{name} must be positive semidefinite (its symmetric part's eigenvalues >= 0, 1/s); "
            f"the smallest is {lowest:.6g}: got {value!r}",
            name=name,
            value=value,
            allowed="positive semidefinite",
        )
    return kp.tolist()


def _per_segment(name: str, value, robot: Robot, what: str) -> list:
    arr = check_array(name, value, (robot.n_segments,), shapes=((),), what=what)
    return np.broadcast_to(arr, (robot.n_segments,)).tolist()


def _weights(value, robot: Robot) -> list:
    m = robot.tendons_per_segment
    shape = (robot.n_segments, m)
    w = check_array("dist_weights", value, shape, shapes=((m,),), what="weight per tendon")
    return np.broadcast_to(w, shape).tolist()


def validate_params(params: dict, robot: Robot) -> dict:
    """Check block parameter names and values; return a normalised copy.

    Parameters
    ----------
    params : dict
        Block parameters (names and defaults in :data:`BLOCK_PARAMS`), and
        the orientation tasks' (``task`` and :data:`TASK_PARAMS`, checked by
        :func:`validate_task_params`).
    robot : Robot
        Gives the sizes of psi0, amplitudes and weights.

    Raises
    ------
    ParameterError
        For an unknown name or a value outside its allowed range.
    """
    check_names("parameter", params, parameter_names())
    task_names = task_parameters()
    out = dict(params)
    out.update(validate_task_params({k: v for k, v in params.items() if k in task_names}))
    if "kp" in out:
        out["kp"] = _gain(out["kp"])
    for name, (lo, lo_open, unit) in _SCALARS.items():
        if name in out:
            out[name] = check_number(name, out[name], lo, lo_open=lo_open, unit=unit)
    if out.get("damping", 0.0) != 0.0 and out["damping"] < MIN_DAMPING:
        raise ParameterError(
            f"damping must be 0 (no damping) or >= {MIN_DAMPING:g} mm (smaller values "
            f"underflow when squared), got {params['damping']!r}",
            name="damping",
            value=params["damping"],
            allowed=f"0 or >= {MIN_DAMPING:g} mm",
        )
    if "compensation" in out:
        out["compensation"] = check_number("compensation", out["compensation"], 0.0, 1.0)
    if "objective" in out:
        check_choice("objective", out["objective"], IK_OBJECTIVES)
    if "saturation" in out:
        check_choice("saturation", out["saturation"], SATURATIONS)
    if "hold" in out:
        out["hold"] = check_bool("hold", out["hold"])
    if out.get("psi0") is not None:
        what = "null-space target configuration, rad"
        out["psi0"] = check_array("psi0", out["psi0"], (robot.n_config,), what=what).tolist()
    if out.get("dist_amplitude") is not None:
        out["dist_amplitude"] = _per_segment(
            "dist_amplitude", out["dist_amplitude"], robot, "amplitude per segment, mm/s"
        )
    if out.get("dist_weights") is not None:
        out["dist_weights"] = _weights(out["dist_weights"], robot)
    return out


def validate_task_params(params: dict) -> dict:
    """Check the orientation tasks' parameter names and values; return a normalised copy.

    Parameters
    ----------
    params : dict
        Any of ``task`` (one of :data:`TASKS`), ``ko`` (scalar or 3x3 gain,
        1/s, as ``kp``), ``orientation_weight`` (mm/rad, > 0, or None) and
        ``adaptive_damping`` (mm, >= 0); names and defaults in
        :data:`TASK_PARAMS`.

    Raises
    ------
    ParameterError
        For an unknown name or a value outside its allowed range.
    """
    check_names("task parameter", params, task_parameters())
    out = dict(params)
    if "task" in out:
        check_choice("task", out["task"], TASKS)
    if "ko" in out:
        out["ko"] = _gain(out["ko"], "ko")
    if out.get("orientation_weight") is not None:
        out["orientation_weight"] = check_number(
            "orientation_weight", out["orientation_weight"], 0.0, lo_open=True, unit="mm/rad"
        )
    if "adaptive_damping" in out:
        out["adaptive_damping"] = check_number(
            "adaptive_damping", out["adaptive_damping"], 0.0, unit="mm"
        )
    return out


def split_params(params: dict) -> tuple[dict, dict]:
    """Split keyword parameters into robot fields and block parameters.

    Parameters
    ----------
    params : dict
        Keyword parameters of :func:`tdcr_sys.loop.closed_loop` and friends.

    Returns
    -------
    (dict, dict)
        The :class:`tdcr_sys.robot.Robot` fields, and the rest.
    """
    robot_kw = {k: v for k, v in params.items() if k in ROBOT_FIELDS}
    rest = {k: v for k, v in params.items() if k not in ROBOT_FIELDS}
    return robot_kw, rest


def check_run_length(dt, duration, solver, source: str = "", limit: int = MAX_STEPS) -> int:
    """The number of steps of a run, once ``dt`` and ``duration`` are known to make one.

    Parameters
    ----------
    dt : float
        Step (fixed solver) or output grid (adaptive solver), s (> 0).
    duration : float
        Run length, s (> 0, a whole multiple of ``dt``).
    solver : {"fixed", "adaptive"}
        The solver (checked).
    source : str, optional
        Where the duration came from, appended to its messages.
    limit : int, optional
        Most steps allowed (:data:`MAX_STEPS`, or :data:`MAX_STEPS_IN_MEMORY`
        for a run kept whole in memory).

    Returns
    -------
    int
        ``duration / dt``.

    Raises
    ------
    ParameterError
        Saying which bound a value breaks and what to do instead.
    """
    dt = check_number("dt", dt, 0.0, lo_open=True, unit="s")
    try:
        duration = check_number("duration", duration, 0.0, lo_open=True, unit="s")
    except ParameterError as exc:
        raise ParameterError(f"{exc}{source}", name="duration", value=duration) from None
    ratio = duration / dt
    if not ratio <= limit:
        why = (
            "with every step kept in memory (max_points=None, the adaptive solver or "
            "engine='control'); stream the run to disk with a bounded copy "
            "(simulate(..., stream=..., max_points=...), or the CLI), use a larger dt, "
            "or split the run"
            if limit < MAX_STEPS
            else "use a larger dt, or split the run into shorter runs, each started "
            "from the last one's configuration (psi_s)"
        )
        # every digit up to 1e15 ("40,000,001", not "4e+07", which reads as allowed)
        count = f"{ratio:,.3f}".rstrip("0").rstrip(".") if ratio < 1e15 else f"{ratio:.3g}"
        raise ParameterError(
            f"duration / dt = {duration:.12g} s / {dt:.12g} s = {count} steps; at most "
            f"{limit:,} steps are allowed in one run ({limit * dt:g} s at this dt): {why}",
            name="duration",
            value=duration,
            allowed=f"duration / dt <= {limit}",
        )
    steps = round(ratio)
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(
            f"duration must be a whole multiple of dt: {duration} s / {dt} s = {duration / dt}"
            f"{source}",
            name="duration",
            value=duration,
        )
    check_choice("solver", solver, SOLVERS)
    return steps
