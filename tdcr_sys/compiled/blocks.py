"""The C blocks of ``fmu/blocks.c`` as Python callables (library ``tdcr_blocks``).

:class:`CBlocks` holds the C structs of one loop (the robot, the
controller's model, the parameters, the trajectory) and calls the C
functions through ctypes: each method takes one input or a batch (arrays
with one row per case, one C call for all of them), so that the C blocks
can be compared with the Python blocks of :mod:`tdcr_sys.blocks` on
thousands of inputs.  The kinematics under them (:func:`bending`,
:func:`chain`, :func:`pose_chain`, :func:`tip_rotation`), the logarithm
of SO(3) (:func:`rotation_log`) and the pseudo-inverses
(:func:`pseudo_inverse_apply`, :func:`pinv_svd_apply`,
:func:`task_inverse_apply`, :func:`pinv_svd_rows_apply`) are module
functions; with ``task="pointing"`` or ``"pose"`` the blocks of the
orientation tasks (``fmu/orientation.c``) are methods too.

The library is built from the package's C sources on first use
(:func:`tdcr_sys.compiled.build.shared_library`).
"""

from __future__ import annotations

import ctypes

import numpy as np

from tdcr_sys.compiled import structs
from tdcr_sys.compiled.build import shared_library
from tdcr_sys.csources import check_layout
from tdcr_sys.errors import BuildError, ParameterError
from tdcr_sys.robot import Robot

__all__ = [
    "API_VERSION",
    "blocks_library",
    "layout",
    "bending",
    "chain",
    "tip",
    "plant_tendon_lengths",
    "pseudo_inverse_apply",
    "pinv_svd_apply",
    "pose_chain",
    "tip_rotation",
    "rotation_log",
    "task_inverse_apply",
    "pinv_svd_rows_apply",
    "CBlocks",
]

API_VERSION = 2  # TDCR_BLOCKS_API_VERSION of blocks_api.c
_LIB = None
_ARR = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
_IARR = np.ctypeslib.ndpointer(np.intc, flags="C_CONTIGUOUS")
_P = ctypes.c_void_p
_N = ctypes.c_int
_F = ctypes.c_double

_SIGNATURES = {
    "tdcr_bending_batch": [_N, _ARR, _ARR],
    "tdcr_chain_batch": [_ARR, _N, _ARR, _ARR, _ARR],
    "tdcr_tip_batch": [_P, _N, _ARR, _ARR],
    "tdcr_tendon_lengths_batch": [_P, _N, _ARR, _ARR],
    "tdcr_pseudo_inverse_batch": [_N, _ARR, _ARR, _F, _ARR],
    "tdcr_pinv_svd_batch": [_N, _ARR, _ARR, _ARR],
    "tdcr_trajectory_batch": [_P, _N, _ARR, _ARR, _ARR, _IARR],
    "tdcr_controller_batch": [_P, _N, _ARR, _ARR, _ARR, _ARR, _ARR],
    "tdcr_ik_batch": [_P, _P, _N, _ARR, _ARR, _ARR],
    "tdcr_tendon_map_batch": [_P, _N, _ARR, _ARR, _ARR],
    "tdcr_disturbance_batch": [_P, _N, _ARR, _ARR],
    "tdcr_motor_batch": [_P, _N, _ARR, _ARR, _ARR, _ARR, _ARR, _ARR],
    "tdcr_rotation_log_batch": [_N, _ARR, _ARR],
    "tdcr_pose_chain_batch": [_ARR, _N, _ARR, _ARR, _ARR, _ARR, _ARR],
    "tdcr_tip_rotation_batch": [_ARR, _N, _ARR, _ARR],
    "tdcr_task_inverse_batch": [_N, _N, _ARR, _ARR, _F, _F, _ARR],
    "tdcr_pinv_svd_k_batch": [_N, _N, _ARR, _ARR, _ARR],
    "tdcr_orientation_batch": [_P, _P, _N, _N, _ARR, _ARR, _ARR, _IARR],
    "tdcr_task_controller_batch": [_P, _P, _N] + [_ARR] * 10,
    "tdcr_task_ik_batch": [_P, _P, _P, _N, _ARR, _ARR, _ARR, _ARR],
}


