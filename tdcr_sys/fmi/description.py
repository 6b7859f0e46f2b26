"""The plant FMU's interface: variable layout, model descriptions and C header.

Pure functions of a :class:`~tdcr_sys.robot.Robot`, for FMI 2.0 (the
default) and FMI 3.0; :mod:`tdcr_sys.fmi.build` writes their texts into
the FMU and compiles it.  Both versions take names, value references,
causalities and dependencies from one variable layout (value references
contiguous from 0, in this order):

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
``theta_max``      parameter    bending limit, rad
``psi_s[0..5]``    parameter    initial configuration, rad
=================  ===========  ==========================================

The FMI 3.0 FMU has the same variables with the same value references
(all ``Float64``) and, as FMI 3 requires, the independent variable ``time``
(s) after them, value reference :data:`TIME_VALUE_REFERENCE`.

The initial state is the tendon map of ``psi_s``.  Outputs depend on the
states only (no direct feedthrough), derivatives on the inputs only.

The bending limit is the rule of :mod:`tdcr_sys.simulate`: every tendon
within its length limits (eq. 16, :meth:`~tdcr_sys.robot.Robot.tendon_limits`)
and every segment's ``theta`` at most ``theta_max``.  A ``psi_s`` past it
fails initialization (an error, as the Python runs refuse it); a run that
bends past it goes on, and the call that crosses it returns a warning with a
``logStatusWarning`` message (once per excursion).  A state whose outputs
would not be finite is an error: no NaN or infinity reaches an output.

Time: in CoSimulation each ``doStep`` must start where the last one ended
(``startTime`` first), within round-off: the FMU cannot go back
(``canGetAndSetFMUstate`` is false) and does not skip time, so other
communication points are errors, as are steps past a defined ``stopTime``.
In ModelExchange ``setTime`` past ``stopTime`` returns a warning (logged
once) instead: variable-step solvers evaluate past the end and interpolate.
Continuous-time states can be set by value reference where the
ModelExchange tables allow it (FMI 2.0.5: Continuous-Time Mode; FMI 3.0.2:
Event and Continuous-Time Mode); FMI 3 getters start in Initialization Mode.
"""

from __future__ import annotations

import re
import uuid
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from tdcr_sys.csources import check_layout
from tdcr_sys.errors import FmuError
from tdcr_sys.robot import Robot
from tdcr_sys.validation import check_choice

__all__ = [
    "MODEL_IDENTIFIER",
    "FMI_VERSIONS",
    "SOURCE_FILES",
    "FMI3_SOURCE_FILES",
    "INCLUDED_FILES",
    "CFLAGS",
    "interface_lines",
    "TIME_VALUE_REFERENCE",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "PARAMETER_NAMES",
    "check_c_layout",
    "render_model_description",
    "render_build_description",
    "render_config_header",
]

MODEL_IDENTIFIER = "tdcr_plant"
FMI_VERSIONS = ("2.0", "3.0")
# The one translation unit of each version: it includes model.c, whose functions
# are static, so the library exports the FMI functions whatever the flags.
SOURCE_FILES = ("fmi2.c",)  # listed in <SourceFiles> and buildDescription.xml
FMI3_SOURCE_FILES = ("fmi3.c",)  # listed in buildDescription.xml
# shipped in sources/, included, not compiled
INCLUDED_FILES = ("plant.c", "model.c", "model.h", "kinematics.c", "fp_exact.h")

# -ffp-contract=off: no fused multiply-add, so the C arithmetic stays the
# same IEEE operations as robot.py even where the target has FMA (model.c
# also says so by pragma, for builds with other flags).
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


# --------------------------------------------------------------- variables


@dataclass(frozen=True)
class _Block:
    """One vector of FMI variables: consecutive value references, one causality."""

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


def check_c_layout(model_h: Path) -> None:
    """Raise ``FmuError`` when the C header's ``VR_*`` macros disagree with the layout.

    The C sources and this module describe the same value references; a
    build from sources that disagree would mislabel every variable.

    Parameters
    ----------
    model_h : Path
        The C header ``model.h`` with one ``#define VR_<NAME> <first vr>``
        per variable vector and ``VR_COUNT``.
    """
    found = {
        m.group(1): int(m.group(2))
        for m in re.finditer(r"^#define\s+VR_(\w+)\s+(\d+)", model_h.read_text(), re.MULTILINE)
    }
    expected = _block_start_vrs()
    if found != expected:
        raise FmuError(
            f"value references in {model_h.name} {found} differ from tdcr_sys.fmi's {expected}; "
            "edit both together",
            function="build_fmu",
            path=str(model_h),
        )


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


# --------------------------------------------------------- model structure


