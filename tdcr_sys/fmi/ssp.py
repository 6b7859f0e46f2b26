"""The whole Fig. 3 loop as an SSP 1.0 package: the plant FMU and the controller FMU, connected.

:func:`build_ssp` builds both FMUs from the repository's C sources, puts
them into ``resources/`` and writes ``SystemStructure.ssd`` (System
Structure and Parameterization 1.0) beside them, zipped as one ``.ssp``:

* components ``plant`` (``resources/tdcr_plant.fmu``) and ``controller``
  (``resources/tdcr_controller.fmu``), each with the connectors of its
  connected variables;
* connections by name: ``plant.p[i] -> controller.p[i]``, ``plant.psi[i]
  -> controller.psi[i]``, ``plant.q[i] -> controller.q[i]`` and
  ``controller.q_dot[i] -> plant.q_dot[i]``;
* the parameters (the start pose ``psi_s`` of the plant, the loop
  parameters and the trajectory of the controller) as one inline
  ``ssv:ParameterSet`` per component, all named :data:`PARAMETER_SET`:
  libcosim applies a component's first set by default, Ecos applies the
  set named at ``init(parameter_set=...)``;
* a ``DefaultExperiment`` (start 0, stop the run's duration) with the OSP
  annotation of a fixed-step algorithm of ``dt`` (libcosim's ``cosim run``
  reads it; Ecos takes the step size as an argument), and on the system
  OMSimulator's annotation of a fixed-step master of ``dt``
  (``oms:FixedStepMaster``; OMSimulator refuses a system without one).

Before zipping, :func:`check_ssp` reads every component's model
description and refuses a missing FMU, a connector or connection naming a
variable the FMU does not have (or of the wrong causality or type) and a
parameter that is not an FMU parameter, saying which; the ``.ssd`` is
validated against the SSP 1.0 XML schema that FMPy ships
(:func:`validate_ssd`, needs lxml).

What a fixed-step master makes of this loop (one sample of communication
delay) is in :mod:`tdcr_sys.cosim` and docs/guide/ssp.md.
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from xml.sax.saxutils import quoteattr

from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.files import atomic_write, scratch_folder
from tdcr_sys.fmi.ssp_settings import check_run_settings, start_pose
from tdcr_sys.validation import check_choice, check_number

__all__ = [
    "SSD_NAME",
    "PARAMETER_SET",
    "DEFAULT_SSP",
    "Component",
    "loop_connections",
    "render_ssd",
    "check_ssp",
    "validate_ssd",
    "write_ssp",
    "build_ssp",
]

SSD_NAME = "SystemStructure.ssd"
PARAMETER_SET = "tdcr"  # one name for every component's set: Ecos applies sets by name
DEFAULT_SSP = Path("build") / "tdcr_loop.ssp"

_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    # OMSimulator's namespace name (an identifier: nothing is fetched from it)
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
# FMI type names (FMI 2 element names; FMI 3's Float64 is a Real here) -> SSP 1.0 type
_SSP_TYPES = {
    "Real": "Real",
    "Float64": "Real",
    "Float32": "Real",
    "Integer": "Integer",
    "Int32": "Integer",
    "Enumeration": "Integer",
    "Boolean": "Boolean",
    "String": "String",
}
_SIGNAL_SIZES = (("p", 3), ("psi", 6), ("q", 9))


@dataclass
class Component:
    """One FMU of the system: its element name, file and parameter values.

    Attributes
    ----------
    name : str
        Element name in the ``.ssd`` (``plant``, ``controller``).
    fmu : Path
        The ``.fmu`` file; it is copied to ``resources/<its name>``.
    parameters : dict
        FMU parameter name -> value (float, int, bool or str), written as
        the component's inline parameter set.
    outputs : tuple of str
        Outputs declared as connectors though no connection reads them
        (the Cosserat plant's ``tension[i]``: what the package offers an
        importer to read).
    """

    name: str
    fmu: Path
    parameters: dict = field(default_factory=dict)
    outputs: tuple = ()

    @property
    def source(self) -> str:
        """The component's ``source`` attribute: ``resources/<fmu file name>``."""
        return f"resources/{Path(self.fmu).name}"


