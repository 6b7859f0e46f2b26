"""The controller FMU's interface: variable layout, start values, model descriptions, C header.

Pure functions of a loop's settings (:func:`controller_start_values`), for
FMI 2.0 (the default) and FMI 3.0; :func:`tdcr_sys.fmi.build.build_controller_fmu`
writes their texts into the FMU and compiles it.  Both versions take names,
value references and causalities from one layout (``fmu/controller.h``,
``CVR_*``): Real variables first, then Integer (FMI 3: Int32), then Boolean,
and in FMI 3 the independent variable ``time`` after them
(:data:`CONTROLLER_TIME_VALUE_REFERENCE`).  The controller has no state;
its outputs depend on the time and directly on its inputs.
"""

from __future__ import annotations

import re
from pathlib import Path
from xml.sax.saxutils import quoteattr

from tdcr_sys.csources import check_layout
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi.controller_tasks import (
    TASK_INCLUDED_FILES,
    _CBlock,
    rotation_dependencies,
    task_blocks,
    task_of,
    task_starts,
)
from tdcr_sys.fmi.description import (
    _UNIT_LINES,
    FMI_VERSIONS,
    MODEL_IDENTIFIER,
    _guid,
    _num,
    interface_lines,
    render_build_description,
)
from tdcr_sys.robot import Robot
from tdcr_sys.validation import check_choice

__all__ = [
    "CONTROLLER_IDENTIFIER",
    "CONTROLLER_INCLUDED_FILES",
    "CONTROLLER_INPUT_NAMES",
    "CONTROLLER_OUTPUT_NAMES",
    "CONTROLLER_PARAMETER_NAMES",
    "CONTROLLER_TIME_VALUE_REFERENCE",
    "MAX_WAYPOINTS",
    "MAX_FILE_WAYPOINTS",
    "WAYPOINT_FILE",
    "TRAJECTORY_KINDS",
    "OBJECTIVE_CODES",
    "SATURATION_CODES",
    "END_CODES",
    "check_controller_c_layout",
    "controller_names",
    "controller_included_files",
    "controller_start_values",
    "render_controller_model_description",
    "render_controller_config_header",
    "render_controller_build_description",
]

#
# The controller FMU (fmu/controller.c) has its own variable layout, in
# value-reference order: Real variables, then Integer, then Boolean
# (fmu/controller.h, CVR_* macros).  Its parameters' start values are the
# settings it is built with (:func:`controller_start_values`).

CONTROLLER_IDENTIFIER = "tdcr_controller"
# shipped in the controller FMU's sources/, included by the glue, not compiled
CONTROLLER_INCLUDED_FILES = (
    "controller.c",
    "controller.h",
    "blocks.c",
    "blocks.h",
    "kinematics.c",
    "model.h",
    "fp_exact.h",
)
MAX_WAYPOINTS = 32  # waypoint_t/x/y/z[0..31] (fmu/controller.h TDCR_MAX_WAYPOINTS)
MAX_FILE_WAYPOINTS = 4096  # rows of resources/waypoints.csv (TDCR_MAX_FILE_WAYPOINTS)
WAYPOINT_FILE = "waypoints.csv"  # in the FMU's resources/
# Integer parameter "trajectory": these kinds, in this order
TRAJECTORY_KINDS = ("circle", "spiral", "point", "waypoints", "waypoint-file")
# Integer parameters "objective", "saturation", "trajectory_end": index in these
OBJECTIVE_CODES = ("paper", "min-bending")
SATURATION_CODES = ("clip", "scale")
END_CODES = ("error", "hold")


