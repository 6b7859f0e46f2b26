"""The FK plant (SPEC section 6) as an FMU, ModelExchange and CoSimulation.

FMI 2.0 (the default) or FMI 3.0.  The C sources live in the repository's
``fmu/`` folder: ``model.c`` holds the equations (a line-by-line mirror of
:mod:`tdcr_sys.robot`), ``fmi2.c`` and ``fmi3.c`` the FMI glue of the two
versions over the same ``model.h``.  :func:`build_fmu` writes
``modelDescription.xml`` and the parameter header ``tdcr_config.h`` from a
:class:`~tdcr_sys.robot.Robot`, compiles ``binaries/linux64/tdcr_plant.so``
(FMI 3: ``binaries/x86_64-linux/``) with gcc from the very sources it ships
in ``sources/`` and zips the ``.fmu``.  :func:`check_fmu` validates and
simulates an FMU of either version with FMPy; :class:`FmuPlant` steps one in
CoSimulation for a closed loop written in Python.

FMI variables (value references contiguous from 0, in this order):

=================  ===========  ==========================================
name               causality    meaning
=================  ===========  ==========================================
``q_dot[0..8]``    input        tendon rates, mm/s
``p[0..2]``        output       tip position, mm
``psi[0..5]``      output       configuration, rad
``q[0..8]``        output       tendon lengths = continuous states, mm
``der(q[0..8])``   local        state derivatives (= ``q_dot``), mm/s
``S[0..2]``        parameter    segment lengths, mm
``d``              parameter    hole circle radius, mm
``gamma[0..8]``    parameter    hole angles, rad
``theta_max``      parameter    bending limit, rad (informational)
``psi_s[0..5]``    parameter    initial configuration, rad
=================  ===========  ==========================================

The FMI 3.0 FMU has the same variables with the same value references
(all ``Float64``) and, as FMI 3 requires, the independent variable ``time``
(s) after them, value reference :data:`TIME_VALUE_REFERENCE`.

The initial state is the tendon map of ``psi_s``.  Outputs depend on the
states only (no direct feedthrough), derivatives on the inputs only.
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import json
import math
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from tdcr_sys.robot import Robot

__all__ = [
    "MODEL_IDENTIFIER",
    "FMI_VERSIONS",
    "TIME_VALUE_REFERENCE",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "PARAMETER_NAMES",
    "FmuBuildError",
    "FmuPlant",
    "build_fmu",
    "check_fmu",
    "compile_sources",
    "render_model_description",
    "render_build_description",
    "render_config_header",
    "reference_outputs",
    "write_default_config",
    "add_cli",
]

MODEL_IDENTIFIER = "tdcr_plant"
FMU_SOURCE_DIR = Path(__file__).resolve().parent.parent / "fmu"
SOURCE_FILES = ("model.c", "fmi2.c")
HEADER_FILES = ("model.h", "fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
FMI3_SOURCE_FILES = ("model.c", "fmi3.c")
FMI3_HEADER_FILES = ("model.h", "fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
CONFIG_HEADER = "tdcr_config.h"
BUILD_DESCRIPTION = "buildDescription.xml"  # FMI 3: sources/ lists its files here
BINARY_DIR = "binaries/linux64"
FMI3_BINARY_DIR = "binaries/x86_64-linux"  # FMI 3 platform tuple
FMI_VERSIONS = ("2.0", "3.0")
DEFAULT_OUT = Path("build") / f"{MODEL_IDENTIFIER}.fmu"

# -ffp-contract=off: no fused multiply-add, so the C arithmetic stays the
# same IEEE operations as robot.py even where the target has FMA.
CFLAGS = (
    "-std=c99",
    "-O2",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-ffp-contract=off",
    "-Wall",
    "-Wextra",
    "-Wl,--no-undefined",
)
LDLIBS = ("-lm",)


class FmuBuildError(RuntimeError, ValueError):
    """The FMU could not be built (no compiler, compilation failed, bad robot).

    A ``RuntimeError`` for library users and a ``ValueError`` so that the
    ``tdcr-sys`` CLI reports it as one line with exit status 2.
    """


@dataclass(frozen=True)
class _Variant:
    """What differs between the FMI 2.0 and the FMI 3.0 FMU of the same model."""

    sources: tuple[str, ...]
    headers: tuple[str, ...]
    binary_dir: str


_VARIANTS = {
    "2.0": _Variant(SOURCE_FILES, HEADER_FILES, BINARY_DIR),
    "3.0": _Variant(FMI3_SOURCE_FILES, FMI3_HEADER_FILES, FMI3_BINARY_DIR),
}


def _variant(fmi_version) -> _Variant:
    if not isinstance(fmi_version, str) or fmi_version not in _VARIANTS:
        raise FmuBuildError(
            f"fmi_version must be one of {', '.join(FMI_VERSIONS)} (a string), got {fmi_version!r}"
        )
    return _VARIANTS[fmi_version]


# --------------------------------------------------------------- variables


@dataclass(frozen=True)
class _Block:
    macro: str  # suffix of the VR_* macro in fmu/model.h
    base: str
    size: int
    causality: str
    variability: str
    initial: str | None
    unit: str
    description: str


_BLOCKS = (
    _Block("Q_DOT", "q_dot", 9, "input", "continuous", None, "mm/s", "tendon rate"),
    _Block("P", "p", 3, "output", "continuous", "calculated", "mm", "tip position"),
    _Block("PSI", "psi", 6, "output", "continuous", "calculated", "rad", "configuration"),
    _Block("Q", "q", 9, "output", "continuous", "calculated", "mm", "tendon length (state)"),
    _Block("DER_Q", "der(q)", 9, "local", "continuous", "calculated", "mm/s", "dq/dt = q_dot"),
    _Block("S", "S", 3, "parameter", "fixed", "exact", "mm", "segment arc length"),
    _Block("D", "d", 1, "parameter", "fixed", "exact", "mm", "radius of the hole circle"),
    _Block("GAMMA", "gamma", 9, "parameter", "fixed", "exact", "rad", "hole angle of tendon"),
    _Block("THETA_MAX", "theta_max", 1, "parameter", "fixed", "exact", "rad", "bending limit"),
    _Block("PSI_S", "psi_s", 6, "parameter", "fixed", "exact", "rad", "initial configuration"),
)


def _names(block: _Block) -> list[str]:
    if block.base == "der(q)":
        return [f"der(q[{i}])" for i in range(block.size)]
    if block.size == 1:
        return [block.base]
    return [f"{block.base}[{i}]" for i in range(block.size)]


def _layout() -> list[tuple[str, int, _Block]]:
    """(name, value reference, block) for every variable, in value-reference order."""
    out = []
    vr = 0
    for block in _BLOCKS:
        for name in _names(block):
            out.append((name, vr, block))
            vr += 1
    return out


INPUT_NAMES = tuple(_names(_BLOCKS[0]))
OUTPUT_NAMES = tuple(_names(_BLOCKS[1]) + _names(_BLOCKS[2]) + _names(_BLOCKS[3]))
PARAMETER_NAMES = tuple(n for n, _, b in _layout() if b.causality == "parameter")


def _block_start_vrs() -> dict[str, int]:
    starts = {}
    vr = 0
    for block in _BLOCKS:
        starts[block.macro] = vr
        vr += block.size
    starts["COUNT"] = vr
    return starts


# FMI 3 only: the independent variable "time" (s) after the model's variables
# (fmu/fmi3.c: VR_TIME = VR_COUNT).
TIME_VALUE_REFERENCE = _block_start_vrs()["COUNT"]


def _check_c_layout(model_h: Path) -> None:
    """Refuse to build when fmu/model.h's VR_* macros disagree with _BLOCKS."""
    found = {
        m.group(1): int(m.group(2))
        for m in re.finditer(r"^#define\s+VR_(\w+)\s+(\d+)", model_h.read_text(), re.MULTILINE)
    }
    expected = _block_start_vrs()
    if found != expected:
        raise FmuBuildError(
            f"value references in {model_h.name} {found} differ from tdcr_sys.fmu's {expected}; "
            "edit both together"
        )


