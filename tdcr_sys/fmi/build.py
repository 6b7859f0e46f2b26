"""Building the plant and the controller FMUs: sources staged, compiled with gcc, zipped.

:func:`build_fmu` writes ``modelDescription.xml`` and the parameter header
``tdcr_config.h`` from a :class:`~tdcr_sys.robot.Robot` (texts of
:mod:`tdcr_sys.fmi.description`), copies the C sources of the repository's
``fmu/`` folder (``model.c``, the equations, a line-by-line mirror of
:mod:`tdcr_sys.robot`; ``fmi2.c`` or ``fmi3.c``, the FMI glue of the two
versions, each the one translation unit that includes ``model.c``) and
``buildDescription.xml`` into ``sources/``, compiles
``binaries/linux64/tdcr_plant.so`` (FMI 3: ``binaries/x86_64-linux/``) from
exactly those sources and zips the ``.fmu``.

:func:`build_controller_fmu` builds the controller FMU the same way from
the same glue, with ``controller.c`` (the model file of the controller
blocks of ``blocks.c``) instead of ``plant.c``; its ``tdcr_config.h`` and
``modelDescription.xml`` carry the loop settings it is built with.

The standard FMI headers are not part of an FMU's sources (FMI 2.0.5,
2.3; FMI 3.0.2, 2.5.1.5): the importer supplies them.  For the builds here
they come from ``fmu/include/`` (:data:`FMI_HEADER_DIR`).
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

from tdcr_sys.csources import SOURCE_DIR, check_layout
from tdcr_sys.errors import FmuError, ParameterError, ToolNotFoundError
from tdcr_sys.files import atomic_write, scratch_folder
from tdcr_sys.fmi.controller_description import (
    CONTROLLER_IDENTIFIER,
    WAYPOINT_FILE,
    check_controller_c_layout,
    controller_included_files,
    controller_start_values,
    render_controller_build_description,
    render_controller_config_header,
    render_controller_model_description,
)
from tdcr_sys.fmi.cosserat_description import (
    COSSERAT_IDENTIFIER,
    COSSERAT_INCLUDED_FILES,
    COSSERAT_MODEL_FILE,
    check_cosserat_c_layout,
    cosserat_start_values,
    render_cosserat_build_description,
    render_cosserat_config_header,
    render_cosserat_model_description,
)
from tdcr_sys.fmi.description import (
    CFLAGS,
    FMI3_SOURCE_FILES,
    FMI_VERSIONS,
    INCLUDED_FILES,
    MODEL_IDENTIFIER,
    SOURCE_FILES,
    check_c_layout,
    render_build_description,
    render_config_header,
    render_model_description,
)
from tdcr_sys.robot import Robot
from tdcr_sys.validation import check_choice

__all__ = [
    "FMU_SOURCE_DIR",
    "FMI_HEADER_DIR",
    "CONFIG_HEADER",
    "DEFAULT_OUT",
    "build_fmu",
    "build_controller_fmu",
    "build_cosserat_fmu",
    "FMU_MODELS",
    "FMU_PLANTS",
    "fmu_file",
    "compile_sources",
    "write_default_config",
]

# the package's C sources (installed inside it, or the checkout's fmu/)
FMU_SOURCE_DIR = SOURCE_DIR
# the standard headers, which the importer supplies (no part of an FMU's sources/)
FMI_HEADER_DIR = FMU_SOURCE_DIR / "include"
HEADER_FILES = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
FMI3_HEADER_FILES = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
CONFIG_HEADER = "tdcr_config.h"
BUILD_DESCRIPTION = "buildDescription.xml"  # FMI 3 format; FMI 2.0.4+ may ship it too
BINARY_DIR = "binaries/linux64"
FMI3_BINARY_DIR = "binaries/x86_64-linux"  # FMI 3 platform tuple
DEFAULT_OUT = Path("build") / f"{MODEL_IDENTIFIER}.fmu"
CONTROLLER_DEFAULT_OUT = Path("build") / f"{CONTROLLER_IDENTIFIER}.fmu"
FMU_MODELS = ("plant", "controller")
FMU_PLANTS = ("cc", "cosserat")  # the plant FMU's models: the CC plant, the Cosserat rod
LDLIBS = ("-lm",)


@dataclass(frozen=True)
class _Variant:
    """What differs between the FMI 2.0 and the FMI 3.0 FMU of the same model."""

    sources: tuple[str, ...]  # compiled
    headers: tuple[str, ...]  # the standard headers in FMI_HEADER_DIR, not shipped
    binary_dir: str


_VARIANTS = {
    "2.0": _Variant(SOURCE_FILES, HEADER_FILES, BINARY_DIR),
    "3.0": _Variant(FMI3_SOURCE_FILES, FMI3_HEADER_FILES, FMI3_BINARY_DIR),
}


def _variant(fmi_version) -> _Variant:
    return _VARIANTS[check_choice("fmi_version", fmi_version, FMI_VERSIONS)]


def write_default_config(path: str | Path | None = None) -> Path:
    """Rewrite the repository's ``fmu/tdcr_config.h`` for ``Robot()``.

    Parameters
    ----------
    path : str or Path, optional
        Target file; default ``fmu/tdcr_config.h`` of the repository.

    Returns
    -------
    Path
        The file written.
    """
    target = Path(path) if path is not None else FMU_SOURCE_DIR / CONFIG_HEADER
    return atomic_write(target, render_config_header(Robot()))


# ------------------------------------------------------------------- build


def compile_sources(
    source_dir: str | Path,
    output: str | Path,
    source_files: tuple[str, ...] = SOURCE_FILES,
    compiler: str = "gcc",
    include_dirs: tuple[str | Path, ...] = (FMI_HEADER_DIR,),
) -> Path:
    """Compile the FMU's C sources into a shared library.

    Parameters
    ----------
    source_dir : str or Path
        Folder with the ``.c`` and ``.h`` files (an FMU's ``sources/``).
    output : str or Path
        The ``.so`` to write.
    source_files : tuple of str, optional
        The translation units, relative to ``source_dir``.
    compiler : str, optional
        C compiler command (gcc-compatible flags).
    include_dirs : tuple of str or Path, optional
        Further include folders, searched after ``source_dir``: the
        importer's standard FMI headers; default :data:`FMI_HEADER_DIR`.

    Returns
    -------
    Path
        ``output``.

    Raises
    ------
    ToolNotFoundError
        If the compiler is not on ``PATH``.
    FmuError
        If compilation fails (``status`` is the compiler's exit status).
    """
    exe = shutil.which(compiler)
    if exe is None:
        raise ToolNotFoundError(
            f"C compiler {compiler!r} not found on PATH; install it (Debian: apt-get install gcc) "
            "to build the FMU"
        )
    source_dir = Path(source_dir)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    cmd = [exe, *CFLAGS, "-I", str(source_dir)]
    for folder in include_dirs:
        cmd += ["-I", str(folder)]
    cmd += ["-o", str(output)]
    cmd += [str(source_dir / f) for f in source_files] + list(LDLIBS)
    returncode, stderr = _run_compiler(cmd)
    if returncode != 0:
        raise _compile_error(compiler, cmd, source_dir, f"exit {returncode}", returncode, stderr)
    if not _is_library(output):
        # a "compiler" that succeeds without writing a library (CC=/bin/true) built nothing
        why = stderr or f"{output} is empty or no shared library"
        raise _compile_error(compiler, cmd, source_dir, "exit 0 and no library", 0, why)
    return output


def _compile_error(compiler, cmd, source_dir, what: str, status: int, stderr: str) -> FmuError:
    """The FmuError of a failed compile: the first error line, the command, the whole output."""
    errors = [ln for ln in stderr.splitlines() if "error" in ln] or stderr.splitlines()
    first = errors[0] if errors else "(no output)"
    return FmuError(
        f"{compiler} failed to compile the FMU ({what}): {first}\n"
        f"command: {' '.join(cmd)}\n{stderr}",
        function="compile",
        status=status,
        path=str(source_dir),
    )


def _is_library(path: Path) -> bool:
    """Whether ``path`` is a non-empty file, on Linux an ELF one (what ``gcc -shared`` writes)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
    except OSError:
        return False
    return head == b"\x7fELF" if sys.platform.startswith("linux") else bool(head)


def _run_compiler(cmd: list) -> tuple[int, str]:
    """Run the compiler; return its exit status and stderr.

    Its temporary files (gcc's ``cc*.s``, ``cc*.o``) go to a scratch folder
    of its own (``TMPDIR``), removed afterwards; if this process is
    interrupted (Ctrl-C, SIGTERM) the compiler is asked to stop with
    SIGTERM, on which gcc removes its files, and waited for.
    """
    with scratch_folder("tdcr_cc_") as tmp:
        env = dict(os.environ, TMPDIR=str(tmp))
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        try:
            _, stderr = proc.communicate()
        except BaseException:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            raise
    return proc.returncode, stderr


def fmu_file(out_path=None, model: str = "plant", plant: str = "cc") -> Path:
    """The ``.fmu`` file that :func:`build_fmu` (or, for ``model="controller"``,
    :func:`build_controller_fmu`; for ``plant="cosserat"``,
    :func:`build_cosserat_fmu`) writes for its ``out_path`` argument.

    Parameters
    ----------
    out_path : str or Path, optional
        As for :func:`build_fmu`: a ``.fmu`` file, an existing folder, or None.
    model : {"plant", "controller"}, optional
        Which FMU.
    plant : {"cc", "cosserat"}, optional
        Which plant (``model="plant"``).

    Returns
    -------
    Path

    Raises
    ------
    ParameterError
        If ``out_path`` is neither a folder nor a ``.fmu`` file.
    """
    model = check_choice("model", model, FMU_MODELS)
    plant = check_choice("plant", plant, FMU_PLANTS)
    if model == "controller":
        return _out_path(out_path, CONTROLLER_IDENTIFIER)
    return _out_path(out_path, MODEL_IDENTIFIER if plant == "cc" else COSSERAT_IDENTIFIER)


def _out_path(out_path, identifier: str = MODEL_IDENTIFIER) -> Path:
    """The ``.fmu`` file ``build_fmu`` writes for its ``out_path`` argument."""
    default = Path("build") / f"{identifier}.fmu"
    out = Path(out_path) if out_path is not None else Path.cwd() / default
    if out.is_dir():
        out = out / f"{identifier}.fmu"
    if out.suffix != ".fmu":
        raise ParameterError(
            f"out_path must end in .fmu, got {str(out)!r}",
            name="out_path",
            value=out_path,
            allowed="a .fmu file or a folder",
        )
    return out


def _check_build_host(variant: _Variant) -> None:
    """Refuse to build off linux64 or without the C sources of ``variant``."""
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuError(
            f"build_fmu builds binaries/linux64 only; this is {sys.platform}/{platform.machine()}",
            function="build_fmu",
        )
    missing = [f for f in variant.sources + INCLUDED_FILES if not (FMU_SOURCE_DIR / f).is_file()]
    missing += [f"include/{f}" for f in variant.headers if not (FMI_HEADER_DIR / f).is_file()]
    if missing:
        raise FmuError(
            f"FMU sources missing in {FMU_SOURCE_DIR}: {missing}",
            function="build_fmu",
            path=str(FMU_SOURCE_DIR),
        )
    check_c_layout(FMU_SOURCE_DIR / "model.h")


def _stage(stage: Path, robot: Robot, fmi_version: str, variant: _Variant, compiler: str) -> None:
    """Write the FMU's files (sources, descriptions, binary) into the folder ``stage``."""
    src = stage / "sources"
    src.mkdir(parents=True)
    for f in variant.sources + INCLUDED_FILES:
        shutil.copy2(FMU_SOURCE_DIR / f, src / f)
    (src / CONFIG_HEADER).write_text(render_config_header(robot, fmi_version=fmi_version))
    (src / BUILD_DESCRIPTION).write_text(render_build_description(fmi_version))
    (stage / "modelDescription.xml").write_text(
        render_model_description(robot, fmi_version=fmi_version)
    )
    compile_sources(
        src,
        stage / variant.binary_dir / f"{MODEL_IDENTIFIER}.so",
        source_files=variant.sources,
        compiler=compiler,
    )


def _zip_folder(folder: Path, archive) -> None:
    """Zip every file under ``folder`` into ``archive``, in sorted order, paths relative."""
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            zf.write(path, path.relative_to(folder).as_posix())


def build_fmu(
    out_path: str | Path | None = None,
    robot: Robot | None = None,
    compiler: str = "gcc",
    fmi_version: str = "2.0",
) -> Path:
    """Build the plant FMU (ModelExchange + CoSimulation, linux64), FMI 2.0 or 3.0.

    Writes ``modelDescription.xml`` and ``sources/`` (the C files of the
    repository's ``fmu/`` folder plus a ``tdcr_config.h`` for ``robot`` and
    ``buildDescription.xml`` with the compiler flags; no standard FMI
    header, the importer supplies those), compiles
    ``binaries/linux64/tdcr_plant.so`` (FMI 3: ``binaries/x86_64-linux/``)
    from exactly those sources and zips everything.  Both versions compile
    the same ``model.c``; only the FMI glue (``fmi2.c`` or ``fmi3.c``)
    differs.  The ``.fmu`` is written atomically: an interrupted build
    leaves no half-written file.

    Parameters
    ----------
    out_path : str or Path, optional
        The ``.fmu`` to write, or an existing folder to put
        ``tdcr_plant.fmu`` in; default ``build/tdcr_plant.fmu`` in the
        current directory.  Parent folders are created.
    robot : Robot, optional
        Robot whose parameters (mm, rad) become the parameter start values;
        must have 3 segments of 3 tendons.  Default ``Robot()`` (the paper's).
    compiler : str, optional
        C compiler command, default ``gcc``.
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the FMU; default "2.0".

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    ParameterError
        If the robot does not fit, the FMI version is unknown or
        ``out_path`` does not end in ``.fmu``.
    ToolNotFoundError
        If the compiler is missing.
    FmuError
        If the platform is not linux64, the C sources are incomplete or
        compilation fails.
    """
    variant = _variant(fmi_version)
    robot = check_layout(robot, needs="the FMU")
    out = _out_path(out_path)
    _check_build_host(variant)
    with scratch_folder("tdcr_fmu_") as tmp:
        stage = tmp / "fmu"
        _stage(stage, robot, fmi_version, variant, compiler)
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, lambda partial: _zip_folder(stage, partial))
    return out


def build_controller_fmu(
    out_path: str | Path | None = None,
    robot: Robot | None = None,
    compiler: str = "gcc",
    fmi_version: str = "2.0",
    *,
    scenario="circle",
    trajectory=None,
    disturbance: str = "none",
    waypoint_file: bool = False,
    task: str = "position",
    **params,
) -> Path:
    """Build the controller FMU (ModelExchange + CoSimulation, linux64), FMI 2.0 or 3.0.

    The five controller-side blocks of Fig. 3 (trajectory, controller, IK,
    tendon map, motor) in C (``fmu/blocks.c``) behind the same FMI glue as
    the plant.  Inputs ``p``, ``psi``, ``q`` (the plant's outputs), outputs
    ``q_dot`` (the plant's input) and ``p_d``, ``e``, ``q_dot_cmd``,
    ``omega``, ``hold``.  Every loop parameter is an FMU parameter whose
    start value is the setting given here (default: the paper's circle
    experiment, as ``tdcr-sys simulate --scenario circle``); see
    :func:`tdcr_sys.fmi.description.controller_start_values`.

    Parameters
    ----------
    out_path : str or Path, optional
        The ``.fmu`` to write, or an existing folder to put
        ``tdcr_controller.fmu`` in; default ``build/tdcr_controller.fmu``.
    robot : Robot, optional
        The controller's robot (3 segments of 3 tendons); default ``Robot()``.
    compiler : str, optional
        C compiler command, default ``gcc``.
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the FMU; default "2.0".
    scenario : str, optional
        ``"circle"`` or ``"spiral"``: the path and the disturbance frequency.
    trajectory : Circle, Spiral, StaticPoint or WaypointTrajectory, optional
        Replaces the scenario's path.
    disturbance : {"none", "paper", "differential"}, optional
        Disturbance preset.
    waypoint_file : bool, optional
        Ship waypoints as ``resources/waypoints.csv`` instead of parameters
        (always so for more than 32 waypoints).
    task : {"position", "pointing", "pose"}, optional
        What it controls; an orientation task's FMU also has the variables
        of :mod:`tdcr_sys.fmi.controller_tasks` (scenario e.g. ``pointing-circle``).
    **params
        Loop parameters (``kp``, ``k0``, ``psi0``, ``damping``, ``objective``,
        ``omega_max``, ``pulley_radius``, ``dist_*``, ``compensation``,
        ``hold``, ``saturation``; an orientation task's ``ko``,
        ``orientation_weight``, ``adaptive_damping``), checked as the
        Python loop checks them.

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    ParameterError
        For a bad setting, robot, FMI version or ``out_path``.
    ToolNotFoundError
        If the compiler is missing.
    FmuError
        If the platform is not linux64, the C sources are incomplete or
        compilation fails.
    """
    variant = _variant(fmi_version)
    robot = check_layout(robot, needs="the FMU")
    starts, csv_text = controller_start_values(
        robot, scenario, trajectory, disturbance, waypoint_file, task, **params
    )
    out = _out_path(out_path, CONTROLLER_IDENTIFIER)
    included = controller_included_files(task)
    _check_controller_host(variant, included)
    with scratch_folder("tdcr_fmu_") as tmp:
        stage = tmp / "fmu"
        _stage_controller(stage, variant, fmi_version, included, starts, csv_text, compiler)
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, lambda partial: _zip_folder(stage, partial))
    return out