_CTRL = (
    _CBlock("P", "p", 3, "input", "Real", "mm", "measured tip position"),
    _CBlock("PSI", "psi", 6, "input", "Real", "rad", "measured configuration"),
    _CBlock("Q", "q", 9, "input", "Real", "mm", "measured tendon length"),
    _CBlock("Q_DOT", "q_dot", 9, "output", "Real", "mm/s", "tendon rate to the plant"),
    _CBlock("P_D", "p_d", 3, "output", "Real", "mm", "desired tip position"),
    _CBlock("E", "e", 3, "output", "Real", "mm", "tracking error p_d - p"),
    _CBlock("Q_DOT_CMD", "q_dot_cmd", 9, "output", "Real", "mm/s", "commanded tendon rate"),
    _CBlock("OMEGA", "omega", 9, "output", "Real", "rad/s", "motor speed"),
    _CBlock("HOLD", "hold", 9, "output", "Real", None, "1 where the motor holds, else 0"),
    _CBlock("KP", "kp", 1, "parameter", "Real", "1/s", "scalar gain Kp = kp I"),
    _CBlock("KP_MATRIX", "kp_matrix", 9, "parameter", "Real", "1/s", "gain Kp, row-major"),
    _CBlock("K0", "k0", 1, "parameter", "Real", "1/s", "null-space gain"),
    _CBlock("PSI0", "psi0", 6, "parameter", "Real", "rad", "null-space target"),
    _CBlock("DAMPING", "damping", 1, "parameter", "Real", "mm", "damped least squares lambda"),
    _CBlock("OMEGA_MAX", "omega_max", 1, "parameter", "Real", "rad/s", "motor speed limit"),
    _CBlock("PULLEY_RADIUS", "pulley_radius", 1, "parameter", "Real", "mm", "pulley radius"),
    _CBlock("DIST_AMPLITUDE", "dist_amplitude", 3, "parameter", "Real", "mm/s", "amplitude"),
    _CBlock("DIST_WEIGHTS", "dist_weights", 9, "parameter", "Real", None, "tendon weight"),
    _CBlock("DIST_FREQUENCY", "dist_frequency", 1, "parameter", "Real", "rad/s", "frequency"),
    _CBlock("DIST_PHASE", "dist_phase", 1, "parameter", "Real", "rad", "disturbance phase"),
    _CBlock("COMPENSATION", "compensation", 1, "parameter", "Real", None, "0..1 estimate"),
    _CBlock("S", "S", 3, "parameter", "Real", "mm", "segment arc length"),
    _CBlock("D", "d", 1, "parameter", "Real", "mm", "radius of the hole circle"),
    _CBlock("GAMMA", "gamma", 9, "parameter", "Real", "rad", "hole angle of tendon"),
    _CBlock("THETA_MAX", "theta_max", 1, "parameter", "Real", "rad", "bending limit"),
    _CBlock("RADIUS", "radius", 1, "parameter", "Real", "mm", "circle, spiral: radius"),
    _CBlock("PERIOD", "period", 1, "parameter", "Real", "s", "circle, spiral: period"),
    _CBlock("Z", "z", 1, "parameter", "Real", "mm", "circle: height; spiral: start z0"),
    _CBlock("DROP", "drop", 1, "parameter", "Real", "mm/rad", "spiral: height factor"),
    _CBlock("POINT", "point", 3, "parameter", "Real", "mm", "point: the target"),
    _CBlock("WAYPOINT_T", "waypoint_t", MAX_WAYPOINTS, "parameter", "Real", "s", "waypoint t"),
    _CBlock("WAYPOINT_X", "waypoint_x", MAX_WAYPOINTS, "parameter", "Real", "mm", "waypoint x"),
    _CBlock("WAYPOINT_Y", "waypoint_y", MAX_WAYPOINTS, "parameter", "Real", "mm", "waypoint y"),
    _CBlock("WAYPOINT_Z", "waypoint_z", MAX_WAYPOINTS, "parameter", "Real", "mm", "waypoint z"),
    _CBlock(
        "TRAJECTORY",
        "trajectory",
        1,
        "parameter",
        "Integer",
        None,
        "0 circle, 1 spiral, 2 point, 3 waypoint parameters, 4 resources/" + WAYPOINT_FILE,
        (0, 4),
    ),
    _CBlock(
        "TRAJECTORY_END",
        "trajectory_end",
        1,
        "parameter",
        "Integer",
        None,
        "after the last waypoint: 0 error, 1 hold",
        (0, 1),
    ),
    _CBlock(
        "N_WAYPOINTS",
        "n_waypoints",
        1,
        "parameter",
        "Integer",
        None,
        "waypoints used of waypoint_*",
        (0, MAX_WAYPOINTS),
    ),
    _CBlock(
        "OBJECTIVE",
        "objective",
        1,
        "parameter",
        "Integer",
        None,
        "null-space objective: 0 paper, 1 min-bending",
        (0, 1),
    ),
    _CBlock(
        "SATURATION",
        "saturation",
        1,
        "parameter",
        "Integer",
        None,
        "motor saturation: 0 clip, 1 scale",
        (0, 1),
    ),
    _CBlock(
        "HOLD_AT_LIMITS",
        "hold_at_limits",
        1,
        "parameter",
        "Boolean",
        None,
        "hold a tendon at its length limit",
    ),
    _CBlock(
        "USE_KP_MATRIX",
        "use_kp_matrix",
        1,
        "parameter",
        "Boolean",
        None,
        "true: Kp = kp_matrix, false: Kp = kp I",
    ),
)


