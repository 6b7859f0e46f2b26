"""The FK plant as an FMI 3.0 FMU (SPEC sections 6 and 10): build, validation,
model description, FMPy ME/CS against the Python plant, the binary's exports,
rebuild from sources, bad use.

The FMU is built once per module in a temporary folder; everything is
skipped (cleanly, with the reason) only when gcc is absent.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tdcr_sys import Robot
from tdcr_sys import fmu as tfmu

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi3 import (  # noqa: E402
    FMU3Model,
    FMU3ScheduledExecution,
    FMU3Slave,
    fmi3Error,
    fmi3Float64,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
)
from fmpy.validation import validate_fmu  # noqa: E402
from fmu_support import (  # noqa: E402  (tests/ is on sys.path under pytest)
    DT,
    check_failed_instantiation,
    configurations,
    fmpy_outputs,
    held_signal,
    input_sequence,
    reference_plant,
    step_times,
)

TOL = 1e-9  # mm (and rad for psi): FMU vs Python to round-off
BINARY = f"binaries/x86_64-linux/{tfmu.MODEL_IDENTIFIER}.so"


# ------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory) -> Path:
    return tfmu.build_fmu(tmp_path_factory.mktemp("fmu3") / "tdcr_plant.fmu", fmi_version="3.0")


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot()


@pytest.fixture(scope="module")
def xml_root(fmu_path) -> ET.Element:
    with zipfile.ZipFile(fmu_path) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


@pytest.fixture(scope="module")
def variables(xml_root) -> dict[str, ET.Element]:
    return {v.get("name"): v for v in xml_root.find("ModelVariables")}


@pytest.fixture(scope="module")
def vrs(variables) -> dict[str, int]:
    return {name: int(v.get("valueReference")) for name, v in variables.items()}


@pytest.fixture(scope="module")
def unzipped(fmu_path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("unzip3")
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(out)
    return out


class Logged:
    """An FMI 3 logMessage callback that keeps (status, message)."""

    def __init__(self):
        self.messages: list[tuple[int, str]] = []
        self.log = tfmu._collecting_log_message(self.messages)

    def last_error(self) -> str:
        errors = [m for s, m in self.messages if s == fmi3Error]
        return errors[-1] if errors else ""


def open_instance(unzipped, kind, logged=None, logging_on=True, token=None, **kwargs):
    md = fmpy.read_model_description(str(unzipped))
    iface = md.coSimulation if kind is FMU3Slave else md.modelExchange
    inst = kind(
        guid=token or md.guid,
        unzipDirectory=str(unzipped),
        modelIdentifier=iface.modelIdentifier,
        instanceName="t",
    )
    inst.instantiate(loggingOn=logging_on, logMessage=logged.log if logged else None, **kwargs)
    return inst


# ---------------------------------------------------- model description


def test_fmpy_validation_reports_no_problem(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_archive_build_description_and_sources(fmu_path):
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
    assert BINARY in names and not any(n.startswith("binaries/linux64") for n in names)
    md = fmpy.read_model_description(str(fmu_path))  # also validates buildDescription.xml
    assert md.fmiVersion == "3.0"
    (config,) = md.buildConfigurations
    assert config.modelIdentifier == tfmu.MODEL_IDENTIFIER
    files = config.sourceFileSets[0].sourceFiles
    assert files == ["model.c", "fmi3.c"]  # the FMI 2 FMU's model.c, FMI 3 glue
    for f in files + ["model.h", "tdcr_config.h", "fmi3Functions.h", "fmi3PlatformTypes.h"]:
        assert f"sources/{f}" in names
    assert not any("fmi2" in n for n in names)
    with zipfile.ZipFile(fmu_path) as zf:
        assert zf.read("sources/model.c") == (tfmu.FMU_SOURCE_DIR / "model.c").read_bytes()
        config_h = zf.read("sources/tdcr_config.h").decode()
    assert f'#define TDCR_GUID "{md.guid}"' in config_h  # the FMI 3 instantiationToken


def test_variables_are_the_fmi2_layout_plus_time(xml_root, variables):
    """Same names, value references, causalities and start values as FMI 2, all Float64."""
    fmi2 = ET.fromstring(tfmu.render_model_description())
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
    elements = list(xml_root.find("ModelVariables"))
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
        for n, v in variables.items()
        if n != "time"
    }
    assert got == expected
    t = variables["time"]
    assert int(t.get("valueReference")) == tfmu.TIME_VALUE_REFERENCE == len(expected)
    assert t.get("causality") == "independent" and t.get("start") is None


def test_model_structure_is_consistent(xml_root, variables, vrs):
    by_vr = {int(v.get("valueReference")): v for v in variables.values()}
    ms = xml_root.find("ModelStructure")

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
    inputs = [vrs[n] for n in tfmu.INPUT_NAMES]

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
    knowns = set(inputs) | {tfmu.TIME_VALUE_REFERENCE}
    knowns |= {vr for vr, v in by_vr.items() if v.get("initial") == "exact"}
    for _, deps, kinds in init:
        assert set(deps) <= knowns and deps == sorted(deps)
        assert set(kinds) <= {"dependent", "constant"}  # the kinds FMI 3 allows there
    first = {u: deps for u, deps, _ in init}
    assert vrs["psi_s[0]"] in first[vrs["q[0]"]]
    assert first[vrs["der(q[2])"]] == [vrs["q_dot[2]"]]


def test_parameter_start_values_and_custom_robot(fmu_path, robot, tmp_path):
    md = fmpy.read_model_description(str(fmu_path))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert [start[f"S[{k}]"] for k in range(3)] == list(robot.segment_lengths)
    assert [start[f"gamma[{i}]"] for i in range(9)] == robot.gamma.ravel().tolist()
    other = Robot(segment_lengths=(40.0, 55.0, 65.0), d=3.5, theta_max=2.5)
    path = tfmu.build_fmu(tmp_path / "other.fmu", robot=other, fmi_version="3.0")
    md2 = fmpy.read_model_description(str(path))
    start = {v.name: float(v.start) for v in md2.modelVariables if v.start is not None}
    assert [start[f"S[{k}]"] for k in range(3)] == [40.0, 55.0, 65.0] and start["d"] == 3.5
    assert md2.guid != md.guid
    psi_s = configurations()[2]
    q_dots = input_sequence(np.random.default_rng(11), n=10)
    with tfmu.FmuPlant(path, dt=DT) as plant:
        assert plant.fmi3
        got = [plant.reset(psi_s=psi_s)] + [plant.step(u) for u in q_dots]
    ref = reference_plant(other, psi_s, q_dots, step_times(10))
    assert np.max(np.abs(np.array(got) - ref)) <= TOL


def test_fmu_plant_failing_instantiation_says_why_and_leaves_no_files(
    fmu_path, tmp_path, monkeypatch
):
    message = "fmi3InstantiateCoSimulation: missing instance name"
    check_failed_instantiation(fmu_path, tmp_path, monkeypatch, message)


# ------------------------------------------------------- FMPy: CS and ME


@pytest.mark.parametrize("case", range(len(configurations())))
def test_fmpy_cs_equals_python_reference(fmu_path, robot, case):
    psi_s = configurations()[case]
    q_dots = input_sequence(np.random.default_rng(case))
    times = step_times()
    res = fmpy.simulate_fmu(
        str(fmu_path),
        fmi_type="CoSimulation",
        start_values={f"psi_s[{i}]": float(x) for i, x in enumerate(psi_s)},
        stop_time=times[-1],
        output_interval=DT,
        input=held_signal(q_dots, times),
        output=list(tfmu.OUTPUT_NAMES),
    )
    assert np.array_equal(res["time"], times)
    got = fmpy_outputs(res)
    ref = reference_plant(robot, psi_s, q_dots, times)
    assert np.max(np.abs(got - ref)) <= TOL
    if case == 0:  # the straight start (theta = 0) exactly, phi (undefined there) included
        assert np.array_equal(got[:4], ref[:4])
        assert np.all(got[:4, 3:9] == 0.0)


def test_fmpy_me_equals_python_reference(fmu_path, robot):
    psi_s = configurations()[1]
    q_dot = np.array([-2.0, 1.0, 1.0, 0.5, -1.0, 0.5, 1.5, 0.0, -1.5])
    signal = held_signal(np.array([q_dot, q_dot]), np.array([0.0, 0.02, 0.04]))
    kwargs = dict(
        fmi_type="ModelExchange",
        start_values={f"psi_s[{i}]": float(x) for i, x in enumerate(psi_s)},
        stop_time=0.04,
        output_interval=DT,
        input=signal,
        output=list(tfmu.OUTPUT_NAMES),
    )
    euler = fmpy.simulate_fmu(str(fmu_path), solver="Euler", step_size=DT, **kwargs)
    assert euler["time"][-1] == 0.04
    ref = reference_plant(robot, psi_s, np.tile(q_dot, (len(euler) - 1, 1)), euler["time"])
    assert np.max(np.abs(fmpy_outputs(euler) - ref)) <= TOL
    cvode = fmpy.simulate_fmu(str(fmu_path), **kwargs)  # variable step: exact for dq/dt = const
    ref = reference_plant(robot, psi_s, np.tile(q_dot, (len(cvode) - 1, 1)), cvode["time"])
    assert np.max(np.abs(fmpy_outputs(cvode) - ref)) <= 1e-6


def test_me_point_by_point(unzipped, robot, vrs):
    """States and inputs through the ME interface: derivatives exact, outputs the Python ones."""
    model = open_instance(unzipped, FMU3Model)
    try:
        assert model.getNumberOfContinuousStates() == 9
        assert model.getNumberOfEventIndicators() == 0
        model.enterInitializationMode(startTime=0.0)
        model.exitInitializationMode()
        assert model.updateDiscreteStates()[:5] == (False, False, False, False, False)
        model.enterContinuousTimeMode()
        nominals = (fmi3Float64 * 9)()
        model.getNominalsOfContinuousStates(nominals, 9)
        assert list(nominals) == [1.0] * 9
        rng = np.random.default_rng(7)
        out_vrs = [vrs[n] for n in tfmu.OUTPUT_NAMES]
        der_vrs = [vrs[f"der(q[{i}])"] for i in range(9)]
        in_vrs = [vrs[n] for n in tfmu.INPUT_NAMES]
        for n, psi in enumerate(configurations() * 4):
            q = robot.tendon_lengths(psi) + (rng.uniform(-3, 3, 9) if n % 2 else 0.0)
            u = rng.uniform(-5, 5, 9)
            model.setTime(0.1 * n)
            model.setContinuousStates((fmi3Float64 * 9)(*q), 9)
            model.setFloat64(in_vrs, u.tolist())
            dx = (fmi3Float64 * 9)()
            model.getContinuousStateDerivatives(dx, 9)
            assert list(dx) == u.tolist()  # dq/dt = q_dot, exactly
            assert model.getFloat64(der_vrs) == u.tolist()
            x = (fmi3Float64 * 9)()
            model.getContinuousStates(x, 9)
            assert list(x) == q.tolist()
            assert model.getFloat64([tfmu.TIME_VALUE_REFERENCE]) == [0.1 * n]
            got = np.array(model.getFloat64(out_vrs))
            assert np.max(np.abs(got - tfmu.reference_outputs(robot, q))) <= TOL
        model.enterEventMode()
        model.terminate()
        assert model.getFloat64([vrs["q[0]"]]) == [x[0]]  # readable when terminated
    finally:
        model.freeInstance()


def test_fmi3_and_fmi2_fmus_agree_bit_for_bit(fmu_path, robot, tmp_path):
    """One model.c: the FMI 3 and FMI 2 FMUs give identical outputs; the loop runs on FMI 3."""
    fmu2 = tfmu.build_fmu(tmp_path / "fmi2.fmu")
    psi_s = configurations()[1]
    q_dots = input_sequence(np.random.default_rng(99))
    rows = []
    for path in (fmu_path, fmu2):
        with tfmu.FmuPlant(path, dt=DT) as plant:
            rows.append(np.array([plant.reset(psi_s=psi_s)] + [plant.step(u) for u in q_dots]))
    assert np.array_equal(rows[0], rows[1])
    assert np.max(np.abs(rows[0] - reference_plant(robot, psi_s, q_dots, step_times()))) <= TOL

    from tdcr_sys.simulate import simulate

    co = simulate("circle", "none", duration=0.3, plant=tfmu.fmu_plant_block(fmu_path, DT))
    ref = simulate("circle", "none", duration=0.3)
    assert np.abs(co.outputs["p"] - ref.outputs["p"]).max() <= 1e-9


def test_check_fmu_and_cli(tmp_path, capsys):
    from tdcr_sys.cli import main

    out = tmp_path / "cli" / "plant3.fmu"
    assert main(["fmu", "build", "--out", str(out), "--fmi-version", "3.0"]) == 0
    assert str(out) in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert 'fmiVersion="3.0"' in zf.read("modelDescription.xml").decode()
    assert main(["fmu", "check", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["problems"] == []
    assert set(report["modes"]) == {"ModelExchange", "CoSimulation"}
    assert all(m["max_error"] <= TOL for m in report["modes"].values())
    with pytest.raises(SystemExit) as info:  # argparse: a choice outside 2.0, 3.0
        main(["fmu", "build", "--out", str(tmp_path / "x.fmu"), "--fmi-version", "1.0"])
    assert info.value.code == 2 and "--fmi-version" in capsys.readouterr().err
    with pytest.raises(tfmu.FmuBuildError, match="fmi_version"):
        tfmu.build_fmu(tmp_path / "y.fmu", fmi_version=3.0)
    assert not (tmp_path / "y.fmu").exists()


# ------------------------------------------------- independent importers

ECOS_SCRIPT = """
import json, sys
from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

