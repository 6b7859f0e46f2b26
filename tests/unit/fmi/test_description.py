"""The plant FMU's interface: FMPy validation, variables, model structure, declared sources,
parameter start values and the committed C header, for FMI 2.0 and FMI 3.0.

The FMUs are built once per session in a temporary folder; everything is
skipped (cleanly, with the reason) only when gcc is absent.
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
import zipfile

import pytest

from tdcr_sys import Robot
from tdcr_sys import fmi as tfmi
from tdcr_sys.fmi.build import CONFIG_HEADER, FMU_SOURCE_DIR

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

BINARY3 = f"binaries/x86_64-linux/{tfmi.MODEL_IDENTIFIER}.so"


def test_fmpy_validation_reports_no_problem(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


# ---------------------------------------------------------------- FMI 2.0


def test_value_references_unique_contiguous_and_named(xml2_root):
    svs = list(xml2_root.find("ModelVariables").iter("ScalarVariable"))
    refs = [int(sv.get("valueReference")) for sv in svs]
    assert sorted(refs) == list(range(len(svs)))  # unique and contiguous from 0
    names = [sv.get("name") for sv in svs]
    assert len(set(names)) == len(names)
    expected = (
        [f"q_dot[{i}]" for i in range(9)]
        + [f"p[{i}]" for i in range(3)]
        + [f"psi[{i}]" for i in range(6)]
        + [f"q[{i}]" for i in range(9)]
        + [f"der(q[{i}])" for i in range(9)]
        + [f"S[{i}]" for i in range(3)]
        + ["d"]
        + [f"gamma[{i}]" for i in range(9)]
        + ["theta_max"]
        + [f"psi_s[{i}]" for i in range(6)]
    )
    assert names == expected
    by = {sv.get("name"): sv for sv in svs}
    assert {by[n].get("causality") for n in tfmi.INPUT_NAMES} == {"input"}
    assert {by[n].get("causality") for n in tfmi.OUTPUT_NAMES} == {"output"}
    assert {by[n].get("causality") for n in tfmi.PARAMETER_NAMES} == {"parameter"}
    assert {by[n].get("variability") for n in tfmi.PARAMETER_NAMES} == {"fixed"}


def test_fmi2_model_structure_is_consistent(xml2_root):
    svs = list(xml2_root.find("ModelVariables").iter("ScalarVariable"))
    index = {sv.get("name"): i + 1 for i, sv in enumerate(svs)}  # FMI indices are 1-based
    var = {i + 1: sv for i, sv in enumerate(svs)}
    ms = xml2_root.find("ModelStructure")

    def unknowns(tag):
        return [
            (int(u.get("index")), [int(x) for x in u.get("dependencies", "").split()])
            for u in ms.find(tag).iter("Unknown")
        ]

    # each der(q[i]) is the derivative of q[i]
    states = set()
    for i in range(9):
        der = var[index[f"der(q[{i}])"]]
        assert int(der.find("Real").get("derivative")) == index[f"q[{i}]"]
        states.add(index[f"q[{i}]"])
    inputs = {index[n] for n in tfmi.INPUT_NAMES}

    derivs = unknowns("Derivatives")
    assert [u for u, _ in derivs] == [index[f"der(q[{i}])"] for i in range(9)]
    for i, (_, deps) in enumerate(derivs):
        assert deps == [index[f"q_dot[{i}]"]]  # derivatives depend on inputs only

    outs = unknowns("Outputs")
    assert [u for u, _ in outs] == [
        i for i, sv in var.items() if sv.get("causality") == "output"
    ]  # every output once, in index order
    for _, deps in outs:
        assert deps and set(deps) <= states  # no direct feedthrough from the inputs
    assert set(dict(outs)[index["p[0]"]]) == states
    assert dict(outs)[index["psi[0]"]] == [index[f"q[{j}]"] for j in range(3)]
    assert dict(outs)[index["q[4]"]] == [index["q[4]"]]

    init = unknowns("InitialUnknowns")
    expected = sorted(
        i
        for i, sv in var.items()
        if sv.get("initial") in ("approx", "calculated")
        and (sv.get("causality") == "output" or i in states or sv.find("Real").get("derivative"))
    )
    assert [u for u, _ in init] == expected  # the required set, ordered by index
    knowns = inputs | {i for i, sv in var.items() if sv.get("initial") == "exact"}
    for _, deps in init:
        assert set(deps) <= knowns and deps == sorted(deps)
    assert dict(init)[index["der(q[2])"]] == [index["q_dot[2]"]]
    assert index["psi_s[0]"] in dict(init)[index["q[0]"]]


def test_fmi2_interfaces_and_sources_declared(fmu2_path, xml2_root):
    with zipfile.ZipFile(fmu2_path) as zf:
        names = set(zf.namelist())
    assert f"binaries/linux64/{tfmi.MODEL_IDENTIFIER}.so" in names
    for tag in ("ModelExchange", "CoSimulation"):
        el = xml2_root.find(tag)
        assert el is not None and el.get("modelIdentifier") == tfmi.MODEL_IDENTIFIER
        files = [f.get("name") for f in el.find("SourceFiles").iter("File")]
        assert files and all(f"sources/{f}" in names for f in files)
    assert xml2_root.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "true"


# ---------------------------------------------------------------- FMI 3.0


def test_fmi3_archive_build_description_and_sources(fmu3_path):
    with zipfile.ZipFile(fmu3_path) as zf:
        names = set(zf.namelist())
    assert BINARY3 in names and not any(n.startswith("binaries/linux64") for n in names)
    md = fmpy.read_model_description(str(fmu3_path))  # also validates buildDescription.xml
    assert md.fmiVersion == "3.0"
    (config,) = md.buildConfigurations
    assert config.modelIdentifier == tfmi.MODEL_IDENTIFIER
    files = config.sourceFileSets[0].sourceFiles
    assert files == ["fmi3.c"]  # the FMI 3 glue, the one translation unit: it includes model.c
    for f in files + ["model.c", "model.h", "kinematics.c", "fp_exact.h", "tdcr_config.h"]:
        assert f"sources/{f}" in names
    assert not any("fmi2" in n for n in names)
    with zipfile.ZipFile(fmu3_path) as zf:
        assert zf.read("sources/model.c") == (FMU_SOURCE_DIR / "model.c").read_bytes()
        config_h = zf.read("sources/tdcr_config.h").decode()
    assert f'#define TDCR_GUID "{md.guid}"' in config_h  # the FMI 3 instantiationToken


def test_fmi3_variables_are_the_fmi2_layout_plus_time(xml3_root, variables3):
    """Same names, value references, causalities and start values as FMI 2, all Float64."""
    fmi2 = ET.fromstring(tfmi.render_model_description())
    expected = {}
    for sv in fmi2.find("ModelVariables").iter("ScalarVariable"):
        real = sv.find("Real")
        expected[sv.get("name")] = (
            int(sv.get("valueReference")),
            sv.get("causality"),
            sv.get("variability"),
            sv.get("initial"),
            real.get("start"),
            real.get("unit"),
        )
    elements = list(xml3_root.find("ModelVariables"))
    assert {e.tag for e in elements} == {"Float64"}
    refs = [int(e.get("valueReference")) for e in elements]
    assert sorted(refs) == list(range(len(elements)))  # unique, contiguous from 0
    names = [e.get("name") for e in elements]
    assert len(set(names)) == len(names)
    assert names[0] == "time" and set(names[1:]) == set(expected)
    got = {
        n: (
            int(v.get("valueReference")),
            v.get("causality"),
            v.get("variability"),
            v.get("initial"),
            v.get("start"),
            v.get("unit"),
        )
        for n, v in variables3.items()
        if n != "time"
    }
    assert got == expected
    t = variables3["time"]
    assert int(t.get("valueReference")) == tfmi.TIME_VALUE_REFERENCE == len(expected)
    assert t.get("causality") == "independent" and t.get("start") is None


def test_fmi3_model_structure_is_consistent(xml3_root, variables3, vrs3):
    vrs = vrs3
    by_vr = {int(v.get("valueReference")): v for v in variables3.values()}
    ms = xml3_root.find("ModelStructure")

    def unknowns(tag):
        return [
            (
                int(u.get("valueReference")),
                [int(x) for x in u.get("dependencies", "").split()],
                u.get("dependenciesKind", "").split(),
            )
            for u in ms.findall(tag)
        ]

    states = [vrs[f"q[{i}]"] for i in range(9)]
    inputs = [vrs[n] for n in tfmi.INPUT_NAMES]

    # every der(q[i]) is the derivative of q[i] and depends on q_dot[i] alone
    derivs = unknowns("ContinuousStateDerivative")
    assert [u for u, _, _ in derivs] == [vrs[f"der(q[{i}])"] for i in range(9)]
    for i, (u, deps, kinds) in enumerate(derivs):
        assert int(by_vr[u].get("derivative")) == states[i]
        assert deps == [inputs[i]] and kinds == ["constant"]

    # every output once, in value-reference order; outputs depend on the states only
    outs = unknowns("Output")
    output_vrs = sorted(vr for vr, v in by_vr.items() if v.get("causality") == "output")
    assert [u for u, _, _ in outs] == output_vrs
    for _, deps, kinds in outs:
        assert deps and set(deps) <= set(states) and len(kinds) == len(deps)
    out = {u: deps for u, deps, _ in outs}
    assert out[vrs["p[0]"]] == states
    assert out[vrs["psi[1]"]] == states[:3]  # segment 1 from its own tendons
    assert out[vrs["psi[5]"]] == states
    assert out[vrs["q[4]"]] == [vrs["q[4]"]]

    # initial unknowns: the outputs (states included) and the derivatives, from the knowns
    init = unknowns("InitialUnknown")
    assert [u for u, _, _ in init] == output_vrs + [vrs[f"der(q[{i}])"] for i in range(9)]
    knowns = set(inputs) | {tfmi.TIME_VALUE_REFERENCE}
    knowns |= {vr for vr, v in by_vr.items() if v.get("initial") == "exact"}
    for _, deps, kinds in init:
        assert set(deps) <= knowns and deps == sorted(deps)
        assert set(kinds) <= {"dependent", "constant"}  # the kinds FMI 3 allows there
    first = {u: deps for u, deps, _ in init}
    assert vrs["psi_s[0]"] in first[vrs["q[0]"]]
    assert first[vrs["der(q[2])"]] == [vrs["q_dot[2]"]]


# ------------------------------------------------ start values and header


def test_parameter_start_values_are_the_robot(fmu_path, robot):
    md = fmpy.read_model_description(str(fmu_path))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert [start[f"S[{k}]"] for k in range(3)] == list(robot.segment_lengths)
    assert start["d"] == robot.d and start["theta_max"] == robot.theta_max
    assert [start[f"gamma[{i}]"] for i in range(9)] == robot.gamma.ravel().tolist()
    assert all(start[f"psi_s[{i}]"] == 0.0 for i in range(6))


def test_committed_config_header_is_current():
    committed = (FMU_SOURCE_DIR / CONFIG_HEADER).read_text()
    assert committed == tfmi.render_config_header(Robot()), (
        "fmu/tdcr_config.h is stale: run "
        "python -c 'from tdcr_sys.fmi import write_default_config; write_default_config()'"
    )