def _cnames(block: _CBlock) -> list[str]:
    return [block.base] if block.size == 1 else [f"{block.base}[{i}]" for i in range(block.size)]


def _controller_layout(task: str = "position") -> list[tuple[str, int, _CBlock]]:
    """(name, value reference, block) of every controller variable, in value-reference order.

    An orientation task's variables follow the position task's
    (:func:`tdcr_sys.fmi.controller_tasks.task_blocks`).
    """
    out, vr = [], 0
    for block in _CTRL + task_blocks(task):
        for name in _cnames(block):
            out.append((name, vr, block))
            vr += 1
    return out


def controller_names(task: str = "position") -> tuple:
    """The input, output and parameter names of a task's controller FMU, in value-reference order.

    Parameters
    ----------
    task : str, optional
        One of :data:`tdcr_sys.parameters.TASKS`.

    Returns
    -------
    (tuple, tuple, tuple)
        Inputs, outputs, parameters; the FMI 3 time's value reference is
        the number of all variables.
    """
    layout = _controller_layout(task)
    return tuple(
        tuple(n for n, _, b in layout if b.causality == c) for c in ("input", "output", "parameter")
    )


def controller_included_files(task: str = "position") -> tuple:
    """The C files a task's controller FMU ships in ``sources/`` (included, not compiled).

    Parameters
    ----------
    task : str, optional
        One of :data:`tdcr_sys.parameters.TASKS`.
    """
    return CONTROLLER_INCLUDED_FILES + (() if task == "position" else TASK_INCLUDED_FILES)


CONTROLLER_INPUT_NAMES = tuple(n for n, _, b in _controller_layout() if b.causality == "input")
CONTROLLER_OUTPUT_NAMES = tuple(n for n, _, b in _controller_layout() if b.causality == "output")
CONTROLLER_PARAMETER_NAMES = tuple(
    n for n, _, b in _controller_layout() if b.causality == "parameter"
)
CONTROLLER_TIME_VALUE_REFERENCE = len(_controller_layout())
# tdcr_sys.parameters.TASKS by code (fmu/orientation.h TDCR_TASK_*)
TASKS_CODE = {"position": 0, "pointing": 1, "pose": 2}


def check_controller_c_layout(controller_h: Path) -> None:
    """Raise ``FmuError`` when ``controller.h``'s ``CVR_*`` macros disagree with the layout.

    Parameters
    ----------
    controller_h : Path
        The C header with one ``#define CVR_<NAME> <first vr>`` per variable
        vector and ``CVR_COUNT``.
    """
    text = controller_h.read_text()
    found = {
        m.group(1): int(m.group(2))
        for m in re.finditer(r"^#define\s+CVR_(\w+)\s+(\d+)", text, re.MULTILINE)
    }
    expected, vr = {}, 0
    for block in _CTRL:
        expected[block.macro] = vr
        vr += block.size
    expected["COUNT"] = vr
    # the orientation tasks' (the same value references for both: the one block
    # whose size differs, the desired orientation, is last)
    for block in task_blocks("pose"):
        expected[block.macro] = vr
        vr += block.size
    if found != expected:
        raise FmuError(
            f"value references in {controller_h.name} {found} differ from tdcr_sys.fmi's "
            f"{expected}; edit both together",
            function="build_controller_fmu",
            path=str(controller_h),
        )


