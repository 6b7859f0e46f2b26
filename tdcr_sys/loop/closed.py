"""The closed loop of Fig. 3 as one object: the interconnected system and its context.

:func:`closed_loop` wires the six blocks of :mod:`tdcr_sys.blocks` by
signal name only (as ``ct.interconnect`` does), so any block can be
replaced by another system with the same signal names, and returns a
:class:`ClosedLoop`: a ``ct.InterconnectedSystem`` (``ct.input_output_response``,
``ct.linearize`` and ``ct.find_operating_point`` take it as it is) whose
context -- robot, the controller's model, scenario, trajectory, plant and
its coupling -- lives in typed fields of its own (:class:`LoopContext`),
never in attributes added to a python-control object.

A loop is built once per structure.  Its numeric parameters (gains, motor
limits, disturbance: :data:`tdcr_sys.parameters.BLOCK_PARAMS`) are
python-control ``params``: the runner (:func:`tdcr_sys.loop.runner.run`),
the evaluator, ``ct.linearize`` and ``ct.find_operating_point`` take other
values at call time (``params=``) without building the interconnection
again.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import (
    BLOCK_PARAMS,
    TASK_PARAMS,
    TASKS,
    loop_parameters,
    orientation_task,
    split_params,
    task_parameters,
    validate_params,
)
from tdcr_sys.plants import Plant, as_plant
from tdcr_sys.plants.jacobi import ClockTrajectory
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import (
    FunctionTrajectory,
    Scenario,
    StaticPoint,
    disturbance_params,
    get_scenario,
)
from tdcr_sys.validation import check_array
from tdcr_sys.workspace import orientation_scenario

__all__ = [
    "closed_loop",
    "ClosedLoop",
    "LoopContext",
    "LOOP_OUTPUTS",
    "TASK_OUTPUTS",
    "loop_outputs",
    "BLOCK_KINDS",
    "block_kind",
    "initial_state",
    "as_trajectory",
    "interconnect_by_name",
]

# Outputs of the closed loop, in this order (the signal names of docs/model.md).
LOOP_OUTPUTS = ("p", "p_d", "e", "psi", "q", "q_dot_cmd", "q_dot", "omega", "hold")
# Outputs of some plants only, after the others when the plant has them
# (the rod plant's tendon tensions, N).
PLANT_OUTPUTS = ("tension",)

# What a loop of an orientation task outputs after LOOP_OUTPUTS (appended, so
# that the position loop's outputs, and every result of them, stay as they are):
# the orientation error, the measured tip rotation and the desired orientation.
TASK_OUTPUTS = {"pointing": ("e_o", "rot", "dir_d"), "pose": ("e_o", "rot", "rot_d")}

# The blocks closed_loop builds itself, by name: the kind of each is its
# factory in tdcr_sys.blocks (the plant's kind is its Plant's).
BLOCK_KINDS = ("trajectory", "controller", "ik", "tendon_map", "motor")

# The blocks an orientation task replaces (tdcr_sys.task_blocks).
_TASK_BLOCKS = ("trajectory", "controller", "ik")


def loop_outputs(task: str = TASKS[0]) -> tuple:
    """The output signals of a loop of ``task``, in order.

    Parameters
    ----------
    task : str, optional
        One of :data:`tdcr_sys.parameters.TASKS`.

    Returns
    -------
    tuple of str
        :data:`LOOP_OUTPUTS`, then for an orientation task its
        :data:`TASK_OUTPUTS`.
    """
    return LOOP_OUTPUTS + (TASK_OUTPUTS[task] if orientation_task(task) else ())


def block_kind(name: str, task: str = TASKS[0]) -> str:
    """The kind of the block ``name`` of :data:`BLOCK_KINDS` in a loop of ``task``.

    Parameters
    ----------
    name : str
        The block's name.
    task : str, optional
        What the loop controls.

    Returns
    -------
    str
        ``name`` itself (its factory in :mod:`tdcr_sys.blocks`), or for the
        trajectory, controller and IK of an orientation task
        ``"<task>-<name>"`` (:mod:`tdcr_sys.task_blocks`).
    """
    return f"{task}-{name}" if orientation_task(task) and name in _TASK_BLOCKS else name


@dataclass(frozen=True)
class LoopContext:
    """What a loop is, besides its interconnection: the fields of :class:`ClosedLoop`.

    Attributes
    ----------
    robot : Robot
        The robot: the plant's geometry, the motor limits, the measured
        ``p`` and ``psi``.
    model_robot : Robot
        The controller's kinematic model (IK and tendon map); ``robot``
        itself unless a model error is studied.
    scenario : Scenario
        The scenario (its disturbance frequency, default path and duration).
    path : object
        The desired path asked for (``position(t)``, ``velocity(t)``, mm).
    trajectory : object
        What the trajectory block reads: ``path``, or ``path`` on a
        co-simulation master's clock (:class:`~tdcr_sys.plants.jacobi.ClockTrajectory`).
    clock_times : ndarray or None
        The master's time of each step k (s) the path is read at, or None
        (``t_k = k dt``).
    plant : Plant
        The plant (its kind, coupling and clock).
    parts : tuple of (str, str)
        ``(block name, kind)`` of each block in the system list: the five
        of :data:`BLOCK_KINDS` (:func:`block_kind`) and ``("plant",
        plant.kind)``.
    task : str
        What the loop controls (:data:`tdcr_sys.parameters.TASKS`); it
        decides the blocks and the outputs (:func:`loop_outputs`).
    """

    robot: Robot
    model_robot: Robot
    scenario: Scenario
    path: object
    trajectory: object
    clock_times: np.ndarray | None
    plant: Plant
    parts: tuple
    task: str = TASKS[0]


class ClosedLoop(ct.InterconnectedSystem):
    """The closed loop: a ``ct.InterconnectedSystem`` with its :class:`LoopContext`.

    Built by :func:`closed_loop`.  Everything python-control sets is
    python-control's; the loop's own fields are :attr:`context` and the
    compiled engine's cache of its C structs (:attr:`twin`), both declared
    slots, so no code adds attributes to the system.

    Parameters
    ----------
    syslist : list of control.InputOutputSystem
        The blocks, in this order.
    context : LoopContext
        The loop's context.
    outputs : list
        Loop outputs: a signal label (from the one block that outputs it),
        ``"block.signal[i]"`` (labelled ``signal[i]``), or
        ``("block.signal[i]", label)``.
    params : dict
        The validated block parameters.
    dt : float
        0 for continuous time, else the sample time, s.
    name : str
        System name.
    inputs : dict or list, optional
        Block inputs fed from outside instead of by their source:
        ``{"block.signal[i]": label}``, or a list of ``"block.signal[i]"``
        (labelled ``signal[i]``).  Default none: the loop has no inputs.
    """

    __slots__ = ("context", "twin")

    def __init__(self, syslist, context, outputs, params, dt, name, inputs=None):
        if inputs is not None and not isinstance(inputs, dict):
            inputs = {i: i.split(".", 1)[1] for i in inputs}
        inputs = inputs or {}
        specs = [o[0] if isinstance(o, tuple) else o for o in outputs]
        labels = [o[1] if isinstance(o, tuple) else o.split(".", 1)[-1] for o in outputs]
        conns, outlist = interconnect_by_name(syslist, specs, inputs)
        super().__init__(
            syslist,
            connections=conns,
            inplist=list(inputs),
            outlist=outlist,
            inputs=list(inputs.values()),
            outputs=labels,
            params=params,
            dt=dt,
            name=name,
        )
        self.context = context
        #: the compiled engine's C structs of this loop, made on first use
        self.twin = None

    # the context, read as fields of the loop
    @property
    def robot(self) -> Robot:
        """The robot (plant geometry, motor limits, measured ``p`` and ``psi``)."""
        return self.context.robot

    @property
    def model_robot(self) -> Robot:
        """The controller's kinematic model (IK and tendon map)."""
        return self.context.model_robot

    @property
    def scenario(self) -> Scenario:
        """The scenario."""
        return self.context.scenario

    @property
    def trajectory(self):
        """What the trajectory block reads (the path, maybe on a master's clock)."""
        return self.context.trajectory

    @property
    def path(self):
        """The desired path asked for (without a master's clock)."""
        return self.context.path

    @property
    def plant(self) -> Plant:
        """The plant (kind, coupling, clock)."""
        return self.context.plant

    @property
    def task(self) -> str:
        """What the loop controls (``"position"``, ``"pointing"`` or ``"pose"``)."""
        return self.context.task

    def check_params(self, params: dict) -> dict:
        """``params`` checked and normalised as :func:`closed_loop` checks its own.

        Parameters
        ----------
        params : dict
            Block parameter overrides (:data:`tdcr_sys.parameters.BLOCK_PARAMS`,
            and for an orientation task :data:`tdcr_sys.parameters.TASK_PARAMS`).

        Raises
        ------
        ParameterError
            For a name or value :func:`tdcr_sys.parameters.validate_params`
            refuses, ``task`` (the loop's structure: build another loop) and
            an orientation task's parameter in a loop of the position task.
        """
        if "task" in params:
            raise ParameterError(
                f"task is the loop's structure, not a parameter to change at run time "
                f"(this loop's task is {self.task!r}): build the loop with "
                f"closed_loop(task={params['task']!r})",
                name="task",
                value=params["task"],
                allowed=self.task,
            )
        out = validate_params(params, self.robot)
        _check_task_params(self.task, out)
        return out

    def initial_state(self, psi_s=None) -> np.ndarray:
        """The loop's state at a start configuration (rad, default straight).

        Parameters
        ----------
        psi_s : array_like, optional
            Start configuration, rad.

        Returns
        -------
        ndarray
            The plant's state: tendon lengths (mm), then any further
            state of the plant (:meth:`tdcr_sys.plants.base.Plant.initial_state`).
        """
        robot = self.robot
        psi = robot.home() if psi_s is None else np.asarray(psi_s, dtype=float)
        return self.plant.initial_state(robot.tendon_lengths(psi))

    def cut(self, inputs: dict, outputs, name: str) -> ClosedLoop:
        """The same blocks wired the same way, cut open at some block inputs.

        Parameters
        ----------
        inputs : dict
            ``"block.signal[i]"`` input -> the external input that feeds
            it instead (e.g. ``{"ik.v_cmd[0]": "v_in[0]", ...}``).
        outputs : list
            Outputs of the cut loop, as for :class:`ClosedLoop`.
        name : str
            System name.

        Returns
        -------
        ClosedLoop
            With this loop's context and parameters.
        """
        return ClosedLoop(self.syslist, self.context, outputs, self.params, self.dt, name, inputs)