fmu, case = sys.argv[1], json.load(open(sys.argv[2]))
EcosLib.set_log_level("warn")
ss = EcosSimulationStructure()
ss.add_model("plant", fmu)
ss.add_parameter_set("init", {f"plant::psi_s[{i}]": x for i, x in enumerate(case["psi_s"])})
sim = EcosSimulation(structure=ss, step_size=case["dt"])
assert sim.init(parameter_set="init")
rows = []
for u in case["q_dot"]:
    for i, x in enumerate(u):
        sim.set_real(f"plant::q_dot[{i}]", x)
    sim.step()
    rows.append([sim.get_real("plant::" + n) for n in case["outputs"]])
sim.terminate()
print(json.dumps(rows))
"""


def _tbb_library_dir() -> Path | None:
    """Folder of libtbb.so.12 from the ``tbb`` wheel (it installs into <prefix>/lib)."""
    try:
        files = importlib.metadata.files("tbb") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == "libtbb.so.12":
            return Path(f.locate()).resolve().parent
    return None


def test_ecos_steps_like_fmpy(fmu_path, tmp_path):
    """Ecos (fmi4c inside, an importer independent of FMPy) runs the FMI 3 FMU alike."""
    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy is not installed (pip install -e '.[test]')")
    tbb = _tbb_library_dir()
    if tbb is None:
        pytest.skip("the tbb wheel (libtbb.so.12, needed by ecospy) is not installed")
    psi_s = configurations()[1]
    q_dots = input_sequence(np.random.default_rng(99), n=20)
    case = tmp_path / "case.json"
    case.write_text(
        json.dumps(
            {
                "psi_s": psi_s.tolist(),
                "q_dot": q_dots.tolist(),
                "dt": DT,
                "outputs": list(tfmu.OUTPUT_NAMES),
            }
        )
    )
    script = tmp_path / "ecos_importer.py"
    script.write_text(ECOS_SCRIPT)
    # libecosc.so needs libtbb.so.12 from outside the loader's path: set at process start
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = os.pathsep.join(
        p for p in (str(tbb), env.get("LD_LIBRARY_PATH", "")) if p
    )
    proc = subprocess.run(
        [sys.executable, str(script), str(fmu_path), str(case)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = np.array(json.loads(proc.stdout.strip().splitlines()[-1]))
    with tfmu.FmuPlant(fmu_path, dt=DT) as plant:
        plant.reset(psi_s=psi_s)
        expected = np.array([plant.step(u) for u in q_dots])
    assert rows.shape == expected.shape
    assert np.max(np.abs(rows - expected)) <= TOL


def test_fmu_manipulation_toolbox_checker(fmu_path):
    if importlib.util.find_spec("fmu_manipulation_toolbox") is None:
        pytest.skip("fmu-manipulation-toolbox is not installed (pip install -e '.[test]')")
    code = "from fmu_manipulation_toolbox.cli.fmutool import fmutool; fmutool()"
    proc = subprocess.run(
        [sys.executable, "-c", code, "-input", str(fmu_path), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert "compliant with FMI-3.0" in log and "No semantic error" in log
    assert "ERROR" not in log


# --------------------------------------------------------------- binary


def _fmi3_function_names() -> set[str]:
    header = (tfmu.FMU_SOURCE_DIR / "fmi3Functions.h").read_text()
    names = set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+)\s*;", header))
    assert len(names) == 75  # the complete FMI 3.0 API
    return names


def test_binary_exports_exactly_the_fmi3_api(unzipped):
    if shutil.which("nm") is None:
        pytest.skip("nm (binutils) is not installed")
    out = subprocess.run(
        ["nm", "-D", "--defined-only", str(unzipped / BINARY)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert {line.split()[-1] for line in out.splitlines() if line.strip()} == (
        _fmi3_function_names()
    )


def test_binary_links_libm_and_loads_now(unzipped):
    if shutil.which("readelf") is None:
        pytest.skip("readelf (binutils) is not installed")
    dyn = subprocess.run(
        ["readelf", "-d", str(unzipped / BINARY)], capture_output=True, text=True, check=True
    ).stdout
    assert "libm.so.6" in re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dyn)
    lib = ctypes.CDLL(str(unzipped / BINARY), mode=os.RTLD_NOW)  # every symbol resolved
    lib.fmi3GetVersion.restype = ctypes.c_char_p
    assert lib.fmi3GetVersion() == b"3.0"


def test_rebuild_from_the_listed_sources(fmu_path, tmp_path):
    """Only what is inside the FMU: the sources buildDescription.xml lists, compiled anew."""
    folder = tmp_path / "x"
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(folder)
    old = (folder / BINARY).read_bytes()
    shutil.rmtree(folder / "binaries")
    md = fmpy.read_model_description(str(folder))
    files = tuple(md.buildConfigurations[0].sourceFileSets[0].sourceFiles)
    tfmu.compile_sources(folder / "sources", folder / BINARY, source_files=files)
    assert (folder / BINARY).read_bytes() == old  # the same compiler and flags: the same .so


def test_rebuild_with_fmpy_cmake(fmu_path, tmp_path, monkeypatch):
    """FMPy's own builder (CMake), from buildDescription.xml alone, gives the same outputs."""
    from fmpy.build import build_platform_binary

    # the cmake wheel that fmpy depends on installs next to this interpreter
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    if shutil.which("cmake", path=path) is None:
        pytest.skip("cmake is not installed (fmpy's build helper needs it)")
    monkeypatch.setenv("PATH", path)
    folder = tmp_path / "y"
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(folder)
    shutil.rmtree(folder / "binaries")
    build_dir = tmp_path / "cmake_build"
    build_dir.mkdir()
    build_platform_binary(folder.resolve(), build_dir=build_dir)
    assert (folder / BINARY).is_file()
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(folder).as_posix())
    psi_s = configurations()[1]
    q_dots = input_sequence(np.random.default_rng(5), n=20)
    rows = []
    for path in (fmu_path, rebuilt):
        with tfmu.FmuPlant(path, dt=DT) as plant:
            rows.append(np.array([plant.reset(psi_s=psi_s)] + [plant.step(u) for u in q_dots]))
    assert np.array_equal(rows[0], rows[1])