def blocks_library() -> ctypes.CDLL:
    """The ``tdcr_blocks`` library, built on first use, with its argument types set.

    Returns
    -------
    ctypes.CDLL

    Raises
    ------
    ToolNotFoundError
        If it has to be built and no C compiler is found.
    BuildError
        If it does not compile or is not of this module's version.
    """
    global _LIB
    if _LIB is None:
        lib = shared_library("blocks_api.c", "tdcr_blocks")
        lib.tdcr_blocks_api_version.restype = ctypes.c_int
        if lib.tdcr_blocks_api_version() != API_VERSION:
            raise BuildError(
                f"tdcr_blocks is of API version {lib.tdcr_blocks_api_version()}, "
                f"tdcr_sys.compiled.blocks expects {API_VERSION}: the sources disagree"
            )
        for name, args in _SIGNATURES.items():
            fn = getattr(lib, name)
            fn.argtypes = args
            fn.restype = None
        lib.tdcr_blocks_layout.argtypes = [
            ctypes.c_int,
            ctypes.POINTER(ctypes.c_char_p),
            ctypes.POINTER(ctypes.c_char_p),
            ctypes.POINTER(ctypes.c_size_t),
        ]
        lib.tdcr_blocks_layout.restype = ctypes.c_int
        _LIB = lib
    return _LIB


def layout() -> dict[tuple[str, str], int]:
    """The struct layout the C compiler chose (blocks_api.c's probes).

    Returns
    -------
    dict
        ``{(type, field): offset}`` in bytes, and ``{(type, ""): sizeof(type)}``.
    """
    lib = blocks_library()
    out = {}
    kind, field, value = ctypes.c_char_p(), ctypes.c_char_p(), ctypes.c_size_t()
    i = 0
    while lib.tdcr_blocks_layout(i, ctypes.byref(kind), ctypes.byref(field), ctypes.byref(value)):
        out[(kind.value.decode(), field.value.decode())] = int(value.value)
        i += 1
    return out


def _rows(name: str, value, width: int) -> tuple[np.ndarray, bool]:
    """``value`` as a C-contiguous (n, width) float array, and whether it was one row."""
    arr = np.ascontiguousarray(value, dtype=np.float64)
    single = arr.ndim == 1
    arr = arr.reshape(1, -1) if single else arr
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ParameterError(
            f"{name} must have {width} values per row, got shape {np.shape(value)}",
            name=name,
            value=np.shape(value),
        )
    return arr, single


def _times(value) -> tuple[np.ndarray, bool]:
    arr = np.ascontiguousarray(value, dtype=np.float64)
    single = arr.ndim == 0
    return arr.reshape(-1), single


def _same_n(*arrays: np.ndarray) -> int:
    n = arrays[0].shape[0]
    if any(a.shape[0] != n for a in arrays):
        raise ParameterError(
            f"the inputs have different numbers of rows: {[a.shape[0] for a in arrays]}"
        )
    return n


def _out(arr: np.ndarray, single: bool) -> np.ndarray:
    return arr[0] if single else arr


def _ref(struct) -> ctypes.c_void_p:
    return ctypes.cast(ctypes.pointer(struct), ctypes.c_void_p)


def bending(t) -> np.ndarray:
    """``bending_functions`` of kinematics.c: ``(f1, f2, df1, df2, vc)`` per angle.

    Parameters
    ----------
    t : float or array_like, shape (n,)
        Bending angles, rad.

    Returns
    -------
    ndarray, shape (5,) or (n, 5)
        As :func:`tdcr_sys.robot.bending_functions`.
    """
    arr, single = _times(t)
    out = np.empty((arr.size, 5))
    blocks_library().tdcr_bending_batch(arr.size, arr, out)
    return _out(out, single)