def _stage_controller(
    stage: Path, variant, fmi_version: str, included, starts: dict, csv_text, compiler
) -> None:
    """The controller FMU's files in ``stage``: sources, descriptions, resources, the binary."""
    src = stage / "sources"
    src.mkdir(parents=True)
    for f in variant.sources + included:
        shutil.copy2(FMU_SOURCE_DIR / f, src / f)
    (src / CONFIG_HEADER).write_text(
        render_controller_config_header(starts, fmi_version=fmi_version)
    )
    (src / BUILD_DESCRIPTION).write_text(render_controller_build_description(fmi_version))
    (stage / "modelDescription.xml").write_text(
        render_controller_model_description(starts, fmi_version=fmi_version)
    )
    if csv_text is not None:
        (stage / "resources").mkdir()
        (stage / "resources" / WAYPOINT_FILE).write_text(csv_text)
    compile_sources(
        src,
        stage / variant.binary_dir / f"{CONTROLLER_IDENTIFIER}.so",
        source_files=variant.sources,
        compiler=compiler,
    )


def _check_controller_host(variant: _Variant, included: tuple) -> None:
    """As :func:`_check_build_host`, for the controller's sources (``included``: its C files)."""
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuError(
            f"build_controller_fmu builds binaries/linux64 only; this is "
            f"{sys.platform}/{platform.machine()}",
            function="build_controller_fmu",
        )
    files = variant.sources + included
    missing = [f for f in files if not (FMU_SOURCE_DIR / f).is_file()]
    missing += [f"include/{f}" for f in variant.headers if not (FMI_HEADER_DIR / f).is_file()]
    if missing:
        raise FmuError(
            f"FMU sources missing in {FMU_SOURCE_DIR}: {missing}",
            function="build_controller_fmu",
            path=str(FMU_SOURCE_DIR),
        )
    check_controller_c_layout(FMU_SOURCE_DIR / "controller.h")


