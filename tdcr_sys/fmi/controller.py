"""The controller FMU in a Python loop: :class:`FmuController` (FMPy) and its block.

:class:`FmuController` evaluates a controller FMU that
:func:`tdcr_sys.fmi.build.build_controller_fmu` makes, of either FMI
version: the outputs at time ``t`` for the inputs ``p``, ``psi``, ``q``.
The controller has no state, so it runs through its ModelExchange
interface, where ``setTime`` gives it the exact time of the Python loop
(a CoSimulation ``doStep`` would accumulate it).  :func:`fmu_controller_block`
wraps one as a python-control block with the signal names of
:data:`CONTROLLER_INPUT_SIGNALS` and :data:`CONTROLLER_OUTPUT_SIGNALS`, in
place of the trajectory, controller, IK, tendon map and motor blocks of
:func:`tdcr_sys.loop.closed_loop`.  A controller FMU of an orientation task
(its ``task`` parameter, :mod:`tdcr_sys.fmi.controller_tasks`) also takes
the measured tip rotation ``rot`` and outputs ``e_o`` and ``dir_d`` or
``rot_d`` (:data:`TASK_SIGNALS`).

.. warning::
   An FMU is a program: :class:`FmuController` loads the ``.so`` inside it
   and runs its native code with the rights of the Python process.  Use only
   FMUs you trust.  The archive is bounded before it is extracted
   (:func:`tdcr_sys.fmi.check.check_archive`).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from tdcr_sys.blocks import Block, signal
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi.controller_description import (
    CONTROLLER_IDENTIFIER,
    CONTROLLER_INPUT_NAMES,
    CONTROLLER_OUTPUT_NAMES,
    controller_names,
)
from tdcr_sys.fmi.instance import FmuInstance, read_model_description
from tdcr_sys.validation import check_number

__all__ = [
    "FmuController",
    "FmuControllerBlock",
    "fmu_controller_block",
    "CONTROLLER_INPUT_SIGNALS",
    "CONTROLLER_OUTPUT_SIGNALS",
    "TASK_SIGNALS",
]

# The block's signals: the plant's outputs in, the loop's signals out.
CONTROLLER_INPUT_SIGNALS = ("p", "psi", "q")
CONTROLLER_OUTPUT_SIGNALS = ("q_dot", "p_d", "e", "q_dot_cmd", "omega", "hold")
# what an orientation task's controller adds: (inputs, outputs)
TASK_SIGNALS = {"pointing": (("rot",), ("e_o", "dir_d")), "pose": (("rot",), ("e_o", "rot_d"))}
_SIZES = {"p": 3, "psi": 6, "q": 9, "q_dot": 9, "p_d": 3, "e": 3, "q_dot_cmd": 9}
_SIZES.update(omega=9, hold=9, rot=9, e_o=3, dir_d=3, rot_d=9)


def _task_of(md) -> str:
    """The task a controller FMU is built for: its ``task`` parameter's start (position: none)."""
    from tdcr_sys.parameters import TASKS

    for v in md.modelVariables:
        if v.name == "task" and v.causality == "parameter":
            return TASKS[int(v.start)]
    return TASKS[0]


def _read_description(path: Path):
    """The model description of ``path``, or ``FmuError`` if it is no controller FMU."""
    md = read_model_description(path)
    if md.modelExchange is None or md.modelExchange.modelIdentifier != CONTROLLER_IDENTIFIER:
        raise FmuError(
            f"{path} is no {CONTROLLER_IDENTIFIER} FMU with a ModelExchange interface",
            path=str(path),
        )
    names = {v.name for v in md.modelVariables}
    ins, outs, _ = controller_names(_task_of(md))
    missing = [n for n in ins + outs if n not in names]
    if missing:
        raise FmuError(f"{path} lacks the controller variables {missing[:3]}...", path=str(path))
    return md