def loop_connections(plant: str = "plant", controller: str = "controller") -> list[tuple]:
    """The connections of the Fig. 3 loop, by variable name.

    Parameters
    ----------
    plant, controller : str, optional
        Element names.

    Returns
    -------
    list of (str, str, str, str)
        ``(start element, start connector, end element, end connector)``:
        the plant's ``p``, ``psi``, ``q`` to the controller's inputs of the
        same names and the controller's ``q_dot`` to the plant's ``q_dot``.
    """
    out = []
    for sig, n in _SIGNAL_SIZES:
        out += [(plant, f"{sig}[{i}]", controller, f"{sig}[{i}]") for i in range(n)]
    out += [(controller, f"q_dot[{i}]", plant, f"q_dot[{i}]") for i in range(9)]
    return out


def _value_element(value) -> str:
    """The ``ssv:`` typed value element of one parameter value."""
    if isinstance(value, bool):
        return f'<ssv:Boolean value="{"true" if value else "false"}"/>'
    if isinstance(value, int):
        return f'<ssv:Integer value="{value}"/>'
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ParameterError(f"a parameter value must be finite, got {value}", value=value)
        return f'<ssv:Real value="{value!r}"/>'  # repr: the shortest exact decimal
    if isinstance(value, str):
        return f"<ssv:String value={quoteattr(value)}/>"
    raise ParameterError(
        f"a parameter value must be a float, int, bool or str, got {value!r}", value=value
    )


def render_ssd(
    components: list[Component],
    connections: list[tuple],
    types: dict,
    dt: float = 1e-3,
    stop_time: float | None = None,
    name: str = "tdcr_loop",
) -> str:
    """The text of ``SystemStructure.ssd`` (SSP 1.0).

    Parameters
    ----------
    components : list of Component
        The FMUs and their parameter values.
    connections : list of tuple
        ``(start element, start connector, end element, end connector)``.
    types : dict
        ``(element, variable) -> (kind, SSP type)`` for every connector:
        kind ``input`` or ``output``, type ``Real``, ``Integer``,
        ``Boolean`` or ``String`` (from the model descriptions).
    dt : float, optional
        Step of the fixed-step algorithm in the OSP annotation, s.
    stop_time : float, optional
        The default experiment's stop time, s.
    name : str, optional
        Name of the system structure and of its system.

    Returns
    -------
    str
        The XML text (UTF-8 declaration, ``\\n`` line ends).
    """
    dt = check_number("dt", dt, 0.0, lo_open=True, unit="s")
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<ssd:SystemStructureDescription "
        + " ".join(f'xmlns:{k}="{v}"' for k, v in _NS.items() if k not in ("osp", "oms"))
        + f' version="1.0" name={quoteattr(name)}>',
        f"  <ssd:System name={quoteattr(name)}>",
        "    <ssd:Elements>",
    ]
    for comp in components:
        lines += _component_lines(comp, connections, types)
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for s_el, s_var, e_el, e_var in connections:
        lines.append(
            f"      <ssd:Connection startElement={quoteattr(s_el)} "
            f"startConnector={quoteattr(s_var)} endElement={quoteattr(e_el)} "
            f"endConnector={quoteattr(e_var)}/>"
        )
    stop = "" if stop_time is None else f' stopTime="{float(stop_time)!r}"'
    lines += [
        "    </ssd:Connections>",
        # OMSimulator chooses its master from its own annotation of the system (without
        # it, it refuses the package and aborts): a fixed-step master of dt
        "    <ssd:Annotations>",
        f'      <ssc:Annotation type="org.openmodelica" xmlns:oms="{_NS["oms"]}">',
        "        <oms:Annotations>",
        "          <oms:SimulationInformation>",
        f'            <oms:FixedStepMaster description="oms-ma" stepSize="{dt!r}"/>',
        "          </oms:SimulationInformation>",
        "        </oms:Annotations>",
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0.0"{stop}>',
        "    <ssd:Annotations>",
        f'      <ssc:Annotation type="com.opensimulationplatform" xmlns:osp="{_NS["osp"]}">',
        "        <osp:Algorithm>",
        f'          <osp:FixedStepAlgorithm baseStepSize="{dt!r}"/>',
        "        </osp:Algorithm>",
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:DefaultExperiment>",
        "</ssd:SystemStructureDescription>",
        "",
    ]
    return "\n".join(lines)