def interconnect_by_name(syslist, outputs, inputs=()):
    """Connections and output list of blocks wired by signal name.

    Every block input ``signal[i]`` is fed by the one block that outputs
    ``signal[i]`` (python-control's implicit connections), unless it is
    one of ``inputs`` (fed from outside).

    Parameters
    ----------
    syslist : list of control.InputOutputSystem
        The blocks.
    outputs : list of str
        Outputs: a signal label (taken from the block that outputs it) or
        ``"block.signal[i]"``.
    inputs : collection of str, optional
        Block inputs fed from outside, ``"block.signal[i]"``.

    Returns
    -------
    (list, list)
        ``connections`` and ``outlist`` for :class:`control.InterconnectedSystem`.

    Raises
    ------
    ParameterError
        When an input has no source or several, or an output no block.
    """
    owner = {}
    for s in syslist:
        for lab in s.output_labels:
            owner.setdefault(lab, []).append(s.name)
    conns = []
    for s in syslist:
        for lab in s.input_labels:
            if f"{s.name}.{lab}" in inputs:
                continue
            src = owner.get(lab, [])
            if len(src) != 1:
                raise ParameterError(
                    f"input {lab!r} of block {s.name!r} has {len(src)} sources "
                    f"({', '.join(src) or 'none'}); it needs exactly one",
                    name=lab,
                )
            conns.append([f"{s.name}.{lab}", f"{src[0]}.{lab}"])
    outlist = []
    for out in outputs:
        if "." in out:
            outlist.append(out)
            continue
        src = owner.get(out)
        if not src:
            raise ParameterError(f"no block of the loop outputs signal {out!r}", name=out)
        outlist.append(f"{src[0]}.{out}")
    return conns, outlist


