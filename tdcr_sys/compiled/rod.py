"""The C twin of the rod statics solver (``fmu/rod.c``, library ``tdcr_rod``) from Python.

:class:`CompiledRodSolver` is :class:`tdcr_sys.rod.statics.RodSolver` with
the solving done in C: the same constructor and ``solve_displacements`` /
``solve_tensions`` calls (the same argument checks, they are the Python
solver's), the same method step for step -- RK4 intervals, unknowns,
residual and scaling, forward-difference Jacobian, Newton with chord steps
and refreshes, continuation, the unloaded start and the warm start from
the last three solutions -- and the same errors
(:class:`~tdcr_sys.errors.ConvergenceError` with the same message and
fields).  A solve returns a :class:`CompiledStatics`: the numbers of a
:class:`~tdcr_sys.rod.statics.StaticsResult` that a loop reads (tip, tip
frame, tensions, path lengths, iterations, residual), not its lazy samples
of the backbone.  The continuous tendon model only.

The C code sums in its own order where numpy calls BLAS and LAPACK, so it
agrees with the Python solver to round-off propagated through Newton, not
bit for bit (tests/unit/compiled/test_rod.py holds the bound).  Units: mm,
N, N*mm, m/s^2.
"""

from __future__ import annotations

import ctypes
import weakref

import numpy as np

from tdcr_sys.errors import BuildError, ConvergenceError, ParameterError, SolverError
from tdcr_sys.rod.model import RodModel
from tdcr_sys.rod.statics import (
    DEFAULT_MAX_ITER,
    DEFAULT_MIN_STEP,
    DEFAULT_TOL,
    MAX_THREADS,
    RodSolver,
)
from tdcr_sys.validation import check_array, check_integer

__all__ = ["API_VERSION", "MAX_SEGMENTS", "MAX_TENDONS", "CompiledRodSolver", "CompiledStatics"]

API_VERSION = 3  # TDCR_ROD_API_VERSION of fmu/rod.h
MAX_SEGMENTS = 16  # TDCR_ROD_MAX_SEG
MAX_TENDONS = 64  # TDCR_ROD_MAX_T
# results of tdcr_rod_solve (TDCR_ROD_*)
_OK, _STALLED, _NO_START, _BAD_ARGS, _NO_MEMORY, _NNLS_ITER = range(6)
_MODES = {"tension": 0, "displacement": 1}
_JOINTS = {"rucker-webster": 0, "consistent": 1}
_LIB = None


class RodModelStruct(ctypes.Structure):
    """``TdcrRodModel`` of fmu/rod.h."""

    _fields_ = [
        ("n_segments", ctypes.c_int),
        ("n_tendons", ctypes.c_int),
        ("intervals", ctypes.c_int),
        ("steps", ctypes.c_int),
        ("joints", ctypes.c_int),
        ("max_iter", ctypes.c_int),
        ("tol", ctypes.c_double),
        ("min_step", ctypes.c_double),
        ("d", ctypes.c_double),
        ("tendon_stiffness", ctypes.c_double),
        ("kse", ctypes.c_double * 3),
        ("kbt", ctypes.c_double * 3),
        ("segment_lengths", ctypes.c_double * MAX_SEGMENTS),
        ("mu", ctypes.c_double * MAX_SEGMENTS),
        ("tendon_segment", ctypes.c_int * MAX_TENDONS),
        ("holes", (ctypes.c_double * 3) * MAX_TENDONS),
    ]


class RodResultStruct(ctypes.Structure):
    """``TdcrRodResult`` of fmu/rod.h."""

    _fields_ = [
        ("status", ctypes.c_int),
        ("iterations", ctypes.c_int),
        ("converged", ctypes.c_int),
        ("residual", ctypes.c_double),
        ("trial_residual", ctypes.c_double),
        ("fraction", ctypes.c_double),
        ("tip", ctypes.c_double * 3),
        ("rot", ctypes.c_double * 9),
        ("msg", ctypes.c_char * 256),
    ]


