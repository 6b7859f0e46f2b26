"""The loop as a fixed-step co-simulation master runs it, in Python and in libcosim and Ecos.

libcosim (``fixed_step_algorithm``) and Ecos (``fixed_step_algorithm``)
both run the SSP package of :mod:`tdcr_sys.fmi.ssp` as a Jacobi master
(read from their sources and measured, docs/guide/ssp.md):

* initialization: in initialization mode, the outputs are read and
  passed to the connected inputs as many times as there are FMUs, so at
  ``t_0`` the controller sees the plant's start outputs ``h(q_0)`` and the
  plant gets ``q_dot = g(t_0, h(q_0))``, as in the all-Python loop;
* step ``k`` (``t_k -> t_k+1``): every FMU steps with the inputs it holds;
  then the outputs are read and passed on.  The plant integrates ``q_k+1
  = q_k + dt u_k``; the controller (no state, direct feedthrough: its
  outputs at a communication point are the blocks' at that time for the
  inputs it holds) is read at ``t_k+1`` while it still holds the plant's
  outputs of ``t_k``.

So for ``k >= 1`` the plant's rate is ``u_k = g(t_k, h(q_k-1))``: the
controller acts at the right time on a measurement one sample old.  The
all-Python loop has ``u_k = g(t_k, h(q_k))``.  :func:`jacobi_plant_block`
is the plant with exactly that one-sample measurement delay (and the
initial exchange), so that ``simulate(..., plant=jacobi_plant_block(...))``
runs the master's semantics with the existing evaluator, and
:func:`simulate_jacobi` does that for a scenario, optionally on a master's
clock (:func:`master_clock`: libcosim's integer nanoseconds, Ecos's summed
steps), with which the 30 s circle in either importer equals the Python
run bit for bit; ``engine="compiled"`` runs the same in C.  :func:`run_ssp`
runs the package itself in libcosim or Ecos (in a subprocess) and returns
what was read after each step.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tdcr_sys.errors import FmuError, ParameterError, ToolNotFoundError
from tdcr_sys.plants.jacobi import ClockTrajectory, JacobiPlant, JacobiPlantBlock, MasterClock
from tdcr_sys.robot import Robot
from tdcr_sys.validation import check_choice, check_integer, check_number

__all__ = [
    "IMPORTERS",
    "CLOCKS",
    "master_clock",
    "ClockTrajectory",
    "MasterClock",
    "JacobiPlant",
    "JacobiPlantBlock",
    "jacobi_plant_block",
    "simulate_jacobi",
    "plant_tip",
    "importer_env",
    "CosimRun",
    "run_ssp",
    "default_record",
]

IMPORTERS = ("libcosim", "ecos")


def jacobi_plant_block(robot: Robot | None = None, dt: float = 1e-3, name: str = "plant"):
    """The plant with a fixed-step master's one-sample measurement delay.

    See :class:`tdcr_sys.plants.jacobi.JacobiPlantBlock`.

    Parameters
    ----------
    robot : Robot, optional
        Robot geometry (default the paper's).
    dt : float, optional
        Sample time, s (> 0).
    name : str, optional
        Block name.

    Returns
    -------
    JacobiPlantBlock
    """
    return JacobiPlantBlock(Robot() if robot is None else robot, dt, name)


CLOCKS = ("exact", "libcosim", "ecos")


def master_clock(clock: str, steps: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The times and step sizes a master hands the FMUs, in its floating-point arithmetic.

    Parameters
    ----------
    clock : {"exact", "libcosim", "ecos"}
        ``exact``: ``t_k = k dt``, step ``dt`` (the Python loop's);
        ``libcosim``: integer nanoseconds, ``t_k = (k n) / 1e9`` in double,
        step ``h_k = t_k+1 - t_k`` (libcosim's ``to_double_duration``);
        ``ecos``: ``t_k+1 = t_k + dt`` added up, step ``dt``.
    steps : int
        Number of steps.
    dt : float
        Communication step, s (libcosim: a whole number of nanoseconds).

    Returns
    -------
    times : ndarray, shape (steps + 1,)
        The controller's time at which the rate the plant integrates over
        step k was made (``t_0``; then the end of step k - 1: the
        controller's ``t + h``), s.
    step_sizes : ndarray, shape (steps,)
        The plant's step size in step k, s.
    """
    check_choice("clock", clock, CLOCKS)
    steps = check_integer("steps", steps, 1)
    dt = check_number("dt", dt, 0.0, lo_open=True, unit="s")
    if clock == "exact":
        return np.arange(steps + 1) * dt, np.full(steps, dt)
    if clock == "libcosim":
        ns = round(dt * 1e9)
        if ns < 1 or abs(ns * 1e-9 - dt) > 1e-12 * dt:
            raise ParameterError(
                f"libcosim steps in whole nanoseconds; dt = {dt!r} s is not", name="dt", value=dt
            )
        points = np.arange(steps + 1, dtype=np.int64) * ns / 1e9  # ns count / 1e9, as C++
        sizes = points[1:] - points[:-1]
        times = np.empty(steps + 1)
        times[0] = 0.0
        times[1:] = points[:-1] + sizes  # the controller's inst->time = t + h
        return times, sizes
    times = np.empty(steps + 1)
    times[0] = 0.0
    for k in range(steps):  # one addition per step, in order
        times[k + 1] = times[k] + dt
    return times, np.full(steps, dt)


def simulate_jacobi(
    scenario="circle",
    disturbance: str = "none",
    dt: float = 1e-3,
    clock: str = "exact",
    engine: str = "fast",
    plant=None,
    **kwargs,
):
    """:func:`tdcr_sys.simulate.simulate` with the semantics of libcosim's and Ecos's master.

    Parameters
    ----------
    scenario : str, optional
        ``"circle"`` or ``"spiral"``.
    disturbance : {"none", "paper", "differential"}, optional
        Disturbance preset.
    dt : float, optional
        Step, s (the SSP's communication step).
    clock : {"exact", "libcosim", "ecos"}, optional
        Whose time arithmetic (:func:`master_clock`): the trajectory is
        read at that master's times and the plant steps by its step sizes
        (the disturbance's time stays ``k dt``).  Default ``t_k = k dt``.
    engine : {"fast", "control", "compiled"}, optional
        ``fast`` (default): the Python blocks through
        :class:`JacobiPlantBlock` and :class:`ClockTrajectory`;
        ``control``: python-control's ``input_output_response`` of the same
        loop; ``compiled``: the same semantics in C
        (:mod:`tdcr_sys.compiled.engine`, a built-in trajectory only), tens
        of times faster: the same numbers bit for bit, but for ``q_dot_cmd``
        while the measured pose is straight (round-off of the pseudo-inverse's
        SVD, as in ``simulate(..., engine="compiled")``; the motor's rates
        and so the states stay equal where it saturates, as from straight).
        A plant other than the CC one runs in ``fast`` or ``control``.
    plant : Plant, str or dict, optional
        The plant the master couples, as :func:`tdcr_sys.plants.as_plant`
        takes it (default the CC plant; e.g. ``{"kind": "cosserat",
        "tip_force": [0, 0.05, 0]}``, the Cosserat plant FMU's package):
        :class:`JacobiPlant` ``plant=``.
    **kwargs
        Further arguments of :func:`~tdcr_sys.simulate.simulate`
        (``duration``, ``psi_s``, ``robot``, ``trajectory``, block
        parameters); not ``solver``.

    Returns
    -------
    SimulationResult
        Its outputs are the loop's signals as the controller saw them
        (``p``, ``psi``, ``q`` one step late); its states the plant's;
        the plant's tip at each step is :func:`plant_tip` of it.
    """
    from tdcr_sys.plants import as_plant
    from tdcr_sys.scenarios import get_scenario
    from tdcr_sys.simulate import simulate

    if "solver" in kwargs:
        raise ParameterError("simulate_jacobi sets solver itself", name="solver")
    robot = kwargs.get("robot")
    if robot is None:
        from tdcr_sys.parameters import split_params

        robot_kw, _ = split_params({k: v for k, v in kwargs.items() if k != "robot"})
        robot = Robot(**robot_kw)
    check_choice("clock", clock, CLOCKS)
    master = None
    if clock != "exact":
        traj = kwargs.get("trajectory") or get_scenario(scenario).trajectory
        duration = kwargs.get("duration") or getattr(traj, "duration", None)
        duration = duration or get_scenario(scenario).duration
        steps = check_integer("steps", round(duration / dt), 1)
        master = MasterClock(*master_clock(clock, steps, dt))
    # None stays None: the CC plant's own Jacobi block, as before any other plant
    inner = None if plant is None else as_plant(plant, robot)
    coupled = JacobiPlant(robot, clock=master, plant=inner)
    return simulate(scenario, disturbance, dt=dt, plant=coupled, engine=engine, **kwargs)


def plant_tip(result) -> np.ndarray:
    """The plant's own tip at each kept step of a run, from its states.

    Parameters
    ----------
    result : SimulationResult
        A run (its ``states`` are the tendon lengths, mm, and its system
        is the loop).

    Returns
    -------
    ndarray
        Shape (3, N), mm: the plant's output ``p`` at the states
        (:meth:`tdcr_sys.plants.base.Plant.tip`), where the run's outputs
        are what the controller saw.
    """
    return result.system.plant.tip(result.states)


# ------------------------------------------------------------ the importers

_LIBCOSIM_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    ssp, case, out = sys.argv[1], json.load(open(sys.argv[2])), sys.argv[3]
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp, step_size=round(case["dt"] * 1e9))  # ns
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    reads = []
    for element, names in case["record"]:
        if element not in index:
            sys.exit(f"libcosim: the SSP has no component {element!r}")
        ref = {v.name.decode(): v.reference for v in ex.slave_variables(index[element])}
        missing = [n for n in names if n not in ref]
        if missing:
            sys.exit(f"libcosim: component {element!r} has no variables {missing}")
        reads.append((index[element], [ref[n] for n in names]))
    rows = np.empty((case["steps"], sum(len(r) for _, r in reads)))
    for k in range(case["steps"]):
        if not ex.step(1):
            sys.exit(f"libcosim: step {k} failed")
        rows[k] = [v for idx, refs in reads for v in obs.last_real_values(idx, refs)]
    np.save(out, rows)
    """
)

_ECOS_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    from ecospy import EcosLib, EcosSimulation

    ssp, case, out = sys.argv[1], json.load(open(sys.argv[2])), sys.argv[3]
    EcosLib.set_log_level("warn")
    sim = EcosSimulation(ssp_path=ssp, step_size=case["dt"])
    if not sim.init(parameter_set=case["parameter_set"]):
        sys.exit("Ecos: init failed")
    ids = [f"{element}::{n}" for element, names in case["record"] for n in names]
    rows = np.empty((case["steps"], len(ids)))
    for k in range(case["steps"]):
        sim.step()
        rows[k] = [sim.get_real(i) for i in ids]
    sim.terminate()
    np.save(out, rows)
    """
)


