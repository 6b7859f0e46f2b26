"""Checking an FMU of the plant or the controller against the Python model.

:func:`check_fmu` validates an FMU of either FMI version with FMPy and
simulates it in ModelExchange and CoSimulation against
:func:`reference_outputs` (the plant) or the Python blocks of
:mod:`tdcr_sys.blocks` (the controller, :func:`controller_reference`);
:func:`robot_from_model_description` gives the
:class:`~tdcr_sys.robot.Robot` whose parameters are an FMU's parameter
start values, so that any plant FMU is compared with its own robot.

.. warning::
   Checking an FMU runs its binary: the native code of the ``.so`` inside
   it, with the rights of the Python process.  Check only FMUs you trust
   (an FMU is a program, not data).  :func:`check_archive` refuses
   archives over :data:`MAX_FMU_BYTES` unpacked or with more than
   :data:`MAX_FMU_FILES` members before anything is extracted.
"""

from __future__ import annotations

import os
import struct
import zipfile
from pathlib import Path

import numpy as np

from tdcr_sys.errors import FmuError
from tdcr_sys.files import scratch_folder
from tdcr_sys.fmi.description import INPUT_NAMES, MODEL_IDENTIFIER, OUTPUT_NAMES, PARAMETER_NAMES
from tdcr_sys.robot import Robot

__all__ = [
    "MAX_FMU_BYTES",
    "MAX_FMU_FILES",
    "check_archive",
    "check_fmu",
    "reference_outputs",
    "parameter_starts",
    "robot_from_model_description",
    "controller_settings",
    "controller_reference",
]

# A constant tendon rate (mm/s) that bends all three segments.
_CHECK_Q_DOT = (-2.0, 1.0, 1.0, 0.5, -1.0, 0.5, 1.5, 0.0, -1.5)
_CHECK_TOL = 1e-9  # mm (and rad for psi): FMU vs Python to round-off
# the Cosserat plant FMU: its C rod solver vs the Python one (tests/unit/fmi/test_cosserat_fmu.py)
_ROD_CHECK_TOL = 1e-8  # mm

# The plant FMU is about 0.1 MB; these bounds are generous and stop zip bombs.
MAX_FMU_BYTES = 64 * 2**20  # the archive and its members unpacked, bytes each
MAX_FMU_FILES = 1000  # members of the archive

_EOCD = b"PK\x05\x06"  # end of central directory record
_ZIP64_LOCATOR = b"PK\x06\x07"


