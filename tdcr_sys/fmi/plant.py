"""The plant FMU in a Python loop: :class:`FmuPlant` (FMPy, CoSimulation) and its block.

:class:`FmuPlant` steps an FMU of either FMI version that
:func:`tdcr_sys.fmi.build.build_fmu` makes; :class:`FmuPlantBlock` wraps
one as a discrete python-control block that replaces
:func:`tdcr_sys.blocks.plant_block` in :func:`tdcr_sys.loop.closed_loop`.

.. warning::
   An FMU is a program: :class:`FmuPlant` (and ``tdcr-sys simulate --plant
   fmu``) loads the ``.so`` inside it and runs its native code with the
   rights of the Python process.  Use only FMUs you trust.  The archive is
   bounded before it is extracted (:func:`tdcr_sys.fmi.check.check_archive`).
"""

from __future__ import annotations

import ctypes
import warnings
from pathlib import Path

import numpy as np

from tdcr_sys.blocks import Block, signal
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.files import scratch_folder
from tdcr_sys.fmi.build import build_fmu
from tdcr_sys.fmi.check import robot_from_model_description
from tdcr_sys.fmi.description import INPUT_NAMES, MODEL_IDENTIFIER, OUTPUT_NAMES, PARAMETER_NAMES
from tdcr_sys.fmi.instance import (
    WARNING_STATUS,
    FmuInstance,
    read_model_description,
)
from tdcr_sys.validation import check_array, check_number

__all__ = ["FmuPlant", "FmuPlantBlock", "fmu_plant_block"]


def _read_plant_description(path: Path):
    """The model description of ``path``, or ``FmuError`` if it is no CoSimulation plant FMU."""
    md = read_model_description(path)
    if md.coSimulation is None:
        raise FmuError(f"{path} has no CoSimulation interface", path=str(path))
    names = {v.name for v in md.modelVariables}
    missing = [n for n in INPUT_NAMES + OUTPUT_NAMES + PARAMETER_NAMES if n not in names]
    if missing:
        raise FmuError(f"{path} lacks the plant variables {missing[:3]}...", path=str(path))
    return md