# --------------------------------------------------------------- bad use


@pytest.fixture
def slave(unzipped):
    """A CoSimulation instance with error logging, in Initialization Mode."""
    logged = Logged()
    s = open_instance(unzipped, FMU3Slave, logged)
    s.logged = logged
    s.enterInitializationMode(startTime=0.0)
    yield s
    s.freeInstance()


def _raises_error(call, logged: Logged, match: str):
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == fmi3Error
    assert re.search(match, logged.last_error()), logged.messages


def _assert_terminated(s):
    """After fmi3Error the FMU is in Terminated (FMI 3.0, 2.3): no more steps, reset helps."""
    _raises_error(lambda: s.doStep(0.0, 1e-3), s.logged, "not allowed in state Terminated")
    s.reset()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)


def test_non_finite_inputs_are_errors_and_change_nothing(slave, vrs):
    slave.exitInitializationMode()
    q_vrs = [vrs[f"q[{i}]"] for i in range(9)]
    before = slave.getFloat64(q_vrs)
    for bad in (math.nan, math.inf, -math.inf):
        _raises_error(
            lambda bad=bad: slave.setFloat64([vrs["q_dot[0]"], vrs["q_dot[1]"]], [1.0, bad]),
            slave.logged,
            "non-finite",
        )
        assert slave.getFloat64([vrs["q_dot[0]"]]) == [0.0]  # rejected as a whole
        assert slave.getFloat64(q_vrs) == before
        _assert_terminated(slave)


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_bad_communication_steps_are_errors(slave, vrs, h):
    slave.exitInitializationMode()
    _raises_error(lambda: slave.doStep(0.0, h), slave.logged, "communicationStepSize")
    assert slave.getFloat64([vrs["q[0]"]]) == [50.0]
    _assert_terminated(slave)