def _check_robot(robot: Robot | None) -> Robot:
    robot = Robot() if robot is None else robot
    if not isinstance(robot, Robot):
        raise FmuBuildError(f"robot must be a tdcr_sys.Robot, got {type(robot).__name__}")
    if robot.n_segments != 3 or robot.tendons_per_segment != 3:
        raise FmuBuildError(
            "the FMU models 3 segments with 3 tendons each; got "
            f"{robot.n_segments} segments x {robot.tendons_per_segment} tendons"
        )
    return robot


def _start_values(robot: Robot) -> dict[str, float]:
    values = {name: 0.0 for name in INPUT_NAMES}
    for k, s in enumerate(robot.segment_lengths):
        values[f"S[{k}]"] = s
    values["d"] = robot.d
    for i, g in enumerate(robot.gamma.ravel()):
        values[f"gamma[{i}]"] = float(g)
    values["theta_max"] = robot.theta_max
    for i in range(6):
        values[f"psi_s[{i}]"] = 0.0
    return values


def _num(x: float) -> str:
    """Shortest text that reads back as the same double (XML and C alike)."""
    return repr(float(x))


def _dependencies(robot_index: dict[str, int]) -> tuple[list, list, list]:
    """ModelStructure entries: lists of (index, [dependency indices], [kinds])."""
    idx = robot_index
    qs = [idx[f"q[{i}]"] for i in range(9)]
    outputs = []
    for i in range(3):
        outputs.append((idx[f"p[{i}]"], qs, ["dependent"] * 9))
    for i in range(6):
        k = i // 2  # psi of segment k comes from the tendons of segments 0..k
        deps = qs[: 3 * (k + 1)]
        outputs.append((idx[f"psi[{i}]"], deps, ["dependent"] * len(deps)))
    for i in range(9):
        outputs.append((idx[f"q[{i}]"], [qs[i]], ["constant"]))
    derivatives = [(idx[f"der(q[{i}])"], [idx[f"q_dot[{i}]"]], ["constant"]) for i in range(9)]

    # Initialization: the knowns are the inputs and the parameters (initial="exact").
    def params_upto(k: int, tendons: list[int] | None = None) -> list[tuple[int, str]]:
        deps = [(idx[f"S[{i}]"], "constant") for i in range(k + 1)]
        deps.append((idx["d"], "dependent"))
        gam = tendons if tendons is not None else list(range(3 * (k + 1)))
        deps += [(idx[f"gamma[{j}]"], "dependent") for j in gam]
        deps += [(idx[f"psi_s[{j}]"], "dependent") for j in range(2 * (k + 1))]
        return sorted(deps)

    initial = []
    for i in range(3):
        deps = [(i_, "dependent") for i_, _ in params_upto(2)]
        initial.append((idx[f"p[{i}]"], deps))
    for i in range(6):
        deps = [(i_, "dependent") for i_, _ in params_upto(i // 2)]
        initial.append((idx[f"psi[{i}]"], deps))
    for i in range(9):
        initial.append((idx[f"q[{i}]"], params_upto(i // 3, [i])))
    for i in range(9):
        initial.append((idx[f"der(q[{i}])"], [(idx[f"q_dot[{i}]"], "constant")]))
    initial = [(u, [d for d, _ in deps], [k for _, k in deps]) for u, deps in sorted(initial)]
    return outputs, derivatives, initial


def render_model_description(robot: Robot | None = None, fmi_version: str = "2.0") -> str:
    """The ``modelDescription.xml`` text for ``robot`` (default ``Robot()``).

    The robot's parameters become the parameter start values; the GUID
    (FMI 3: the ``instantiationToken``) is a hash of the rest of the text,
    so equal parameters give equal GUIDs.  Both versions take names, value
    references, causalities and dependencies from the same variable layout.

    Parameters
    ----------
    robot : Robot, optional
        A 3-segment, 3-tendon robot.
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the document; default "2.0".

    Returns
    -------
    str
        The XML document.
    """
    robot = _check_robot(robot)
    _variant(fmi_version)  # a known version, or FmuBuildError
    xml = (_render_xml if fmi_version == "2.0" else _render_xml3)(robot, "@GUID@")
    return xml.replace("@GUID@", _guid(xml))


def _guid(xml_without_guid: str) -> str:
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "tdcr_sys:" + xml_without_guid)) + "}"


_DESCRIPTION = (
    "FK plant of a 3-segment tendon-driven continuum robot: integrator of the tendon "
    "lengths q, outputs tip p, configuration psi and q (mm, rad, s)"
)
_UNIT_LINES = (
    '    <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>',
    '    <Unit name="mm/s"><BaseUnit m="1" s="-1" factor="0.001"/></Unit>',
    '    <Unit name="rad"><BaseUnit rad="1"/></Unit>',
)
_DEFAULT_EXPERIMENT = '  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>'


def _variable_attrs(name: str, vr: int, block: _Block) -> str:
    """name, valueReference, causality, variability (and initial) of one variable, FMI 2 and 3."""
    attrs = (
        f'name={quoteattr(name)} valueReference="{vr}" '
        f'causality="{block.causality}" variability="{block.variability}"'
    )
    if block.initial is not None:
        attrs += f' initial="{block.initial}"'
    return attrs


def _variable_description(name: str, block: _Block) -> str:
    desc = block.description
    if block.size > 1:
        desc += f" {name[name.index('[') + 1 : name.index(']')]}"
    return desc


def _render_xml(robot: Robot, guid: str) -> str:
    layout = _layout()
    index = {name: i + 1 for i, (name, _, _) in enumerate(layout)}  # 1-based, as FMI counts
    starts = _start_values(robot)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription",
        '  fmiVersion="2.0"',
        f'  modelName="{MODEL_IDENTIFIER}"',
        f'  guid="{guid}"',
        f"  description={quoteattr(_DESCRIPTION)}",
        '  generationTool="tdcr_sys"',
        '  variableNamingConvention="structured"',
        '  numberOfEventIndicators="0">',
        "",
    ]
    sources = ["    <SourceFiles>"]
    sources += [f'      <File name="{f}"/>' for f in SOURCE_FILES]
    sources += ["    </SourceFiles>"]
    common = (
        f'modelIdentifier="{MODEL_IDENTIFIER}" canNotUseMemoryManagementFunctions="true" '
        'canGetAndSetFMUstate="false" canSerializeFMUstate="false" '
        'providesDirectionalDerivative="false"'
    )
    lines += [f'  <ModelExchange {common} completedIntegratorStepNotNeeded="true">']
    lines += sources + ["  </ModelExchange>", ""]
    lines += [
        f"  <CoSimulation {common}",
        '    canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false"',
        '    maxOutputDerivativeOrder="0" canRunAsynchronuously="false">',
    ]
    lines += sources + ["  </CoSimulation>", ""]
    lines += ["  <UnitDefinitions>", *_UNIT_LINES, "  </UnitDefinitions>", ""]
    lines += [
        "  <LogCategories>",
        '    <Category name="logStatusError" description="errors (always reported)"/>',
        '    <Category name="logCalls" description="informational messages"/>',
        "  </LogCategories>",
        "",
        _DEFAULT_EXPERIMENT,
        "",
        "  <ModelVariables>",
    ]
    for name, vr, block in layout:
        attrs = _variable_attrs(name, vr, block)
        attrs += f" description={quoteattr(_variable_description(name, block))}"
        real = f'unit="{block.unit}"'
        if name in starts:
            real += f' start="{_num(starts[name])}"'
        if block.base == "der(q)":
            real += f' derivative="{index[name[4:-1]]}"'
        lines.append(f"    <!-- index {index[name]} -->")
        lines.append(f"    <ScalarVariable {attrs}>")
        lines.append(f"      <Real {real}/>")
        lines.append("    </ScalarVariable>")
    lines += ["  </ModelVariables>", "", "  <ModelStructure>"]
    outputs, derivatives, initial = _dependencies(index)
    for tag, entries in (
        ("Outputs", outputs),
        ("Derivatives", derivatives),
        ("InitialUnknowns", initial),
    ):
        lines.append(f"    <{tag}>")
        for unknown, deps, kinds in entries:
            lines.append(
                f'      <Unknown index="{unknown}" dependencies="{" ".join(map(str, deps))}" '
                f'dependenciesKind="{" ".join(kinds)}"/>'
            )
        lines.append(f"    </{tag}>")
    lines += ["  </ModelStructure>", "", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def _render_xml3(robot: Robot, token: str) -> str:
    """FMI 3.0 text: the variables of ``_layout()`` as Float64, keyed by value reference."""
    layout = _layout()
    vrs = {name: vr for name, vr, _ in layout}  # FMI 3 refers to variables by value reference
    starts = _start_values(robot)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription",
        '  fmiVersion="3.0"',
        f'  modelName="{MODEL_IDENTIFIER}"',
        f'  instantiationToken="{token}"',
        f"  description={quoteattr(_DESCRIPTION)}",
        '  generationTool="tdcr_sys"',
        '  variableNamingConvention="structured">',
        "",
    ]
    # the sources are listed in sources/buildDescription.xml (FMI 3)
    common = (
        f'modelIdentifier="{MODEL_IDENTIFIER}" canGetAndSetFMUState="false" '
        'canSerializeFMUState="false"\n    providesDirectionalDerivatives="false" '
        'providesAdjointDerivatives="false" providesPerElementDependencies="false"'
    )
    lines += [
        f"  <ModelExchange {common}",
        '    needsCompletedIntegratorStep="false" providesEvaluateDiscreteStates="false"/>',
        "",
        f"  <CoSimulation {common}",
        '    canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0"',
        '    providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false"',
        '    canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"',
        '    providesEvaluateDiscreteStates="false"/>',
        "",
    ]
    lines += ["  <UnitDefinitions>", *_UNIT_LINES]
    lines += ['    <Unit name="s"><BaseUnit s="1"/></Unit>', "  </UnitDefinitions>", ""]
    lines += [
        "  <LogCategories>",
        '    <Category name="logStatusError" description="errors (on with loggingOn)"/>',
        '    <Category name="logCalls" description="informational messages"/>',
        "  </LogCategories>",
        "",
        _DEFAULT_EXPERIMENT,
        "",
        "  <ModelVariables>",
        f'    <Float64 name="time" valueReference="{TIME_VALUE_REFERENCE}" '
        'causality="independent" variability="continuous" unit="s"',
        '      description="simulation time"/>',
    ]
    for name, vr, block in layout:
        attrs = _variable_attrs(name, vr, block)
        attrs += f' unit="{block.unit}"'
        if name in starts:
            attrs += f' start="{_num(starts[name])}"'
        if block.base == "der(q)":
            attrs += f' derivative="{vrs[name[4:-1]]}"'
        lines.append(f"    <Float64 {attrs}")
        lines.append(f"      description={quoteattr(_variable_description(name, block))}/>")
    lines += ["  </ModelVariables>", "", "  <ModelStructure>"]
    outputs, derivatives, initial = _dependencies(vrs)
    for tag, entries in (
        ("Output", outputs),
        ("ContinuousStateDerivative", derivatives),
        ("InitialUnknown", initial),
    ):
        for unknown, deps, kinds in entries:
            lines.append(
                f'    <{tag} valueReference="{unknown}" dependencies="{" ".join(map(str, deps))}"'
                f' dependenciesKind="{" ".join(kinds)}"/>'
            )
    lines += ["  </ModelStructure>", "", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def render_build_description() -> str:
    """The FMI 3.0 ``sources/buildDescription.xml``: how to compile the shipped sources.

    Returns
    -------
    str
        The XML document (FMI 3.0 ``fmiBuildDescription``).
    """
    flags = " ".join(f for f in CFLAGS if f not in ("-shared", "-Wl,--no-undefined"))
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<fmiBuildDescription fmiVersion="3.0">',
        f'  <BuildConfiguration modelIdentifier="{MODEL_IDENTIFIER}"',
        '    description="a shared library of the two C files; -ffp-contract=off keeps the '
        'arithmetic that of tdcr_sys/robot.py">',
        f'    <SourceFileSet language="C99" compiler="gcc" compilerOptions="{flags}">',
    ]
    lines += [f'      <SourceFile name="{f}"/>' for f in FMI3_SOURCE_FILES]
    lines += [
        "    </SourceFileSet>",
        '    <Library name="m" external="true" description="the C math library (-lm)"/>',
        "  </BuildConfiguration>",
        "</fmiBuildDescription>",
        "",
    ]
    return "\n".join(lines)


def render_config_header(robot: Robot | None = None, fmi_version: str = "2.0") -> str:
    """The C header ``tdcr_config.h``: GUID and parameter start values of ``robot``.

    It also carries ``Robot._solve`` (numpy's pseudo-inverse rows of the
    per-segment tendon map) so that the C inverse uses the very same
    coefficients as robot.py while ``d`` and ``gamma`` keep these values.

    Parameters
    ----------
    robot : Robot, optional
        A 3-segment, 3-tendon robot; default ``Robot()``.
    fmi_version : {"2.0", "3.0"}, optional
        Whose model description the ``TDCR_GUID`` macro matches: the FMI 2
        ``guid`` (default; the repository's copy) or the FMI 3
        ``instantiationToken``.

    Returns
    -------
    str
        The header text.
    """
    robot = _check_robot(robot)
    xml = render_model_description(robot, fmi_version=fmi_version)
    guid = re.search(r'(?:guid|instantiationToken)="([^"]+)"', xml).group(1)

    def arr(values) -> str:
        return "{" + ", ".join(_num(v) for v in values) + "}"

    solve = "{" + ", ".join("{" + ", ".join(arr(r) for r in seg) + "}" for seg in robot._solve)
    solve += "}"
    return "\n".join(
        [
            "/* Generated by tdcr_sys.fmu.render_config_header(); do not edit.",
            " * build_fmu() writes this file anew into every FMU's sources/ from the",
            " * Robot it is given; the copy in the repository is the one for Robot(). */",
            "#ifndef TDCR_CONFIG_H",
            "#define TDCR_CONFIG_H",
            "",
            f'#define TDCR_GUID "{guid}"',
            f"#define TDCR_DEFAULT_S {arr(robot.segment_lengths)}",
            f"#define TDCR_DEFAULT_D {_num(robot.d)}",
            f"#define TDCR_DEFAULT_GAMMA {arr(robot.gamma.ravel())}",
            f"#define TDCR_DEFAULT_THETA_MAX {_num(robot.theta_max)}",
            "#define TDCR_DEFAULT_PSI_S {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}",
            "#define TDCR_HAVE_DEFAULT_SOLVE 1",
            f"#define TDCR_DEFAULT_SOLVE {solve}",
            "",
            "#endif /* TDCR_CONFIG_H */",
            "",
        ]
    )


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
    target.write_text(render_config_header(Robot()))
    return target


# ------------------------------------------------------------------- build


def compile_sources(
    source_dir: str | Path,
    output: str | Path,
    source_files: tuple[str, ...] = SOURCE_FILES,
    compiler: str = "gcc",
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

    Returns
    -------
    Path
        ``output``.

    Raises
    ------
    FmuBuildError
        If the compiler is missing or compilation fails.
    """
    exe = shutil.which(compiler)
    if exe is None:
        raise FmuBuildError(
            f"C compiler {compiler!r} not found on PATH; install it (Debian: apt-get install gcc) "
            "to build the FMU"
        )
    source_dir = Path(source_dir)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    cmd = [exe, *CFLAGS, "-I", str(source_dir), "-o", str(output)]
    cmd += [str(source_dir / f) for f in source_files] + list(LDLIBS)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        errors = [
            ln for ln in proc.stderr.splitlines() if "error" in ln
        ] or proc.stderr.splitlines()
        first = errors[0] if errors else "(no output)"
        raise FmuBuildError(
            f"{compiler} failed to compile the FMU (exit {proc.returncode}): {first}\n"
            f"command: {' '.join(cmd)}\n{proc.stderr}"
        )
    return output


def build_fmu(
    out_path: str | Path | None = None,
    robot: Robot | None = None,
    compiler: str = "gcc",
    fmi_version: str = "2.0",
) -> Path:
    """Build the plant FMU (ModelExchange + CoSimulation, linux64), FMI 2.0 or 3.0.

    Writes ``modelDescription.xml`` and ``sources/`` (the C files of the
    repository's ``fmu/`` folder plus a ``tdcr_config.h`` for ``robot``;
    FMI 3 adds ``sources/buildDescription.xml``), compiles
    ``binaries/linux64/tdcr_plant.so`` (FMI 3: ``binaries/x86_64-linux/``)
    from exactly those sources and zips everything.  Both versions compile
    the same ``model.c``; only the FMI glue (``fmi2.c`` or ``fmi3.c``)
    differs.

    Parameters
    ----------
    out_path : str or Path, optional
        The ``.fmu`` to write, or an existing folder to put
        ``tdcr_plant.fmu`` in; default ``build/tdcr_plant.fmu`` in the
        current directory.  Parent folders are created.
    robot : Robot, optional
        Robot whose parameters become the parameter start values; must
        have 3 segments of 3 tendons.  Default ``Robot()`` (the paper's).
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
    FmuBuildError
        (a ``RuntimeError`` and ``ValueError``) if the robot does not fit,
        the FMI version is unknown, the platform is not linux64, gcc is
        missing or compilation fails.
    """
    variant = _variant(fmi_version)
    robot = _check_robot(robot)
    out = Path(out_path) if out_path is not None else Path.cwd() / DEFAULT_OUT
    if out.is_dir():
        out = out / f"{MODEL_IDENTIFIER}.fmu"
    if out.suffix != ".fmu":
        raise FmuBuildError(f"out_path must end in .fmu, got {str(out)!r}")
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuBuildError(
            f"build_fmu builds binaries/linux64 only; this is {sys.platform}/{platform.machine()}"
        )
    files = variant.sources + variant.headers
    missing = [f for f in files if not (FMU_SOURCE_DIR / f).is_file()]
    if missing:
        raise FmuBuildError(f"FMU sources missing in {FMU_SOURCE_DIR}: {missing}")
    _check_c_layout(FMU_SOURCE_DIR / "model.h")

    with tempfile.TemporaryDirectory(prefix="tdcr_fmu_") as tmp:
        stage = Path(tmp) / "fmu"
        src = stage / "sources"
        src.mkdir(parents=True)
        for f in files:
            shutil.copy2(FMU_SOURCE_DIR / f, src / f)
        (src / CONFIG_HEADER).write_text(render_config_header(robot, fmi_version=fmi_version))
        if fmi_version == "3.0":
            (src / BUILD_DESCRIPTION).write_text(render_build_description())
        (stage / "modelDescription.xml").write_text(
            render_model_description(robot, fmi_version=fmi_version)
        )
        compile_sources(
            src,
            stage / variant.binary_dir / f"{MODEL_IDENTIFIER}.so",
            source_files=variant.sources,
            compiler=compiler,
        )

        out.parent.mkdir(parents=True, exist_ok=True)
        partial = out.with_name(out.name + ".partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(p for p in stage.rglob("*") if p.is_file()):
                zf.write(path, path.relative_to(stage).as_posix())
        partial.replace(out)  # never leave a half-written .fmu behind
    return out


# ------------------------------------------------------------ reference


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


def _parameter_starts(md) -> dict[str, float]:
    """The FMU's parameter start values by name (mm, rad), all of :data:`PARAMETER_NAMES`."""
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    missing = [n for n in PARAMETER_NAMES if n not in start]
    if missing:
        raise ValueError(
            f"the FMU lacks the plant parameters {missing} (a {MODEL_IDENTIFIER} FMU has "
            "S[0..2], d, gamma[0..8], theta_max and psi_s[0..5])"
        )
    return start


def _robot_from_model_description(md) -> Robot:
    """The Robot whose parameters are the FMU's parameter start values."""
    start = _parameter_starts(md)
    d = start["d"]
    return Robot(
        segment_lengths=tuple(start[f"S[{k}]"] for k in range(3)),
        d=d,
        # disc_radius is no FMU parameter; it only bounds d in Robot's checks
        disc_radius=max(5.0, 2.0 * d),
        hole_angles=tuple(tuple(start[f"gamma[{3 * k + j}]"] for j in range(3)) for k in range(3)),
        theta_max=start["theta_max"],
    )


# ------------------------------------------------------------------ check


def check_fmu(path: str | Path, stop_time: float = 0.2, step: float = 1e-3) -> dict:
    """Validate an FMU with FMPy and simulate it in ModelExchange and CoSimulation.

    Each mode runs ``stop_time`` s with a constant, bending tendon rate and
    compares every output sample with :func:`reference_outputs` of the
    state ``q0 + t q_dot`` (exact for an integrator, ``q0`` the tendon map of
    the ``psi_s`` start values), for the robot given by the FMU's parameter
    start values; a mode passes within 1e-9.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    stop_time : float, optional
        Simulated time per mode, s.
    step : float, optional
        Communication step (CS) and Euler step (ME), s.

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
    """
    import fmpy
    from fmpy.validation import validate_fmu

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no FMU file at {path}")
    report = {"path": str(path), "problems": [], "modes": {}}
    try:
        report["problems"] = list(validate_fmu(str(path)))
    except zipfile.BadZipFile as exc:  # reported, not raised
        report["problems"].append(f"not an FMU (an FMU is a zip archive): {exc}")
        report["ok"] = False
        return report
    try:
        md = fmpy.read_model_description(str(path))
        robot = _robot_from_model_description(md)
        psi_s = [_parameter_starts(md)[f"psi_s[{i}]"] for i in range(6)]
        q_start = robot.tendon_lengths(psi_s)
    except Exception as exc:  # reported, not raised
        report["problems"].append(f"cannot read the model description: {exc}")
        report["ok"] = False
        return report

    q_dot = np.array([-2.0, 1.0, 1.0, 0.5, -1.0, 0.5, 1.5, 0.0, -1.5])  # bends all segments
    signal = np.zeros(2, dtype=[("time", float)] + [(n, float) for n in INPUT_NAMES])
    signal["time"] = [0.0, stop_time]
    for i, name in enumerate(INPUT_NAMES):
        signal[name] = q_dot[i]
    for mode, kwargs in (
        ("ModelExchange", {"solver": "Euler", "step_size": step}),
        ("CoSimulation", {}),
    ):
        entry: dict = {}
        try:
            res = fmpy.simulate_fmu(
                str(path),
                fmi_type=mode,
                stop_time=stop_time,
                output_interval=step,
                input=signal,
                output=list(OUTPUT_NAMES),
                **kwargs,
            )
            got = np.array([res[n] for n in OUTPUT_NAMES]).T
            # the initial state is the tendon map of the psi_s start values (SPEC section 6)
            ref = np.array([reference_outputs(robot, q_start + t * q_dot) for t in res["time"]])
            err = float(np.max(np.abs(got - ref)))
            entry = {"ok": bool(err <= 1e-9), "steps": int(len(res) - 1), "max_error": err}
        except Exception as exc:  # a failing FMU is a report, not a crash
            entry = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        report["modes"][mode] = entry
    report["ok"] = not report["problems"] and all(m["ok"] for m in report["modes"].values())
    return report


# ------------------------------------------------------------ FmuPlant


def _collecting_callbacks(sink):
    """FMI 2 callbacks whose logger appends ``(status, message)`` to ``sink``.

    Returns the callbacks struct and the logger object; both must stay
    referenced while the FMU instance lives.
    """
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    def log(env, name, status, category, message):
        sink.append((int(status), message.decode("utf-8", "replace")))

    logger = fmi2CallbackLoggerTYPE(log)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    # FMPy's native proxy formats the printf-style message before Python sees it
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks, logger


def _collecting_log_message(sink):
    """FMI 3 ``logMessage`` callback appending ``(status, message)`` to ``sink``.

    FMI 3 messages come formatted, with ``#`` written as ``##`` (``#vr#``
    marks a value reference); the sink gets them with ``#`` restored.
    """

    def log(env, status, category, message):
        sink.append((int(status), message.decode("utf-8", "replace").replace("##", "#")))

    return log


class FmuPlant:
    """The plant FMU stepped in CoSimulation through FMPy's ``FMU2Slave`` (or ``FMU3Slave``).

    Time is ``t_k = start_time + k dt`` (never accumulated).  Each
    :meth:`step` holds ``q_dot`` over ``[t_k, t_k + dt]``, which the FMU
    integrates exactly: ``q <- q + dt q_dot``.  FMUs of both FMI versions
    that :func:`build_fmu` makes are accepted; an FMI 3.0 FMU is terminated
    by a call it rejects (as the standard says), so after such a
    ``ValueError`` only :meth:`reset` (or :meth:`close`) is useful.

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
    log : collections.deque of (int, str)
        The FMU's last log messages with their FMI status (3 = fmi2Error,
        fmi3Error).  A call the FMU rejects raises ``ValueError`` quoting
        its message.
    fmi3 : bool
        The FMU is an FMI 3.0 FMU.

    Examples
    --------
    >>> with FmuPlant("build/tdcr_plant.fmu", dt=1e-3) as plant:  # doctest: +SKIP
    ...     y = plant.step(np.zeros(9))   # [p (3), psi (6), q (9)]
    """

    output_names = OUTPUT_NAMES
    input_names = INPUT_NAMES

    def __init__(
        self,
        path: str | Path,
        dt: float = 1e-3,
        start_time: float = 0.0,
        instance_name: str = "plant",
    ):
        import fmpy
        from fmpy.fmi2 import FMU2Slave

        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")
        if not math.isfinite(start_time):
            raise ValueError(f"start_time must be finite, got {start_time!r}")
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no FMU file at {path}")
        self.dt = float(dt)
        self.start_time = float(start_time)
        try:
            self._md = fmpy.read_model_description(str(path))
        except Exception as exc:  # not a zip archive, no or a broken modelDescription.xml
            raise ValueError(f"{path} is not a readable FMU: {exc}") from exc
        if self._md.coSimulation is None:
            raise ValueError(f"{path} has no CoSimulation interface")
        vrs = {v.name: v.valueReference for v in self._md.modelVariables}
        missing = [n for n in INPUT_NAMES + OUTPUT_NAMES + PARAMETER_NAMES if n not in vrs]
        if missing:
            raise ValueError(f"{path} lacks the plant variables {missing[:3]}...")
        self.robot = _robot_from_model_description(self._md)
        self._vr = vrs
        self.fmi3 = self._md.fmiVersion.startswith("3.")
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave as slave_class
        else:
            slave_class = FMU2Slave
        self._unzip = fmpy.extract(str(path))
        self._closed = False
        try:
            self._open(slave_class, instance_name)
        except BaseException:
            self.close()  # free the instance and delete the extracted files
            raise

    def _open(self, slave_class, instance_name: str) -> None:
        """Load, instantiate and initialize the FMU extracted to ``self._unzip``."""
        vrs = self._vr
        self._slave = slave_class(
            guid=self._md.guid,
            unzipDirectory=self._unzip,
            modelIdentifier=self._md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        # keep the FMU's messages (FMPy's default logger only prints them) so that
        # a failing call can say why
        self.log: collections.deque[tuple[int, str]] = collections.deque(maxlen=200)
        try:
            if self.fmi3:
                # FMI 3: without loggingOn the FMU must not log, not even errors
                self._logger = _collecting_log_message(self.log)
                self._slave.instantiate(loggingOn=True, logMessage=self._logger)
            else:
                self._callbacks, self._logger = _collecting_callbacks(self.log)
                self._slave.instantiate(callbacks=self._callbacks)
        except Exception as exc:  # FMPy only says "Failed to instantiate"; the FMU logged why
            errors = [m for status, m in self.log if status >= 3]
            raise ValueError(f"FMU instantiation failed: {errors[-1] if errors else exc}") from exc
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
            from it larger than 1e-9 mm); otherwise ``ValueError``.

        Returns
        -------
        ndarray, shape (18,)
            ``[p, psi, q]`` at the start, mm / rad / mm.
        """
        self._check_open()
        if psi_s is not None and q0 is not None:
            raise ValueError("give psi_s or q0, not both")
        if q0 is not None:
            q0 = np.asarray(q0, dtype=float)
            if q0.shape != (9,) or not np.all(np.isfinite(q0)):
                raise ValueError(f"q0 must be 9 finite tendon lengths (mm), got {q0!r}")
            psi_s = self.robot.config_from_tendons(q0)
            off = float(np.max(np.abs(self.robot.tendon_lengths(psi_s) - q0)))
            if off > 1e-9:
                raise ValueError(
                    f"q0 is {off:.3g} mm away from any tendon map; the FMU's initial state is "
                    "the tendon map of psi_s (SPEC section 6)"
                )
        if psi_s is not None:
            psi_s = np.asarray(psi_s, dtype=float)
            if psi_s.shape != (6,) or not np.all(np.isfinite(psi_s)):
                raise ValueError(f"psi_s must be 6 finite angles (rad), got {psi_s!r}")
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
            Tendon rates, mm/s.

        Returns
        -------
        ndarray, shape (18,)
            ``[p, psi, q]`` at ``t_{k+1}``: mm, rad, mm.
        """
        self._check_open()
        if np.shape(q_dot) != (9,):  # assigning would broadcast a scalar to all nine
            raise ValueError(f"q_dot must be 9 tendon rates (mm/s), got shape {np.shape(q_dot)}")
        self._in_np[:] = q_dot
        s = self._slave
        with self._fmi_errors(f"step at t = {self.time} s"):
            if self.fmi3:
                s.fmi3SetFloat64(s.component, self._in_vr, 9, self._in_val, 9)
                s.fmi3DoStep(s.component, self.time, self.dt, True, *self._do_step_refs)
            else:
                s.fmi2SetReal(s.component, self._in_vr, 9, self._in_val)
                s.fmi2DoStep(s.component, self.time, self.dt, 1)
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

    def close(self) -> None:
        """Terminate and free the FMU instance and delete its extracted files."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):
            self._slave.terminate()
        with contextlib.suppress(Exception):
            self._slave.freeInstance()
        shutil.rmtree(self._unzip, ignore_errors=True)

    @contextlib.contextmanager
    def _fmi_errors(self, what: str):
        """Turn FMPy's FMICallException into a ValueError with the FMU's message."""
        from fmpy.fmi1 import FMICallException

        try:
            yield
        except FMICallException as exc:
            errors = [m for status, m in self.log if status >= 3]  # fmi2/3 Error, Fatal
            reason = errors[-1] if errors else str(exc)
            raise ValueError(f"FMU {what} failed: {reason}") from exc

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError("the FmuPlant is closed")

    def __enter__(self) -> FmuPlant:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - best effort at interpreter exit
        with contextlib.suppress(Exception):
            self.close()


def fmu_plant_block(path=None, dt: float = 1e-3, name: str = "plant"):
    """The plant FMU as a discrete python-control block, stepped with ``doStep``.

    Drop-in replacement for :func:`tdcr_sys.blocks.plant_block` in
    :func:`tdcr_sys.loop.closed_loop`: the same name, input ``q_dot``
    (mm/s), outputs ``p`` (mm), ``psi`` (rad), ``q`` (mm) and states ``q``
    (mm), no direct feedthrough.  The state python-control keeps is the
    FMU's: each update holds ``q_dot`` over one communication step ``dt``
    and returns the FMU's new ``q``.  When python-control asks for a state
    the FMU is not in (the initial state, or a rewind), the FMU is
    re-initialized at it; that must be a tendon map (SPEC section 6).

    Parameters
    ----------
    path : str or Path, optional
        The ``.fmu``; default: build one from ``fmu/`` into a temporary folder.
    dt : float, optional
        Communication step, s (> 0).
    name : str, optional
        Block name.

    Returns
    -------
    control.NonlinearIOSystem
        With attribute ``fmu`` (the :class:`FmuPlant`).
    """

    from tdcr_sys.blocks import Block, signal

    if path is None:
        # FmuPlant runs from its own extracted copy: the built .fmu can go at once
        with tempfile.TemporaryDirectory(prefix="tdcr_fmu_") as tmp:
            built = build_fmu(Path(tmp) / f"{MODEL_IDENTIFIER}.fmu")
            plant = FmuPlant(built, dt=dt, instance_name=name)
    else:
        plant = FmuPlant(path, dt=dt, instance_name=name)
    state = {"y": plant.outputs()}

    def sync(x):
        # The FMU holds one state; follow python-control if it asks for another.
        if not np.array_equal(x, state["y"][9:]):
            state["y"] = plant.reset(q0=x)

    def updfcn(t, x, u, params):
        sync(x)
        state["y"] = plant.step(u)
        return state["y"][9:].copy()

    def outfcn(t, x, u, params):
        sync(x)
        return state["y"].tolist()

    sys = Block(
        updfcn,
        outfcn,
        inputs=signal("q_dot", 9),
        outputs=signal("p", 3) + signal("psi", 6) + signal("q", 9),
        states=signal("q", 9),
        dt=float(dt),
        name=name,
        feedthrough=False,
    )
    sys.fmu = plant
    return sys


# -------------------------------------------------------------------- CLI


def _cmd_build(args) -> int:
    print(build_fmu(args.out, fmi_version=args.fmi_version))
    return 0


def _cmd_check(args) -> int:
    report = check_fmu(args.path)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{report['path']}: {'OK' if report['ok'] else 'FAILED'}")
        for problem in report["problems"]:
            print(f"  validation: {problem}")
        if not report["problems"]:
            print("  validation: no problems (fmpy.validation.validate_fmu)")
        for mode, entry in report["modes"].items():
            detail = (
                f"{entry['steps']} steps, max |FMU - Python| = {entry['max_error']:.3g}"
                if "max_error" in entry
                else entry.get("error", "")
            )
            print(f"  {mode}: {'ok' if entry['ok'] else 'FAILED'} ({detail})")
    return 0 if report["ok"] else 1


def add_cli(subparsers) -> None:
    """Register ``fmu build [--out PATH] [--fmi-version V]`` and ``fmu check PATH [--json]``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``tdcr-sys`` sub-command collection.
    """
    p = subparsers.add_parser(
        "fmu", help="build or check the FK plant FMU (FMI 2.0 or 3.0, ME + CS)"
    )
    sub = p.add_subparsers(dest="fmu_command", required=True, parser_class=type(p))
    b = sub.add_parser("build", help="compile and zip the FMU (needs gcc)")
    b.add_argument(
        "--out", default=None, help=f"output .fmu (default: {DEFAULT_OUT} in the current folder)"
    )
    b.add_argument(
        "--fmi-version",
        choices=FMI_VERSIONS,
        default="2.0",
        help="FMI version of the FMU (default: 2.0)",
    )
    b.set_defaults(func=_cmd_build)
    c = sub.add_parser("check", help="validate with FMPy and simulate in ME and CS")
    c.add_argument("path", help="the .fmu file")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.set_defaults(func=_cmd_check)