def _initial_parameters(idx: dict[str, int], k: int, tendons=None) -> list[tuple[int, str]]:
    """The parameters (index, kind) an initial unknown of segment ``k`` depends on.

    The knowns of initialization are the inputs and the parameters
    (``initial="exact"``): segment lengths up to ``k``, ``d``, the hole
    angles of ``tendons`` (default: all of segments 0..k) and ``psi_s`` of
    segments 0..k.
    """
    deps = [(idx[f"S[{i}]"], "constant") for i in range(k + 1)]
    deps.append((idx["d"], "dependent"))
    gam = tendons if tendons is not None else list(range(3 * (k + 1)))
    deps += [(idx[f"gamma[{j}]"], "dependent") for j in gam]
    deps += [(idx[f"psi_s[{j}]"], "dependent") for j in range(2 * (k + 1))]
    return sorted(deps)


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

    initial = []
    for i in range(3):
        deps = [(i_, "dependent") for i_, _ in _initial_parameters(idx, 2)]
        initial.append((idx[f"p[{i}]"], deps))
    for i in range(6):
        deps = [(i_, "dependent") for i_, _ in _initial_parameters(idx, i // 2)]
        initial.append((idx[f"psi[{i}]"], deps))
    for i in range(9):
        initial.append((idx[f"q[{i}]"], _initial_parameters(idx, i // 3, [i])))
    for i in range(9):
        initial.append((idx[f"der(q[{i}])"], [(idx[f"q_dot[{i}]"], "constant")]))
    initial = [(u, [d for d, _ in deps], [k for _, k in deps]) for u, deps in sorted(initial)]
    return outputs, derivatives, initial


# ------------------------------------------------------- model description


def render_model_description(robot: Robot | None = None, fmi_version: str = "2.0") -> str:
    """The ``modelDescription.xml`` text for ``robot`` (default ``Robot()``).

    The robot's parameters become the parameter start values; the GUID
    (FMI 3: the ``instantiationToken``) is a hash of the rest of the text,
    so equal parameters give equal GUIDs.  Both versions take names, value
    references, causalities and dependencies from the same variable layout.

    Parameters
    ----------
    robot : Robot, optional
        A 3-segment, 3-tendon robot (lengths in mm, angles in rad).
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the document; default "2.0".

    Returns
    -------
    str
        The XML document.

    Raises
    ------
    ParameterError
        If the robot does not have 3 segments of 3 tendons or the FMI
        version is not one of :data:`FMI_VERSIONS`.
    """
    robot = check_layout(robot, needs="the FMU")
    check_choice("fmi_version", fmi_version, FMI_VERSIONS)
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


def _xml2_header(guid: str) -> list[str]:
    """FMI 2.0: the root element's attributes, the two interfaces, units and log categories."""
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
    lines += interface_lines(MODEL_IDENTIFIER, "2.0")
    lines += ["  <UnitDefinitions>", *_UNIT_LINES, "  </UnitDefinitions>", ""]
    lines += [
        "  <LogCategories>",
        '    <Category name="logStatusError" description="errors (always reported)"/>',
        '    <Category name="logStatusWarning" description="bending past theta_max (always '
        'reported)"/>',
        '    <Category name="logCalls" description="informational messages"/>',
        "  </LogCategories>",
        "",
        _DEFAULT_EXPERIMENT,
        "",
    ]
    return lines


def _render_xml(robot: Robot, guid: str) -> str:
    """FMI 2.0 text: ScalarVariables with 1-based indices, the ModelStructure by index."""
    layout = _layout()
    index = {name: i + 1 for i, (name, _, _) in enumerate(layout)}  # 1-based, as FMI counts
    starts = _start_values(robot)
    lines = _xml2_header(guid) + ["  <ModelVariables>"]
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


def interface_lines(identifier: str, fmi_version: str) -> list[str]:
    """The ``<ModelExchange>`` and ``<CoSimulation>`` elements of one of our FMUs.

    Both FMUs (the plant and the controller) declare the same capabilities
    and share the FMI glue; only the model identifier differs.  FMI 2.0
    lists the one translation unit under each interface; FMI 3.0 lists the
    sources in ``sources/buildDescription.xml`` instead.

    Parameters
    ----------
    identifier : str
        The ``modelIdentifier`` (the binary's name).
    fmi_version : {"2.0", "3.0"}
        FMI version of the description.

    Returns
    -------
    list of str
        Lines of the model description, each element followed by a blank line.
    """
    check_choice("fmi_version", fmi_version, FMI_VERSIONS)
    if fmi_version == "2.0":
        sources = ["    <SourceFiles>"]
        sources += [f'      <File name="{f}"/>' for f in SOURCE_FILES]
        sources += ["    </SourceFiles>"]
        common = (
            f'modelIdentifier="{identifier}" canNotUseMemoryManagementFunctions="true" '
            'canGetAndSetFMUstate="false" canSerializeFMUstate="false" '
            'providesDirectionalDerivative="false"'
        )
        lines = [f'  <ModelExchange {common} completedIntegratorStepNotNeeded="true">']
        lines += sources + ["  </ModelExchange>", ""]
        lines += [
            f"  <CoSimulation {common}",
            '    canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false"',
            '    maxOutputDerivativeOrder="0" canRunAsynchronuously="false">',
        ]
        return lines + sources + ["  </CoSimulation>", ""]
    common = (
        f'modelIdentifier="{identifier}" canGetAndSetFMUState="false" '
        'canSerializeFMUState="false"\n    providesDirectionalDerivatives="false" '
        'providesAdjointDerivatives="false" providesPerElementDependencies="false"'
    )
    return [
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


def _xml3_header(token: str) -> list[str]:
    """FMI 3.0: the root element's attributes, the two interfaces, units and log categories."""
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
    lines += interface_lines(MODEL_IDENTIFIER, "3.0")
    lines += ["  <UnitDefinitions>", *_UNIT_LINES]
    lines += ['    <Unit name="s"><BaseUnit s="1"/></Unit>', "  </UnitDefinitions>", ""]
    lines += [
        "  <LogCategories>",
        '    <Category name="logStatusError" description="errors (on with loggingOn)"/>',
        '    <Category name="logStatusWarning" description="bending past theta_max (on with '
        'loggingOn)"/>',
        '    <Category name="logCalls" description="informational messages"/>',
        "  </LogCategories>",
        "",
        _DEFAULT_EXPERIMENT,
        "",
    ]
    return lines


def _render_xml3(robot: Robot, token: str) -> str:
    """FMI 3.0 text: the variables of ``_layout()`` as Float64, keyed by value reference."""
    layout = _layout()
    vrs = {name: vr for name, vr, _ in layout}  # FMI 3 refers to variables by value reference
    starts = _start_values(robot)
    lines = _xml3_header(token) + [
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


def render_build_description(fmi_version: str = "3.0") -> str:
    """The ``sources/buildDescription.xml``: how to compile the shipped sources.

    The format is FMI 3.0's; FMI 2.0.4 and later let an FMI 2.0 FMU ship the
    same file (it takes precedence over ``<SourceFiles>``).  It names the one
    translation unit and the flags the FMU's own binary was built with.  The
    standard headers (``fmi2Functions.h``, ``fmi3Functions.h``, ...) are no
    part of the FMU: the importer supplies them.  The sources are safe to
    build with other flags too: all internal functions are static and
    ``fp_exact.h`` turns floating-point contraction off by pragma; they need
    IEEE arithmetic (no ``-ffast-math``).

    Parameters
    ----------
    fmi_version : {"2.0", "3.0"}, optional
        The FMU's FMI version: which glue file is compiled; default "3.0".

    Returns
    -------
    str
        The XML document (FMI 3.0 ``fmiBuildDescription``).
    """
    check_choice("fmi_version", fmi_version, FMI_VERSIONS)
    files = SOURCE_FILES if fmi_version == "2.0" else FMI3_SOURCE_FILES
    flags = " ".join(f for f in CFLAGS if f not in ("-shared", "-Wl,--no-undefined"))
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<fmiBuildDescription fmiVersion="3.0">',
        f'  <BuildConfiguration modelIdentifier="{MODEL_IDENTIFIER}"',
        f'    description="a shared library of {files[0]} (it includes model.c); the FMI '
        "headers come from the importer; -ffp-contract=off (also a pragma, fp_exact.h) keeps "
        'the arithmetic that of tdcr_sys/robot.py; no -ffast-math">',
        f'    <SourceFileSet language="C99" compiler="gcc" compilerOptions="{flags}">',
    ]
    lines += [f'      <SourceFile name="{f}"/>' for f in files]
    lines += [
        "    </SourceFileSet>",
        '    <Library name="m" external="true" description="the C math library (-lm)"/>',
        "  </BuildConfiguration>",
        "</fmiBuildDescription>",
        "",
    ]
    return "\n".join(lines)


# The banner is part of every FMU's sources/tdcr_config.h, hence of the FMU's
# bytes: an FMU built from the same robot stays byte-identical.
_CONFIG_BANNER = (
    "/* Generated by tdcr_sys.fmi.description.render_config_header(); do not edit.",
    " * build_fmu() writes this file anew into every FMU's sources/ from the",
    " * Robot it is given; the copy in the repository is the one for Robot(). */",
)


def render_config_header(robot: Robot | None = None, fmi_version: str = "2.0") -> str:
    """The C header ``tdcr_config.h``: GUID and parameter start values of ``robot``.

    It also carries ``Robot.inverse_rows`` (numpy's pseudo-inverse rows of the
    per-segment tendon map) so that the C inverse uses the very same
    coefficients as robot.py while ``d`` and ``gamma`` keep these values.

    Parameters
    ----------
    robot : Robot, optional
        A 3-segment, 3-tendon robot (lengths in mm, angles in rad); default
        ``Robot()``.
    fmi_version : {"2.0", "3.0"}, optional
        Whose model description the ``TDCR_GUID`` macro matches: the FMI 2
        ``guid`` (default; the repository's copy) or the FMI 3
        ``instantiationToken``.

    Returns
    -------
    str
        The header text.
    """
    robot = check_layout(robot, needs="the FMU")
    xml = render_model_description(robot, fmi_version=fmi_version)
    guid = re.search(r'(?:guid|instantiationToken)="([^"]+)"', xml).group(1)

    def arr(values) -> str:
        return "{" + ", ".join(_num(v) for v in values) + "}"

    rows = robot.inverse_rows
    solve = "{" + ", ".join("{" + ", ".join(arr(r) for r in seg) + "}" for seg in rows)
    solve += "}"
    return "\n".join(
        [
            *_CONFIG_BANNER,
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