def test_steps_past_stop_time_and_non_finite_time_are_errors(unzipped, vrs):
    logged = Logged()
    s = open_instance(unzipped, FMU3Slave, logged)
    s.logged = logged
    try:
        s.enterInitializationMode(startTime=0.0, stopTime=0.002)
        s.exitInitializationMode()
        s.setFloat64([vrs["q_dot[0]"]], [2.0])
        assert s.doStep(0.0, 0.001) == (False, False, False, 0.001)
        s.doStep(0.001, 0.001)  # up to stopTime is fine
        _raises_error(lambda: s.doStep(0.002, 0.001), logged, "stopTime")
        assert s.getFloat64([vrs["q[0]"]]) == [50.0 + 0.001 * 2.0 + 0.001 * 2.0]
        s.reset()
        _raises_error(lambda: s.enterInitializationMode(startTime=math.nan), logged, "finite")
        s.reset()
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        _raises_error(lambda: s.doStep(math.nan, 1e-3), logged, "non-finite")
    finally:
        s.freeInstance()


def test_parameters_are_fixed_after_initialization(slave, vrs):
    slave.setFloat64([vrs["psi_s[0]"]], [0.4])  # allowed during initialization
    slave.exitInitializationMode()
    assert slave.getFloat64([vrs["psi[0]"], vrs["d"]]) == pytest.approx([0.4, 4.0], abs=1e-12)
    _raises_error(lambda: slave.setFloat64([vrs["d"]], [5.0]), slave.logged, "fixed parameter")
    assert slave.getFloat64([vrs["d"]]) == [4.0]
    _assert_terminated(slave)