class FmuController(FmuInstance):
    """A controller FMU evaluated through FMPy (``FMU2Model`` or ``FMU3Model``).

    :meth:`outputs` sets the time and the inputs and returns the outputs:
    the controller blocks' outputs at that time for those inputs (direct
    feedthrough, no state).  Parameters (FMI names: ``kp``, ``omega_max``,
    ``trajectory``, ...) can be changed with :meth:`reset`.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    instance_name : str, optional
        FMI instance name.
    parameters : dict, optional
        Parameter values by FMI name (Real, Integer or Boolean), instead of
        the FMU's start values.

    Attributes
    ----------
    path : Path
        The ``.fmu`` file.
    log : collections.deque of (int, str)
        The FMU's last log messages with their FMI status (3 = error).
    fmi3 : bool
        The FMU is an FMI 3.0 FMU.
    task : str
        The task the FMU is built for (``"position"``, ``"pointing"`` or ``"pose"``).
    input_names, output_names : tuple of str
        Its inputs and outputs (FMI names), in the order :meth:`outputs` takes and returns them.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    FmuError
        If the file is no controller FMU, cannot be loaded, or refuses the
        parameters (the message quotes the FMU's).

    Notes
    -----
    This runs the FMU's native code: use only FMUs you trust.
    """

    input_names = CONTROLLER_INPUT_NAMES
    output_names = CONTROLLER_OUTPUT_NAMES

    _what = "controller FMU"
    _closed_name = "FmuController"
    _catch_any = True  # a parameter value that is no number is the FMU's initialization failing
    _read_description = staticmethod(_read_description)

    def __init__(
        self, path: str | Path, instance_name: str = "controller", parameters: dict | None = None
    ):
        super().__init__(path)
        self._vars = {v.name: v for v in self._md.modelVariables}
        self.task = _task_of(self._md)
        self.input_names, self.output_names, _ = controller_names(self.task)
        try:
            self._open(instance_name)
            self.reset(parameters)
        except BaseException:
            self.close()
            raise

    def _open(self, instance_name: str) -> None:
        """Load and instantiate the FMU's ModelExchange interface; make the call buffers."""
        if self.fmi3:
            from fmpy.fmi3 import FMU3Model as model_class
        else:
            from fmpy.fmi2 import FMU2Model as model_class
        self._load(model_class, CONTROLLER_IDENTIFIER, instance_name)
        self._instantiate()
        self._initialized = False
        vr = self._vars
        n_in, n_out = len(self.input_names), len(self.output_names)
        self._in_vr = (ctypes.c_uint * n_in)(*[vr[n].valueReference for n in self.input_names])
        self._in_val = (ctypes.c_double * n_in)()
        self._in_np = np.ctypeslib.as_array(self._in_val)
        self._out_vr = (ctypes.c_uint * n_out)(*[vr[n].valueReference for n in self.output_names])
        self._out_val = (ctypes.c_double * n_out)()
        self._out_np = np.ctypeslib.as_array(self._out_val)

    def _set_parameters(self, parameters: dict) -> None:
        f = self._fmu
        for name, value in parameters.items():
            var = self._vars.get(name)
            if var is None or var.causality != "parameter":
                raise ParameterError(
                    f"{name!r} is no parameter of the controller FMU",
                    name=name,
                    value=value,
                    allowed="the FMU's parameter names",
                )
            vr = [var.valueReference]
            if var.type in ("Real", "Float64"):
                (f.setFloat64 if self.fmi3 else f.setReal)(vr, [float(value)])
            elif var.type in ("Integer", "Int32"):
                (f.setInt32 if self.fmi3 else f.setInteger)(vr, [int(value)])
            else:
                f.setBoolean(vr, [bool(value)])

    def reset(self, parameters: dict | None = None) -> None:
        """(Re)initialize at time 0 with the start values and then ``parameters``.

        Parameters
        ----------
        parameters : dict, optional
            Parameter values by FMI name.
        """
        self._check_open()
        f = self._fmu
        with self._fmi_errors("initialization"):
            if self._initialized:
                f.reset()
            self._initialized = True
            if self.fmi3:
                f.enterInitializationMode(startTime=0.0)
            else:
                f.setupExperiment(startTime=0.0)
                f.enterInitializationMode()
            self._set_parameters(parameters or {})
            f.exitInitializationMode()
            if self.fmi3:
                f.updateDiscreteStates()
            else:
                f.newDiscreteStates()
            f.enterContinuousTimeMode()

    def outputs(self, t: float, p, psi, q, rot=None) -> np.ndarray:
        """The outputs at time ``t`` (s) for the inputs ``p`` (mm), ``psi`` (rad), ``q`` (mm).

        Parameters
        ----------
        t : float
            Time, s (the trajectory's and the disturbance's).
        p : array_like, shape (3,)
            Measured tip, mm.
        psi : array_like, shape (6,)
            Measured configuration, rad.
        q : array_like, shape (9,)
            Measured tendon lengths, mm.
        rot : array_like, shape (9,), optional
            Measured tip rotation, row-major (an orientation task's FMU only,
            where it is needed).

        Returns
        -------
        ndarray, shape (42,) (orientation tasks: 48 or 54)
            ``[q_dot (9, mm/s), p_d (3, mm), e (3, mm), q_dot_cmd (9, mm/s),
            omega (9, rad/s), hold (9)]``, :data:`CONTROLLER_OUTPUT_NAMES`
            order; for an orientation task then ``e_o`` (3, rad) and
            ``dir_d`` (3) or ``rot_d`` (9) (:attr:`output_names`).

        Raises
        ------
        FmuError
            If the FMU refuses (a non-finite input, an ended path); the
            message is the FMU's.
        ParameterError
            For ``rot`` missing with an orientation task's FMU, or given
            with the position task's.
        """
        self._check_open()
        if (rot is None) != (self.task == "position"):
            raise ParameterError(
                f"the controller FMU of task {self.task!r} "
                + ("takes the measured tip rotation rot" if rot is None else "takes no rot"),
                name="rot",
                value=self.task,
            )
        self._in_np[:3] = p
        self._in_np[3:9] = psi
        self._in_np[9:18] = q
        if rot is not None:
            self._in_np[18:] = rot
        n_in, n_out = len(self._in_np), len(self._out_np)
        f = self._fmu
        with self._fmi_errors(f"evaluation at t = {t} s"):
            if self.fmi3:
                f.fmi3SetTime(f.component, float(t))
                f.fmi3SetFloat64(f.component, self._in_vr, n_in, self._in_val, n_in)
                f.fmi3GetFloat64(f.component, self._out_vr, n_out, self._out_val, n_out)
            else:
                f.fmi2SetTime(f.component, float(t))
                f.fmi2SetReal(f.component, self._in_vr, n_in, self._in_val)
                f.fmi2GetReal(f.component, self._out_vr, n_out, self._out_val)
        return self._out_np.copy()