def default_record() -> list[tuple[str, list[str]]]:
    """What :func:`run_ssp` reads by default: the plant's and the controller's signals.

    Returns
    -------
    list of (str, list of str)
        ``plant``: ``p``, ``psi``, ``q`` and its input ``q_dot``;
        ``controller``: ``q_dot``, ``p_d``, ``e``, ``q_dot_cmd``,
        ``omega``, ``hold`` (indexed names).
    """

    def names(*sigs):
        return [f"{s}[{i}]" for s, n in sigs for i in range(n)]

    return [
        ("plant", names(("p", 3), ("psi", 6), ("q", 9), ("q_dot", 9))),
        (
            "controller",
            names(("q_dot", 9), ("p_d", 3), ("e", 3), ("q_dot_cmd", 9), ("omega", 9), ("hold", 9)),
        ),
    ]


@dataclass
class CosimRun:
    """What an importer read after each step of an SSP run.

    Attributes
    ----------
    importer : str
        ``libcosim`` or ``ecos``.
    time : ndarray
        ``t_k = k dt`` of the rows, k = 1..steps, s.
    values : dict
        ``"element.variable"`` -> ndarray (steps,), as read after each
        step.  Outputs are the same in both importers; an *input* read
        after step k is, in libcosim, the value the FMU held during step
        k and, in Ecos, the value passed on for step k+1 (Ecos passes the
        values on before it returns).  Ecos reads the controller's outputs
        again after that hand-over (for the new inputs); libcosim returns
        those read right after the step.
    wall_time_s : float
        The importer process's run time, s.
    """

    importer: str
    time: np.ndarray
    values: dict
    wall_time_s: float

    def signal(self, element: str, name: str) -> np.ndarray:
        """An indexed signal, shape (size, steps): ``signal("plant", "p")`` is the tip, mm.

        Parameters
        ----------
        element : str
            Component name.
        name : str
            Signal name without index (``p``, ``q_dot``...).
        """
        rows, i = [], 0
        while f"{element}.{name}[{i}]" in self.values:
            rows.append(self.values[f"{element}.{name}[{i}]"])
            i += 1
        if not rows:
            raise ParameterError(
                f"the run recorded no {element}.{name}[...]", name=f"{element}.{name}"
            )
        return np.array(rows)