def test_outputs_states_and_time_cannot_be_set(slave, vrs):
    for name in ("p[0]", "psi[3]", "q[2]", "der(q[1])"):
        _raises_error(
            lambda n=name: slave.setFloat64([vrs[n]], [1.0]), slave.logged, "cannot be set"
        )
        slave.reset()
    _raises_error(
        lambda: slave.setFloat64([tfmu.TIME_VALUE_REFERENCE], [1.0]),
        slave.logged,
        "independent variable",
    )


def test_unknown_value_references_are_errors(slave, vrs):
    slave.exitInitializationMode()
    bad = tfmu.TIME_VALUE_REFERENCE + 1
    _raises_error(lambda: slave.getFloat64([bad]), slave.logged, f"unknown value reference {bad}")
    slave.reset()
    _raises_error(lambda: slave.setFloat64([1000], [0.0]), slave.logged, "unknown value reference")
    slave.reset()
    _raises_error(lambda: slave.getInt32([0]), slave.logged, "only Float64")
    slave.reset()
    _raises_error(lambda: slave.setBoolean([0], [True]), slave.logged, "only Float64")
    slave.reset()
    # one value per value reference: all variables are scalars
    values = (fmi3Float64 * 2)()
    vr = (ctypes.c_uint * 1)(vrs["p[0]"])
    _raises_error(
        lambda: slave.fmi3GetFloat64(slave.component, vr, 1, values, 2), slave.logged, "nValues"
    )