def _component_lines(comp: Component, connections: list[tuple], types: dict) -> list[str]:
    """The ``ssd:Component`` element of one FMU: connectors, then its parameter set."""
    lines = [
        f"      <ssd:Component name={quoteattr(comp.name)} "
        f'type="application/x-fmu-sharedlibrary" source={quoteattr(comp.source)}>'
    ]
    # connectors in the order of the connections: a stable, readable file
    used = []
    for s_el, s_var, e_el, e_var in connections:
        for el, var in ((s_el, s_var), (e_el, e_var)):
            if el == comp.name and var not in used:
                used.append(var)
    used += [var for var in comp.outputs if var not in used]
    if used:
        lines.append("        <ssd:Connectors>")
        for var in used:
            kind, typ = types[(comp.name, var)]
            lines.append(
                f"          <ssd:Connector name={quoteattr(var)} kind={quoteattr(kind)}>"
                f"<ssc:{typ}/></ssd:Connector>"
            )
        lines.append("        </ssd:Connectors>")
    if comp.parameters:
        lines += [
            "        <ssd:ParameterBindings>",
            "          <ssd:ParameterBinding>",
            "            <ssd:ParameterValues>",
            f'              <ssv:ParameterSet version="1.0" name="{PARAMETER_SET}">',
            "                <ssv:Parameters>",
        ]
        for pname, value in comp.parameters.items():
            lines.append(
                f"                  <ssv:Parameter name={quoteattr(pname)}>"
                f"{_value_element(value)}</ssv:Parameter>"
            )
        lines += [
            "                </ssv:Parameters>",
            "              </ssv:ParameterSet>",
            "            </ssd:ParameterValues>",
            "          </ssd:ParameterBinding>",
            "        </ssd:ParameterBindings>",
        ]
    lines.append("      </ssd:Component>")
    return lines


# ------------------------------------------------------------------ checks


def _fmu_variables(path: Path, element: str) -> dict:
    """``name -> (causality, variability, SSP type)`` of the FMU at ``path``."""
    import fmpy

    if not Path(path).is_file():
        raise FmuError(
            f"the FMU of component {element!r} is missing: {path} does not exist",
            path=str(path),
        )
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as exc:  # not a zip, no or a broken modelDescription.xml
        raise FmuError(
            f"the FMU of component {element!r} ({path}) is not a readable FMU: {exc}",
            function="read_model_description",
            path=str(path),
        ) from exc
    if md.coSimulation is None:
        raise FmuError(
            f"the FMU of component {element!r} ({path}) has no CoSimulation interface",
            path=str(path),
        )
    return {
        v.name: (v.causality, v.variability, _SSP_TYPES.get(v.type, v.type))
        for v in md.modelVariables
    }


def _check_variable(variables: dict, element: str, var: str, kind: str, fmu: Path) -> str:
    """The SSP type of ``element.var``, which must be an FMU variable of causality ``kind``."""
    if var not in variables:
        near = sorted(n for n in variables if n.split("[")[0] == var.split("[")[0])[:6]
        hint = f" (it has {', '.join(near)})" if near else ""
        raise ParameterError(
            f"component {element!r}: the FMU {Path(fmu).name} has no variable {var!r}{hint}",
            name=f"{element}.{var}",
            value=var,
        )
    causality, _, typ = variables[var]
    if causality != kind:
        raise ParameterError(
            f"component {element!r}: variable {var!r} of {Path(fmu).name} has causality "
            f"{causality!r}, a connection needs an {kind}",
            name=f"{element}.{var}",
            value=causality,
            allowed=kind,
        )
    return typ