class FmuPlant(FmuInstance):
    """The plant FMU stepped in CoSimulation through FMPy's ``FMU2Slave`` (or ``FMU3Slave``).

    Time is ``t_k = start_time + k dt`` (never accumulated).  Each
    :meth:`step` holds ``q_dot`` over ``[t_k, t_k + dt]``, which the FMU
    integrates exactly: ``q <- q + dt q_dot``.  FMUs of both FMI versions
    that :func:`~tdcr_sys.fmi.build.build_fmu` makes are accepted; an FMI
    3.0 FMU is terminated by a call it rejects (as the standard says), so
    after such an ``FmuError`` only :meth:`reset` (or :meth:`close`) is
    useful.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    dt : float, optional
        Communication step, s (> 0).  Default 1e-3.
    start_time : float, optional
        Time of the initial state, s.
    instance_name : str, optional
        FMI instance name.

    Attributes
    ----------
    path : Path
        The ``.fmu`` file.
    robot : Robot
        The robot of the FMU's parameter start values.
    log : collections.deque of (int, str)
        The FMU's last log messages with their FMI status (3 = fmi2Error,
        fmi3Error).  A call the FMU rejects raises
        :class:`~tdcr_sys.errors.FmuError` quoting its message.
    fmi3 : bool
        The FMU is an FMI 3.0 FMU.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    FmuError
        If the file is no plant FMU, is too large to extract
        (:func:`~tdcr_sys.fmi.check.check_archive`), its binary is missing or
        cannot be loaded, or the FMU cannot be instantiated.

    Warns
    -----
    RuntimeWarning
        When a step returns the FMU's warning status (the plant bent past
        ``theta_max``), quoting the FMU's message.

    Notes
    -----
    This runs the FMU's native code: use only FMUs you trust.

    Examples
    --------
    >>> with FmuPlant("build/tdcr_plant.fmu", dt=1e-3) as plant:  # doctest: +SKIP
    ...     y = plant.step(np.zeros(9))   # [p (3), psi (6), q (9)]
    """

    output_names = OUTPUT_NAMES
    input_names = INPUT_NAMES

    _what = "FMU"
    _closed_name = "FmuPlant"
    _read_description = staticmethod(_read_plant_description)

    def __init__(
        self,
        path: str | Path,
        dt: float = 1e-3,
        start_time: float = 0.0,
        instance_name: str = "plant",
    ):
        self.dt = check_number("dt", dt, 0.0, lo_open=True, unit="s")
        self.start_time = check_number("start_time", start_time, unit="s")
        super().__init__(path)
        try:
            self._vr = {v.name: v.valueReference for v in self._md.modelVariables}
            self.robot = robot_from_model_description(self._md)
            self._open(instance_name)
        except BaseException:
            self.close()  # free the instance and delete the extracted files
            raise

    def _open(self, instance_name: str) -> None:
        """Load, instantiate and initialize the FMU extracted to ``self._unzip``."""
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave as slave_class
        else:
            from fmpy.fmi2 import FMU2Slave as slave_class
        vrs = self._vr
        ident = self._md.coSimulation.modelIdentifier
        self._load(
            slave_class,
            ident,
            instance_name,
            f" for {ident!r} (missing, not a shared library for this platform, or without "
            "the FMI functions)",
        )
        self._slave = self._fmu  # the CoSimulation instance (the benchmark steps it directly)
        self._instantiate()
        if self.fmi3:
            self._do_step_out = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool())
            self._do_step_time = ctypes.c_double()
            self._do_step_refs = tuple(ctypes.byref(b) for b in self._do_step_out) + (
                ctypes.byref(self._do_step_time),
            )
        # preallocated ctypes buffers: fmpy's convenience setters allocate per call
        self._in_vr = (ctypes.c_uint * 9)(*[vrs[n] for n in INPUT_NAMES])
        self._in_val = (ctypes.c_double * 9)()
        self._in_np = np.ctypeslib.as_array(self._in_val)
        self._out_vr = (ctypes.c_uint * 18)(*[vrs[n] for n in OUTPUT_NAMES])
        self._out_val = (ctypes.c_double * 18)()
        self._out_np = np.ctypeslib.as_array(self._out_val)
        self._k = 0
        self._initialized = False
        self.reset()

    # -------------------------------------------------------------- state
    @property
    def time(self) -> float:
        """Current time ``t_k``, s."""
        return self.start_time + self._k * self.dt

    @property
    def steps(self) -> int:
        """Steps taken since the last :meth:`reset`."""
        return self._k

    def _start_configuration(self, psi_s, q0):
        """The checked ``psi_s`` (rad) to start from, from ``psi_s`` or ``q0``, or None."""
        if psi_s is not None and q0 is not None:
            raise ParameterError("give psi_s or q0, not both", name="q0", value=q0)
        if q0 is not None:
            q0 = check_array("q0", q0, (9,), what="tendon lengths, mm")
            psi_s = self.robot.config_from_tendons(q0)
            off = float(np.max(np.abs(self.robot.tendon_lengths(psi_s) - q0)))
            if off > 1e-9:
                raise ParameterError(
                    f"q0 is {off:.3g} mm away from any tendon map; the FMU's initial state is "
                    "the tendon map of psi_s",
                    name="q0",
                    value=q0,
                    allowed="a tendon map",
                )
        if psi_s is not None:
            psi_s = check_array("psi_s", psi_s, (6,), what="configuration, rad")
        return psi_s

    def reset(self, psi_s=None, q0=None) -> np.ndarray:
        """Re-initialize the FMU at ``start_time``; return the initial outputs.

        Parameters
        ----------
        psi_s : array_like, shape (6,), optional
            Initial configuration, rad; the state becomes its tendon map.
            Default: the FMU's ``psi_s`` start values (straight).
        q0 : array_like, shape (9,), optional
            Initial tendon lengths, mm, instead of ``psi_s``.  The FMU starts
            from a tendon map, so ``q0`` must be one (no common-mode offset
            from it larger than 1e-9 mm); otherwise ``ParameterError``.

        Returns
        -------
        ndarray, shape (18,)
            ``[p, psi, q]`` at the start, mm / rad / mm.
        """
        self._check_open()
        psi_s = self._start_configuration(psi_s, q0)
        s = self._slave
        with self._fmi_errors("reset"):
            if self.fmi3:
                s.reset()  # allowed in every state, also after a rejected call
                s.enterInitializationMode(startTime=self.start_time)
                if psi_s is not None:
                    s.setFloat64(
                        [self._vr[f"psi_s[{i}]"] for i in range(6)], [float(x) for x in psi_s]
                    )
                s.exitInitializationMode()
            else:
                if self._initialized:
                    s.reset()
                s.setupExperiment(startTime=self.start_time)
                s.enterInitializationMode()
                if psi_s is not None:
                    s.setReal(
                        [self._vr[f"psi_s[{i}]"] for i in range(6)], [float(x) for x in psi_s]
                    )
                s.exitInitializationMode()
        self._initialized = True
        self._k = 0
        return self.outputs()

    def step(self, q_dot) -> np.ndarray:
        """Hold ``q_dot`` (9, mm/s) for one step ``dt``; return the outputs after it.

        Parameters
        ----------
        q_dot : array_like, shape (9,)
            Tendon rates, mm/s.  Non-finite rates are the FMU's to refuse
            (an ``FmuError`` quoting its message).

        Returns
        -------
        ndarray, shape (18,)
            ``[p, psi, q]`` at ``t_{k+1}``: mm, rad, mm.

        Warns
        -----
        RuntimeWarning
            When the step bends the plant past ``theta_max`` (the FMU's
            warning, once per excursion); the step is taken.
        """
        self._check_open()
        # Only the shape is checked here, once per step of a loop: assigning would
        # broadcast a scalar to all nine rates.
        if np.shape(q_dot) != (9,):
            raise ParameterError(
                f"q_dot must be 9 tendon rates (mm/s), got shape {np.shape(q_dot)}",
                name="q_dot",
                value=q_dot,
                allowed="shape (9,)",
            )
        self._in_np[:] = q_dot
        s = self._slave
        with self._fmi_errors(f"step at t = {self.time} s"):
            if self.fmi3:
                s.fmi3SetFloat64(s.component, self._in_vr, 9, self._in_val, 9)
                status = s.fmi3DoStep(s.component, self.time, self.dt, True, *self._do_step_refs)
            else:
                s.fmi2SetReal(s.component, self._in_vr, 9, self._in_val)
                status = s.fmi2DoStep(s.component, self.time, self.dt, 1)
        if status == WARNING_STATUS:
            said = [m for st, m in self.log if st == WARNING_STATUS]
            message = said[-1] if said else "(no message)"
            warnings.warn(f"FMU step at t = {self.time} s: {message}", RuntimeWarning, stacklevel=2)
        self._k += 1
        return self.outputs()

    def outputs(self) -> np.ndarray:
        """Current outputs ``[p (3, mm), psi (6, rad), q (9, mm)]`` as a new array."""
        self._check_open()
        s = self._slave
        if self.fmi3:
            with self._fmi_errors("reading the outputs"):
                s.fmi3GetFloat64(s.component, self._out_vr, 18, self._out_val, 18)
        else:
            s.fmi2GetReal(s.component, self._out_vr, 18, self._out_val)
        return self._out_np.copy()

    def named_outputs(self) -> dict[str, float]:
        """Current outputs by FMI variable name (``p[0]``, ..., ``q[8]``)."""
        return dict(zip(OUTPUT_NAMES, self.outputs().tolist()))