def test_invalid_parameters_fail_initialization(slave, vrs):
    slave.setFloat64([vrs["d"]], [-1.0])
    _raises_error(slave.exitInitializationMode, slave.logged, "d must be > 0")
    slave.reset()  # Terminated: start over, the parameters are the start values again
    assert slave.getFloat64([vrs["d"]]) == [4.0]
    slave.setFloat64([vrs["gamma[1]"]], [2.0 * math.pi])  # the same hole as gamma[0] = 0
    slave.enterInitializationMode(startTime=0.0)
    _raises_error(slave.exitInitializationMode, slave.logged, "coincide")


def test_unsupported_capabilities_are_errors(unzipped, slave, vrs):
    slave.exitInitializationMode()
    calls = [
        (slave.getFMUState, "canGetAndSetFMUState"),
        (lambda: slave.getDirectionalDerivative([9], [18], [1.0]), "DirectionalDerivatives"),
        (lambda: slave.getAdjointDerivative([9], [18], [1.0]), "AdjointDerivatives"),
        (lambda: slave.getOutputDerivatives([vrs["p[0]"]], [1]), "maxOutputDerivativeOrder"),
        (slave.enterConfigurationMode, "structural parameters"),
        (slave.enterEventMode, "hasEventMode"),
        (slave.enterStepMode, "hasEventMode"),
        (lambda: slave.getClock([0]), "no clocks"),
        (
            lambda: slave.fmi3GetNumberOfVariableDependencies(
                slave.component, 9, ctypes.byref(ctypes.c_size_t())
            ),
            "providesPerElementDependencies",
        ),
        (lambda: slave.fmi3ActivateModelPartition(slave.component, 0, 0.0), "Scheduled"),
        (lambda: slave.fmi3EvaluateDiscreteStates(slave.component), "EvaluateDiscreteStates"),
        (lambda: slave.fmi3GetContinuousStates(slave.component, None, 9), "Model Exchange"),
    ]
    for call, match in calls:
        _raises_error(call, slave.logged, match)
        slave.reset()
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
    for kwargs, match in (({"eventModeUsed": True}, "hasEventMode"), ({}, "ScheduledExecution")):
        logged = Logged()
        kind = FMU3Slave if kwargs else FMU3ScheduledExecution
        with pytest.raises(Exception, match="instantiate"):
            open_instance(unzipped, kind, logged, **kwargs)
        assert match in logged.last_error()