def chain(robot: Robot, psi) -> tuple[np.ndarray, np.ndarray]:
    """Tip (mm) and task Jacobian (mm/rad) of kinematics.c's ``tdcr_chain``.

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons (its arc lengths).
    psi : array_like, shape (6,) or (n, 6)
        Configurations, rad.

    Returns
    -------
    tip : ndarray, shape (3,) or (n, 3)
    jac : ndarray, shape (3, 6) or (n, 3, 6)
        As :meth:`Robot.tip_and_jacobian`.
    """
    check_layout(robot, needs=structs.ENGINE)
    arr, single = _rows("psi", psi, structs.NPSI)
    n = arr.shape[0]
    tip = np.empty((n, 3))
    jac = np.empty((n, 3, structs.NPSI))
    lengths = np.array(robot.segment_lengths)
    blocks_library().tdcr_chain_batch(lengths, n, arr, tip, jac)
    return _out(tip, single), _out(jac, single)


def tip(robot: Robot, psi) -> np.ndarray:
    """The plant's ``tdcr_tip`` (kinematics.c via model.h's TdcrParams), mm.

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons.
    psi : array_like, shape (6,) or (n, 6)
        Configurations, rad.

    Returns
    -------
    ndarray, shape (3,) or (n, 3)
    """
    par = structs.plant_params(robot)
    arr, single = _rows("psi", psi, structs.NPSI)
    out = np.empty((arr.shape[0], 3))
    blocks_library().tdcr_tip_batch(_ref(par), arr.shape[0], arr, out)
    return _out(out, single)


def plant_tendon_lengths(robot: Robot, psi) -> np.ndarray:
    """The plant's ``tdcr_tendon_lengths`` (kinematics.c), mm.

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons.
    psi : array_like, shape (6,) or (n, 6)
        Configurations, rad.

    Returns
    -------
    ndarray, shape (9,) or (n, 9)
    """
    par = structs.plant_params(robot)
    arr, single = _rows("psi", psi, structs.NPSI)
    out = np.empty((arr.shape[0], structs.NQ))
    blocks_library().tdcr_tendon_lengths_batch(_ref(par), arr.shape[0], arr, out)
    return _out(out, single)


def _jw(jac, w):
    j = np.ascontiguousarray(jac, dtype=np.float64)
    single = j.ndim == 2
    j = j.reshape(1, 3, structs.NPSI) if single else j
    if j.ndim != 3 or j.shape[1:] != (3, structs.NPSI):
        raise ParameterError(f"jac must be (3, 6) or (n, 3, 6), got {np.shape(jac)}", name="jac")
    wr, _ = _rows("w", w, 3)
    _same_n(j, wr)
    return j, wr, single


def pseudo_inverse_apply(jac, w, damping: float = 0.0) -> np.ndarray:
    """blocks.c's ``pseudo_inverse_apply``: ``J# w`` (rad/s), the mirror of the Python one.

    Parameters
    ----------
    jac : array_like, shape (3, 6) or (n, 3, 6)
        Task Jacobians, mm/rad.
    w : array_like, shape (3,) or (n, 3)
        Task-space vectors, mm/s.
    damping : float, optional
        Damped-least-squares lambda, mm.

    Returns
    -------
    ndarray, shape (6,) or (n, 6)
    """
    j, wr, single = _jw(jac, w)
    out = np.empty((j.shape[0], structs.NPSI))
    blocks_library().tdcr_pseudo_inverse_batch(j.shape[0], j, wr, float(damping), out)
    return _out(out, single)


def pinv_svd_apply(jac, w) -> np.ndarray:
    """The Jacobi-SVD Moore-Penrose pseudo-inverse of blocks.c applied to ``w``.

    Equals ``numpy.linalg.pinv(jac, rcond=1e-10) @ w`` to round-off.

    Parameters
    ----------
    jac : array_like, shape (3, 6) or (n, 3, 6)
        Matrices.
    w : array_like, shape (3,) or (n, 3)
        Vectors.

    Returns
    -------
    ndarray, shape (6,) or (n, 6)
    """
    j, wr, single = _jw(jac, w)
    out = np.empty((j.shape[0], structs.NPSI))
    blocks_library().tdcr_pinv_svd_batch(j.shape[0], j, wr, out)
    return _out(out, single)