def closed_loop(
    scenario="circle",
    disturbance: str = "none",
    dt: float = 1e-3,
    robot: Robot | None = None,
    trajectory=None,
    plant=None,
    name: str = "tdcr",
    model_robot: Robot | None = None,
    task: str = TASKS[0],
    **params,
) -> ClosedLoop:
    """The closed loop of Fig. 3: a python-control interconnected system with its context.

    Parameters
    ----------
    scenario : str or Scenario, optional
        ``"circle"`` or ``"spiral"`` (the paper's experiments): sets the trajectory
        (unless ``trajectory`` is given) and the disturbance frequency.
    disturbance : {"none", "paper", "differential"}, optional
        Disturbance preset (docs/model.md, "Disturbance and compensation").
    dt : float, optional
        Sample time, s; 0 builds the continuous-time loop.
    robot : Robot, optional
        Robot geometry; default ``Robot(**robot_fields)`` from ``params``.
    trajectory : object, optional
        Replaces the scenario's trajectory: an object with ``position(t)``
        and ``velocity(t)``, a callable ``t -> (x, y, z)`` (mm; velocity by
        central differences), or a 3-vector (a fixed target, mm).
    plant : Plant, str or control.InputOutputSystem, optional
        The plant (:mod:`tdcr_sys.plants`; default the CC plant of
        ``robot``); a python-control system with the plant's signal names
        (no direct feedthrough) stands in for it as it is.
    name : str, optional
        Name of the interconnected system.
    model_robot : Robot, optional
        The controller's kinematic model, used by the IK (task Jacobian)
        and the tendon map (tendon Jacobian) only; the plant, the motor
        limits and the measured ``p``, ``psi`` stay those of ``robot``.
        Default ``robot`` (a perfect model).  A different model is a model
        error (e.g. a wrong ``d``, segment length or hole angle); it must
        have the same numbers of segments and tendons.
    task : {"position", "pointing", "pose"}, optional
        What the loop controls (docs/model.md, "Orientation tasks"): the tip
        position (the paper's loop, default), position and tip direction, or
        position and tip frame.  An orientation task takes the trajectory,
        controller and IK of :mod:`tdcr_sys.task_blocks`, the plant's
        measured tip rotation ``rot`` and a trajectory with a desired
        orientation (:mod:`tdcr_sys.orientation_paths`, e.g. the scenario
        ``pointing-circle``).
    **params
        Block parameters (``kp``, ``k0``, ``psi0``, ``damping``,
        ``objective``, ``omega_max``, ``pulley_radius``, ``dist_*``,
        ``compensation``, ``hold``, ``saturation``; for an orientation task
        also ``ko``, ``orientation_weight``, ``adaptive_damping``) and robot
        fields.  Unknown names raise :class:`tdcr_sys.errors.ParameterError`.

    Returns
    -------
    ClosedLoop
        A ``control.InterconnectedSystem``: no inputs; outputs ``p, p_d,
        e, psi, q, q_dot_cmd, q_dot, omega, hold`` (indexed names), then for
        an orientation task ``e_o`` (rad), ``rot`` (row-major) and ``dir_d``
        or ``rot_d`` (:func:`loop_outputs`); states ``plant_q[0..]`` (mm).
        Its ``params`` hold the validated block parameters; its context
        (:class:`LoopContext`) the rest.
    """
    robot_kw, block_kw = split_params(params)
    robot = _robot(robot, robot_kw)
    oriented = orientation_task(task)
    the_plant = as_plant(plant, robot)
    scen = get_scenario(scenario)
    if trajectory is None:
        # an orientation scenario's target as this robot can point at it along the path
        scen = orientation_scenario(scen, robot)
    dist = disturbance_params(disturbance, robot.n_segments, robot.tendons_per_segment)
    merged = {"dist_frequency": scen.dist_frequency, **dist, **block_kw}
    if "task" in merged:
        raise ParameterError(
            "give the task as closed_loop(task=...), not among the block parameters",
            name="task",
            value=merged["task"],
        )
    merged = validate_params(merged, robot)
    _check_task_params(task, merged)
    path = scen.trajectory if trajectory is None else as_trajectory(trajectory)
    path, traj, times = _clocked(path, the_plant, dt)
    model = _model_robot(model_robot, robot)
    full = {**loop_parameters(task), **merged}

    plant_block = the_plant.block(dt, orientation=True) if oriented else the_plant.block(dt)
    syslist = _blocks(traj, dt, robot, model, full, task) + [plant_block]
    parts = tuple((k, block_kind(k, task)) for k in BLOCK_KINDS) + (("plant", the_plant.kind),)
    context = LoopContext(robot, model, scen, path, traj, times, the_plant, parts, task)
    outputs = _output_labels(syslist, task)
    return ClosedLoop(syslist, context, outputs, full, dt if dt > 0 else 0, name)