class FmuPlantBlock(Block):
    """The plant FMU as a discrete python-control block, stepped with ``doStep``.

    Drop-in replacement for :func:`tdcr_sys.blocks.plant_block` in
    :func:`tdcr_sys.loop.closed_loop`: input ``q_dot`` (mm/s), outputs
    ``p`` (mm), ``psi`` (rad), ``q`` (mm) and states ``q`` (mm), no direct
    feedthrough.  The state python-control keeps is the FMU's: each update
    holds ``q_dot`` over one communication step ``fmu.dt`` and returns the
    FMU's new ``q``.  When python-control asks for a state the FMU is not
    in (the initial state, or a rewind), the FMU is re-initialized at it;
    that must be a tendon map (the FMU starts from the tendon map of its
    ``psi_s``).

    Parameters
    ----------
    fmu : FmuPlant
        The open FMU; its ``dt`` (s) is the block's sample time.
    name : str, optional
        Block name.

    Attributes
    ----------
    fmu : FmuPlant
        The FMU the block steps.
    """

    fmu: FmuPlant

    def __init__(self, fmu: FmuPlant, name: str = "plant"):
        if not isinstance(fmu, FmuPlant):
            raise ParameterError(
                f"fmu must be an FmuPlant, got {type(fmu).__name__}", name="fmu", value=fmu
            )
        super().__init__(
            self._update,
            self._output,
            inputs=signal("q_dot", 9),
            outputs=signal("p", 3) + signal("psi", 6) + signal("q", 9),
            states=signal("q", 9),
            dt=fmu.dt,
            name=name,
            feedthrough=False,
        )
        self.fmu = fmu
        self._y = fmu.outputs()  # the FMU's outputs at its current state

    def _sync(self, x) -> None:
        """Follow python-control if it asks for a state the FMU is not in."""
        if not np.array_equal(x, self._y[9:]):
            self._y = self.fmu.reset(q0=x)

    def _update(self, t, x, u, params):
        self._sync(x)
        self._y = self.fmu.step(u)
        return self._y[9:].copy()

    def _output(self, t, x, u, params):
        self._sync(x)
        return self._y.tolist()


def fmu_plant_block(path=None, dt: float = 1e-3, name: str = "plant") -> FmuPlantBlock:
    """The plant FMU at ``path`` as a discrete python-control block (see :class:`FmuPlantBlock`).

    Parameters
    ----------
    path : str or Path, optional
        The ``.fmu``; default: build one from ``fmu/`` into a temporary folder.
    dt : float, optional
        Communication step, s (> 0).
    name : str, optional
        Block name (also the FMI instance name).

    Returns
    -------
    FmuPlantBlock
        With attribute ``fmu`` (the :class:`FmuPlant`).

    Raises
    ------
    FmuError
        If the file is no loadable plant FMU (see :class:`FmuPlant`).

    Notes
    -----
    A given FMU's native code runs in this process: use only FMUs you trust.
    """
    if path is None:
        # FmuPlant runs from its own extracted copy: the built .fmu can go at once
        with scratch_folder("tdcr_fmu_") as tmp:
            built = build_fmu(tmp / f"{MODEL_IDENTIFIER}.fmu")
            plant = FmuPlant(built, dt=dt, instance_name=name)
    else:
        plant = FmuPlant(path, dt=dt, instance_name=name)
    return FmuPlantBlock(plant, name=name)