def pose_chain(robot: Robot, psi) -> tuple:
    """orientation.c's ``tdcr_pose_chain``: rotation, tip (mm), J (mm/rad), J_w (rad/rad).

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons (its arc lengths).
    psi : array_like, shape (6,) or (n, 6)
        Configurations, rad.

    Returns
    -------
    rot : ndarray, shape (3, 3) or (n, 3, 3)
    tip : ndarray, shape (3,) or (n, 3)
    jac, ang : ndarray, shape (3, 6) or (n, 3, 6)
        As :func:`tdcr_sys.orientation.pose_and_jacobians`.
    """
    check_layout(robot, needs=structs.ENGINE)
    arr, single = _rows("psi", psi, structs.NPSI)
    n = arr.shape[0]
    rot, tip = np.empty((n, 3, 3)), np.empty((n, 3))
    jac, ang = np.empty((n, 3, structs.NPSI)), np.empty((n, 3, structs.NPSI))
    blocks_library().tdcr_pose_chain_batch(
        np.array(robot.segment_lengths), n, arr, rot, tip, jac, ang
    )
    return tuple(_out(a, single) for a in (rot, tip, jac, ang))


def tip_rotation(robot: Robot, psi) -> np.ndarray:
    """orientation.c's ``tdcr_tip_rotation`` (the plant's ``rot``), shape (3, 3) or (n, 3, 3).

    Parameters
    ----------
    robot : Robot
        3 segments of 3 tendons.
    psi : array_like, shape (6,) or (n, 6)
        Configurations, rad.
    """
    check_layout(robot, needs=structs.ENGINE)
    arr, single = _rows("psi", psi, structs.NPSI)
    out = np.empty((arr.shape[0], 3, 3))
    blocks_library().tdcr_tip_rotation_batch(
        np.array(robot.segment_lengths), arr.shape[0], arr, out
    )
    return _out(out, single)


def rotation_log(rot) -> np.ndarray:
    """orientation.c's ``tdcr_rotation_log`` (:func:`tdcr_sys.so3.rotation_log`), rad.

    Parameters
    ----------
    rot : array_like, shape (3, 3) or (n, 3, 3)
        Rotation matrices.

    Returns
    -------
    ndarray, shape (3,) or (n, 3)
    """
    arr = np.ascontiguousarray(rot, dtype=np.float64)
    single = arr.ndim == 2
    arr, _ = _rows("rot", arr.reshape(-1, 9), 9)
    out = np.empty((arr.shape[0], 3))
    blocks_library().tdcr_rotation_log_batch(arr.shape[0], arr, out)
    return _out(out, single)


def _kw(jac, w):
    j = np.ascontiguousarray(jac, dtype=np.float64)
    single = j.ndim == 2
    j = j.reshape((1, *j.shape)) if single else j
    if j.ndim != 3 or not 1 <= j.shape[1] <= 6 or j.shape[2] != structs.NPSI:
        raise ParameterError(f"jac must be (k, 6) or (n, k, 6), k <= 6, got {np.shape(jac)}")
    wr, _ = _rows("w", w, j.shape[1])
    _same_n(j, wr)
    return j, wr, single


def task_inverse_apply(jac, w, damping: float = 0.0, adaptive: float = 0.0) -> np.ndarray:
    """orientation.c's ``task_inverse_apply``: ``J# w`` (rad/s) for k x 6 Jacobians.

    Parameters
    ----------
    jac : array_like, shape (k, 6) or (n, k, 6)
        Task Jacobians, mm/rad (k <= 6).
    w : array_like, shape (k,) or (n, k)
        Task-space vectors, mm/s.
    damping, adaptive : float, optional
        Constant and largest adaptive damping, mm.

    Returns
    -------
    ndarray, shape (6,) or (n, 6)
    """
    j, wr, single = _kw(jac, w)
    out = np.empty((j.shape[0], structs.NPSI))
    blocks_library().tdcr_task_inverse_batch(
        j.shape[0], j.shape[1], j, wr, float(damping), float(adaptive), out
    )
    return _out(out, single)