def _output_labels(syslist: list, task: str) -> list:
    """The loop's outputs: those of the task (:func:`loop_outputs`), then the plant's own."""
    outputs = []
    for sig in loop_outputs(task):
        outputs += blocks.signal(sig, _signal_size(syslist, sig))
    plant_labels = syslist[-1].output_labels
    for sig in PLANT_OUTPUTS:
        n = sum(1 for lab in plant_labels if lab.startswith(sig + "["))
        outputs += blocks.signal(sig, n)
    return outputs


def _check_task_params(task: str, params: dict) -> None:
    """Refuse the orientation tasks' parameters in a loop of the position task."""
    if orientation_task(task):
        return
    names = sorted(set(params) & set(task_parameters()))
    if names:
        raise ParameterError(
            f"{', '.join(names)} apply to the orientation tasks (task 'pointing' or 'pose'), "
            f"not to task {task!r}",
            name=names[0],
            value=params[names[0]],
            allowed=TASKS[1:],
        )


def _clocked(path, plant: Plant, dt: float):
    """``(path, what the trajectory block reads, the master's times or None)``."""
    if isinstance(path, ClockTrajectory):
        return path.trajectory, path, path.times
    if plant.clock is not None:
        return path, ClockTrajectory(path, plant.clock.times, dt), plant.clock.times
    return path, path, None