def _tbb_library_dir() -> Path | None:
    """Folder of libtbb.so.12 from the ``tbb`` wheel (ecospy's libecosc.so needs it)."""
    try:
        files = importlib.metadata.files("tbb") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == "libtbb.so.12":
            return Path(f.locate()).resolve().parent
    return None


def importer_env(importer: str) -> dict:
    """The environment a subprocess needs to load ``importer`` (a copy of this one's).

    Ecos's libecosc.so needs libtbb.so.12, which the ``tbb`` wheel puts in
    ``<prefix>/lib``, outside the loader's search path: its folder goes
    first in ``LD_LIBRARY_PATH``, which the loader reads at process start
    only (hence a subprocess).

    Parameters
    ----------
    importer : {"libcosim", "ecos"}
        The co-simulation master.

    Returns
    -------
    dict
        Environment variables for ``subprocess.run(..., env=...)``.

    Raises
    ------
    ToolNotFoundError
        When its Python package (or, for Ecos, the tbb library) is missing.
    """
    module = {"libcosim": "libcosimpy", "ecos": "ecospy"}[importer]
    if importlib.util.find_spec(module) is None:
        raise ToolNotFoundError(
            f"running the SSP in {importer} needs {module} (pip install {module})"
        )
    env = dict(os.environ)
    if importer == "ecos":
        tbb = _tbb_library_dir()
        if tbb is None:
            raise ToolNotFoundError("ecospy needs libtbb.so.12: pip install tbb")
        # the loader reads LD_LIBRARY_PATH at process start only: hence the subprocess
        env["LD_LIBRARY_PATH"] = os.pathsep.join(
            p for p in (str(tbb), env.get("LD_LIBRARY_PATH", "")) if p
        )
    return env


