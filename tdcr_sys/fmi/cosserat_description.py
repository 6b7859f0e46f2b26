"""The Cosserat plant FMU's interface: variable layout, model descriptions and C header.

The FMU of :class:`tdcr_sys.plants.cosserat.CosseratPlant` (``fmu/cosserat_plant.c``
over the C rod solver ``fmu/rod.c``): the CC plant FMU's variables
(:mod:`tdcr_sys.fmi.description`, value references 0 to 55, the same names
and meaning, ``p`` now the rod's tip) and after them, in this order:

=========================  ===========  ======================================
name                       causality    meaning
=========================  ===========  ======================================
``tension[0..8]``          output       tendon tensions, N (slack 0)
``tip_force[0..2]``        input        tip force, base frame, N
``tip_moment[0..2]``       input        tip moment, base frame, N*mm
``youngs_modulus``         parameter    backbone's Young's modulus, GPa
``poisson``                parameter    Poisson's ratio, in (-1, 0.5]
``backbone_radius``        parameter    backbone radius, mm, in (0, d)
``backbone_density``       parameter    backbone density, kg/m^3
``disc_mass``              parameter    mass of one spacer disc, g
``gravity[0..2]``          parameter    gravity, base frame, m/s^2
``discs_per_segment``      parameter    spacer discs per segment (Integer)
=========================  ===========  ======================================

FMI 3.0 adds ``time`` after them (value reference
:data:`COSSERAT_TIME_VALUE_REFERENCE`), ``discs_per_segment`` is an
``Int32`` there.  The outputs ``p`` and ``tension`` depend on the state and
directly on the load inputs (the statics is solved for the load of the
moment); ``psi`` and ``q`` on the state only.  The solver's discretisation
and tolerance (:class:`tdcr_sys.rod.statics.RodSolver`'s defaults) and the
tendon model (``joints``, ``tendon_stiffness``) are built in: the rod
model given to the build sets them, and the start values of the parameters.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi.description import (
    _BLOCKS,
    _DEFAULT_EXPERIMENT,
    _UNIT_LINES,
    _Block,
    _dependencies,
    _guid,
    _names,
    _num,
    _start_values,
    interface_lines,
    render_config_header,
)
from tdcr_sys.validation import check_choice

__all__ = [
    "COSSERAT_IDENTIFIER",
    "COSSERAT_MODEL_FILE",
    "COSSERAT_INCLUDED_FILES",
    "COSSERAT_TIME_VALUE_REFERENCE",
    "COSSERAT_INPUT_NAMES",
    "COSSERAT_OUTPUT_NAMES",
    "COSSERAT_PARAMETER_NAMES",
    "LOAD_NAMES",
    "check_cosserat_c_layout",
    "cosserat_start_values",
    "render_cosserat_model_description",
    "render_cosserat_config_header",
    "render_cosserat_build_description",
]

COSSERAT_IDENTIFIER = "tdcr_cosserat_plant"
# the model file in fmu/, shipped as the FMU's sources/plant.c (the name the glue includes)
COSSERAT_MODEL_FILE = "cosserat_plant.c"
# shipped in sources/ besides the glue and plant.c, included, not compiled
COSSERAT_INCLUDED_FILES = (
    "model.c",
    "model.h",
    "kinematics.c",
    "fp_exact.h",
    "rod.h",
    "rod.c",
    "rod_ode.c",
    "rod_shooting.c",
    "rod_pool.c",
    "rod_newton.c",
    "rod_lu.c",
    "rod_solve.c",
)
_FMI_VERSIONS = ("2.0", "3.0")


@dataclass(frozen=True)
class _RodBlock(_Block):
    """A vector of the rod's variables; ``type`` is FMI 2's Real or Integer."""

    type: str = "Real"


_ROD_BLOCKS = (
    _RodBlock("TENSION", "tension", 9, "output", "continuous", "calculated", "N", "tension"),
    _RodBlock("TIP_FORCE", "tip_force", 3, "input", "continuous", None, "N", "tip force"),
    _RodBlock("TIP_MOMENT", "tip_moment", 3, "input", "continuous", None, "N.mm", "tip moment"),
    _RodBlock("YOUNGS_MODULUS", "youngs_modulus", 1, "parameter", "fixed", "exact", "GPa", "E"),
    _RodBlock("POISSON", "poisson", 1, "parameter", "fixed", "exact", "", "Poisson's ratio"),
    _RodBlock(
        "BACKBONE_RADIUS", "backbone_radius", 1, "parameter", "fixed", "exact", "mm", "radius"
    ),
    _RodBlock(
        "BACKBONE_DENSITY",
        "backbone_density",
        1,
        "parameter",
        "fixed",
        "exact",
        "kg/m3",
        "backbone density",
    ),
    _RodBlock("DISC_MASS", "disc_mass", 1, "parameter", "fixed", "exact", "g", "disc mass"),
    _RodBlock("GRAVITY", "gravity", 3, "parameter", "fixed", "exact", "m/s2", "gravity"),
    _RodBlock(
        "DISCS",
        "discs_per_segment",
        1,
        "parameter",
        "fixed",
        "exact",
        "",
        "discs per segment",
        "Integer",
    ),
)
_ALL_BLOCKS = _BLOCKS + _ROD_BLOCKS
# what the rod's blocks say in full (the description attribute)
_LONG = {
    "tension": "tendon tension (slack 0)",
    "tip_force": "tip force, base frame",
    "tip_moment": "tip moment, base frame",
    "youngs_modulus": "Young's modulus of the backbone",
    "backbone_radius": "radius of the solid round backbone",
    "gravity": "gravitational acceleration, base frame",
    "discs_per_segment": "spacer discs per segment (mass only, continuous tendon model)",
}


def _layout() -> list[tuple[str, int, _Block]]:
    """(name, value reference, block) for every variable, in value-reference order."""
    out, vr = [], 0
    for block in _ALL_BLOCKS:
        for name in _names(block):
            out.append((name, vr, block))
            vr += 1
    return out


def _block_start_vrs() -> dict[str, int]:
    starts, vr = {}, 0
    for block in _ALL_BLOCKS:
        starts[block.macro] = vr
        vr += block.size
    return starts, vr


COSSERAT_TIME_VALUE_REFERENCE = _block_start_vrs()[1]
LOAD_NAMES = tuple(_names(_ROD_BLOCKS[1]) + _names(_ROD_BLOCKS[2]))
COSSERAT_INPUT_NAMES = tuple(_names(_BLOCKS[0])) + LOAD_NAMES
COSSERAT_OUTPUT_NAMES = tuple(
    _names(_BLOCKS[1]) + _names(_BLOCKS[2]) + _names(_BLOCKS[3]) + _names(_ROD_BLOCKS[0])
)
COSSERAT_PARAMETER_NAMES = tuple(n for n, _, b in _layout() if b.causality == "parameter")


def check_cosserat_c_layout(model_h: Path, model_c: Path) -> None:
    """Raise ``FmuError`` when the C value references disagree with the layout.

    Parameters
    ----------
    model_h : Path
        ``model.h`` (the CC plant's ``VR_*`` macros, value references 0 to 55).
    model_c : Path
        ``cosserat_plant.c`` (the rod's ``VR_*`` macros and ``VR_ROD_COUNT``).
    """
    pattern = r"^#define\s+VR_(\w+)\s+(\d+)"
    found = {}
    for path in (model_h, model_c):
        for m in re.finditer(pattern, path.read_text(), re.MULTILINE):
            found[m.group(1)] = int(m.group(2))
    starts, count = _block_start_vrs()
    expected = {**starts, "COUNT": starts["TENSION"], "ROD_COUNT": count}
    if found != expected:
        raise FmuError(
            f"value references in {model_h.name} and {model_c.name} {found} differ from "
            f"tdcr_sys.fmi.cosserat_description's {expected}; edit both together",
            function="build_cosserat_fmu",
            path=str(model_c),
        )


def cosserat_start_values(rod=None, gravity=(0.0, 0.0, 0.0)) -> dict:
    """The start value of every variable that has one: the CC plant's, the loads', the rod's.

    Parameters
    ----------
    rod : RodModel, optional
        The rod (its robot: 3 segments of 3 tendons); default ``RodModel()``.
        The continuous tendon model only (the C solver has no discrete one).
    gravity : array_like (3,), optional
        Gravitational acceleration, base frame, m/s^2.

    Returns
    -------
    dict
        Start value by variable name (mm, rad, N, N*mm, GPa, kg/m^3, g, m/s^2).

    Raises
    ------
    ParameterError
        For the discrete tendon model, a robot of another layout or a
        non-finite gravity.
    """
    # the rod's model needs numpy: imported here, so that the command line's help does not
    from tdcr_sys.csources import check_layout
    from tdcr_sys.rod.model import RodModel
    from tdcr_sys.validation import check_array

    rod = RodModel() if rod is None else rod
    if not isinstance(rod, RodModel):
        raise ParameterError(f"rod must be a tdcr_sys.rod.RodModel, got {rod!r}", name="rod")
    if rod.tendon_model != "continuous":
        raise ParameterError(
            "the Cosserat plant FMU solves the continuous tendon model (the C solver has no "
            "discrete one)",
            name="tendon_model",
            value=rod.tendon_model,
            allowed="continuous",
        )
    check_layout(rod.robot, needs="the FMU")
    g = check_array("gravity", gravity, (3,), what="x, y, z in the base frame, m/s^2")
    values = _start_values(rod.robot)
    values.update({name: 0.0 for name in LOAD_NAMES})
    values["youngs_modulus"] = rod.youngs_modulus
    values["poisson"] = rod.poisson
    values["backbone_radius"] = rod.backbone_radius
    values["backbone_density"] = rod.backbone_density
    values["disc_mass"] = rod.disc_mass
    for i in range(3):
        values[f"gravity[{i}]"] = float(g[i])
    values["discs_per_segment"] = rod.discs_per_segment
    return values


def _rod_dependencies(idx: dict[str, int]) -> tuple[list, list, list]:
    """The CC plant's ModelStructure with the load inputs and the rod's parameters added."""
    outputs, derivatives, initial = _dependencies(idx)
    qs = [idx[f"q[{i}]"] for i in range(9)]
    loads = [idx[n] for n in LOAD_NAMES]
    rod_params = [
        idx[n] for n, _, b in _layout() if b in _ROD_BLOCKS and b.causality == "parameter"
    ]
    p_rows = {idx[f"p[{i}]"] for i in range(3)}
    outputs = [
        (u, qs + loads, ["dependent"] * 15) if u in p_rows else (u, deps, kinds)
        for u, deps, kinds in outputs
    ]
    outputs += [(idx[f"tension[{i}]"], qs + loads, ["dependent"] * 15) for i in range(9)]
    # p and the tensions at the start: the rod's statics of the start state under the loads
    geometry = next(d for u, d, _ in initial if u == idx["p[0]"])
    rod_deps = sorted(geometry + loads + rod_params)
    new_initial = []
    for u, deps, kinds in initial:
        if u in p_rows:
            deps, kinds = rod_deps, ["dependent"] * len(rod_deps)
        new_initial.append((u, deps, kinds))
    new_initial += [
        (idx[f"tension[{i}]"], rod_deps, ["dependent"] * len(rod_deps)) for i in range(9)
    ]
    return outputs, derivatives, sorted(new_initial)


_DESCRIPTION = (
    "Cosserat-rod plant of a 3-segment tendon-driven continuum robot: integrator of the "
    "tendon lengths q; outputs the rod's tip p and tensions under the tip load (inputs) and "
    "gravity, the CC configuration psi of q, and q (mm, rad, N, s)"
)
_ROD_UNITS = (
    '    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>',
    '    <Unit name="N.mm"><BaseUnit kg="1" m="2" s="-2" factor="0.001"/></Unit>',
    '    <Unit name="GPa"><BaseUnit kg="1" m="-1" s="-2" factor="1000000000"/></Unit>',
    '    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>',
    '    <Unit name="g"><BaseUnit kg="1" factor="0.001"/></Unit>',
    '    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>',
)
_LOG_LINES = (
    "  <LogCategories>",
    '    <Category name="logStatusError" description="errors: bad parameters, a statics solve '
    'that failed (always reported)"/>',
    '    <Category name="logStatusWarning" description="warnings (always reported)"/>',
    '    <Category name="logCalls" description="informational messages"/>',
    "  </LogCategories>",
    "",
)


def _header(fmi_version: str, guid: str) -> list[str]:
    key = "guid" if fmi_version == "2.0" else "instantiationToken"
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription",
        f'  fmiVersion="{fmi_version}"',
        f'  modelName="{COSSERAT_IDENTIFIER}"',
        f'  {key}="{guid}"',
        f"  description={quoteattr(_DESCRIPTION)}",
        '  generationTool="tdcr_sys"',
        '  variableNamingConvention="structured"'
        + (' numberOfEventIndicators="0">' if fmi_version == "2.0" else ">"),
        "",
    ]
    lines += interface_lines(COSSERAT_IDENTIFIER, fmi_version)
    lines += ["  <UnitDefinitions>", *_UNIT_LINES, *_ROD_UNITS]
    if fmi_version == "3.0":
        lines.append('    <Unit name="s"><BaseUnit s="1"/></Unit>')
    return lines + ["  </UnitDefinitions>", "", *_LOG_LINES, _DEFAULT_EXPERIMENT, ""]


def _attrs(name: str, vr: int, block: _Block, starts: dict) -> tuple[str, str]:
    """The element's common attributes and its type attributes (unit, start)."""
    attrs = (
        f'name={quoteattr(name)} valueReference="{vr}" '
        f'causality="{block.causality}" variability="{block.variability}"'
    )
    if block.initial is not None:
        attrs += f' initial="{block.initial}"'
    typed = f'unit="{block.unit}"' if block.unit else ""
    if name in starts:
        value = starts[name]
        text = str(int(value)) if getattr(block, "type", "Real") == "Integer" else _num(value)
        typed += f'{" " if typed else ""}start="{text}"'
    return attrs, typed


def _description_of(name: str, block: _Block) -> str:
    desc = _LONG.get(block.base, block.description)
    if block.size > 1:
        desc += f" {name[name.index('[') + 1 : name.index(']')]}"
    return desc


def _render(starts: dict, fmi_version: str, guid: str) -> str:
    layout = _layout()
    v3 = fmi_version == "3.0"
    # FMI 2 refers to variables by 1-based index, FMI 3 by value reference
    ref = {name: (vr if v3 else i + 1) for i, (name, vr, _) in enumerate(layout)}
    lines = _header(fmi_version, guid) + ["  <ModelVariables>"]
    if v3:
        lines += [
            f'    <Float64 name="time" valueReference="{COSSERAT_TIME_VALUE_REFERENCE}" '
            'causality="independent" variability="continuous" unit="s"',
            '      description="simulation time"/>',
        ]
    for name, vr, block in layout:
        attrs, typed = _attrs(name, vr, block, starts)
        if block.base == "der(q)":
            typed += f' derivative="{ref[name[4:-1]]}"'
        desc = quoteattr(_description_of(name, block))
        integer = getattr(block, "type", "Real") == "Integer"
        if v3:
            tag = "Int32" if integer else "Float64"
            lines += [f"    <{tag} {attrs} {typed}".rstrip(), f"      description={desc}/>"]
        else:
            tag = "Integer" if integer else "Real"
            lines += [
                f"    <!-- index {ref[name]} -->",
                f"    <ScalarVariable {attrs} description={desc}>",
                f"      <{tag} {typed}/>".replace(" />", "/>"),
                "    </ScalarVariable>",
            ]
    lines += ["  </ModelVariables>", "", "  <ModelStructure>"]
    outputs, derivatives, initial = _rod_dependencies(ref)
    tags = ("Output", "ContinuousStateDerivative", "InitialUnknown")
    if not v3:
        tags = ("Outputs", "Derivatives", "InitialUnknowns")
    for tag, entries in zip(tags, (outputs, derivatives, initial)):
        if not v3:
            lines.append(f"    <{tag}>")
        for unknown, deps, kinds in entries:
            what = f'valueReference="{unknown}"' if v3 else f'index="{unknown}"'
            element = "    <" + tag if v3 else "      <Unknown"
            lines.append(
                f'{element} {what} dependencies="{" ".join(map(str, deps))}" '
                f'dependenciesKind="{" ".join(kinds)}"/>'
            )
        if not v3:
            lines.append(f"    </{tag}>")
    lines += ["  </ModelStructure>", "", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def render_cosserat_model_description(starts: dict, fmi_version: str = "2.0") -> str:
    """The Cosserat plant FMU's ``modelDescription.xml`` for the start values ``starts``.

    The GUID (FMI 3: the ``instantiationToken``) is a hash of the rest of
    the text, so equal start values give equal GUIDs.

    Parameters
    ----------
    starts : dict
        Start value by variable name, from :func:`cosserat_start_values`.
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the document; default "2.0".

    Returns
    -------
    str
        The XML document.
    """
    check_choice("fmi_version", fmi_version, _FMI_VERSIONS)
    xml = _render(starts, fmi_version, "@GUID@")
    return xml.replace("@GUID@", _guid(xml))


def render_cosserat_config_header(rod, starts: dict, solver: dict, fmi_version: str = "2.0") -> str:
    """The Cosserat FMU's ``tdcr_config.h``: the CC plant's macros, the GUID, the rod's.

    Parameters
    ----------
    rod : RodModel
        The rod (its robot gives the CC macros; its ``joints`` and
        ``tendon_stiffness`` are built in).
    starts : dict
        Start values, from :func:`cosserat_start_values`.
    solver : dict
        The solver's ``intervals`` (per segment), ``steps`` (RK4 steps per
        interval), ``tol``, ``max_iter`` and ``min_step``.
    fmi_version : {"2.0", "3.0"}, optional
        Whose model description the GUID matches.

    Returns
    -------
    str
        The header text.
    """
    from tdcr_sys.rod.model import JOINTS

    cc = render_config_header(rod.robot)
    xml = render_cosserat_model_description(starts, fmi_version)
    guid = re.search(r'(?:guid|instantiationToken)="([^"]+)"', xml).group(1)
    cc = re.sub(r'#define TDCR_GUID "[^"]+"', f'#define TDCR_GUID "{guid}"', cc)
    cc = cc.replace(
        "tdcr_sys.fmi.description.render_config_header()",
        "tdcr_sys.fmi.cosserat_description.render_cosserat_config_header()",
    )
    cc = cc.replace("build_fmu() writes", "build_cosserat_fmu() writes").replace(
        " * Robot it is given; the copy in the repository is the one for Robot(). */",
        " * RodModel it is given (the repository has no copy of it). */",
    )
    stiffness = rod.tendon_stiffness
    gravity = "{" + ", ".join(_num(starts[f"gravity[{i}]"]) for i in range(3)) + "}"
    rod_lines = [
        f"#define TDCR_ROD_DEFAULT_YOUNGS_MODULUS {_num(starts['youngs_modulus'])}",
        f"#define TDCR_ROD_DEFAULT_POISSON {_num(starts['poisson'])}",
        f"#define TDCR_ROD_DEFAULT_BACKBONE_RADIUS {_num(starts['backbone_radius'])}",
        f"#define TDCR_ROD_DEFAULT_BACKBONE_DENSITY {_num(starts['backbone_density'])}",
        f"#define TDCR_ROD_DEFAULT_DISC_MASS {_num(starts['disc_mass'])}",
        f"#define TDCR_ROD_DEFAULT_GRAVITY {gravity}",
        f"#define TDCR_ROD_DEFAULT_DISCS {int(starts['discs_per_segment'])}",
        f"#define TDCR_ROD_JOINTS {JOINTS.index(rod.joints)}",
        "#define TDCR_ROD_TENDON_STIFFNESS "
        + ("INFINITY" if math.isinf(stiffness) else _num(stiffness)),
        f"#define TDCR_ROD_INTERVALS {int(solver['intervals'])}",
        f"#define TDCR_ROD_STEPS {int(solver['steps'])}",
        f"#define TDCR_ROD_TOL {_num(solver['tol'])}",
        f"#define TDCR_ROD_MAX_ITER {int(solver['max_iter'])}",
        f"#define TDCR_ROD_MIN_STEP {_num(solver['min_step'])}",
        "",
    ]
    head, tail = cc.rsplit("#endif /* TDCR_CONFIG_H */", 1)
    return head + "\n".join(rod_lines) + "#endif /* TDCR_CONFIG_H */" + tail


def render_cosserat_build_description(fmi_version: str = "2.0") -> str:
    """The Cosserat FMU's ``sources/buildDescription.xml`` (the format of FMI 3.0).

    Parameters
    ----------
    fmi_version : {"2.0", "3.0"}, optional
        The FMU's FMI version: which glue file is compiled.

    Returns
    -------
    str
        The XML document.
    """
    from tdcr_sys.fmi.description import render_build_description

    text = render_build_description(fmi_version)
    text = text.replace('modelIdentifier="tdcr_plant"', f'modelIdentifier="{COSSERAT_IDENTIFIER}"')
    return text.replace(
        "(it includes model.c)",
        "(it includes plant.c, the Cosserat plant, which includes model.c and the rod solver "
        "rod.c)",
    ).replace("that of tdcr_sys/robot.py", "that of tdcr_sys/robot.py and tdcr_sys/rod")
