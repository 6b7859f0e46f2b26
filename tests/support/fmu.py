"""Shared by the FMU tests: poses, held input sequences, the Python reference plant, FMU helpers.

Not a test module (no ``test_`` prefix); the FMU tests import it.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np

from tdcr_sys import Robot
from tdcr_sys.fmi import INPUT_NAMES, OUTPUT_NAMES, reference_outputs

N_STEPS = 40
DT = 1e-3
TOL = 1e-9  # mm (and rad for psi): FMU vs Python to round-off
ZERO_TOKEN = "{00000000-0000-0000-0000-000000000000}"


def random_psi(rng, zero_segments=()) -> np.ndarray:
    """A random configuration (rad) with the given segments exactly straight."""
    psi = np.empty(6)
    psi[0::2] = rng.uniform(0.0, 1.2, 3)
    psi[1::2] = rng.uniform(-math.pi, math.pi, 3)
    for k in zero_segments:
        psi[2 * k] = 0.0
    return psi


def configurations() -> list[np.ndarray]:
    """Random poses plus the straight one and poses with single straight segments."""
    rng = np.random.default_rng(20240611)
    return [
        np.zeros(6),
        random_psi(rng),
        random_psi(rng, zero_segments=(1,)),
        random_psi(rng, zero_segments=(0, 2)),
        random_psi(rng),
    ]


def input_sequence(rng, n=N_STEPS) -> np.ndarray:
    """Piecewise-constant tendon rates (mm/s), with a few quiet and common-mode steps."""
    u = rng.uniform(-5.0, 5.0, (n, 9))
    u[:3] = 0.0  # the start pose is held for a while (theta stays exactly 0 if it was)
    u[3:6] = np.repeat(rng.uniform(-5.0, 5.0, (3, 3)), 3, axis=1)  # uniform per segment
    return u


def step_times(n=N_STEPS, dt=DT) -> np.ndarray:
    """Communication points t_k = k dt (never accumulated), s."""
    return np.array([k * dt for k in range(n + 1)])


# The Python reference plant: q[k+1] = q[k] + h_k q_dot[k] with the input held
# over the step; outputs [p, psi, q].  One function, so that another plant can
# replace it.
def reference_plant(robot: Robot, psi_s, q_dots, times) -> np.ndarray:
    """Outputs [p, psi, q] at every communication point, from psi_s (rad)."""
    q = robot.tendon_lengths(psi_s)
    out = [reference_outputs(robot, q)]
    for k, u in enumerate(q_dots):
        q = q + (times[k + 1] - times[k]) * u
        out.append(reference_outputs(robot, q))
    return np.array(out)


def held_signal(q_dots, times) -> np.ndarray:
    """FMPy input table holding q_dots[k] on [t_k, t_k+1): a duplicate time per switch."""
    rows = [(times[0], *q_dots[0])]
    for k in range(1, len(q_dots)):
        rows.append((times[k], *q_dots[k - 1]))
        rows.append((times[k], *q_dots[k]))
    rows.append((times[-1], *q_dots[-1]))
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in INPUT_NAMES])


def fmpy_outputs(result) -> np.ndarray:
    """FMPy result columns in the order [p, psi, q]."""
    return np.array([result[n] for n in OUTPUT_NAMES]).T


def psi_start_values(psi_s) -> dict[str, float]:
    """FMPy start values setting the initial configuration psi_s (rad)."""
    return {f"psi_s[{i}]": float(x) for i, x in enumerate(psi_s)}


# The case the independent importers and the rebuilt FMUs are compared on.
IMPORTER_CASE = {
    "psi_s": configurations()[1].tolist(),
    "q_dot": input_sequence(np.random.default_rng(99)).tolist(),
    "dt": DT,
}


def plant_rows(path, case=IMPORTER_CASE) -> np.ndarray:
    """FmuPlant outputs of ``case`` (psi_s, q_dot, dt): after the reset, then after each step."""
    from tdcr_sys.fmi.plant import FmuPlant

    with FmuPlant(path, dt=case["dt"]) as plant:
        first = plant.reset(psi_s=case["psi_s"])
        return np.array([first] + [plant.step(u) for u in case["q_dot"]])


def edited_fmu(fmu_path: Path, out: Path, edit) -> Path:
    """A copy of the FMU whose modelDescription.xml went through ``edit`` (binary unchanged)."""
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            dst.writestr(info, data)
    return out


def replaced_member(fmu_path: Path, out: Path, name: str, data: bytes | None) -> Path:
    """A copy of the FMU whose member ``name`` holds ``data`` (None: without that member)."""
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            if info.filename != name:
                dst.writestr(info, src.read(info))
            elif data is not None:
                dst.writestr(info, data)
    return out


def rezip(folder: Path, out: Path) -> Path:
    """Zip the files under ``folder`` (sorted, relative paths) into the FMU ``out``."""
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(folder).as_posix())
    return out


def unzip(fmu_path: Path, folder: Path) -> Path:
    """Extract the FMU into ``folder``; return it."""
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(folder)
    return folder


def check_failed_instantiation(fmu_path, tmp_path, monkeypatch, message: str) -> None:
    """An FmuPlant with an empty instance name fails quoting ``message`` and leaves no files."""
    import tempfile

    import pytest

    from tdcr_sys.errors import FmuError
    from tdcr_sys.fmi.plant import FmuPlant

    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # where fmpy.extract unzips
    with pytest.raises(FmuError, match=message):
        FmuPlant(fmu_path, instance_name="")
    assert list(scratch.iterdir()) == []


# ------------------------------------------------ FMI instances with a log


class Fmi2Log:
    """FMI 2 callbacks whose log lines are kept (formatted by FMPy's native proxy)."""

    def __init__(self):
        from tdcr_sys.fmi.instance import collecting_callbacks

        self.messages: list[tuple[int, str]] = []
        self.callbacks, self._keep = collecting_callbacks(self.messages)

    def last_error(self) -> str:
        from fmpy.fmi2 import fmi2Error

        errors = [m for s, m in self.messages if s == fmi2Error]
        return errors[-1] if errors else ""


class Fmi3Log:
    """An FMI 3 logMessage callback that keeps (status, message)."""

    def __init__(self):
        from tdcr_sys.fmi.instance import collecting_log_message

        self.messages: list[tuple[int, str]] = []
        self.log = collecting_log_message(self.messages)

    def last_error(self) -> str:
        from fmpy.fmi3 import fmi3Error

        errors = [m for s, m in self.messages if s == fmi3Error]
        return errors[-1] if errors else ""


def open_fmi2(fmu_path, kind, tmp_path, logged: Fmi2Log | None = None):
    """An instantiated FMU2Slave or FMU2Model (``kind``) of the FMU, extracted under tmp_path."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(fmu_path))
    unzipped = fmpy.extract(str(fmu_path), unzipdir=str(tmp_path / f"unzip_{kind.__name__}"))
    ident = (md.coSimulation if kind is FMU2Slave else md.modelExchange).modelIdentifier
    inst = kind(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=ident, instanceName="t")
    inst.instantiate(callbacks=logged.callbacks if logged else None)
    return inst


def open_fmi3(unzipped, kind, logged: Fmi3Log | None = None, logging_on=True, token=None, **kw):
    """An instantiated FMI 3 instance (``kind``: FMU3Slave, FMU3Model, ...) of an extracted FMU."""
    import fmpy
    from fmpy.fmi3 import FMU3Slave

    md = fmpy.read_model_description(str(unzipped))
    iface = md.coSimulation if kind is FMU3Slave else md.modelExchange
    inst = kind(
        guid=token or md.guid,
        unzipDirectory=str(unzipped),
        modelIdentifier=iface.modelIdentifier,
        instanceName="t",
    )
    inst.instantiate(loggingOn=logging_on, logMessage=logged.log if logged else None, **kw)
    return inst


def run_importer(script: str, fmu: Path, tmp_path: Path, case: dict, env=None) -> np.ndarray:
    """The rows an importer script prints (a JSON list on one stdout line) for ``case``.

    The script runs in a subprocess as ``python importer.py FMU case.json``
    (an importer that crashes takes only that process down); it must exit 0.
    The importer's own C code prints too (Ecos: "Loading FMI version 3..."),
    from a buffer of its own that may reach stdout after the script's line:
    the rows are the last line that is a JSON list, not the last line.
    """
    (tmp_path / "case.json").write_text(json.dumps(case))
    (tmp_path / "importer.py").write_text(script)
    proc = subprocess.run(
        [sys.executable, str(tmp_path / "importer.py"), str(fmu), str(tmp_path / "case.json")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return np.array(json_rows(proc.stdout))


def json_rows(stdout: str) -> list:
    """The last line of ``stdout`` that is a JSON list (see :func:`run_importer`)."""
    for line in reversed(stdout.splitlines()):
        if line.lstrip().startswith("["):
            try:
                return json.loads(line)
            except ValueError:
                continue
    raise AssertionError(f"no JSON rows in the importer's output: {stdout[-2000:]!r}")


# ------------------------------------------------------- FMU binaries

# per FMI version: the binary folder of this platform (linux, x86_64)
BINARY_DIRS = {"2.0": "binaries/linux64", "3.0": "binaries/x86_64-linux"}
# per FMI version: functions header, export macro, name prefix, size of the API
_FMI_API = {
    "2.0": ("fmi2Functions.h", "FMI2_Export", "fmi2", 44),
    "3.0": ("fmi3Functions.h", "FMI3_Export", "fmi3", 75),
}


def fmi_api(version: str) -> set[str]:
    """The function names the FMI ``version`` headers declare (the complete API, asserted)."""
    from tdcr_sys.fmi.build import FMI_HEADER_DIR

    header, export, prefix, size = _FMI_API[version]
    text = (FMI_HEADER_DIR / header).read_text()
    names = set(re.findall(rf"{export}\s+{prefix}\w+TYPE\s+({prefix}\w+)\s*;", text))
    assert len(names) == size  # the complete FMI API of the version
    return names


def exported_symbols(so: Path) -> set[str]:
    """The dynamic symbols a shared library defines (``nm -D --defined-only``)."""
    out = subprocess.run(
        ["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True
    ).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def has_fma() -> bool:
    """This CPU has fused multiply-add (``-march=native`` would emit it)."""
    try:
        return " fma " in Path("/proc/cpuinfo").read_text()
    except OSError:
        return False


def check_plain_build(so: Path, version: str, native: bool) -> None:
    """A binary built without the FMU's flags exports the FMI API only and, built for
    this CPU (``native``), holds no fused multiply-add (where binutils are installed)."""
    if shutil.which("nm") is not None:
        assert exported_symbols(so) == fmi_api(version)
    if native and shutil.which("objdump") is not None:
        asm = subprocess.run(["objdump", "-d", str(so)], capture_output=True, text=True).stdout
        assert not re.search(r"\bvfn?m(add|sub)\w*", asm), "fused multiply-add in the binary"


# ------------------------------------------------------- FMUs built once


def shared_build(factory, key: str, name: str, build) -> Path:
    """The file ``build(path)`` writes, built once per session for every xdist worker.

    The workers' temporary folders have one parent per session: the first
    worker to take the lock there builds (into a temporary name, renamed
    when whole), the others wait for it and read the same file. Without
    xdist the session's own temporary folder holds it. The files are only
    read (FMPy extracts an FMU into a folder of its own per instance).

    Parameters
    ----------
    factory : pytest.TempPathFactory
        pytest's ``tmp_path_factory``.
    key : str
        Unique for what ``build`` makes (e.g. ``plant-2.0``): its folder.
    name : str
        The file's name (e.g. ``tdcr_plant.fmu``; an SSP package keeps it).
    build : callable
        ``build(path)`` writes the file to ``path`` (same suffix as ``name``).
    """
    import fcntl

    base = factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / "shared-builds" / key
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / name
    with open(folder / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not target.exists():
            part = folder / f".{os.getpid()}-{name}"
            build(part)
            os.replace(part, target)
    return target


def plant_fmu(version: str, factory) -> Path:
    """The default robot's plant FMU for FMI ``version``, built once per session."""
    from tdcr_sys.fmi import build_fmu

    return shared_build(
        factory, f"plant-{version}", "tdcr_plant.fmu", lambda p: build_fmu(p, fmi_version=version)
    )


# ------------------------------------------------------- the controller FMU


def controller_fmu(version: str, factory, **settings) -> Path:
    """The controller FMU of ``settings`` (build_controller_fmu's) for FMI ``version``.

    Built on first use (:func:`shared_build`) and shared by every controller
    test of the session, on every worker.
    """
    import hashlib

    from tdcr_sys.fmi import build_controller_fmu

    # the settings' repr names them (a trajectory's includes its points)
    key = hashlib.sha256(repr(sorted(settings.items())).encode()).hexdigest()[:16]
    return shared_build(
        factory,
        f"controller-{version}-{key}",
        "tdcr_controller.fmu",
        lambda path: build_controller_fmu(path, fmi_version=version, **settings),
    )


def loop_blocks_chain(sys):
    """``f(t, p, psi, q)``: the five controller-side blocks of a ``closed_loop`` system, in order.

    The outputs in the controller FMU's order ``[q_dot, p_d, e, q_dot_cmd, omega, hold]``,
    each block evaluated with the loop's own parameters.
    """
    named = {s.name: s for s in sys.syslist}
    par = sys.params

    def outputs(t, p, psi, q):
        pv = named["trajectory"].output(t, [], [], params=par)
        c = named["controller"].output(t, [], np.r_[pv, p], params=par)
        psi_dot = named["ik"].output(t, [], np.r_[c[:3], psi], params=par)
        qdc = named["tendon_map"].output(t, [], np.r_[psi_dot, psi], params=par)
        m = named["motor"].output(t, [], np.r_[qdc, q], params=par)
        return np.r_[m[:9], pv[:3], c[3:], qdc, m[9:]]

    return outputs


def task_blocks_chain(sys):
    """``f(t, p, psi, q, rot)``: the five controller-side blocks of an orientation task's loop.

    The outputs in the task controller FMU's order ``[q_dot, p_d, e, q_dot_cmd, omega,
    hold, e_o, dir_d or rot_d]``, each block evaluated with the loop's own parameters.
    """
    named = {s.name: s for s in sys.syslist}
    par = sys.params
    nd = 3 if sys.task == "pointing" else 9

    def outputs(t, p, psi, q, rot):
        pv = named["trajectory"].output(t, [], [], params=par)
        c = named["controller"].output(t, [], np.r_[pv, p, rot], params=par)
        psi_dot = named["ik"].output(t, [], np.r_[c[:3], c[6:9], psi], params=par)
        qdc = named["tendon_map"].output(t, [], np.r_[psi_dot, psi], params=par)
        m = named["motor"].output(t, [], np.r_[qdc, q], params=par)
        return np.r_[m[:9], pv[:3], c[3:6], qdc, m[9:], c[9:12], pv[6 : 6 + nd]]

    return outputs


def waypoint_file_fmu(version: str, factory) -> Path:
    """The controller FMU whose path is resources/waypoints.csv: (0, 1, 2) s, end=error."""
    from tdcr_sys.scenarios import WaypointTrajectory

    traj = WaypointTrajectory([0.0, 1.0, 2.0], [[40, 0, 90], [45, 5, 95], [40, 10, 90]])
    return controller_fmu(version, factory, trajectory=traj, waypoint_file=True)