def _trajectory_starts(trajectory, waypoint_file: bool) -> tuple[dict, str | None]:
    """The trajectory parameters of a built-in path, and the resource CSV text (or None)."""
    from tdcr_sys.scenarios import Circle, Spiral, StaticPoint, WaypointTrajectory

    circle = Circle()
    out = {
        "radius": circle.radius,
        "period": circle.period,
        "z": circle.z,
        "drop": Spiral().drop,
        "point": StaticPoint().point,
        "n_waypoints": 0,
        "waypoints": [],
        "trajectory_end": 0,
    }
    csv_text = None
    kind = type(trajectory)
    if kind is Circle:
        out.update(trajectory=0, radius=trajectory.radius, period=trajectory.period)
        out["z"] = trajectory.z
    elif kind is Spiral:
        out.update(trajectory=1, radius=trajectory.radius, period=trajectory.period)
        out.update(z=trajectory.z0, drop=trajectory.drop)
    elif kind is StaticPoint:
        out.update(trajectory=2, point=tuple(trajectory.point))
    elif kind is WaypointTrajectory:
        rows = [(t, *p) for t, p in zip(trajectory.times, trajectory.points)]
        out["trajectory_end"] = END_CODES.index(trajectory.end)
        if waypoint_file or len(rows) > MAX_WAYPOINTS:
            if len(rows) > MAX_FILE_WAYPOINTS:
                raise ParameterError(
                    f"the controller FMU takes at most {MAX_FILE_WAYPOINTS} waypoints, "
                    f"got {len(rows)}",
                    name="trajectory",
                    value=len(rows),
                    allowed=f"<= {MAX_FILE_WAYPOINTS} waypoints",
                )
            out["trajectory"] = 4
            csv_text = "t,x,y,z\n" + "".join(",".join(_num(v) for v in r) + "\n" for r in rows)
        else:
            out.update(trajectory=3, n_waypoints=len(rows), waypoints=rows)
    else:
        raise ParameterError(
            "the controller FMU runs the built-in trajectories (Circle, Spiral, StaticPoint, "
            f"WaypointTrajectory); got {kind.__name__}",
            name="trajectory",
            value=trajectory,
            allowed=TRAJECTORY_KINDS,
        )
    return out, csv_text


def controller_start_values(
    robot: Robot | None = None,
    scenario="circle",
    trajectory=None,
    disturbance: str = "none",
    waypoint_file: bool = False,
    task: str = "position",
    **params,
) -> tuple[dict, str | None]:
    """Start values of every controller FMU variable for a loop's settings.

    The settings are those of :func:`tdcr_sys.loop.closed_loop` (and
    ``tdcr-sys simulate``): the scenario gives the trajectory and the
    disturbance frequency, the disturbance preset (``none``, ``paper``,
    ``differential``; :func:`tdcr_sys.scenarios.disturbance_params`) sets
    ``dist_amplitude`` (Python's ``None`` = all 0), ``dist_weights``
    (``None`` = all 1) and ``compensation``; ``params`` override them and
    are checked by :func:`tdcr_sys.parameters.validate_params`.

    Parameters
    ----------
    robot : Robot, optional
        The controller's robot (3 segments of 3 tendons): its model for the
        IK and tendon map and the tendon limits of the motor's hold.
    scenario : str or Scenario, optional
        ``"circle"`` (default: the paper's circle experiment) or ``"spiral"``.
    trajectory : Circle, Spiral, StaticPoint or WaypointTrajectory, optional
        Replaces the scenario's path (mm, s).
    disturbance : str, optional
        Disturbance preset.
    waypoint_file : bool, optional
        Put waypoints into ``resources/waypoints.csv`` (``trajectory`` = 4)
        instead of the parameter arrays; always so for more than
        :data:`MAX_WAYPOINTS` waypoints.
    task : {"position", "pointing", "pose"}, optional
        What the controller controls; an orientation task's FMU has the
        variables of :mod:`tdcr_sys.fmi.controller_tasks` too, and its
        trajectory (the scenario's, e.g. ``pointing-circle``) a desired
        orientation.
    **params
        Loop parameters (``kp``, ``k0``, ``psi0``, ``damping``, ``objective``,
        ``omega_max``, ``pulley_radius``, ``dist_*``, ``compensation``,
        ``hold``, ``saturation``; an orientation task's ``ko``,
        ``orientation_weight``, ``adaptive_damping``).

    Returns
    -------
    (dict, str or None)
        Start value by variable name (inputs: the straight robot's plant
        outputs; outputs have none), and the text of the waypoint resource
        file or None.
    """
    from tdcr_sys.orientation_paths import position_path
    from tdcr_sys.parameters import loop_parameters, orientation_task, validate_params
    from tdcr_sys.scenarios import disturbance_params, get_scenario

    robot = check_layout(robot, needs="the FMU")
    oriented = orientation_task(task)
    scen = get_scenario(scenario)
    dist = disturbance_params(disturbance, robot.n_segments, robot.tendons_per_segment)
    merged = validate_params({"dist_frequency": scen.dist_frequency, **dist, **params}, robot)
    full = {**loop_parameters(task), **merged}
    if not oriented and set(full) - set(loop_parameters()):
        extra = sorted(set(full) - set(loop_parameters()))
        raise ParameterError(
            f"{', '.join(extra)} apply to the orientation tasks' controller FMU (task "
            "'pointing' or 'pose'), not to task 'position'",
            name=extra[0],
            value=full[extra[0]],
        )
    traj = scen.trajectory if trajectory is None else trajectory
    path, csv_text = _trajectory_starts(position_path(traj) if oriented else traj, waypoint_file)
    starts = _starts(robot, full, path)
    if oriented:
        starts.update(task_starts(task, traj, full, robot))
    return starts, csv_text