def build_cosserat_fmu(
    out_path: str | Path | None = None,
    rod=None,
    compiler: str = "gcc",
    fmi_version: str = "2.0",
    *,
    gravity=(0.0, 0.0, 0.0),
) -> Path:
    """Build the Cosserat plant FMU (ModelExchange + CoSimulation, linux64), FMI 2.0 or 3.0.

    :class:`tdcr_sys.plants.cosserat.CosseratPlant` in C: the CC plant
    FMU's variables (input ``q_dot`` mm/s; outputs ``p`` mm, now the rod's
    tip, ``psi`` rad, ``q`` mm) plus the outputs ``tension[0..8]`` (N), the
    inputs ``tip_force[0..2]`` (N) and ``tip_moment[0..2]`` (N*mm, base
    frame) and the rod's parameters (:mod:`tdcr_sys.fmi.cosserat_description`).
    The same FMI glue as the plant (``fmi2.c`` or ``fmi3.c``), with
    ``fmu/cosserat_plant.c`` shipped as the ``sources/plant.c`` it includes
    and the C rod solver (``rod.c`` and its parts).  The solver's
    discretisation and tolerance are :class:`tdcr_sys.rod.statics.RodSolver`'s
    defaults.  The ``.fmu`` is written atomically.

    Parameters
    ----------
    out_path : str or Path, optional
        The ``.fmu`` to write, or an existing folder to put
        ``tdcr_cosserat_plant.fmu`` in; default
        ``build/tdcr_cosserat_plant.fmu`` in the current directory.
    rod : RodModel, optional
        The rod (continuous tendon model, a robot of 3 segments of 3
        tendons) whose parameters become the start values; default
        ``RodModel()``.
    compiler : str, optional
        C compiler command, default ``gcc``.
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the FMU; default "2.0".
    gravity : array_like (3,), optional
        Start value of the gravity parameters, base frame, m/s^2.

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    ParameterError
        If the rod does not fit, the FMI version is unknown or ``out_path``
        does not end in ``.fmu``.
    ToolNotFoundError
        If the compiler is missing.
    FmuError
        If the platform is not linux64, the C sources are incomplete or
        compilation fails.
    """
    from tdcr_sys.rod.model import RodModel
    from tdcr_sys.rod.statics import DEFAULT_MIN_STEP, RodSolver

    variant = _variant(fmi_version)
    rod = RodModel() if rod is None else rod
    starts = cosserat_start_values(rod, gravity)
    reference = RodSolver(rod)
    solver = {
        "intervals": reference.intervals_per_segment,
        "steps": reference.steps_per_segment // reference.intervals_per_segment,
        "tol": reference.tol,
        "max_iter": reference.max_iter,
        "min_step": DEFAULT_MIN_STEP,
    }
    out = _out_path(out_path, COSSERAT_IDENTIFIER)
    included = (COSSERAT_MODEL_FILE, *COSSERAT_INCLUDED_FILES)
    _check_sources("build_cosserat_fmu", variant, included)
    check_cosserat_c_layout(FMU_SOURCE_DIR / "model.h", FMU_SOURCE_DIR / COSSERAT_MODEL_FILE)
    with scratch_folder("tdcr_fmu_") as tmp:
        stage = tmp / "fmu"
        src = stage / "sources"
        src.mkdir(parents=True)
        for f in variant.sources + COSSERAT_INCLUDED_FILES:
            shutil.copy2(FMU_SOURCE_DIR / f, src / f)
        # the glue includes "plant.c": the Cosserat model file takes that name
        shutil.copy2(FMU_SOURCE_DIR / COSSERAT_MODEL_FILE, src / "plant.c")
        header = render_cosserat_config_header(rod, starts, solver, fmi_version)
        (src / CONFIG_HEADER).write_text(header)
        (src / BUILD_DESCRIPTION).write_text(render_cosserat_build_description(fmi_version))
        (stage / "modelDescription.xml").write_text(
            render_cosserat_model_description(starts, fmi_version)
        )
        compile_sources(
            src,
            stage / variant.binary_dir / f"{COSSERAT_IDENTIFIER}.so",
            source_files=variant.sources,
            compiler=compiler,
        )
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, lambda partial: _zip_folder(stage, partial))
    return out


def _check_sources(function: str, variant: _Variant, included: tuple) -> None:
    """Refuse to build off linux64 or without the glue of ``variant`` and the files ``included``."""
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuError(
            f"{function} builds binaries/linux64 only; this is {sys.platform}/{platform.machine()}",
            function=function,
        )
    missing = [f for f in variant.sources + included if not (FMU_SOURCE_DIR / f).is_file()]
    missing += [f"include/{f}" for f in variant.headers if not (FMI_HEADER_DIR / f).is_file()]
    if missing:
        raise FmuError(
            f"FMU sources missing in {FMU_SOURCE_DIR}: {missing}",
            function=function,
            path=str(FMU_SOURCE_DIR),
        )