def pinv_svd_rows_apply(jac, w) -> np.ndarray:
    """The Jacobi-SVD Moore-Penrose pseudo-inverse of k x 6 matrices applied to ``w``.

    Equals ``numpy.linalg.pinv(jac, rcond=1e-10) @ w`` to round-off.

    Parameters
    ----------
    jac : array_like, shape (k, 6) or (n, k, 6)
        Matrices (k <= 6).
    w : array_like, shape (k,) or (n, k)
        Vectors.

    Returns
    -------
    ndarray, shape (6,) or (n, 6)
    """
    j, wr, single = _kw(jac, w)
    out = np.empty((j.shape[0], structs.NPSI))
    blocks_library().tdcr_pinv_svd_k_batch(j.shape[0], j.shape[1], j, wr, out)
    return _out(out, single)


class CBlocks:
    """The five controller-side blocks of one loop, in C.

    Parameters
    ----------
    robot : Robot
        The plant's robot (the motor's tendon length limits); 3 segments of 3 tendons.
    params : dict, optional
        The loop's block parameters (``sys.params`` of
        :func:`tdcr_sys.loop.closed_loop`); missing names take their defaults.
    trajectory : object, optional
        A Circle, Spiral, StaticPoint or WaypointTrajectory (default none:
        :meth:`trajectory` then refuses).
    model_robot : Robot, optional
        The controller's kinematic model (IK, tendon map); default ``robot``.
    task : {"position", "pointing", "pose"}, optional
        The orientation tasks add :meth:`orientation`, :meth:`task_controller`
        and :meth:`task_ik`; ``params`` may then hold the task parameters
        (``ko``, ``orientation_weight``, ``adaptive_damping``), and the
        trajectory is an orientation trajectory whose ``path`` is one of
        the above.

    Attributes
    ----------
    geometry, controller_params, ik_params, motor_params, trajectory_struct
        The ctypes structs passed to C (see :mod:`tdcr_sys.compiled.structs`).
    task_struct, orientation_struct
        The orientation tasks' structs (None for the position task).
    """

    def __init__(
        self,
        robot: Robot,
        params: dict | None = None,
        trajectory=None,
        model_robot=None,
        task: str = "position",
    ):
        params = {} if params is None else params
        model = robot if model_robot is None else model_robot
        self.lib = blocks_library()
        self.task = task
        names = structs.task_parameters()
        loop_params = {k: v for k, v in params.items() if k not in names}
        self.task_struct = structs.task_params(params, task, model)
        self.geometry = structs.geometry(model)
        self.controller_params = structs.controller_params(loop_params)
        self.ik_params = structs.ik_params(loop_params, model)
        self.motor_params = structs.motor_params(loop_params, robot)
        self.orientation_struct = None
        if trajectory is not None and task != "position":
            self.orientation_struct = structs.orientation(trajectory)
            trajectory = trajectory.path
        self.trajectory_struct = None if trajectory is None else structs.trajectory(trajectory)

    def trajectory(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position (mm) and velocity (mm/s) at time(s) t (s).

        Parameters
        ----------
        t : float or array_like, shape (n,)
            Times, s.

        Returns
        -------
        p_d, v_d : ndarray, shape (3,) or (n, 3)
            NaN where the status is an error.
        status : ndarray of int, shape () or (n,)
            0 (TDCR_OK), or -1 (TDCR_ERROR: the path has ended before t).
        """
        if self.trajectory_struct is None:
            raise ParameterError("CBlocks was built without a trajectory", name="trajectory")
        arr, single = _times(t)
        n = arr.size
        p_d, v_d = np.empty((n, 3)), np.empty((n, 3))
        status = np.empty(n, dtype=np.intc)
        self.lib.tdcr_trajectory_batch(_ref(self.trajectory_struct), n, arr, p_d, v_d, status)
        return _out(p_d, single), _out(v_d, single), _out(status, single)

    def controller(self, p_d, v_d, p) -> tuple[np.ndarray, np.ndarray]:
        """``v_cmd = v_d + Kp (p_d - p)`` (mm/s) and ``e = p_d - p`` (mm).

        Parameters
        ----------
        p_d, v_d, p : array_like, shape (3,) or (n, 3)
            Desired position (mm), desired velocity (mm/s), tip (mm).

        Returns
        -------
        v_cmd, e : ndarray, shape (3,) or (n, 3)
        """
        a, single = _rows("p_d", p_d, 3)
        b, _ = _rows("v_d", v_d, 3)
        c, _ = _rows("p", p, 3)
        n = _same_n(a, b, c)
        v_cmd, e = np.empty((n, 3)), np.empty((n, 3))
        self.lib.tdcr_controller_batch(_ref(self.controller_params), n, a, b, c, v_cmd, e)
        return _out(v_cmd, single), _out(e, single)

    def ik(self, v_cmd, psi) -> np.ndarray:
        """The null-space IK: ``psi_dot`` (rad/s) for ``v_cmd`` (mm/s) at ``psi`` (rad).

        Parameters
        ----------
        v_cmd : array_like, shape (3,) or (n, 3)
            Commanded tip velocity, mm/s.
        psi : array_like, shape (6,) or (n, 6)
            Configuration, rad.

        Returns
        -------
        ndarray, shape (6,) or (n, 6)
        """
        v, single = _rows("v_cmd", v_cmd, 3)
        s, _ = _rows("psi", psi, structs.NPSI)
        n = _same_n(v, s)
        out = np.empty((n, structs.NPSI))
        self.lib.tdcr_ik_batch(_ref(self.geometry), _ref(self.ik_params), n, v, s, out)
        return _out(out, single)

    def tendon_map(self, psi_dot, psi) -> np.ndarray:
        """Commanded tendon rates ``J_q,psi(psi) psi_dot``, mm/s.

        Parameters
        ----------
        psi_dot : array_like, shape (6,) or (n, 6)
            Configuration rates, rad/s.
        psi : array_like, shape (6,) or (n, 6)
            Configuration, rad.

        Returns
        -------
        ndarray, shape (9,) or (n, 9)
        """
        a, single = _rows("psi_dot", psi_dot, structs.NPSI)
        b, _ = _rows("psi", psi, structs.NPSI)
        n = _same_n(a, b)
        out = np.empty((n, structs.NQ))
        self.lib.tdcr_tendon_map_batch(_ref(self.geometry), n, a, b, out)
        return _out(out, single)

    def disturbance(self, t) -> np.ndarray:
        """The actuation disturbance delta(t) per tendon, mm/s.

        Parameters
        ----------
        t : float or array_like, shape (n,)
            Times, s.

        Returns
        -------
        ndarray, shape (9,) or (n, 9)
        """
        arr, single = _times(t)
        out = np.empty((arr.size, structs.NQ))
        self.lib.tdcr_disturbance_batch(_ref(self.motor_params), arr.size, arr, out)
        return _out(out, single)

    def motor(self, t, q_dot_cmd, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The motors: tendon rates (mm/s), motor speeds (rad/s) and hold flags.

        Parameters
        ----------
        t : float or array_like, shape (n,)
            Times, s (the disturbance's).
        q_dot_cmd : array_like, shape (9,) or (n, 9)
            Commanded tendon rates, mm/s.
        q : array_like, shape (9,) or (n, 9)
            Tendon lengths, mm.

        Returns
        -------
        q_dot, omega, hold : ndarray, shape (9,) or (n, 9)
        """
        tt, _ = _times(t)
        a, single = _rows("q_dot_cmd", q_dot_cmd, structs.NQ)
        b, _ = _rows("q", q, structs.NQ)
        n = _same_n(a, b)
        if tt.size == 1 and n > 1:
            tt = np.full(n, tt[0])
        _same_n(tt.reshape(-1, 1), a)
        q_dot, omega, hold = (np.empty((n, structs.NQ)) for _ in range(3))
        self.lib.tdcr_motor_batch(_ref(self.motor_params), n, tt, a, b, q_dot, omega, hold)
        return _out(q_dot, single), _out(omega, single), _out(hold, single)

    def orientation(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The desired orientation at time(s) t (s): ``dir_d`` (pointing) or ``rot_d`` (pose).

        Parameters
        ----------
        t : float or array_like, shape (n,)
            Times, s.

        Returns
        -------
        orient : ndarray, shape (3,) or (n, 3) for pointing, (9,) or (n, 9) for pose
            Unit direction, or rotation row-major; NaN where the status is an error.
        w_d : ndarray, shape (3,) or (n, 3)
            Desired angular velocity, rad/s.
        status : ndarray of int, shape () or (n,)
            0 (TDCR_OK) or -1 (the path has ended, reached the target, or has no rotation).
        """
        if self.orientation_struct is None:
            raise ParameterError("CBlocks was built without an orientation task and trajectory")
        arr, single = _times(t)
        n = arr.size
        orient = np.empty((n, 9 if self.task == "pose" else 3))
        w_d = np.empty((n, 3))
        status = np.empty(n, dtype=np.intc)
        code = structs.TASK_CODES[self.task]
        self.lib.tdcr_orientation_batch(
            _ref(self.trajectory_struct),
            _ref(self.orientation_struct),
            code,
            n,
            arr,
            orient,
            w_d,
            status,
        )
        return _out(orient, single), _out(w_d, single), _out(status, single)

    def task_controller(self, p_d, v_d, orient_d, w_d, p, rot) -> tuple:
        """The orientation tasks' controller: ``v_cmd``, ``e``, ``w_cmd``, ``e_o``.

        Parameters
        ----------
        p_d, v_d : array_like, shape (3,) or (n, 3)
            Desired position (mm) and velocity (mm/s).
        orient_d : array_like, shape (3,)/(n, 3) (pointing) or (9,)/(n, 9) (pose)
            Desired direction or rotation (row-major).
        w_d : array_like, shape (3,) or (n, 3)
            Desired angular velocity, rad/s.
        p : array_like, shape (3,) or (n, 3)
            Tip, mm.
        rot : array_like, shape (9,) or (n, 9)
            Measured tip rotation, row-major.

        Returns
        -------
        v_cmd, e, w_cmd, e_o : ndarray, shape (3,) or (n, 3)
            mm/s, mm, rad/s, rad.
        """
        a, single = _rows("p_d", p_d, 3)
        b, _ = _rows("v_d", v_d, 3)
        c, _ = _rows("orient_d", orient_d, 9 if self.task == "pose" else 3)
        d, _ = _rows("w_d", w_d, 3)
        f, _ = _rows("p", p, 3)
        g, _ = _rows("rot", rot, 9)
        n = _same_n(a, b, c, d, f, g)
        outs = [np.empty((n, 3)) for _ in range(4)]
        self.lib.tdcr_task_controller_batch(
            _ref(self.controller_params), _ref(self.task_struct), n, a, b, c, d, f, g, *outs
        )
        return tuple(_out(o, single) for o in outs)

    def task_ik(self, v_cmd, w_cmd, psi) -> np.ndarray:
        """The orientation tasks' IK: ``psi_dot`` (rad/s).

        Parameters
        ----------
        v_cmd : array_like, shape (3,) or (n, 3)
            Commanded tip velocity, mm/s.
        w_cmd : array_like, shape (3,) or (n, 3)
            Commanded angular velocity, rad/s.
        psi : array_like, shape (6,) or (n, 6)
            Configuration, rad.

        Returns
        -------
        ndarray, shape (6,) or (n, 6)
        """
        v, single = _rows("v_cmd", v_cmd, 3)
        w, _ = _rows("w_cmd", w_cmd, 3)
        s, _ = _rows("psi", psi, structs.NPSI)
        n = _same_n(v, w, s)
        out = np.empty((n, structs.NPSI))
        self.lib.tdcr_task_ik_batch(
            _ref(self.geometry), _ref(self.ik_params), _ref(self.task_struct), n, v, w, s, out
        )
        return _out(out, single)