def rod_library() -> ctypes.CDLL:
    """The ``tdcr_rod`` library: built on first use, its functions' types set.

    Returns
    -------
    ctypes.CDLL

    Raises
    ------
    ToolNotFoundError
        When it has to be built and no C compiler is found.
    BuildError
        When the sources do not compile, or the library is of another API version.
    """
    global _LIB
    from tdcr_sys.compiled.build import shared_library

    lib = shared_library("rod.c", "tdcr_rod")
    if lib is _LIB:
        return lib
    lib.tdcr_rod_api_version.restype = ctypes.c_int
    if lib.tdcr_rod_api_version() != API_VERSION:
        raise BuildError(
            f"tdcr_rod is of API version {lib.tdcr_rod_api_version()}, this package needs "
            f"{API_VERSION}: a stale library in the cache"
        )
    arr = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
    lib.tdcr_rod_new.argtypes = [ctypes.POINTER(RodModelStruct)]
    lib.tdcr_rod_new.restype = ctypes.c_void_p
    lib.tdcr_rod_free.argtypes = [ctypes.c_void_p]
    lib.tdcr_rod_free.restype = None
    lib.tdcr_rod_reset.argtypes = [ctypes.c_void_p]
    lib.tdcr_rod_reset.restype = None
    lib.tdcr_rod_set_threads.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.tdcr_rod_set_threads.restype = ctypes.c_int
    lib.tdcr_rod_unknowns.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    lib.tdcr_rod_unknowns.restype = ctypes.c_int
    lib.tdcr_rod_solve.argtypes = [ctypes.c_void_p, ctypes.c_int] + [arr] * 6
    lib.tdcr_rod_solve.argtypes += [ctypes.c_void_p, ctypes.POINTER(RodResultStruct)]
    lib.tdcr_rod_solve.restype = ctypes.c_int
    ptr = ctypes.c_void_p
    lib.tdcr_rod_plant_outputs.argtypes = [ptr, ctypes.c_double, ptr, ptr, ptr, ptr]
    lib.tdcr_rod_plant_outputs.restype = ctypes.c_int
    _LIB = lib
    return lib


def model_struct(model: RodModel, steps: int, intervals: int, tol: float, max_iter: int):
    """The ``TdcrRodModel`` of a rod model and a solver's discretisation and tolerances.

    Parameters
    ----------
    model : RodModel
        The robot (continuous tendon model).
    steps : int
        RK4 steps per shooting interval.
    intervals : int
        Shooting intervals per segment.
    tol : float
        Largest scaled residual accepted.
    max_iter : int
        Most Newton steps per attempt.

    Returns
    -------
    RodModelStruct
    """
    n, t = model.n_segments, model.n_tendons
    if n > MAX_SEGMENTS or t > MAX_TENDONS:
        raise ParameterError(
            f"the compiled rod solver runs up to {MAX_SEGMENTS} segments and {MAX_TENDONS} "
            f"tendons; this robot has {n} and {t}: use tdcr_sys.rod.RodSolver",
            name="model",
            value=(n, t),
        )
    kse, kbt = model.stiffness()
    st = RodModelStruct()
    st.n_segments, st.n_tendons, st.intervals, st.steps = n, t, intervals, steps
    st.joints = _JOINTS[model.joints]
    st.max_iter = max_iter
    st.tol, st.min_step = tol, DEFAULT_MIN_STEP
    st.d = model.robot.d
    st.tendon_stiffness = model.tendon_stiffness
    st.kse[:] = [float(v) for v in kse]
    st.kbt[:] = [float(v) for v in kbt]
    st.segment_lengths[:n] = [float(v) for v in model.segment_lengths]
    st.mu[:n] = [float(v) for v in model.mass_per_length()]
    st.tendon_segment[:t] = [int(v) for v in model.tendon_segments()]
    for i, hole in enumerate(model.holes()):
        st.holes[i][:] = [float(v) for v in hole]
    return st


class CompiledStatics:
    """One equilibrium from the C solver: the numbers of a StaticsResult a loop reads.

    Parameters
    ----------
    model : RodModel
        The robot solved.
    mode : str
        ``"tension"`` or ``"displacement"``.
    loads : tdcr_sys.rod.shooting.Loads
        The loads solved for (free tendon lengths in mm, or tensions in N).
    res : RodResultStruct
        The C solver's result (tip, frame, iterations, residual).
    tensions : ndarray, shape (n m,)
        Tensions, N (slack 0).
    lengths : ndarray, shape (n m,)
        Tendon path lengths, mm.
    x : ndarray
        The scaled unknowns of the solution.

    Attributes
    ----------
    mode : str
        ``"tension"`` or ``"displacement"``.
    tip_mm : ndarray, shape (3,)
        Tip disc centre, base frame, mm.
    tip_rotation : ndarray, shape (3, 3)
        Tip disc frame (columns: its axes in the base frame).
    tensions_N : ndarray, shape (n m,)
        Tendon tensions, N (slack tendons 0).
    path_lengths_mm : ndarray, shape (n m,)
        Length of every tendon's path, mm.
    displacements_mm : ndarray, shape (n m,)
        Tendon displacements, mm, shortening positive.
    slack : ndarray of bool, shape (n m,)
        Tendons without tension.
    converged : bool
        Whether the residual is within the tolerance.
    iterations : int
        Newton steps taken.
    residual : float
        Largest scaled residual at the solution.
    unknowns : ndarray
        The scaled unknowns of the solution (``State.x`` of the Python solver).
    tip_force_N, tip_moment_Nmm, gravity_m_s2 : ndarray, shape (3,)
        The loads solved for (N, N*mm, m/s^2).
    """

    def __init__(self, model: RodModel, mode: str, loads, res, tensions, lengths, x):
        self.model = model
        self.mode = mode
        self.tip_force_N = loads.force.copy()
        self.tip_moment_Nmm = loads.moment.copy()
        self.gravity_m_s2 = loads.gravity.copy()
        self.tip_mm = np.array(res.tip[:])
        self.tip_rotation = np.array(res.rot[:]).reshape(3, 3)
        self.tensions_N = tensions
        self.path_lengths_mm = lengths
        if mode == "displacement":
            free = loads.lengths
        else:
            free = lengths / (1.0 + tensions / model.tendon_stiffness)
        self.displacements_mm = model.straight_lengths() - free
        self.slack = tensions == 0.0
        self.converged = bool(res.converged)
        self.iterations = int(res.iterations)
        self.residual = float(res.residual)
        self.unknowns = x