def _starts(robot: Robot, full: dict, path: dict) -> dict:
    """Start values by name of the checked loop parameters ``full`` and trajectory ``path``."""
    from tdcr_sys.parameters import loop_parameters

    s: dict = {}
    straight = robot.home()
    for name, values in (
        ("p", robot.tip(straight)),
        ("psi", [0.0] * 6),
        ("q", robot.tendon_lengths(straight)),
    ):
        for i, v in enumerate(values):
            s[f"{name}[{i}]"] = float(v)
    kp = full["kp"]
    if isinstance(kp, float):
        s["kp"], s["use_kp_matrix"] = kp, False
        matrix = [kp if i % 4 == 0 else 0.0 for i in range(9)]
    else:
        s["kp"], s["use_kp_matrix"] = loop_parameters()["kp"], True
        matrix = [float(x) for row in kp for x in row]
    for i, v in enumerate(matrix):
        s[f"kp_matrix[{i}]"] = v
    s["k0"] = full["k0"]
    psi0 = full["psi0"] if full["psi0"] is not None else [0.0] * 6
    for i, v in enumerate(psi0):
        s[f"psi0[{i}]"] = float(v)
    for name in ("damping", "omega_max", "pulley_radius", "dist_frequency", "dist_phase"):
        s[name] = float(full[name])
    s["compensation"] = float(full["compensation"])
    amp = full["dist_amplitude"] if full["dist_amplitude"] is not None else [0.0] * 3
    for i, v in enumerate(amp):
        s[f"dist_amplitude[{i}]"] = float(v)
    w = full["dist_weights"]
    flat = [1.0] * 9 if w is None else [float(x) for row in w for x in row]
    for i, v in enumerate(flat):
        s[f"dist_weights[{i}]"] = v
    for k, v in enumerate(robot.segment_lengths):
        s[f"S[{k}]"] = float(v)
    s["d"] = float(robot.d)
    for i, g in enumerate(robot.gamma.ravel()):
        s[f"gamma[{i}]"] = float(g)
    s["theta_max"] = float(robot.theta_max)
    for name in ("radius", "period", "z", "drop"):
        s[name] = float(path[name])
    for i, v in enumerate(path["point"]):
        s[f"point[{i}]"] = float(v)
    rows = path["waypoints"]
    for i in range(MAX_WAYPOINTS):
        row = rows[i] if i < len(rows) else (0.0, 0.0, 0.0, 0.0)
        for axis, v in zip("txyz", row):
            s[f"waypoint_{axis}[{i}]"] = float(v)
    s["trajectory"] = path["trajectory"]
    s["trajectory_end"] = path["trajectory_end"]
    s["n_waypoints"] = path["n_waypoints"]
    s["objective"] = OBJECTIVE_CODES.index(full["objective"])
    s["saturation"] = SATURATION_CODES.index(full["saturation"])
    s["hold_at_limits"] = bool(full["hold"])
    return s