def _member_count(path: Path) -> int | None:
    """The member count the zip archive declares (read from its end), or None if no zip."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        f.seek(max(0, size - (22 + 65535)))  # the record and its longest comment
        tail = f.read()
        at = tail.rfind(_EOCD)
        if at < 0 or len(tail) - at < 22:
            return None
        count = struct.unpack("<H", tail[at + 10 : at + 12])[0]
        locator = tail.rfind(_ZIP64_LOCATOR, 0, at)
        if count == 0xFFFF and locator >= 0 and len(tail) - locator >= 20:
            f.seek(struct.unpack("<Q", tail[locator + 8 : locator + 16])[0])
            record = f.read(56)
            if len(record) == 56:
                count = struct.unpack("<Q", record[32:40])[0]
    return count


def check_archive(path: str | Path) -> None:
    """Refuse an FMU archive too large to unpack, before anything is read from it.

    The archive itself, the number of its members (read from the zip's end
    record, before the member list is loaded) and their unpacked sizes are
    bounded by :data:`MAX_FMU_BYTES` and :data:`MAX_FMU_FILES`.  A file that
    is no zip archive passes: reading it reports that.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.

    Raises
    ------
    FmuError
        If a bound is exceeded (the message says which, and the limit).
    """
    path = Path(path)
    size = os.path.getsize(path)
    if size > MAX_FMU_BYTES:
        raise FmuError(
            f"{path} is {size} bytes; FMU archives are limited to {MAX_FMU_BYTES} bytes",
            function="extract",
            path=str(path),
        )
    count = _member_count(path)
    if count is None:
        return
    if count > MAX_FMU_FILES:
        raise FmuError(
            f"{path} has {count} members; FMU archives are limited to {MAX_FMU_FILES}",
            function="extract",
            path=str(path),
        )
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
    except zipfile.BadZipFile:
        return
    unpacked = sum(i.file_size for i in infos)
    if len(infos) > MAX_FMU_FILES or unpacked > MAX_FMU_BYTES:
        raise FmuError(
            f"{path} unpacks to {unpacked} bytes in {len(infos)} members; FMU archives are "
            f"limited to {MAX_FMU_BYTES} bytes and {MAX_FMU_FILES} members",
            function="extract",
            path=str(path),
        )


def reference_outputs(robot: Robot, q) -> np.ndarray:
    """Python plant outputs ``[p (3), psi (6), q (9)]`` for tendon lengths ``q`` (mm).

    The semantics the FMU must reproduce: ``psi = config_from_tendons(q)``,
    ``p = tip(psi)``.

    Parameters
    ----------
    robot : Robot
        The robot the FMU was built for.
    q : array_like, shape (9,)
        Tendon lengths, mm.

    Returns
    -------
    ndarray, shape (18,)
        Tip (mm), configuration (rad) and q (mm), in :data:`OUTPUT_NAMES` order.
    """
    q = np.asarray(q, dtype=float)
    psi = robot.config_from_tendons(q)
    return np.concatenate([robot.tip(psi), psi, q])


def parameter_starts(md) -> dict[str, float]:
    """The FMU's parameter start values by name (mm, rad), all of :data:`PARAMETER_NAMES`.

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription
        The FMU's model description (``fmpy.read_model_description``).

    Raises
    ------
    FmuError
        If a plant parameter is missing (not a tdcr_plant FMU).
    """
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    missing = [n for n in PARAMETER_NAMES if n not in start]
    if missing:
        raise FmuError(
            f"the FMU lacks the plant parameters {missing} (a {MODEL_IDENTIFIER} FMU has "
            "S[0..2], d, gamma[0..8], theta_max and psi_s[0..5])",
            function="read_model_description",
        )
    return start


def robot_from_model_description(md) -> Robot:
    """The Robot whose parameters are the FMU's parameter start values.

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription
        The FMU's model description (``fmpy.read_model_description``).
    """
    start = parameter_starts(md)
    d = start["d"]
    return Robot(
        segment_lengths=tuple(start[f"S[{k}]"] for k in range(3)),
        d=d,
        # disc_radius is no FMU parameter; it only bounds d in Robot's checks
        disc_radius=max(5.0, 2.0 * d),
        hole_angles=tuple(tuple(start[f"gamma[{3 * k + j}]"] for j in range(3)) for k in range(3)),
        theta_max=start["theta_max"],
    )


def _simulate_held(path: Path, mode: str, inputs, values, outputs, stop_time, step):
    """FMPy's run of one interface from 0 to ``stop_time`` (s), the inputs held at ``values``.

    ``path`` is the FMU's extracted folder (:func:`check_fmu` extracts it
    once, into a folder of its own that it removes: FMPy would extract the
    archive anew per run and leave that copy behind when the run fails).
    Outputs every ``step`` s (also ModelExchange's Euler step); returns
    FMPy's structured result with a ``time`` column and the ``outputs``.
    The input signal has one row, which FMPy hands the FMU as it is: with
    two rows it interpolates ``w0 v + w1 v``, which is not ``v`` to the
    last bit (the controller's outputs then differed from the Python
    blocks' by 8e-13 relative for inputs off by an ulp).
    """
    import fmpy

    signal = np.zeros(1, dtype=[("time", float)] + [(n, float) for n in inputs])
    for name, value in zip(inputs, values):
        signal[name] = value
    kwargs = {"solver": "Euler", "step_size": step} if mode == "ModelExchange" else {}
    cwd = os.getcwd()
    try:
        return fmpy.simulate_fmu(
            str(path),
            fmi_type=mode,
            stop_time=stop_time,
            output_interval=step,
            input=signal,
            output=list(outputs),
            **kwargs,
        )
    finally:
        # FMPy enters the binary's folder to load it and stays there if that fails
        os.chdir(cwd)


def _stepped_plant(robot: Robot, q_start, q_dot, steps: int, step: float, rod=None) -> np.ndarray:
    """The Python plant's outputs over ``steps`` steps of ``step`` s at a constant ``q_dot``.

    The discrete plant block's own update, ``q_k+1 = q_k + step q_dot``:
    the sums the FMU makes (CoSimulation's ``doStep``, FMPy's Euler in
    ModelExchange), not the exact ``q0 + t q_dot``, which differs from them
    by the round-off of ``k`` additions (1.4e-12 mm in ``q`` after 200
    steps, 1.5e-11 in ``p``).  With ``rod`` (a CosseratPlant) ``p`` is its
    rod's tip at those states.
    """
    from tdcr_sys.blocks import plant_block

    plant = plant_block(robot, dt=step)
    q, out = np.asarray(q_start, dtype=float), []
    # the Cosserat plant FMU's Python twin (its unloaded rod: the FMU's start values)
    outputs = None if rod is None else rod.outputs_of()
    for _ in range(steps + 1):
        y = plant.output(0.0, q, q_dot) if rod is None else outputs(0.0, q)[: len(OUTPUT_NAMES)]
        out.append(y)
        q = plant.dynamics(0.0, q, q_dot)
    return np.array(out)


def _check_mode(path: Path, mode: str, robot: Robot, q_start, stop_time, step, rod=None) -> dict:
    """Simulate one interface with a constant rate; compare every sample with the Python plant."""
    q_dot = np.array(_CHECK_Q_DOT)
    try:
        res = _simulate_held(path, mode, INPUT_NAMES, q_dot, OUTPUT_NAMES, stop_time, step)
        got = np.array([res[n] for n in OUTPUT_NAMES]).T
        # the initial state is the tendon map of the psi_s start values
        ref = _stepped_plant(robot, q_start, q_dot, len(res) - 1, step, rod)
        err = float(np.max(np.abs(got - ref)))
        tol = _CHECK_TOL if rod is None else _ROD_CHECK_TOL
        return {"ok": bool(err <= tol), "steps": int(len(res) - 1), "max_error": err}
    except Exception as exc:  # a failing FMU is a report, not a crash
        return {"ok": False, "error": f"{type(exc).__name__}: {exc}"}


def check_fmu(path: str | Path, stop_time: float = 0.2, step: float = 1e-3, twin=None) -> dict:
    """Validate an FMU with FMPy and simulate it in ModelExchange and CoSimulation.

    This runs the FMU's native code (see the module's warning): check
    only FMUs you trust.  The archive is bounded first (:func:`check_archive`).

    Each mode runs ``stop_time`` s with a constant, bending tendon rate and
    compares every output sample with the Python plant block stepped at
    ``step`` from the same state (``q0``, the tendon map of the ``psi_s``
    start values), for the robot given by the FMU's parameter start values;
    a mode passes within 1e-9, and the FMUs this package builds give 0
    (the same floating-point operations).  A controller FMU (model
    identifier ``tdcr_controller``) is run with its inputs held at a bent
    pose measured with a tip error, every output sample compared with
    :func:`controller_reference` of the settings its parameter start values
    are (:func:`controller_settings`), within 1e-9 relative.  With
    ``twin``, a plant FMU it knows (the Cosserat plant FMU,
    :func:`tdcr_sys.fmi.ssp_check.rod_twin`) is compared with that Python
    plant instead, within 1e-8 mm (the C solver's round-off against the
    Python one).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    stop_time : float, optional
        Simulated time per mode, s.
    step : float, optional
        Communication step (CS) and Euler step (ME), s.
    twin : callable, optional
        ``twin(md, robot) -> plant or None``: the Python plant (with
        ``outputs_of()``) of a plant FMU other than the CC one.

    Returns
    -------
    dict
        ``{"path", "problems": [...], "modes": {"ModelExchange": {...},
        "CoSimulation": {...}}, "ok": bool}``; each mode has ``ok``,
        ``steps``, ``max_error`` (mm or rad) or ``error`` (message).

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    FmuError
        If the archive exceeds the bounds of :func:`check_archive`.
    """
    import fmpy
    from fmpy.validation import validate_fmu

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no FMU file at {path}")
    check_archive(path)
    report = {"path": str(path), "problems": [], "modes": {}}
    try:
        report["problems"] = list(validate_fmu(str(path)))
    except zipfile.BadZipFile as exc:  # reported, not raised
        report["problems"].append(f"not an FMU (an FMU is a zip archive): {exc}")
        report["ok"] = False
        return report
    with scratch_folder("tdcr_check_") as tmp:
        try:
            md = fmpy.read_model_description(str(path))
            unzipped = Path(fmpy.extract(str(path), unzipdir=str(tmp / "fmu")))
            if md.coSimulation is not None and md.coSimulation.modelIdentifier == _CONTROLLER:
                return _check_controller(path, unzipped, md, report, stop_time, step)
            robot = robot_from_model_description(md)
            psi_s = [parameter_starts(md)[f"psi_s[{i}]"] for i in range(6)]
            q_start = robot.tendon_lengths(psi_s)
            rod = None if twin is None else twin(md, robot)
        except Exception as exc:  # reported, not raised
            report["problems"].append(f"cannot read the model description: {exc}")
            report["ok"] = False
            return report
        for mode in ("ModelExchange", "CoSimulation"):
            report["modes"][mode] = _check_mode(
                unzipped, mode, robot, q_start, stop_time, step, rod
            )
    report["ok"] = not report["problems"] and all(m["ok"] for m in report["modes"].values())
    return report


# ------------------------------------------------------------ controller

_CONTROLLER = "tdcr_controller"  # controller_description.CONTROLLER_IDENTIFIER
# The controller's check input: a bent pose (rad) measured with a tip error (mm).
_CHECK_PSI = (0.4, 0.3, 0.5, -1.0, 0.6, 2.0)
_CHECK_TIP_ERROR = (1.0, -1.0, 0.5)


def controller_settings(md, path: str | Path | None = None) -> tuple:
    """The Python loop's settings of a controller FMU's parameter start values.

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription
        The controller FMU's model description.
    path : str or Path, optional
        The ``.fmu``; needed for ``trajectory`` = 4 (its
        ``resources/waypoints.csv``).

    Returns
    -------
    (Robot, trajectory, dict)
        The robot (mm, rad), the trajectory object and the loop parameters
        (names of :data:`tdcr_sys.parameters.BLOCK_PARAMS`; an orientation
        task's FMU also ``task`` and the orientation parameters, its
        trajectory a ``PointAt`` or ``TurningPose``).
    """
    import tempfile

    from tdcr_sys.fmi.controller_description import (
        END_CODES,
        OBJECTIVE_CODES,
        SATURATION_CODES,
        WAYPOINT_FILE,
    )
    from tdcr_sys.scenarios import Circle, Spiral, StaticPoint, WaypointTrajectory

    def value(v):
        if v.type == "Boolean":
            return v.start in (True, "true", "1", 1)
        return int(v.start) if v.type in ("Integer", "Int32") else float(v.start)

    s = {v.name: value(v) for v in md.modelVariables if v.causality == "parameter"}

    def vec(base, n):
        return [s[f"{base}[{i}]"] for i in range(n)]

    d = s["d"]
    gamma = vec("gamma", 9)
    robot = Robot(
        segment_lengths=tuple(vec("S", 3)),
        d=d,
        disc_radius=max(5.0, 2.0 * d),
        hole_angles=tuple(tuple(gamma[3 * k : 3 * k + 3]) for k in range(3)),
        theta_max=s["theta_max"],
    )
    kp = np.reshape(vec("kp_matrix", 9), (3, 3)).tolist() if s["use_kp_matrix"] else s["kp"]
    amp = vec("dist_amplitude", 3)
    params = {
        "kp": kp,
        "k0": s["k0"],
        "psi0": vec("psi0", 6),
        "damping": s["damping"],
        "objective": OBJECTIVE_CODES[s["objective"]],
        "omega_max": s["omega_max"],
        "pulley_radius": s["pulley_radius"],
        "dist_amplitude": amp if any(a != 0.0 for a in amp) else None,
        "dist_weights": np.reshape(vec("dist_weights", 9), (3, 3)).tolist(),
        "dist_frequency": s["dist_frequency"],
        "dist_phase": s["dist_phase"],
        "compensation": s["compensation"],
        "hold": s["hold_at_limits"],
        "saturation": SATURATION_CODES[s["saturation"]],
    }
    kind, end = s["trajectory"], END_CODES[s["trajectory_end"]]
    if kind == 0:
        traj = Circle(s["radius"], s["period"], s["z"])
    elif kind == 1:
        traj = Spiral(s["radius"], s["period"], s["z"], s["drop"])
    elif kind == 2:
        traj = StaticPoint(tuple(vec("point", 3)))
    elif kind == 3:
        n = s["n_waypoints"]
        points = np.array([vec(f"waypoint_{a}", 32)[:n] for a in "xyz"]).T
        traj = WaypointTrajectory(vec("waypoint_t", 32)[:n], points, name="waypoints", end=end)
    else:
        with zipfile.ZipFile(path) as zf, tempfile.TemporaryDirectory() as tmp:
            csv = Path(tmp) / WAYPOINT_FILE
            csv.write_bytes(zf.read(f"resources/{WAYPOINT_FILE}"))
            traj = WaypointTrajectory.from_csv(csv, end=end)
    if "task" in s:
        traj = _task_settings(s, vec, traj, params)
    return robot, traj, params


def _task_settings(s: dict, vec, path, params: dict):
    """An orientation task's parameters (into ``params``) and its trajectory on ``path``."""
    from tdcr_sys.orientation_paths import PointAt, TurningPose
    from tdcr_sys.parameters import TASKS

    params["task"] = TASKS[s["task"]]
    params["ko"] = (
        np.reshape(vec("ko_matrix", 9), (3, 3)).tolist() if s["use_ko_matrix"] else s["ko"]
    )
    params["orientation_weight"] = s["orientation_weight"]
    params["adaptive_damping"] = s["adaptive_damping"]
    if s["orientation"] == 0:
        return PointAt(path, tuple(vec("pointing_target", 3)))
    return TurningPose(path, np.reshape(vec("rotation0", 9), (3, 3)), s["rate"])


def controller_reference(robot: Robot, trajectory, params: dict):
    """The Python blocks' chain trajectory -> controller -> ik -> tendon_map -> motor.

    Parameters
    ----------
    robot : Robot
        The controller's robot.
    trajectory : object
        The path (``position(t)``, ``velocity(t)``).
    params : dict
        Loop parameters (missing ones take their defaults).

    Returns
    -------
    callable
        ``f(t, p, psi, q, rot=None) -> ndarray (42,)``: ``[q_dot, p_d, e,
        q_dot_cmd, omega, hold]`` at time ``t`` (s), the controller FMU's
        outputs in their order; for an orientation task (``params["task"]``)
        the measured rotation ``rot`` (row-major) goes in and ``e_o`` and
        ``dir_d`` or ``rot_d`` follow.
    """
    from tdcr_sys import blocks
    from tdcr_sys.parameters import BLOCK_PARAMS, TASK_PARAMS, loop_parameters

    task = params.get("task", "position")
    full = {**loop_parameters(task), **{k: v for k, v in params.items() if k != "task"}}
    traj = blocks.trajectory_block(trajectory, task=task)
    ko = {"ko": full["ko"]} if task != "position" else {}
    ctrl = blocks.controller_block(kp=full["kp"], task=task, **ko)
    ik_keys = ("k0", "psi0", "damping", "objective")
    ik_task = {k: full[k] for k in TASK_PARAMS["ik"]} if task != "position" else {}
    ik = blocks.ik_block(robot, **{k: full[k] for k in ik_keys}, task=task, **ik_task)
    tmap = blocks.tendon_map_block(robot)
    motor = blocks.motor_block(robot, **{k: full[k] for k in BLOCK_PARAMS["motor"]})
    nd = {"position": 0, "pointing": 3, "pose": 9}[task]

    def outputs(t, p, psi, q, rot=None):
        pv = traj.output(t, [], [])
        if task == "position":
            c = ctrl.output(t, [], np.r_[pv, p])
            psi_dot = ik.output(t, [], np.r_[c[:3], psi])
        else:
            c = ctrl.output(t, [], np.r_[pv, p, rot])
            psi_dot = ik.output(t, [], np.r_[c[:3], c[6:9], psi])
        q_dot_cmd = tmap.output(t, [], np.r_[psi_dot, psi])
        m = motor.output(t, [], np.r_[q_dot_cmd, q])
        head = np.r_[m[:9], pv[:3], c[3:6], q_dot_cmd, m[9:]]
        return head if task == "position" else np.r_[head, c[9:12], pv[6 : 6 + nd]]

    return outputs


def _check_controller(
    path: Path, unzipped: Path, md, report: dict, stop_time: float, step: float
) -> dict:
    """Simulate the controller FMU in both interfaces, its inputs held at a bent pose with a
    tip error (the measurement of _CHECK_PSI), against the Python blocks."""

    from tdcr_sys.fmi.controller_description import controller_names

    try:
        robot, traj, params = controller_settings(md, path)
        ref = controller_reference(robot, traj, params)
    except Exception as exc:  # reported, not raised
        report["problems"].append(f"cannot read the controller's settings: {exc}")
        report["ok"] = False
        return report
    ins, outs, _ = controller_names(params.get("task", "position"))
    psi = np.array(_CHECK_PSI)
    p, q = robot.tip(psi) + np.array(_CHECK_TIP_ERROR), robot.tendon_lengths(psi)
    # an orientation task's measured rotation: the pose's, a little off (an orientation error)
    rot = None if len(ins) == 18 else robot.forward(psi + 0.02)[:3, :3].ravel()
    inputs = np.r_[p, psi, q] if rot is None else np.r_[p, psi, q, rot]
    for mode in ("ModelExchange", "CoSimulation"):
        try:
            res = _simulate_held(unzipped, mode, ins, inputs, outs, stop_time, step)
            got = np.array([res[n] for n in outs]).T
            want = np.array([ref(t, p, psi, q, rot) for t in res["time"]])
            err = float(np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want))))
            entry = {"ok": bool(err <= _CHECK_TOL), "steps": int(len(res) - 1), "max_error": err}
        except Exception as exc:  # a failing FMU is a report, not a crash
            entry = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        report["modes"][mode] = entry
    report["ok"] = not report["problems"] and all(m["ok"] for m in report["modes"].values())
    return report