class CompiledRodSolver(RodSolver):
    """:class:`~tdcr_sys.rod.statics.RodSolver` solved in C (see the module docstring).

    Parameters
    ----------
    model : RodModel, optional
        The robot (default ``RodModel()``); the continuous tendon model.
    steps_per_segment : int, optional
        RK4 steps per segment (default 32).
    intervals_per_segment : int, optional
        Shooting intervals per segment (default 8, or the largest divisor
        of ``steps_per_segment`` up to 8).
    tol : float, optional
        Largest scaled residual accepted (default 1e-8).
    max_iter : int, optional
        Most Newton steps per attempt (default 30).
    threads : int, optional
        Threads each evaluation's shooting intervals are integrated on
        (1 to 8, default 1: the caller's alone).  The solution is the
        serial one bit for bit; more threads than free cores only wait on
        one another (a study's workers keep 1).

    Raises
    ------
    ParameterError
        For the Python solver's bad arguments, a thread count out of range,
        and for the discrete tendon model (no C twin yet).
    SolverError
        If the threads do not start.
    """

    def __init__(
        self,
        model: RodModel | None = None,
        *,
        steps_per_segment: int | None = None,
        intervals_per_segment: int | None = None,
        tol: float = DEFAULT_TOL,
        max_iter: int = DEFAULT_MAX_ITER,
        threads: int = 1,
    ):
        super().__init__(
            model,
            steps_per_segment=steps_per_segment,
            intervals_per_segment=intervals_per_segment,
            tol=tol,
            max_iter=max_iter,
        )
        threads = check_integer("threads", threads, 1, MAX_THREADS)
        if self.model.tendon_model != "continuous":
            raise ParameterError(
                "the compiled rod solver runs the continuous tendon model; the discrete one "
                "needs tdcr_sys.rod.RodSolver",
                name="tendon_model",
                value=self.model.tendon_model,
                allowed="continuous",
            )
        ips = self.intervals_per_segment
        struct = model_struct(
            self.model, self.steps_per_segment // ips, ips, self.tol, self.max_iter
        )
        lib = rod_library()
        handle = lib.tdcr_rod_new(ctypes.byref(struct))
        if not handle:
            raise ParameterError("the compiled rod solver refused the model", name="model")
        self._lib, self._handle = lib, handle
        self._free = weakref.finalize(self, lib.tdcr_rod_free, handle)
        if threads > 1 and lib.tdcr_rod_set_threads(handle, threads) != 0:
            raise SolverError(f"the compiled rod solver could not start {threads} threads")
        self.threads = threads

    def reset(self) -> None:
        """Forget the last solutions: the next call starts from the unloaded robot."""
        super().reset()
        self._lib.tdcr_rod_reset(self._handle)

    def _solve(self, mode, values, tip_force, tip_moment, gravity) -> CompiledStatics:
        loads = self._loads(mode, values, tip_force, tip_moment, gravity)
        m = self.model
        if mode == "tension":
            act = loads.tensions
        else:
            act = check_array(
                "displacements", values, (m.n_tendons,), what="mm, shortening positive"
            )
        act = np.ascontiguousarray(act, dtype=float)
        grav = bool(np.any(loads.gravity != 0.0))
        lib = self._lib
        x = np.empty(lib.tdcr_rod_unknowns(self._handle, _MODES[mode], int(grav)))
        tensions = np.empty(m.n_tendons)
        lengths = np.empty(m.n_tendons)
        res = RodResultStruct()
        vec = [np.ascontiguousarray(v, dtype=float) for v in (loads.force, loads.moment)]
        rc = lib.tdcr_rod_solve(
            self._handle,
            _MODES[mode],
            act,
            *vec,
            np.ascontiguousarray(loads.gravity, dtype=float),
            tensions,
            lengths,
            x.ctypes.data,
            ctypes.byref(res),
        )
        if rc != _OK:
            _raise(rc, res)
        return CompiledStatics(m, mode, loads, res, tensions, lengths, x)


def _raise(rc: int, res: RodResultStruct):
    """The Python solver's error for a C status."""
    msg = res.msg.decode()
    if rc in (_STALLED, _NO_START):
        fraction = res.fraction if rc == _STALLED else 0.0
        raise ConvergenceError(
            msg, residual=res.residual, iterations=int(res.iterations), fraction=fraction
        )
    if rc == _NNLS_ITER:
        # scipy's nnls raises a RuntimeError there: SolverError is one
        raise SolverError(msg)
    if rc == _NO_MEMORY:
        raise MemoryError(msg)
    raise ParameterError(msg)