def _signals(names) -> list[str]:
    return [s for name in names for s in signal(name, _SIZES[name])]


class FmuControllerBlock(Block):
    """A controller FMU as a static python-control block (direct feedthrough).

    Inputs ``p[0..2]`` (mm), ``psi[0..5]`` (rad), ``q[0..8]`` (mm); outputs
    ``q_dot[0..8]`` (mm/s), ``p_d[0..2]`` (mm), ``e[0..2]`` (mm),
    ``q_dot_cmd[0..8]`` (mm/s), ``omega[0..8]`` (rad/s), ``hold[0..8]``:
    at time ``t`` the FMU's outputs for the inputs at ``t``, as the five
    Python blocks it replaces compute them.  An orientation task's FMU
    also takes ``rot[0..8]`` and outputs ``e_o[0..2]`` (rad) and
    ``dir_d[0..2]`` or ``rot_d[0..8]`` (:data:`TASK_SIGNALS`).

    Parameters
    ----------
    fmu : FmuController
        The open controller FMU.
    dt : float, optional
        Sample time, s (0: a continuous-time block).
    name : str, optional
        Block name.

    Attributes
    ----------
    fmu : FmuController
        The FMU the block evaluates.
    """

    fmu: FmuController

    def __init__(self, fmu: FmuController, dt: float = 0, name: str = "controller_fmu"):
        if not isinstance(fmu, FmuController):
            raise ParameterError(
                f"fmu must be an FmuController, got {type(fmu).__name__}", name="fmu", value=fmu
            )
        dt = check_number("dt", dt, 0.0, unit="s (0 = continuous time)")
        ins, outs = TASK_SIGNALS.get(fmu.task, ((), ()))
        super().__init__(
            None,
            self._output,
            inputs=_signals(CONTROLLER_INPUT_SIGNALS + ins),
            outputs=_signals(CONTROLLER_OUTPUT_SIGNALS + outs),
            name=name,
            dt=dt if dt > 0 else 0,
        )
        self.fmu = fmu

    def _output(self, t, x, u, params):
        rot = None if self.fmu.task == "position" else u[18:27]
        return self.fmu.outputs(t, u[:3], u[3:9], u[9:18], rot).tolist()


def fmu_controller_block(
    path, dt: float = 0, name: str = "controller_fmu", parameters: dict | None = None
) -> FmuControllerBlock:
    """The controller FMU at ``path`` as a python-control block (see :class:`FmuControllerBlock`).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` (:func:`tdcr_sys.fmi.build.build_controller_fmu`).
    dt : float, optional
        Sample time, s (0: continuous time).
    name : str, optional
        Block name (also the FMI instance name).
    parameters : dict, optional
        Parameter values by FMI name instead of the FMU's start values.

    Returns
    -------
    FmuControllerBlock
        With attribute ``fmu`` (the :class:`FmuController`).

    Notes
    -----
    The FMU's native code runs in this process: use only FMUs you trust.
    """
    return FmuControllerBlock(
        FmuController(path, instance_name=name, parameters=parameters), dt, name
    )