def _blocks(trajectory, dt: float, robot: Robot, model: Robot, full: dict, task: str) -> list:
    """The five blocks before the plant; the IK and tendon map use the controller's ``model``."""
    controller_kw = {k: full[k] for k in TASK_PARAMS["controller"] if k in full}
    ik_kw = {k: full[k] for k in TASK_PARAMS["ik"] if k in full}
    return [
        blocks.trajectory_block(trajectory, dt, task=task),
        blocks.controller_block(dt, kp=full["kp"], task=task, **controller_kw),
        blocks.ik_block(
            model,
            dt,
            k0=full["k0"],
            psi0=full["psi0"],
            damping=full["damping"],
            objective=full["objective"],
            task=task,
            **ik_kw,
        ),
        blocks.tendon_map_block(model, dt),
        blocks.motor_block(robot, dt, **{k: full[k] for k in BLOCK_PARAMS["motor"]}),
    ]


def _model_robot(model, robot: Robot) -> Robot:
    """The controller's model: ``robot`` itself, or a Robot of the same sizes."""
    if model is None:
        return robot
    if not isinstance(model, Robot):
        raise ParameterError(
            f"model_robot must be a tdcr_sys.Robot, got {model!r}", name="model_robot", value=model
        )
    sizes = (model.n_segments, model.tendons_per_segment)
    if sizes != (robot.n_segments, robot.tendons_per_segment):
        raise ParameterError(
            f"model_robot must have the robot's {robot.n_segments} segments of "
            f"{robot.tendons_per_segment} tendons, got {sizes[0]} of {sizes[1]}",
            name="model_robot",
            value=sizes,
        )
    return model


def _robot(robot, fields: dict) -> Robot:
    """The loop's robot: given, or built from robot fields (not both)."""
    if robot is None:
        return Robot(**fields)
    if not isinstance(robot, Robot):
        raise ParameterError(
            f"robot must be a tdcr_sys.Robot, got {robot!r}", name="robot", value=robot
        )
    if fields:
        raise ParameterError(
            f"give either robot= or robot fields, not both ({sorted(fields)})", name="robot"
        )
    return robot


def as_trajectory(trajectory):
    """A trajectory object from what :func:`closed_loop` accepts as ``trajectory``.

    Parameters
    ----------
    trajectory : object, callable or array_like
        An object with ``position(t)`` and ``velocity(t)`` (returned as it is),
        a callable ``t -> (x, y, z)`` in mm (velocity by central differences),
        or a fixed point, mm.
    """
    if hasattr(trajectory, "position") and hasattr(trajectory, "velocity"):
        return trajectory
    if callable(trajectory) and not hasattr(trajectory, "position"):
        return FunctionTrajectory(trajectory)
    what = "an object with position(t) and velocity(t), a callable t -> (x, y, z) or a point, mm"
    return StaticPoint(tuple(check_array("trajectory", trajectory, (3,), what=what).tolist()))


def _signal_size(syslist, sig: str) -> int:
    for s in syslist:
        n = sum(1 for lab in s.output_labels if lab.startswith(sig + "["))
        if n:
            return n
    raise ParameterError(f"no block of the loop outputs signal {sig!r}", name=sig)


def initial_state(sys, psi_s=None) -> np.ndarray:
    """Loop state (the plant's: tendon lengths, mm, first) for a start configuration.

    Parameters
    ----------
    sys : ClosedLoop
        A loop from :func:`closed_loop`.
    psi_s : array_like, optional
        Start configuration, rad (default straight).
    """
    return sys.initial_state(psi_s)