def _value_text(value, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Integer":
        return str(int(value))
    return _num(value)


_CTRL_DESCRIPTION = (
    "Controller of a 3-segment tendon-driven continuum robot (trajectory, P controller, "
    "null-space IK, tendon map, motor): inputs p, psi, q; outputs q_dot and the loop "
    "signals (mm, rad, s); direct feedthrough, no state"
)


def _description(task: str) -> str:
    if task == "position":
        return _CTRL_DESCRIPTION
    what = "direction" if task == "pointing" else "frame"
    return (
        f"Controller of a 3-segment tendon-driven continuum robot, task {task} (tip position "
        f"and {what}: trajectory, P controller, task IK, tendon map, motor): inputs p, psi, q, "
        "rot; outputs q_dot and the loop signals (mm, rad, s); direct feedthrough, no state"
    )


def _ctrl_dependencies(index: dict[str, int], task: str) -> list[tuple[int, list[int]]]:
    """(output, the inputs it depends on) for every controller output."""
    p = [index[f"p[{i}]"] for i in range(3)]
    psi = [index[f"psi[{i}]"] for i in range(6)]
    # an orientation task's IK also follows w_cmd, of the measured rotation
    rot = [] if task == "position" else [index[f"rot[{i}]"] for i in rotation_dependencies(task)]
    out = []
    for name, _, block in _controller_layout(task):
        if block.causality != "output":
            continue
        i = int(name[name.index("[") + 1 : -1])
        if block.base in ("p_d", "dir_d", "rot_d"):
            deps = []
        elif block.base == "e":
            deps = [p[i]]
        elif block.base == "e_o":
            deps = rot
        elif block.base == "q_dot_cmd":
            deps = p + psi + rot
        else:  # q_dot, omega, hold: the motor also looks at its own tendon's length
            deps = p + psi + rot + [index[f"q[{i}]"]]
        out.append((index[name], sorted(deps)))
    return out


def _ctrl_variable_attrs(name: str, vr: int, block: _CBlock) -> str:
    variability = {"input": "continuous", "output": "continuous", "parameter": "fixed"}[
        block.causality
    ]
    if block.type != "Real":
        variability = "fixed" if block.causality == "parameter" else "discrete"
    attrs = (
        f'name={quoteattr(name)} valueReference="{vr}" '
        f'causality="{block.causality}" variability="{variability}"'
    )
    if block.causality == "output":
        attrs += ' initial="calculated"'
    elif block.causality == "parameter":
        attrs += ' initial="exact"'
    return attrs


def _ctrl_description(name: str, block: _CBlock) -> str:
    if block.size > 1:
        return f"{block.description} {name[name.index('[') + 1 : name.index(']')]}"
    return block.description


def _ctrl_type_attrs(name: str, block: _CBlock, starts: dict, fmi3: bool) -> str:
    attrs = ""
    if block.unit is not None:
        attrs += f' unit="{block.unit}"'
    if block.bounds is not None:
        attrs += f' min="{block.bounds[0]}" max="{block.bounds[1]}"'
    if name in starts:
        attrs += f' start="{_value_text(starts[name], block.type)}"'
    return attrs.strip()


def _ctrl_units() -> list[str]:
    return [
        "  <UnitDefinitions>",
        *_UNIT_LINES,
        '    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>',
        '    <Unit name="1/s"><BaseUnit s="-1"/></Unit>',
        '    <Unit name="s"><BaseUnit s="1"/></Unit>',
        '    <Unit name="mm/rad"><BaseUnit m="1" rad="-1" factor="0.001"/></Unit>',
        "  </UnitDefinitions>",
        "",
    ]


_CTRL_LOG = (
    "  <LogCategories>",
    '    <Category name="logStatusError" description="errors (bad parameters or inputs, an '
    'ended path)"/>',
    '    <Category name="logStatusWarning" description="warnings"/>',
    '    <Category name="logCalls" description="informational messages"/>',
    "  </LogCategories>",
    "",
)
_CTRL_EXPERIMENT = '  <DefaultExperiment startTime="0" stopTime="30" stepSize="0.001"/>'


def _render_controller_xml2(starts: dict, guid: str) -> str:
    task = task_of(starts)
    layout = _controller_layout(task)
    index = {name: i + 1 for i, (name, _, _) in enumerate(layout)}
    ident = CONTROLLER_IDENTIFIER
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription",
        '  fmiVersion="2.0"',
        f'  modelName="{ident}"',
        f'  guid="{guid}"',
        f"  description={quoteattr(_description(task))}",
        '  generationTool="tdcr_sys"',
        '  variableNamingConvention="structured"',
        '  numberOfEventIndicators="0">',
        "",
    ]
    lines += interface_lines(ident, "2.0")
    lines += _ctrl_units() + list(_CTRL_LOG) + [_CTRL_EXPERIMENT, "", "  <ModelVariables>"]
    for name, vr, block in layout:
        attrs = _ctrl_variable_attrs(name, vr, block)
        attrs += f" description={quoteattr(_ctrl_description(name, block))}"
        lines.append(f"    <!-- index {index[name]} -->")
        lines.append(f"    <ScalarVariable {attrs}>")
        lines.append(f"      <{block.type} {_ctrl_type_attrs(name, block, starts, False)}/>")
        lines.append("    </ScalarVariable>")
    lines += ["  </ModelVariables>", "", "  <ModelStructure>", "    <Outputs>"]
    deps = _ctrl_dependencies(index, task)
    for unknown, d in deps:
        kinds = " ".join(["dependent"] * len(d))
        lines.append(
            f'      <Unknown index="{unknown}" dependencies="{" ".join(map(str, d))}" '
            f'dependenciesKind="{kinds}"/>'
        )
    # initial outputs: no dependencies attribute = all inputs and exact parameters
    lines += ["    </Outputs>", "    <InitialUnknowns>"]
    lines += [f'      <Unknown index="{unknown}"/>' for unknown, _ in deps]
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def _render_controller_xml3(starts: dict, token: str) -> str:
    task = task_of(starts)
    layout = _controller_layout(task)
    vrs = {name: vr for name, vr, _ in layout}
    ident = CONTROLLER_IDENTIFIER
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription",
        '  fmiVersion="3.0"',
        f'  modelName="{ident}"',
        f'  instantiationToken="{token}"',
        f"  description={quoteattr(_description(task))}",
        '  generationTool="tdcr_sys"',
        '  variableNamingConvention="structured">',
        "",
    ]
    lines += interface_lines(ident, "3.0")
    lines += _ctrl_units() + list(_CTRL_LOG) + [_CTRL_EXPERIMENT, "", "  <ModelVariables>"]
    lines += [
        f'    <Float64 name="time" valueReference="{len(layout)}" '
        'causality="independent" variability="continuous" unit="s"',
        '      description="simulation time"/>',
    ]
    tag3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    for name, vr, block in layout:
        attrs = _ctrl_variable_attrs(name, vr, block)
        extra = _ctrl_type_attrs(name, block, starts, True)
        lines.append(f"    <{tag3[block.type]} {attrs}{' ' + extra if extra else ''}")
        lines.append(f"      description={quoteattr(_ctrl_description(name, block))}/>")
    lines += ["  </ModelVariables>", "", "  <ModelStructure>"]
    deps = _ctrl_dependencies(vrs, task)
    for unknown, d in deps:
        kinds = " ".join(["dependent"] * len(d))
        lines.append(
            f'    <Output valueReference="{unknown}" dependencies="{" ".join(map(str, d))}"'
            f' dependenciesKind="{kinds}"/>'
        )
    lines += [f'    <InitialUnknown valueReference="{unknown}"/>' for unknown, _ in deps]
    lines += ["  </ModelStructure>", "", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def render_controller_model_description(starts: dict, fmi_version: str = "2.0") -> str:
    """The controller FMU's ``modelDescription.xml`` for the start values ``starts``.

    Parameters
    ----------
    starts : dict
        Start value by variable name, from :func:`controller_start_values`.
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the document; default "2.0".

    Returns
    -------
    str
        The XML document; its GUID (FMI 3: ``instantiationToken``) is a hash
        of the rest of the text.
    """
    check_choice("fmi_version", fmi_version, FMI_VERSIONS)
    render = _render_controller_xml2 if fmi_version == "2.0" else _render_controller_xml3
    xml = render(starts, "@GUID@")
    return xml.replace("@GUID@", _guid(xml))


def render_controller_config_header(starts: dict, fmi_version: str = "2.0") -> str:
    """The controller FMU's ``tdcr_config.h``: the model file, GUID and start values.

    It defines ``TDCR_FMU_CONTROLLER`` (the glue then includes
    ``controller.c``) and the start values of ``starts`` as C initializers,
    so that the binary's start values are those of the model description.

    Parameters
    ----------
    starts : dict
        Start value by variable name, from :func:`controller_start_values`.
    fmi_version : {"2.0", "3.0"}, optional
        Whose model description the GUID matches.

    Returns
    -------
    str
        The header text.
    """
    xml = render_controller_model_description(starts, fmi_version=fmi_version)
    guid = re.search(r'(?:guid|instantiationToken)="([^"]+)"', xml).group(1)
    task = task_of(starts)
    fields = []
    for block in _CTRL + task_blocks(task):
        if block.causality != "parameter":
            continue
        values = [starts[n] for n in _cnames(block)]
        text = [_num(v) if block.type == "Real" else str(int(v)) for v in values]
        init = text[0] if block.size == 1 else "{" + ", ".join(text) + "}"
        fields.append(f"    .{block.base} = {init}")

    def arr(base: str, n: int) -> str:
        return "{" + ", ".join(_num(starts[f"{base}[{i}]"]) for i in range(n)) + "}"

    return "\n".join(
        [
            "/* Generated by tdcr_sys.fmi.description.render_controller_config_header(); do not",
            " * edit.  build_controller_fmu() writes it into the controller FMU's sources/. */",
            "#ifndef TDCR_CONFIG_H",
            "#define TDCR_CONFIG_H",
            "",
            "#define TDCR_FMU_CONTROLLER 1",
            f'#define TDCR_GUID "{guid}"',
            "#define TDCR_CTRL_DEFAULTS { \\",
            ", \\\n".join(fields) + " \\",
            "}",
            f"#define TDCR_CTRL_START_P {arr('p', 3)}",
            f"#define TDCR_CTRL_START_PSI {arr('psi', 6)}",
            f"#define TDCR_CTRL_START_Q {arr('q', 9)}",
            *_task_defines(task, starts, arr),
            "",
            "#endif /* TDCR_CONFIG_H */",
            "",
        ]
    )


def _task_defines(task: str, starts: dict, arr) -> list[str]:
    """The config header's lines of an orientation task (none for the position task)."""
    if task == "position":
        return []
    return [
        f"#define TDCR_CTRL_TASK {TASKS_CODE[task]}",
        f"#define TDCR_CTRL_NDESIRED {3 if task == 'pointing' else 9}",
        f"#define TDCR_CTRL_START_ROT {arr('rot', 9)}",
    ]


def render_controller_build_description(fmi_version: str = "3.0") -> str:
    """The controller FMU's ``sources/buildDescription.xml`` (FMI 3.0 format).

    Parameters
    ----------
    fmi_version : {"2.0", "3.0"}, optional
        Which glue file is compiled; default "3.0".

    Returns
    -------
    str
        The XML document.
    """
    text = render_build_description(fmi_version)
    return text.replace(
        f'modelIdentifier="{MODEL_IDENTIFIER}"', f'modelIdentifier="{CONTROLLER_IDENTIFIER}"'
    ).replace("(it includes model.c)", "(it includes controller.c, by tdcr_config.h)")
