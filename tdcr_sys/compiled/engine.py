"""The compiled engine: the whole loop of Fig. 3 in C, one call per chunk of steps.

``simulate(..., engine="compiled")`` runs the loop that
:func:`tdcr_sys.loop.closed_loop` built, not in its Python blocks but in
the C mirror of them (``fmu/blocks.c``, the plant ``fmu/model.c``), stepped
by ``fmu/engine.c``: one ctypes call per chunk of
:data:`tdcr_sys.recording.CHUNK_STEPS` steps, written into numpy arrays that
go to the run's :class:`~tdcr_sys.recording.Recorder` as the Python
engine's chunks do (same metrics, result files and kept copy; memory stays
bounded).  The numbers come from the structs filled from the loop's own
robot, model robot, parameters and trajectory
(:mod:`tdcr_sys.compiled.structs`), so the Python blocks stay the one
readable reference and the C code its mirror.

The shared library is built on first use from the package's C sources
(:func:`tdcr_sys.compiled.build.shared_library`), cached and rebuilt when
those sources change.

What it runs: the fixed-step discrete loop of the built-in plant with a
built-in trajectory (circle, spiral, fixed point, waypoints), and the
continuous loop of the adaptive solver (:func:`continuous_loop`: the same
blocks at the times and states LSODA asks for); for the orientation tasks
(``task="pointing"`` or ``"pose"``) their blocks (``fmu/orientation.c``) on
the built-in desired orientations (``PointAt``, ``TurningPose``, waypoint
directions), with the outputs ``e_o``, ``rot``, ``dir_d`` or ``rot_d``
after the position task's 60.  A replacement plant
(``plant=``, e.g. the FMU) and a Python trajectory (a callable or an
object of one's own) need the Python engines.

What has a C twin is said in one place, :data:`TWINS`: the blocks
:func:`tdcr_sys.loop.closed_loop` builds and the plants of
:mod:`tdcr_sys.plants` by kind -- the CC plant, the CC plant as a
fixed-step co-simulation master couples it (``jacobi``: its outputs one
step late, the master's step sizes, the path read on the master's clock:
``tdcr_engine_run_jacobi`` of fmu/engine.c), and the Cosserat rod
(``cosserat``: the C rod solver as the plant, called from the C loop,
:mod:`tdcr_sys.compiled.rod_plant`; its tensions after the other outputs).
A loop with any other part is refused by name before anything runs.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from tdcr_sys.compiled.structs import COMPILED_TRAJECTORIES, TASK_CODES
from tdcr_sys.csources import check_layout
from tdcr_sys.errors import NonFiniteError, ParameterError, SolverError
from tdcr_sys.orientation_paths import position_path
from tdcr_sys.recording import CHUNK_STEPS, RunEnd
from tdcr_sys.robot import beyond_reach
from tdcr_sys.scenarios import check_reachable

__all__ = [
    "TWINS",
    "run_compiled",
    "continuous_loop",
    "floor_seconds",
    "check_compiled",
    "compiled_reachable",
    "engine_library",
    "LoopStructs",
    "Status",
]

# What the C code has a twin of: the loop's parts (block name -> kinds, the
# position task's and the orientation tasks' of tdcr_sys.loop.block_kind) and
# the trajectories (blocks.h, TDCR_TRAJ_*; orientation.h, TDCR_ORIENT_*).
TWINS = {
    "trajectory": ("trajectory", "pointing-trajectory", "pose-trajectory"),
    "controller": ("controller", "pointing-controller", "pose-controller"),
    "ik": ("ik", "pointing-ik", "pose-ik"),
    "tendon_map": ("tendon_map",),
    "motor": ("motor",),
    "plant": ("cc", "jacobi", "cosserat"),
}

# Results of fmu/engine.c's functions (ENG_*).
_OK, _NONFINITE, _PATH_ENDED, _BAD_ARGS, _PLANT_FAILED = 0, 1, 2, 3, 4

_LIB = None


class Status(ctypes.Structure):
    """Where a C run stopped and why (``TdcrEngineStatus`` of fmu/engine.c)."""

    _fields_ = [
        ("status", ctypes.c_int),
        ("block", ctypes.c_int),
        ("signal", ctypes.c_int),
        ("step", ctypes.c_long),
        ("value", ctypes.c_double),
        ("msg", ctypes.c_char * 256),
    ]


def engine_library() -> ctypes.CDLL:
    """The engine's shared library: built on first use, rebuilt when the C sources change.

    Returns
    -------
    ctypes.CDLL
        ``tdcr_engine`` with the argument types of its functions set.

    Raises
    ------
    ToolNotFoundError
        When it has to be built and no C compiler is found.
    BuildError
        When the sources do not compile.
    """
    global _LIB
    from tdcr_sys.compiled.build import shared_library

    # asked for each loop (a hash of the sources, a few milliseconds), so that
    # changed sources give a new library also in a long-lived process
    lib = shared_library("engine.c", "tdcr_engine")
    if lib is not _LIB:
        ptr = ctypes.c_void_p
        dbl_p = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        out_p = ctypes.c_void_p  # None allowed: not written
        # the loop's structs: plant, model, controller, IK, motor, path, task, orientation,
        # and the outside plant (the rod's hook; None: the CC plant)
        run_args = [ptr] * 9 + [ctypes.c_double, ctypes.c_long, ctypes.c_long, dbl_p]
        lib.tdcr_engine_run.argtypes = run_args + [out_p, out_p, ctypes.POINTER(Status)]
        lib.tdcr_engine_run.restype = ctypes.c_int
        lib.tdcr_engine_floor.argtypes = run_args + [ctypes.POINTER(Status)]
        lib.tdcr_engine_floor.restype = ctypes.c_int
        lib.tdcr_engine_positions.argtypes = [
            ptr,
            ctypes.c_double,
            ctypes.c_long,
            ctypes.c_long,
            dbl_p,
            ctypes.POINTER(Status),
        ]
        lib.tdcr_engine_positions.restype = ctypes.c_int
        lib.tdcr_engine_run_jacobi.argtypes = [ptr] * 9 + [
            ctypes.c_double,
            out_p,  # times (None: k dt)
            ctypes.c_long,
            out_p,  # step sizes (None: dt)
            ctypes.c_long,
            ctypes.c_long,
            ctypes.c_long,
            dbl_p,
            dbl_p,
            out_p,
            out_p,
            ctypes.POINTER(Status),
        ]
        lib.tdcr_engine_run_jacobi.restype = ctypes.c_int
        lib.tdcr_engine_positions_at.argtypes = [
            ptr,
            dbl_p,
            ctypes.c_long,
            ctypes.c_long,
            dbl_p,
            ctypes.POINTER(Status),
        ]
        lib.tdcr_engine_positions_at.restype = ctypes.c_int
        lib.tdcr_engine_eval.argtypes = [ptr] * 9 + [ctypes.c_long, dbl_p, dbl_p, out_p, out_p]
        lib.tdcr_engine_eval.argtypes += [ctypes.POINTER(Status)]
        lib.tdcr_engine_eval.restype = ctypes.c_int
        lib.tdcr_engine_noutputs.argtypes = [ctypes.c_int]
        lib.tdcr_engine_noutputs.restype = ctypes.c_int
        _LIB = lib
    return lib


def check_compiled(loop) -> None:
    """Refuse, before anything runs, a loop the compiled engine has no twin of.

    Parameters
    ----------
    loop : ClosedLoop
        The loop (:func:`tdcr_sys.loop.closed_loop`).

    Raises
    ------
    ParameterError
        Naming the part (block, plant or trajectory) without a C twin and
        what is allowed.
    """
    for name, kind in loop.context.parts:
        if kind in TWINS.get(name, ()):
            continue
        twins = "; ".join(f"{n}: {', '.join(k)}" for n, k in TWINS.items())
        if name == "plant":
            what = f"plant {kind!r}: a replacement plant (plant=..., e.g. the FMU)"
        else:
            what = f"block {name!r} ({kind})"
        raise ParameterError(
            f"engine='compiled' has no C twin of the {what} needs engine='fast' or "
            f"'control' (the C twins: {twins})",
            name=name,
            value=kind,
            allowed=twins,
        )
    path = position_path(loop.path)
    if type(path) not in COMPILED_TRAJECTORIES:
        kinds = ", ".join(t.__name__ for t in COMPILED_TRAJECTORIES)
        what = type(path).__name__
        if loop.context.clock_times is not None:
            what = f"{type(loop.trajectory).__name__} around a {what}"
        raise ParameterError(
            f"engine='compiled' runs the built-in trajectories ({kinds}) in C, also on a "
            f"master's clock; this {what} (e.g. a Python callable) needs engine='fast'",
            name="trajectory",
            value=loop.trajectory,
            allowed=kinds,
        )
    if loop.context.clock_times is not None and loop.plant.coupling != "jacobi":
        raise ParameterError(
            "engine='compiled' reads a path on a master's clock (ClockTrajectory) only "
            "with the plant a master couples (tdcr_sys.cosim.simulate_jacobi); with the "
            "built-in plant use engine='fast'",
            name="trajectory",
            value=loop.trajectory,
        )


class LoopStructs:
    """The C structs of one loop, filled from its context and kept alive together.

    Parameters
    ----------
    sys : ClosedLoop
        A loop of :func:`tdcr_sys.loop.closed_loop`.
    params : dict, optional
        Parameter overrides (the loop's own parameters otherwise).
    """

    def __init__(self, sys, params=None):
        from tdcr_sys.compiled import structs

        check_compiled(sys)
        robot, model = sys.robot, sys.model_robot
        check_layout(robot, needs=structs.ENGINE)
        params = sys.params if not params else {**sys.params, **sys.check_params(params)}
        self._jacobi(sys)
        # asked once per loop: finding it hashes the C sources (a few ms)
        self.lib = engine_library()
        self.plant = structs.plant_model(robot)
        self.model = structs.geometry(model)
        self.ctrl = structs.controller_params(params)
        self.ik = structs.ik_params(params, model)
        self.motor = structs.motor_params(params, robot)
        # the spline's arrays live as long as this object (the struct points into them)
        self.traj = structs.trajectory(position_path(sys.path))
        # the loop's own (a clock's wrapper too): its errors are the Python engine's
        self.trajectory = sys.trajectory
        self.task_code = TASK_CODES[sys.task]
        self.task = self.orient = None
        if sys.task != "position":
            self.task = structs.task_params(params, sys.task, model)
            self.orient = structs.orientation(sys.path)
        # the rod plant's C solver, warm-started over the loop's runs as its block's is
        self.rod = None
        if sys.plant.kind == "cosserat":
            from tdcr_sys.compiled.rod_plant import CompiledRodPlant

            self.rod = CompiledRodPlant(sys.plant)
        self.pointers = tuple(
            ctypes.c_void_p(None) if s is None else ctypes.cast(ctypes.pointer(s), ctypes.c_void_p)
            for s in (
                self.plant,
                self.model,
                self.ctrl,
                self.ik,
                self.motor,
                self.traj,
                self.task,
                self.orient,
            )
        ) + (ctypes.c_void_p(None) if self.rod is None else self.rod.pointer(),)
        self.noutputs = self.lib.tdcr_engine_noutputs(self.task_code)
        if self.rod is not None:
            self.noutputs += sys.robot.n_tendons  # the tensions after the other outputs

    def _jacobi(self, sys) -> None:
        """``jacobi``, ``times`` and ``step_sizes`` of the loop: a master's coupling, or not."""
        plant = sys.plant
        self.jacobi = plant.coupling == "jacobi"
        times = sys.context.clock_times
        self.times = None if times is None else np.ascontiguousarray(times, dtype=float)
        self.step_sizes = None
        if not self.jacobi:
            return
        if plant.robot != sys.robot:
            # the C plant is the loop's robot: a plant of another robot is another run
            raise ParameterError(
                "engine='compiled' runs the Jacobi plant of the loop's own robot; this "
                "plant's robot differs: build it from the same Robot, or use engine='fast'",
                name="plant",
                value=plant.robot,
            )
        sizes = plant.clock.step_sizes if plant.clock is not None else plant.step_sizes
        if sizes is not None:
            self.step_sizes = np.ascontiguousarray(sizes, dtype=float).ravel()

    @classmethod
    def of(cls, sys, params=None) -> LoopStructs:
        """The structs of ``sys``, made once per loop (the reach check and the run share them).

        Parameters
        ----------
        sys : ClosedLoop
            A loop of :func:`tdcr_sys.loop.closed_loop`; its structs are
            kept in its :attr:`~tdcr_sys.loop.closed.ClosedLoop.twin`.
        params : dict, optional
            Parameter overrides: structs of their own, not kept.
        """
        if params:
            return cls(sys, params)
        if sys.twin is None:
            sys.twin = cls(sys)
        return sys.twin


def _raise_status(st: Status, sys, dt, loop: LoopStructs, time=None, state=None):
    """The Python engine's error for a C stop (same type, same message) at step ``st.step``.

    ``time`` (s) when the stop is not at ``st.step * dt`` (the continuous
    loop); ``state`` the tendon lengths of the stop (mm; a plant's failure).
    """
    t = float(st.step * dt) if time is None else time
    if st.status == _PLANT_FAILED and loop.rod is not None:
        loop.rod.raise_failure(t, state)
    if st.status == _NONFINITE:
        block = sys.syslist[st.block]
        sig = block.output_labels[st.signal]
        raise NonFiniteError.at(block.name, sig, st.value, t)
    if st.status == _PATH_ENDED:
        # the trajectory's own check says it in its own words
        traj = loop.trajectory
        traj.position(t)
        if loop.task is not None:
            # also the desired orientation (a PointAt path reaching its target)
            (traj.rotation if loop.task_code == TASK_CODES["pose"] else traj.direction)(t)
            traj.angular_velocity(t)
    raise SolverError(f"the compiled engine stopped at step {st.step}: {st.msg.decode()}")


def compiled_reachable(sys, steps: int, dt: float) -> None:
    """:func:`tdcr_sys.scenarios.check_reachable` of a run's times, with the C trajectory.

    The desired positions of every ``t_i = i dt`` come from the engine's
    trajectory code in chunks (the Python check, point by point, was the
    largest part of a short compiled run); at the first point beyond the
    reach the Python check runs on that time alone, so the error is the
    same.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        The loop.
    steps : int
        The run's last step index.
    dt : float
        Step, s.

    Raises
    ------
    UnreachableError
        At the first point beyond the robot's reach.
    """
    loop = LoopStructs.of(sys)
    lib = loop.lib
    times = _clock(loop, steps)
    reach = sys.robot.reach()
    limit = reach * (1.0 + 1e-12)
    st = Status()
    for a in range(0, steps + 1, CHUNK_STEPS):
        n = min(steps + 1, a + CHUNK_STEPS) - a
        pts = np.empty((n, 3))
        if times is None:
            rc = lib.tdcr_engine_positions(loop.pointers[5], dt, a, n, pts, ctypes.byref(st))
        else:  # on a master's clock, as its ClockTrajectory reads the path
            rc = lib.tdcr_engine_positions_at(loop.pointers[5], times, a, n, pts, ctypes.byref(st))
        if rc == _PATH_ENDED:
            _raise_status(st, sys, dt, loop)
        if rc != _OK:
            raise SolverError(f"the compiled engine refused the trajectory: {st.msg.decode()}")
        bad = ~np.all(np.isfinite(pts), axis=1) | np.any(np.abs(pts) > limit, axis=1)
        bad |= np.einsum("ij,ij->i", pts, pts) > limit * limit
        for j in np.nonzero(bad)[0]:
            # decide with the Python rule (exact norm), which also words the error
            t = float((a + j) * dt)
            p = np.asarray(sys.trajectory.position(t), dtype=float)
            if not np.all(np.isfinite(p)) or beyond_reach(p, reach) is not None:
                check_reachable(sys.trajectory, [t], reach)


def _clock(loop: LoopStructs, steps: int) -> np.ndarray | None:
    """The loop's master times, refused when they do not cover steps 0 .. ``steps``."""
    times = loop.times
    if times is not None and times.size < steps + 1:
        raise ParameterError(
            f"the master's clock has {times.size} times; a run of {steps} steps needs "
            f"{steps + 1} (master_clock(clock, {steps}, dt))",
            name="trajectory",
            value=times.size,
            allowed=f">= {steps + 1} times",
        )
    return times


def run_compiled(sys, steps, dt, x0, progress, rec, params=None, chunk_steps=None):
    """Run the loop in C: the compiled engine of :func:`tdcr_sys.loop.runner.run`.

    A loop whose plant a master couples (coupling ``jacobi``) runs
    ``tdcr_engine_run_jacobi``: outputs as the controller saw them (the
    plant's one step late), states the plant's own, the path on the
    master's clock and the plant stepping by the master's step sizes, as
    :func:`tdcr_sys.cosim.simulate_jacobi`'s Python run.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        The discrete loop of :func:`tdcr_sys.loop.closed_loop`.
    steps : int
        Last step index (the run has ``steps + 1`` samples, ``t_i = i dt``).
    dt : float
        Step, s.
    x0 : ndarray
        Start state (tendon lengths, mm).
    progress : bool
        Show a progress bar (per chunk).
    rec : tdcr_sys.recording.Recording
        Takes the chunks; may end the run after one.
    params : dict, optional
        Parameter overrides.
    chunk_steps : int, optional
        Steps per C call (and per chunk the recorder takes; default
        :data:`tdcr_sys.recording.CHUNK_STEPS`).

    Returns
    -------
    tdcr_sys.recording.RunEnd

    Raises
    ------
    NonFiniteError
        Naming block, signal and time, as the Python engine.
    ParameterError
        When a waypoint path ends before the run (``end="error"``).
    """
    from tdcr_sys.progress import progress_bar

    loop = LoopStructs.of(sys, params)
    nout = loop.noutputs
    if nout != sys.noutputs or sys.nstates != 9:
        raise SolverError(
            f"the compiled engine writes {nout} outputs and 9 states; this loop has "
            f"{sys.noutputs} and {sys.nstates}"
        )
    x = np.array(x0, dtype=float)
    st = Status()
    chunk = _chunk_call(loop, steps, dt, x, st)
    bar = progress_bar(steps + 1, progress, "step")
    # One pair of chunk buffers for the whole run: fresh 2 MB arrays per chunk
    # cost page faults worth half the C time; the recorder copies what it keeps
    # (the kept steps, the result file's rows), so a buffer may be refilled.
    buffers = {}
    chunk_steps = CHUNK_STEPS if chunk_steps is None else chunk_steps
    try:
        for a in range(0, steps + 1, chunk_steps):
            times = np.arange(a, min(steps + 1, a + chunk_steps)) * dt
            n = times.size
            if n not in buffers:
                buffers[n] = (np.empty((nout, n)), np.empty((9, n)))
            y, xs = buffers[n]
            rc = chunk(a, n, y, xs)
            if loop.rod is not None:
                loop.rod.count()
            if rc != _OK:
                # as the Python engine: the chunk of the stop is not recorded
                _raise_status(st, sys, dt, loop, state=x)
            rec.add(a, times, y, xs)
            if bar is not None:
                bar.update(n)
            if rec.stop(x):
                return RunEnd(a + n - 1, x.copy(), a + n - 1 < steps)
    finally:
        if bar is not None:
            bar.close()
    return RunEnd(steps, x.copy(), False)


def _chunk_call(loop: LoopStructs, steps: int, dt: float, x, st: Status):
    """``chunk(a, n, y, xs)``: the C call running the steps ``a`` to ``a + n - 1`` from ``x``.

    A master's coupling runs ``tdcr_engine_run_jacobi`` with the measured
    state carried from chunk to chunk (the C run sets it at k = 0), the
    master's times and step sizes; else ``tdcr_engine_run``.
    """
    lib = loop.lib
    if not loop.jacobi:

        def chunk(a, n, y, xs):
            return lib.tdcr_engine_run(
                *loop.pointers, dt, a, n, x, y.ctypes.data, xs.ctypes.data, ctypes.byref(st)
            )

        return chunk
    times = _clock(loop, steps)
    sizes = loop.step_sizes
    xm = x.copy()
    clock = (
        None if times is None else times.ctypes.data,
        0 if times is None else times.size,
        None if sizes is None else sizes.ctypes.data,
        0 if sizes is None else sizes.size,
    )

    def chunk(a, n, y, xs):
        return lib.tdcr_engine_run_jacobi(
            *loop.pointers,
            dt,
            *clock,
            a,
            n,
            x,
            xm,
            y.ctypes.data,
            xs.ctypes.data,
            ctypes.byref(st),
        )

    return chunk


def continuous_loop(sys, params=None):
    """The continuous loop's right-hand side and outputs from the C blocks.

    The adaptive solver's two functions (:func:`tdcr_sys.loop.runner.run`)
    for ``engine="compiled"``: the blocks are the discrete loop's, evaluated
    at the times and states the solver asks for, and the plant is the
    integrator ``q' = q_dot``.

    Parameters
    ----------
    sys : ClosedLoop
        The continuous loop of :func:`tdcr_sys.loop.closed_loop` (``dt = 0``).
    params : dict, optional
        Parameter overrides.

    Returns
    -------
    rhs : callable
        ``rhs(t, x) -> q_dot`` (mm/s) at time t (s) and tendon lengths x (mm).
    outputs : callable
        ``outputs(times, x) -> y``: the loop outputs (rows; 60 for the
        position task) at the times (s) and the states (columns of the
        C-contiguous ``x``, mm).

    Raises
    ------
    NonFiniteError
        Naming block, signal and time, as the Python blocks.
    """
    loop = LoopStructs.of(sys, params)
    lib = loop.lib
    nout = loop.noutputs
    st = Status()
    t_one = np.empty(1)
    x_one = np.empty(9)

    def call(times, x, y, dx):
        rc = lib.tdcr_engine_eval(*loop.pointers, times.size, times, x, y, dx, ctypes.byref(st))
        if loop.rod is not None:
            loop.rod.count()
        if rc != _OK:
            j = st.step
            state = x.reshape(9, times.size)[:, j]
            _raise_status(st, sys, None, loop, time=float(times[j]), state=state)

    def rhs(t, x):
        t_one[0] = t
        x_one[:] = x
        dx = np.empty(9)
        call(t_one, x_one, None, dx.ctypes.data)
        return dx

    def outputs(times, x):
        y = np.empty((nout, times.size))
        call(np.ascontiguousarray(times, dtype=float), x, y.ctypes.data, None)
        return y

    return rhs, outputs


def floor_seconds(sys, steps: int, dt: float, x0, repeat: int = 3) -> float:
    """Best wall time, s, of the loop's C steps alone (no recording, no checks).

    The bench's floor: the same maths as :func:`run_compiled` in one call.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        The loop.
    steps : int
        Last step index.
    dt : float
        Step, s.
    x0 : array_like
        Start state, mm.
    repeat : int, optional
        Runs timed; the fastest counts.
    """
    import time

    loop = LoopStructs.of(sys)
    if loop.jacobi or loop.rod is not None:
        # (the rod's floor would move its solver's warm start past the loop's runs)
        raise ParameterError(
            "the bench's floor runs the built-in plant's loop, not a master's coupling "
            "nor the rod plant",
            name="plant",
        )
    lib = loop.lib
    st = Status()
    best = math.inf
    for _ in range(repeat):
        x = np.array(x0, dtype=float)
        start = time.perf_counter()
        rc = lib.tdcr_engine_floor(*loop.pointers, dt, 0, steps + 1, x, ctypes.byref(st))
        best = min(best, time.perf_counter() - start)
        if rc != _OK:
            _raise_status(st, sys, dt, loop)
    return best