def _check_parameters(variables: dict, comp: Component, connected=frozenset()) -> None:
    """Each bound value must be a parameter of its type (an int for a Real becomes a float).

    The start value of an input no connection feeds may be bound too (the
    Cosserat plant's tip load): the importers set it before initialization
    and nothing overwrites it; a connected input's would be overwritten.
    """
    for pname, value in comp.parameters.items():
        if pname not in variables:
            raise ParameterError(
                f"component {comp.name!r}: the FMU {Path(comp.fmu).name} has no parameter "
                f"{pname!r}",
                name=f"{comp.name}.{pname}",
                value=value,
            )
        causality, variability, typ = variables[pname]
        if causality != "parameter" and (causality != "input" or pname in connected):
            raise ParameterError(
                f"component {comp.name!r}: {pname!r} of {Path(comp.fmu).name} has causality "
                f"{causality!r}, not a parameter (or an input no connection feeds)",
                name=f"{comp.name}.{pname}",
                value=causality,
                allowed="parameter",
            )
        if typ == "Real" and isinstance(value, int) and not isinstance(value, bool):
            # an integer written as ssv:Integer would not set a Real variable
            comp.parameters[pname] = value = float(value)
        given = _value_element(value).split()[0][5:]
        if given != typ:
            raise ParameterError(
                f"component {comp.name!r}: parameter {pname!r} is a {typ}, got {value!r}",
                name=f"{comp.name}.{pname}",
                value=value,
                allowed=typ,
            )


def _connector_types(components: list[Component], connections: list[tuple]) -> dict:
    """Check everything against the model descriptions; the connectors' (kind, type)."""
    by_name = {}
    for comp in components:
        if comp.name in by_name:
            raise ParameterError(f"two components are named {comp.name!r}", name=comp.name)
        by_name[comp.name] = comp
    variables = {c.name: _fmu_variables(Path(c.fmu), c.name) for c in components}
    types, targets = {}, set()
    for conn in connections:
        if len(conn) != 4:
            raise ParameterError(
                f"a connection is (start element, start variable, end element, end "
                f"variable), got {conn!r}",
                value=conn,
            )
        s_el, s_var, e_el, e_var = conn
        for el in (s_el, e_el):
            if el not in by_name:
                raise ParameterError(
                    f"connection {conn!r} names component {el!r}, which the system does not "
                    f"have (it has {sorted(by_name)})",
                    name=el,
                    value=conn,
                )
        s_typ = _check_variable(variables[s_el], s_el, s_var, "output", by_name[s_el].fmu)
        e_typ = _check_variable(variables[e_el], e_el, e_var, "input", by_name[e_el].fmu)
        if s_typ != e_typ:
            raise ParameterError(f"connection {conn!r} joins a {s_typ} to a {e_typ}", value=conn)
        if (e_el, e_var) in targets:
            raise ParameterError(f"input {e_el}.{e_var} is connected twice", value=conn)
        targets.add((e_el, e_var))
        types[(s_el, s_var)] = ("output", s_typ)
        types[(e_el, e_var)] = ("input", e_typ)
    for comp in components:
        _check_parameters(variables[comp.name], comp, {v for el, v in targets if el == comp.name})
        for var in comp.outputs:
            types[(comp.name, var)] = (
                "output",
                _check_variable(variables[comp.name], comp.name, var, "output", comp.fmu),
            )
    return types