def run_ssp(
    ssp: str | Path,
    importer: str = "libcosim",
    steps: int = 30_000,
    dt: float = 1e-3,
    record=None,
    timeout: float = 600.0,
) -> CosimRun:
    """Run an SSP package in libcosim or Ecos (a subprocess); what was read after each step.

    Parameters
    ----------
    ssp : str or Path
        The ``.ssp`` (e.g. from :func:`tdcr_sys.fmi.ssp.build_ssp`).
    importer : {"libcosim", "ecos"}, optional
        libcosim (``libcosimpy``: ``CosimExecution.from_ssp_file``, its
        fixed-step algorithm) or Ecos (``ecospy``: ``EcosSimulation``
        from the SSP, parameter set :data:`tdcr_sys.fmi.ssp.PARAMETER_SET`).
    steps : int, optional
        Number of steps (30 000: the 30 s circle at 1 ms).
    dt : float, optional
        Communication step, s.
    record : list of (str, list of str), optional
        ``(element, variable names)`` to read; default :func:`default_record`.
    timeout : float, optional
        Bound of the importer's run time, s.

    Returns
    -------
    CosimRun

    Raises
    ------
    ToolNotFoundError
        If the importer's package is not installed.
    FmuError
        If the importer fails (its message quoted) or times out.

    Notes
    -----
    The importer loads the FMUs' native code: use only packages you trust.
    """
    import time as _time

    from tdcr_sys.fmi.ssp import PARAMETER_SET

    check_choice("importer", importer, IMPORTERS)
    steps = check_integer("steps", steps, 1)
    dt = check_number("dt", dt, 0.0, lo_open=True, unit="s")
    ssp = Path(ssp).resolve()
    if not ssp.is_file():
        raise ParameterError(f"no SSP package at {ssp}", name="ssp", value=str(ssp))
    record = default_record() if record is None else [(e, list(n)) for e, n in record]
    env = importer_env(importer)
    script = _LIBCOSIM_SCRIPT if importer == "libcosim" else _ECOS_SCRIPT
    case = {"dt": dt, "steps": steps, "record": record, "parameter_set": PARAMETER_SET}
    with tempfile.TemporaryDirectory(prefix="tdcr_cosim_") as tmp:
        tmp = Path(tmp)
        (tmp / "run.py").write_text(script)
        (tmp / "case.json").write_text(json.dumps(case))
        start = _time.perf_counter()
        try:
            proc = subprocess.run(
                [
                    sys.executable,
                    str(tmp / "run.py"),
                    str(ssp),
                    str(tmp / "case.json"),
                    str(tmp / "rows.npy"),
                ],
                capture_output=True,
                text=True,
                timeout=timeout,
                env=env,
                cwd=tmp,
            )
        except subprocess.TimeoutExpired as exc:
            raise FmuError(f"{importer} did not finish {steps} steps in {timeout:g} s") from exc
        wall = _time.perf_counter() - start
        if proc.returncode != 0 or not (tmp / "rows.npy").is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
            raise FmuError(
                f"{importer} failed to run {ssp.name} (exit status {proc.returncode}): "
                + " | ".join(tail),
                status=proc.returncode,
                path=str(ssp),
            )
        rows = np.load(tmp / "rows.npy")
    keys = [f"{e}.{n}" for e, names in record for n in names]
    values = {k: rows[:, j].copy() for j, k in enumerate(keys)}
    return CosimRun(importer, np.arange(1, steps + 1) * dt, values, wall)