def test_calls_out_of_order_are_errors(unzipped, vrs):
    logged = Logged()
    s = open_instance(unzipped, FMU3Slave, logged)
    s.logged = logged
    try:
        assert s.getFloat64([vrs["psi_s[0]"]]) == [0.0]  # start values before initialization
        _raises_error(lambda: s.getFloat64([vrs["p[0]"]]), logged, "no start value")
        s.reset()
        _raises_error(lambda: s.doStep(0.0, 1e-3), logged, "not allowed in state Instantiated")
        s.reset()
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        s.terminate()
        assert s.getFloat64([vrs["p[2]"]]) == [150.0]  # outputs stay readable
        _raises_error(lambda: s.doStep(0.0, 1e-3), logged, "not allowed in state Terminated")
        s.reset()
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        s.doStep(0.0, 1e-3)
    finally:
        s.freeInstance()


def test_me_bad_states_are_errors(unzipped):
    logged = Logged()
    model = open_instance(unzipped, FMU3Model, logged)
    try:
        for n, match in ((9, "non-finite state"), (8, "expected 9")):
            model.reset()
            model.enterInitializationMode(startTime=0.0)
            model.exitInitializationMode()
            model.enterContinuousTimeMode()
            x = (fmi3Float64 * 9)(*([50.0] * 8 + [math.nan]))
            _raises_error(lambda n=n, x=x: model.setContinuousStates(x, n), logged, match)
        model.reset()
        model.enterInitializationMode(startTime=0.0)
        model.exitInitializationMode()
        _raises_error(lambda: model.setTime(math.inf), logged, "non-finite time")
    finally:
        model.freeInstance()