def validate_ssd(text: str) -> None:
    """Validate the text of a ``.ssd`` against the SSP 1.0 XML schema (FMPy's copy).

    Parameters
    ----------
    text : str
        The XML.

    Raises
    ------
    ParameterError
        If the XML is not well formed or does not follow the schema (the
        schema's first complaint, with its line).
    ToolNotFoundError
        If lxml or FMPy's schema files are not installed.
    """
    from tdcr_sys.errors import ToolNotFoundError

    try:
        import fmpy
        from lxml import etree
    except ImportError as exc:
        raise ToolNotFoundError(
            f"validating an .ssd needs lxml and fmpy (pip install lxml fmpy): {exc}"
        ) from exc
    xsd = Path(fmpy.__file__).resolve().parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    if not xsd.is_file():
        raise ToolNotFoundError(f"FMPy ships no SSP 1.0 schema here: {xsd}")
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    try:
        doc = etree.fromstring(text.encode("utf-8"))
    except etree.XMLSyntaxError as exc:
        raise ParameterError(f"the .ssd is not well-formed XML: {exc}") from exc
    if not schema.validate(doc):
        err = schema.error_log.last_error
        raise ParameterError(
            f"the .ssd does not follow the SSP 1.0 schema: line {err.line}: {err.message}"
        )


_READ_VALUE = {
    "Real": float,
    "Integer": int,
    "Boolean": lambda s: s in ("true", "1"),
    "String": str,
}


def _parse_ssd(text: str):
    """Components ``[(name, source, {param: value})]`` and connections of an .ssd text."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ParameterError(f"the .ssd is not well-formed XML: {exc}") from exc
    ssd, ssv = f"{{{_NS['ssd']}}}", f"{{{_NS['ssv']}}}"
    comps = []
    for c in root.iter(ssd + "Component"):
        params = {}
        for p in c.iter(ssv + "Parameter"):
            child = next(iter(p))
            kind, raw = child.tag.split("}")[1], child.get("value")
            if kind not in _READ_VALUE:
                raise ParameterError(
                    f"parameter {p.get('name')!r} of component {c.get('name')!r} is an "
                    f"ssv:{kind}; the FMUs here take Real, Integer, Boolean and String values",
                    name=p.get("name"),
                )
            params[p.get("name")] = _READ_VALUE[kind](raw)
        comps.append((c.get("name"), c.get("source"), params))
    conns = [
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iter(ssd + "Connection")
    ]
    return comps, conns


def check_ssp(path: str | Path) -> dict:
    """Check an ``.ssp`` archive or an unpacked SSP folder against its FMUs.

    Every component's FMU must be in the package, every connection must
    join an existing output to an existing input of the same type, and
    every bound parameter must be an FMU parameter; the ``.ssd`` must
    follow the SSP 1.0 schema.

    Parameters
    ----------
    path : str or Path
        The ``.ssp`` file or a folder holding ``SystemStructure.ssd``.

    Returns
    -------
    dict
        ``components`` (name -> source), ``connections`` (their number),
        ``parameters`` (name -> number of bound parameters).

    Raises
    ------
    FmuError
        If a component's FMU is missing or unreadable.
    ParameterError
        If the ``.ssd`` is missing or invalid, or a connection or parameter
        names a variable that does not exist (the message says which).
    """
    path = Path(path)
    with scratch_folder("tdcr_ssp_") as tmp:
        if path.is_dir():
            folder = path
        else:
            if not zipfile.is_zipfile(path):
                raise ParameterError(f"{path} is no SSP archive (not a zip file)", value=str(path))
            from tdcr_sys.fmi.check import check_archive

            check_archive(path)  # bounded before anything is unpacked
            folder = tmp
            with zipfile.ZipFile(path) as zf:
                _safe_extract(zf, folder)
        ssd = folder / SSD_NAME
        if not ssd.is_file():
            raise ParameterError(f"{path} holds no {SSD_NAME}", value=str(path))
        text = ssd.read_text(encoding="utf-8")
        validate_ssd(text)
        comps, conns = _parse_ssd(text)
        components = [Component(n, _inside(folder, n, s), p) for n, s, p in comps]
        _connector_types(components, conns)
    return {
        "components": {n: s for n, s, _ in comps},
        "connections": len(conns),
        "parameters": {n: len(p) for n, _, p in comps},
    }


def _inside(folder: Path, element: str, source) -> Path:
    """The FMU file a component's ``source`` names, which must lie inside the package."""
    if not source:
        raise ParameterError(f"component {element!r} has no source", name=element)
    target = (folder / PurePosixPath(source)).resolve()
    if folder.resolve() not in target.parents:
        raise ParameterError(
            f"component {element!r}: source {source!r} points outside the package",
            name=element,
            value=source,
        )
    return target


