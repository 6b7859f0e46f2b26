"""The controller FMU of an orientation task: its variables after the position task's, their starts.

A controller FMU built for ``task="pointing"`` or ``"pose"``
(:func:`tdcr_sys.fmi.build.build_controller_fmu`) has the position task's
variables (:mod:`tdcr_sys.fmi.controller_description`) and then these, in
value-reference order (``fmu/controller.h``, ``CVR_ROT`` ..): the measured
tip rotation ``rot[0..8]`` in (row-major, as the plant's ``rot``), the
orientation error ``e_o[0..2]`` out, the orientation gain ``ko`` (or
``ko_matrix`` with ``use_ko_matrix``), ``orientation_weight``,
``adaptive_damping``, the desired orientation (``orientation`` 0: the tip
points at ``pointing_target``, :class:`~tdcr_sys.orientation_paths.PointAt`;
1: the frame ``rotation0`` turning at ``rate`` about the base z axis,
:class:`~tdcr_sys.orientation_paths.TurningPose`), the ``task`` it is built
for, and last the desired orientation's output ``dir_d[0..2]`` (pointing)
or ``rot_d[0..8]`` (pose).  The position task's FMU has none of them: its
variables, description and sources' behaviour stay as they were.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import TASKS
from tdcr_sys.robot import Robot

__all__ = [
    "TASK_INCLUDED_FILES",
    "ORIENTATION_CODES",
    "task_blocks",
    "task_starts",
    "task_of",
    "rotation_dependencies",
]

# shipped in an orientation task's controller FMU too (included by controller.c)
TASK_INCLUDED_FILES = ("controller_task.c", "orientation.c", "orientation.h")
# Integer parameter "orientation": these desired orientations, in this order
ORIENTATION_CODES = ("point-at", "turning")


@dataclass(frozen=True)
class _CBlock:
    """One vector of controller FMU variables (consecutive value references)."""

    macro: str  # suffix of the CVR_* macro in fmu/controller.h
    base: str
    size: int
    causality: str
    type: str  # "Real", "Integer" or "Boolean" (FMI 3: Float64, Int32, Boolean)
    unit: str | None
    description: str
    bounds: tuple[int, int] | None = None  # Integer min, max


def task_blocks(task: str) -> tuple:
    """The variables an orientation task's controller FMU has after the position task's.

    Parameters
    ----------
    task : str
        One of :data:`tdcr_sys.parameters.TASKS` (none for ``"position"``).

    Returns
    -------
    tuple of _CBlock
    """
    if task == TASKS[0]:
        return ()
    code = TASKS.index(task)
    pointing = task == "pointing"
    desired = (
        _CBlock("DESIRED", "dir_d", 3, "output", "Real", None, "desired tip direction, unit")
        if pointing
        else _CBlock("DESIRED", "rot_d", 9, "output", "Real", None, "desired tip frame, row-major")
    )
    return (
        _CBlock("ROT", "rot", 9, "input", "Real", None, "measured tip rotation, row-major"),
        _CBlock("E_O", "e_o", 3, "output", "Real", "rad", "orientation error"),
        _CBlock("KO", "ko", 1, "parameter", "Real", "1/s", "scalar gain Ko = ko I"),
        _CBlock("KO_MATRIX", "ko_matrix", 9, "parameter", "Real", "1/s", "gain Ko, row-major"),
        _CBlock(
            "ORIENTATION_WEIGHT",
            "orientation_weight",
            1,
            "parameter",
            "Real",
            "mm/rad",
            "length weighting the orientation rows of the task Jacobian",
        ),
        _CBlock(
            "ADAPTIVE_DAMPING",
            "adaptive_damping",
            1,
            "parameter",
            "Real",
            "mm",
            "largest damping of the IK near singularities",
        ),
        _CBlock(
            "POINTING_TARGET",
            "pointing_target",
            3,
            "parameter",
            "Real",
            "mm",
            "orientation 0: the point the tip points at",
        ),
        _CBlock(
            "ROTATION0", "rotation0", 9, "parameter", "Real", None, "orientation 1: frame at t = 0"
        ),
        _CBlock(
            "RATE", "rate", 1, "parameter", "Real", "rad/s", "orientation 1: turning rate about z"
        ),
        _CBlock(
            "TASK",
            "task",
            1,
            "parameter",
            "Integer",
            None,
            f"the task this FMU is built for: {code} ({task})",
            (code, code),
        ),
        _CBlock(
            "ORIENTATION",
            "orientation",
            1,
            "parameter",
            "Integer",
            None,
            "desired orientation: 0 point at pointing_target, 1 rotation0 turning at rate",
            (0, 1),
        ),
        _CBlock(
            "USE_KO_MATRIX",
            "use_ko_matrix",
            1,
            "parameter",
            "Boolean",
            None,
            "true: Ko = ko_matrix, false: Ko = ko I",
        ),
        desired,
    )


def task_of(starts: dict) -> str:
    """The task of a controller FMU's start values (:func:`task_starts` sets ``task``).

    Parameters
    ----------
    starts : dict
        Start value by variable name.
    """
    return TASKS[int(starts.get("task", 0))]


def rotation_dependencies(task: str) -> list[int]:
    """The entries of ``rot`` an orientation task's outputs depend on (row-major indices).

    Pointing compares the tip direction, the third column (``rot[2]``,
    ``rot[5]``, ``rot[8]``); the pose the whole frame.

    Parameters
    ----------
    task : str
        ``"pointing"`` or ``"pose"``.
    """
    return [2, 5, 8] if task == "pointing" else list(range(9))


def _gain_starts(name: str, value, default: float) -> dict:
    """``name``, ``name_matrix[0..8]`` and ``use_name_matrix`` of a scalar or 3x3 gain."""
    out = {}
    if isinstance(value, float):
        out[name], out[f"use_{name}_matrix"] = value, False
        matrix = [value if i % 4 == 0 else 0.0 for i in range(9)]
    else:
        out[name], out[f"use_{name}_matrix"] = default, True
        matrix = [float(x) for row in value for x in row]
    for i, v in enumerate(matrix):
        out[f"{name}_matrix[{i}]"] = v
    return out


def task_starts(task: str, trajectory, full: dict, robot: Robot) -> dict:
    """The start values of an orientation task's variables for a loop's settings.

    Parameters
    ----------
    task : {"pointing", "pose"}
        The task.
    trajectory : PointAt or TurningPose
        The desired orientation (:mod:`tdcr_sys.orientation_paths`).
    full : dict
        The loop's checked parameters (``ko``, ``orientation_weight``,
        ``adaptive_damping``).
    robot : Robot
        The controller's robot (its length is the weight's default).

    Returns
    -------
    dict
        Start value by variable name (``rot``: the straight robot's, the identity).

    Raises
    ------
    ParameterError
        For a desired orientation the FMU has no parameters of.
    """
    from tdcr_sys.orientation_paths import DEFAULT_POINTING_TARGET, PointAt, TurningPose
    from tdcr_sys.parameters import TASK_PARAMS

    s = {f"rot[{i}]": float(v) for i, v in enumerate(np.eye(3).ravel())}
    s.update(_gain_starts("ko", full["ko"], TASK_PARAMS["controller"]["ko"]))
    weight = full["orientation_weight"]
    s["orientation_weight"] = float(robot.total_length if weight is None else weight)
    s["adaptive_damping"] = float(full["adaptive_damping"])
    target, rotation0, rate = DEFAULT_POINTING_TARGET, np.eye(3), 0.0
    kind = type(trajectory)
    if kind is PointAt:
        orientation, target = 0, trajectory.target
    elif kind is TurningPose:
        orientation, rotation0, rate = 1, np.asarray(trajectory.rotation0), trajectory.rate
    else:
        raise ParameterError(
            f"the controller FMU of task {task!r} needs a desired orientation, PointAt or "
            f"TurningPose (the scenarios pointing-circle, pose-circle); got {kind.__name__} "
            "(CSV waypoint orientations run in the Python loop only)",
            name="trajectory",
            value=trajectory,
            allowed=("PointAt", "TurningPose"),
        )
    for i, v in enumerate(target):
        s[f"pointing_target[{i}]"] = float(v)
    for i, v in enumerate(np.asarray(rotation0, dtype=float).ravel()):
        s[f"rotation0[{i}]"] = float(v)
    s["rate"] = float(rate)
    s["task"] = TASKS.index(task)
    s["orientation"] = orientation
    return s