def test_logging_follows_logging_on(unzipped, vrs):
    """loggingOn = false: no messages at all (FMI 3.0), yet the error status."""
    logged = Logged()
    s = open_instance(unzipped, FMU3Slave, logged, logging_on=False)
    try:
        s.enterInitializationMode(startTime=0.0)
        with pytest.raises(FMICallException):
            s.setFloat64([vrs["q_dot[0]"]], [math.nan])
        assert logged.messages == []
        s.setDebugLogging(True, [])  # all categories
        s.reset()
        with pytest.raises(FMICallException):
            s.doStep(0.0, 1e-3)
        assert "not allowed in state Instantiated" in logged.last_error()
        with pytest.raises(FMICallException):
            s.setDebugLogging(True, ["noSuchCategory"])
        assert "unknown log category" in logged.last_error()
    finally:
        s.freeInstance()


def test_null_pointers_and_wrong_token_are_errors_not_crashes(unzipped, slave):
    slave.exitInitializationMode()
    c = slave.component
    with pytest.raises(FMICallException):
        slave.fmi3GetFloat64(c, None, 1, None, 1)
    slave.reset()
    with pytest.raises(FMICallException):
        slave.fmi3SetFloat64(c, None, 2, None, 2)
    slave.reset()
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.fmi3DoStep(c, 0.0, 1e-3, True, None, None, None, None)
    assert "NULL" in slave.logged.last_error()
    with pytest.raises(FMICallException):
        slave.fmi3DoStep(None, 0.0, 1e-3, True, None, None, None, None)  # no instance at all
    assert (
        slave.fmi3InstantiateCoSimulation(
            b"x",
            b"{00000000-0000-0000-0000-000000000000}",
            None,
            False,
            False,
            False,
            False,
            None,
            0,
            None,
            fmi3LogMessageCallback(),  # no logger either
            fmi3IntermediateUpdateCallback(),
        )
        is None
    )
    slave.fmi3FreeInstance(None)
    logged = Logged()
    with pytest.raises(Exception, match="instantiate"):
        open_instance(unzipped, FMU3Slave, logged, token="{00000000-0000-0000-0000-000000000000}")
    assert "instantiationToken" in logged.last_error()