def _safe_extract(zf: zipfile.ZipFile, folder: Path) -> None:
    """Extract an archive, refusing members that would land outside ``folder``."""
    root = folder.resolve()
    for info in zf.infolist():
        target = (folder / info.filename).resolve()
        if root != target and root not in target.parents:
            raise ParameterError(f"SSP member {info.filename!r} points outside the package")
    zf.extractall(folder)


# ----------------------------------------------------------------- writing


def write_ssp(
    out: str | Path,
    components: list[Component],
    connections: list[tuple],
    dt: float = 1e-3,
    stop_time: float | None = None,
    name: str = "tdcr_loop",
) -> Path:
    """Write an SSP package of existing FMUs, checked before it is zipped.

    Parameters
    ----------
    out : str or Path
        The ``.ssp`` to write (its folder is created).
    components : list of Component
        The FMUs (each copied to ``resources/``) and their parameter values.
    connections : list of tuple
        ``(start element, start variable, end element, end variable)``.
    dt : float, optional
        The fixed step of the default experiment, s.
    stop_time : float, optional
        The default experiment's stop time, s.
    name : str, optional
        The system's name.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    FmuError
        If a component's FMU is missing or unreadable.
    ParameterError
        If a connection or parameter names a variable that does not exist
        or has the wrong causality or type, or ``out`` does not end in
        ``.ssp``.
    """
    out = Path(out)
    _check_suffix(out)
    types = _connector_types(components, connections)
    sources = [c.source for c in components]
    if len(set(sources)) != len(sources):
        raise ParameterError(f"two components use FMU files of the same name: {sources}")
    text = render_ssd(components, connections, types, dt, stop_time, name)
    validate_ssd(text)

    def write(partial):
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(SSD_NAME, text)
            for comp in components:
                zf.write(comp.fmu, comp.source)

    out.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(out, write)


def _check_suffix(out: Path) -> None:
    if out.suffix != ".ssp":
        raise ParameterError(f"an SSP package ends in .ssp, got {out}", name="out", value=str(out))


# ------------------------------------------------------ the Fig. 3 package

_CASTS = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def _parameter_set(fmu: Path, element: str, starts: dict) -> dict:
    """The values of ``starts`` that are parameters of ``fmu``, typed as the FMU declares them."""
    variables = _fmu_variables(fmu, element)
    out = {}
    for pname, value in starts.items():
        if pname not in variables:
            # an FMU of another model (or version) would run without this setting
            raise ParameterError(
                f"component {element!r}: the FMU {fmu.name} has no variable {pname!r}, "
                "which the controller's settings need",
                name=f"{element}.{pname}",
                value=value,
            )
        causality, _, typ = variables[pname]
        if causality == "parameter":
            out[pname] = _CASTS[typ](value)
    return out


def build_ssp(
    out: str | Path | None = None,
    scenario="circle",
    disturbance: str = "none",
    psi_s=None,
    dt: float = 1e-3,
    duration: float | None = None,
    robot=None,
    trajectory=None,
    fmi_version: str = "2.0",
    plant_fmu: str | Path | None = None,
    controller_fmu: str | Path | None = None,
    plant: str = "cc",
    rod=None,
    **params,
) -> Path:
    """Build the Fig. 3 loop as an SSP 1.0 package: both FMUs, connected, parameterized.

    The controller FMU is built with the run's settings as its start values
    (:func:`tdcr_sys.fmi.build.build_controller_fmu`); the same values are
    its parameter set in the ``.ssd``, beside the plant's ``psi_s``: the
    package says what it runs, and a given FMU runs these settings too.

    Parameters
    ----------
    out : str or Path, optional
        The ``.ssp`` to write; default :data:`DEFAULT_SSP` (current folder).
    scenario : {"circle", "spiral"}, optional
        The paper's experiment: the controller's trajectory, the
        disturbance frequency and the default experiment's stop time.
    disturbance : {"none", "paper", "differential"}, optional
        Disturbance preset (the controller's motor parameters).
    psi_s : array_like, optional
        The plant's start configuration, rad (default straight).
    dt : float, optional
        The communication step of the default experiment, s (> 0).
    duration : float, optional
        The default experiment's stop time, s (default the scenario's).
    robot : Robot, optional
        The robot of both FMUs (default the paper's).
    trajectory : object, optional
        Replaces the scenario's path (a Circle, Spiral, StaticPoint or
        WaypointTrajectory; see the controller FMU).
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the FMUs built (libcosim and Ecos run 2.0).
    plant_fmu, controller_fmu : str or Path, optional
        Use these FMUs instead of building them (checked all the same).
    plant : {"cc", "cosserat"}, optional
        The plant FMU: the CC plant (default) or the Cosserat rod.
    rod : dict, optional
        With ``plant="cosserat"``: its loads (``tip_force`` N, ``tip_moment``
        N*mm, ``gravity`` m/s^2) and RodModel fields (``youngs_modulus``
        GPa...), see :func:`tdcr_sys.fmi.ssp_rod.rod_component`.
    **params
        Block parameters (``kp``, ``k0``, ``omega_max``...), as for
        :func:`tdcr_sys.simulate.simulate`.

    Returns
    -------
    Path
        The package written.

    Raises
    ------
    ParameterError
        For a parameter out of range, or an FMU whose variables do not fit
        the connections or parameters (the message says which).
    FmuError
        If a given FMU is missing or unreadable, or a build fails.
    ToolNotFoundError
        If the compiler (or lxml, for the schema) is missing.
    """
    from tdcr_sys.fmi.build import build_controller_fmu
    from tdcr_sys.fmi.controller_description import controller_start_values
    from tdcr_sys.robot import Robot
    from tdcr_sys.scenarios import get_scenario

    out = DEFAULT_SSP if out is None else Path(out)
    _check_suffix(out)
    robot = Robot() if robot is None else robot
    scen = get_scenario(scenario)
    starts, _ = controller_start_values(robot, scen, trajectory, disturbance, False, **params)
    psi = start_pose(robot, psi_s)
    dt, stop = check_run_settings(robot, scen, trajectory, disturbance, psi, dt, duration, params)
    with scratch_folder("tdcr_ssp_") as tmp:
        plant_comp = _plant_component(tmp, plant, robot, psi, rod, fmi_version, plant_fmu)
        if controller_fmu is None:
            controller_fmu = build_controller_fmu(
                tmp / "tdcr_controller.fmu",
                robot,
                fmi_version=fmi_version,
                scenario=scen,
                trajectory=trajectory,
                disturbance=disturbance,
                **params,
            )
        ctrl = Path(controller_fmu)
        ctrl_comp = Component("controller", ctrl, _parameter_set(ctrl, "controller", starts))
        return write_ssp(out, [plant_comp, ctrl_comp], loop_connections(), dt=dt, stop_time=stop)


def _plant_component(tmp: Path, plant: str, robot, psi, rod, fmi_version: str, plant_fmu):
    """The ``plant`` component: the CC plant FMU or the Cosserat one, built unless given."""
    from tdcr_sys.fmi.build import build_fmu
    from tdcr_sys.fmi.ssp_rod import TENSIONS, rod_component

    check_choice("plant", plant, ("cc", "cosserat"))
    if plant == "cosserat":
        fmu, values = rod_component(tmp, robot, psi, rod, fmi_version, plant_fmu)
        return Component("plant", fmu, values, outputs=TENSIONS)
    if rod:
        raise ParameterError("rod settings are for plant='cosserat'", name="rod", value=rod)
    if plant_fmu is None:
        plant_fmu = build_fmu(tmp / "tdcr_plant.fmu", robot, fmi_version=fmi_version)
    return Component("plant", Path(plant_fmu), {f"psi_s[{i}]": float(x) for i, x in enumerate(psi)})
