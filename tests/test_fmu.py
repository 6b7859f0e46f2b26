"""The FK plant FMU (SPEC sections 6 and 10): build, validation, FMPy ME/CS,
two independent importers, the binary's exports, rebuild from sources, bad use.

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
import textwrap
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
from fmpy.fmi2 import (  # noqa: E402
    FMU2Model,
    FMU2Slave,
    fmi2Error,
    fmi2EventInfo,
    fmi2Real,
)
from fmpy.validation import validate_fmu  # noqa: E402
from fmu_support import (  # noqa: E402  (tests/ is on sys.path under pytest)
    DT,
    N_STEPS,
    check_failed_instantiation,
    configurations,
    fmpy_outputs,
    held_signal,
    input_sequence,
    reference_plant,
    step_times,
)

TOL = 1e-9  # mm (and rad for psi): FMU vs Python to round-off


# ------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory) -> Path:
    return tfmu.build_fmu(tmp_path_factory.mktemp("fmu") / "tdcr_plant.fmu")


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot()


@pytest.fixture(scope="module")
def xml_root(fmu_path) -> ET.Element:
    with zipfile.ZipFile(fmu_path) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


@pytest.fixture(scope="module")
def vrs(xml_root) -> dict[str, int]:
    return {
        sv.get("name"): int(sv.get("valueReference"))
        for sv in xml_root.find("ModelVariables").iter("ScalarVariable")
    }


def psi_start_values(psi_s) -> dict[str, float]:
    return {f"psi_s[{i}]": float(x) for i, x in enumerate(psi_s)}


class Logged:
    """FMI callbacks whose log lines are kept (formatted by FMPy's native proxy)."""

    def __init__(self):
        self.messages: list[tuple[int, str]] = []
        self.callbacks, self._keep = tfmu._collecting_callbacks(self.messages)

    def last_error(self) -> str:
        errors = [m for s, m in self.messages if s == fmi2Error]
        return errors[-1] if errors else ""


def open_instance(fmu_path, kind, tmp_path, logged=None):
    md = fmpy.read_model_description(str(fmu_path))
    unzip = fmpy.extract(str(fmu_path), unzipdir=str(tmp_path / f"unzip_{kind.__name__}"))
    ident = (md.coSimulation if kind is FMU2Slave else md.modelExchange).modelIdentifier
    inst = kind(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident, instanceName="t")
    inst.instantiate(callbacks=logged.callbacks if logged else None)
    return inst


# ---------------------------------------------------- model description


def test_fmpy_validation_reports_no_problem(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_value_references_unique_contiguous_and_named(xml_root):
    svs = list(xml_root.find("ModelVariables").iter("ScalarVariable"))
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
    assert {by[n].get("causality") for n in tfmu.INPUT_NAMES} == {"input"}
    assert {by[n].get("causality") for n in tfmu.OUTPUT_NAMES} == {"output"}
    assert {by[n].get("causality") for n in tfmu.PARAMETER_NAMES} == {"parameter"}
    assert {by[n].get("variability") for n in tfmu.PARAMETER_NAMES} == {"fixed"}


def test_model_structure_is_consistent(xml_root):
    svs = list(xml_root.find("ModelVariables").iter("ScalarVariable"))
    index = {sv.get("name"): i + 1 for i, sv in enumerate(svs)}  # FMI indices are 1-based
    var = {i + 1: sv for i, sv in enumerate(svs)}
    ms = xml_root.find("ModelStructure")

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
    inputs = {index[n] for n in tfmu.INPUT_NAMES}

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


def test_interfaces_and_sources_declared(fmu_path, xml_root):
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
    assert f"binaries/linux64/{tfmu.MODEL_IDENTIFIER}.so" in names
    for tag in ("ModelExchange", "CoSimulation"):
        el = xml_root.find(tag)
        assert el is not None and el.get("modelIdentifier") == tfmu.MODEL_IDENTIFIER
        files = [f.get("name") for f in el.find("SourceFiles").iter("File")]
        assert files and all(f"sources/{f}" in names for f in files)
    assert xml_root.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "true"


def test_parameter_start_values_are_the_robot(fmu_path, robot):
    md = fmpy.read_model_description(str(fmu_path))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert [start[f"S[{k}]"] for k in range(3)] == list(robot.segment_lengths)
    assert start["d"] == robot.d and start["theta_max"] == robot.theta_max
    assert [start[f"gamma[{i}]"] for i in range(9)] == robot.gamma.ravel().tolist()
    assert all(start[f"psi_s[{i}]"] == 0.0 for i in range(6))


def test_committed_config_header_is_current():
    committed = (tfmu.FMU_SOURCE_DIR / tfmu.CONFIG_HEADER).read_text()
    assert committed == tfmu.render_config_header(Robot()), (
        "fmu/tdcr_config.h is stale: run "
        "python -c 'from tdcr_sys.fmu import write_default_config; write_default_config()'"
    )


# ------------------------------------------------------- FMPy: CS and ME


@pytest.mark.parametrize("case", range(len(configurations())))
def test_fmpy_cs_equals_python_reference(fmu_path, robot, case):
    psi_s = configurations()[case]
    q_dots = input_sequence(np.random.default_rng(case))
    times = step_times()
    res = fmpy.simulate_fmu(
        str(fmu_path),
        fmi_type="CoSimulation",
        start_values=psi_start_values(psi_s),
        stop_time=times[-1],
        output_interval=DT,
        input=held_signal(q_dots, times),
        output=list(tfmu.OUTPUT_NAMES),
    )
    assert np.array_equal(res["time"], times)
    got = fmpy_outputs(res)
    ref = reference_plant(robot, psi_s, q_dots, times)
    assert np.max(np.abs(got - ref)) <= TOL
    # the straight start is reproduced exactly, phi (undefined there) included
    if case == 0:
        assert np.array_equal(got[:4], ref[:4])


def test_fmpy_me_equals_python_reference(fmu_path, robot):
    psi_s = configurations()[1]
    # FMPy's ME driver updates inputs only at output points: a constant rate
    q_dot = np.array([-2.0, 1.0, 1.0, 0.5, -1.0, 0.5, 1.5, 0.0, -1.5])
    signal = held_signal(np.array([q_dot, q_dot]), np.array([0.0, 0.02, 0.04]))
    times = step_times()
    kwargs = dict(
        fmi_type="ModelExchange",
        start_values=psi_start_values(psi_s),
        stop_time=times[-1],
        output_interval=DT,
        input=signal,
        output=list(tfmu.OUTPUT_NAMES),
    )
    euler = fmpy.simulate_fmu(str(fmu_path), solver="Euler", step_size=DT, **kwargs)
    assert euler["time"][-1] == times[-1]
    ref = reference_plant(robot, psi_s, np.tile(q_dot, (len(euler) - 1, 1)), euler["time"])
    assert np.max(np.abs(fmpy_outputs(euler) - ref)) <= TOL
    cvode = fmpy.simulate_fmu(str(fmu_path), **kwargs)  # variable step: exact for dq/dt = const
    ref = reference_plant(robot, psi_s, np.tile(q_dot, (len(cvode) - 1, 1)), cvode["time"])
    assert np.max(np.abs(fmpy_outputs(cvode) - ref)) <= 1e-6


def test_me_point_by_point(fmu_path, robot, vrs, tmp_path):
    """Set states and inputs through the ME interface; derivatives and outputs match."""
    model = open_instance(fmu_path, FMU2Model, tmp_path)
    try:
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        model.exitInitializationMode()
        info = fmi2EventInfo()
        info.newDiscreteStatesNeeded = 1
        while info.newDiscreteStatesNeeded:
            model.fmi2NewDiscreteStates(model.component, ctypes.byref(info))
        model.enterContinuousTimeMode()
        rng = np.random.default_rng(7)
        out_vrs = [vrs[n] for n in tfmu.OUTPUT_NAMES]
        der_vrs = [vrs[f"der(q[{i}])"] for i in range(9)]
        in_vrs = [vrs[n] for n in tfmu.INPUT_NAMES]
        for n, psi in enumerate(configurations() * 4):
            q = robot.tendon_lengths(psi) + (rng.uniform(-3, 3, 9) if n % 2 else 0.0)
            u = rng.uniform(-5, 5, 9)
            model.setTime(0.1 * n)
            model.setContinuousStates((fmi2Real * 9)(*q), 9)
            model.setReal(in_vrs, u.tolist())
            dx = (fmi2Real * 9)()
            model.getDerivatives(dx, 9)
            assert list(dx) == u.tolist()  # dq/dt = q_dot, exactly
            assert model.getReal(der_vrs) == u.tolist()
            x = (fmi2Real * 9)()
            model.getContinuousStates(x, 9)
            assert list(x) == q.tolist()
            got = np.array(model.getReal(out_vrs))
            assert np.max(np.abs(got - tfmu.reference_outputs(robot, q))) <= TOL
            if n % 2 == 0:  # q is the tendon map of psi: the tip is psi's tip
                assert np.max(np.abs(got[:3] - robot.tip(psi))) <= 1e-9
        model.terminate()
    finally:
        model.freeInstance()


def test_hole_angles_set_at_run_time_use_the_c_inverse(fmu_path, tmp_path):
    """gamma != the built-in values: the C adjugate inverse, checked against Robot."""
    gamma = np.array([[0.1, 2.0, 4.3], [0.9, 2.6, 5.0], [1.5, 3.3, 5.7]])
    other = Robot(hole_angles=gamma)
    psi_s = configurations()[1]
    q_dots = input_sequence(np.random.default_rng(3))
    times = step_times()
    start = psi_start_values(psi_s) | {f"gamma[{i}]": g for i, g in enumerate(gamma.ravel())}
    res = fmpy.simulate_fmu(
        str(fmu_path),
        fmi_type="CoSimulation",
        start_values=start,
        stop_time=times[-1],
        output_interval=DT,
        input=held_signal(q_dots, times),
        output=list(tfmu.OUTPUT_NAMES),
    )
    ref = reference_plant(other, psi_s, q_dots, times)
    assert np.max(np.abs(fmpy_outputs(res) - ref)) <= TOL


def test_custom_robot_becomes_start_values(tmp_path):
    other = Robot(segment_lengths=(40.0, 55.0, 65.0), d=3.5, theta_max=2.5)
    path = tfmu.build_fmu(tmp_path / "other.fmu", robot=other)
    md = fmpy.read_model_description(str(path))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert [start[f"S[{k}]"] for k in range(3)] == [40.0, 55.0, 65.0]
    assert start["d"] == 3.5 and start["theta_max"] == 2.5
    assert md.guid != fmpy.read_model_description(str(tfmu.build_fmu(tmp_path / "d.fmu"))).guid
    psi_s = configurations()[2]
    q_dots = input_sequence(np.random.default_rng(11), n=10)
    times = step_times(10)
    with tfmu.FmuPlant(path, dt=DT) as plant:
        got = [plant.reset(psi_s=psi_s)] + [plant.step(u) for u in q_dots]
    assert np.max(np.abs(np.array(got) - reference_plant(other, psi_s, q_dots, times))) <= TOL


def test_fmu_plant_api(fmu_path, robot):
    psi_s = configurations()[4]
    q_dots = input_sequence(np.random.default_rng(5))
    times = step_times()
    with tfmu.FmuPlant(fmu_path, dt=DT) as plant:
        y0 = plant.reset(psi_s=psi_s)
        assert plant.time == 0.0 and plant.steps == 0
        got = [y0] + [plant.step(u) for u in q_dots]
        assert plant.steps == N_STEPS and plant.time == N_STEPS * DT
        assert np.max(np.abs(np.array(got) - reference_plant(robot, psi_s, q_dots, times))) <= TOL
        named = plant.named_outputs()
        assert list(named) == list(tfmu.OUTPUT_NAMES) and named["q[8]"] == got[-1][17]
        # default reset: the FMU's psi_s start values (straight)
        assert np.array_equal(plant.reset()[9:], robot.tendon_lengths(np.zeros(6)))
        # reset from tendon lengths that are a tendon map
        q0 = robot.tendon_lengths(configurations()[1])
        assert np.max(np.abs(plant.reset(q0=q0)[9:] - q0)) <= 1e-9
        with pytest.raises(ValueError, match="tendon map"):
            plant.reset(q0=q0 + np.r_[1.0, 1.0, 1.0, np.zeros(6)])  # common mode
        with pytest.raises(ValueError):
            plant.step(np.zeros(8))
        with pytest.raises(ValueError, match="non-finite"):  # the FMU's own message
            plant.step(np.r_[np.zeros(8), np.nan])
        with pytest.raises(ValueError, match="psi_s"):
            plant.reset(psi_s=[0.0] * 5)
    with pytest.raises(ValueError, match="closed"):
        plant.outputs()
    with pytest.raises(ValueError, match="dt"):
        tfmu.FmuPlant(fmu_path, dt=0.0)


def _edited_fmu(fmu_path: Path, out: Path, edit) -> Path:
    """A copy of the FMU whose modelDescription.xml went through ``edit`` (binary unchanged)."""
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            dst.writestr(info, data)
    return out


def test_fmu_plant_step_rejects_wrong_shapes(fmu_path):
    with tfmu.FmuPlant(fmu_path, dt=DT) as plant:
        y0 = plant.outputs()
        for bad in (5.0, [5.0], np.ones((1, 9)), np.ones((9, 1))):
            with pytest.raises(ValueError, match="q_dot must be 9 tendon rates"):
                plant.step(bad)  # a scalar or a (1,) array must not be broadcast to all nine
        assert plant.steps == 0 and np.array_equal(plant.outputs(), y0)


def test_fmu_plant_failing_instantiation_says_why_and_leaves_no_files(
    fmu_path, tmp_path, monkeypatch
):
    check_failed_instantiation(fmu_path, tmp_path, monkeypatch, "missing instance name")


def test_files_that_are_no_plant_fmu_are_clear_errors(fmu_path, tmp_path, capsys):
    from tdcr_sys.cli import main

    junk = tmp_path / "junk.fmu"
    junk.write_text("not a zip archive")
    report = tfmu.check_fmu(junk)
    assert not report["ok"] and "zip" in report["problems"][0]
    assert main(["fmu", "check", str(junk)]) == 1  # a failed check, no traceback
    assert "zip" in capsys.readouterr().out
    with pytest.raises(ValueError, match="not a readable FMU"):
        tfmu.FmuPlant(junk)
    # an FMU without the plant parameter d: the missing name, not KeyError('d')
    foreign = _edited_fmu(
        fmu_path, tmp_path / "foreign.fmu", lambda x: x.replace('name="d"', 'name="radius"')
    )
    with pytest.raises(ValueError, match=r"lacks the plant variables \['d'\]"):
        tfmu.FmuPlant(foreign)
    report = tfmu.check_fmu(foreign)
    assert not report["ok"]
    assert any("lacks the plant parameters ['d']" in p for p in report["problems"])


def test_check_fmu_checks_the_initial_state(fmu_path, tmp_path):
    """An FMU that does not start at the tendon map of its psi_s start values fails."""
    # modelDescription.xml says psi_s[0] = 0.5; the binary still starts straight
    lying = _edited_fmu(
        fmu_path,
        tmp_path / "lying.fmu",
        lambda x: re.sub(r'(name="psi_s\[0\]".*?start=")0\.0"', r'\g<1>0.5"', x, flags=re.S),
    )
    md = fmpy.read_model_description(str(lying))
    assert {v.name: v.start for v in md.modelVariables}["psi_s[0]"] == "0.5"
    report = tfmu.check_fmu(lying)
    assert not report["ok"]
    assert all(m["max_error"] > 1.0 for m in report["modes"].values()), report


# ------------------------------------------------- independent importers

IMPORTER_CASE = {
    "psi_s": configurations()[1].tolist(),
    "q_dot": input_sequence(np.random.default_rng(99)).tolist(),
    "dt": DT,
}

LIBCOSIM_SCRIPT = textwrap.dedent(
    """
    import json, sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    fmu, case = sys.argv[1], json.load(open(sys.argv[2]))
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=round(case["dt"] * 1e9))  # ns
    slave = CosimLocalSlave(fmu_path=fmu, instance_name="plant")
    idx = ex.add_local_slave(local_slave=slave)
    ref = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    manip = CosimManipulator.create_override()
    ex.add_manipulator(manipulator=manip)
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    for i, x in enumerate(case["psi_s"]):
        assert ex.real_initial_value(idx, ref[f"psi_s[{i}]"], x)
    ins = [ref[f"q_dot[{i}]"] for i in range(9)]
    outs = [ref[n] for n in case["outputs"]]
    rows = []
    for u in case["q_dot"]:
        assert manip.slave_real_values(idx, ins, u)
        assert ex.step(1)
        rows.append(obs.last_real_values(idx, outs))
    print(json.dumps(rows))
    """
)

ECOS_SCRIPT = textwrap.dedent(
    """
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
)


def run_importer(script: str, fmu_path: Path, tmp_path: Path, env=None) -> np.ndarray:
    case = tmp_path / "case.json"
    case.write_text(json.dumps(IMPORTER_CASE | {"outputs": list(tfmu.OUTPUT_NAMES)}))
    src = tmp_path / "importer.py"
    src.write_text(script)
    proc = subprocess.run(
        [sys.executable, str(src), str(fmu_path), str(case)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return np.array(json.loads(proc.stdout.strip().splitlines()[-1]))


@pytest.fixture(scope="module")
def fmpy_importer_rows(fmu_path) -> np.ndarray:
    with tfmu.FmuPlant(fmu_path, dt=IMPORTER_CASE["dt"]) as plant:
        plant.reset(psi_s=IMPORTER_CASE["psi_s"])
        return np.array([plant.step(u) for u in IMPORTER_CASE["q_dot"]])


def test_libcosim_steps_like_fmpy(fmu_path, tmp_path, fmpy_importer_rows, robot):
    if importlib.util.find_spec("libcosimpy") is None:
        pytest.skip("libcosimpy is not installed (pip install -e '.[test]')")
    rows = run_importer(LIBCOSIM_SCRIPT, fmu_path, tmp_path)
    assert rows.shape == fmpy_importer_rows.shape
    assert np.max(np.abs(rows - fmpy_importer_rows)) <= TOL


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


def test_ecos_steps_like_fmpy(fmu_path, tmp_path, fmpy_importer_rows):
    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy is not installed (pip install -e '.[test]')")
    tbb = _tbb_library_dir()
    if tbb is None:
        pytest.skip("the tbb wheel (libtbb.so.12, needed by ecospy) is not installed")
    # libecosc.so needs libtbb.so.12, which the tbb wheel puts in <prefix>/lib,
    # outside the loader's search path: the loader reads LD_LIBRARY_PATH only at
    # process start, hence a subprocess.
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = os.pathsep.join(
        p for p in (str(tbb), env.get("LD_LIBRARY_PATH", "")) if p
    )
    rows = run_importer(ECOS_SCRIPT, fmu_path, tmp_path, env=env)
    assert rows.shape == fmpy_importer_rows.shape
    assert np.max(np.abs(rows - fmpy_importer_rows)) <= TOL


def _fmutool(fmu: Path) -> subprocess.CompletedProcess:
    code = "import sys; from fmu_manipulation_toolbox.cli.fmutool import fmutool; fmutool()"
    return subprocess.run(
        [sys.executable, "-c", code, "-input", str(fmu), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_fmu_manipulation_toolbox_checker(fmu_path, tmp_path):
    if importlib.util.find_spec("fmu_manipulation_toolbox") is None:
        pytest.skip("fmu-manipulation-toolbox is not installed (pip install -e '.[test]')")
    proc = _fmutool(fmu_path)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert "compliant with FMI-2.0" in log and "No semantic error" in log
    assert "ERROR" not in log
    # the checker does catch a broken model description (a duplicate name)
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="p[1]"', b'name="p[0]"')
            dst.writestr(item, data)
    assert _fmutool(broken).returncode != 0


# --------------------------------------------------------------- binary


def _fmi2_function_names() -> set[str]:
    header = (tfmu.FMU_SOURCE_DIR / "fmi2Functions.h").read_text()
    names = set(re.findall(r"FMI2_Export\s+fmi2\w+TYPE\s+(fmi2\w+)\s*;", header))
    assert len(names) == 44  # the complete FMI 2.0 API
    return names


@pytest.fixture(scope="module")
def binary(fmu_path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bin")
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(out)
    return out / "binaries" / "linux64" / f"{tfmu.MODEL_IDENTIFIER}.so"


def _defined_dynamic_symbols(so: Path) -> set[str]:
    out = subprocess.run(
        ["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True
    ).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def test_binary_exports_exactly_the_fmi2_api(binary):
    if shutil.which("nm") is None:
        pytest.skip("nm (binutils) is not installed")
    assert _defined_dynamic_symbols(binary) == _fmi2_function_names()


def test_binary_links_libm_and_loads_now(binary):
    if shutil.which("readelf") is None:
        pytest.skip("readelf (binutils) is not installed")
    dyn = subprocess.run(
        ["readelf", "-d", str(binary)], capture_output=True, text=True, check=True
    ).stdout
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dyn)
    assert "libm.so.6" in needed
    lib = ctypes.CDLL(str(binary), mode=os.RTLD_NOW)  # every symbol resolved at load
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    assert lib.fmi2GetVersion() == b"2.0"


def _rezip(folder: Path, out: Path) -> Path:
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(folder).as_posix())
    return out


def _cs_rows(path: Path) -> np.ndarray:
    with tfmu.FmuPlant(path, dt=IMPORTER_CASE["dt"]) as plant:
        plant.reset(psi_s=IMPORTER_CASE["psi_s"])
        return np.array([plant.step(u) for u in IMPORTER_CASE["q_dot"]])


def test_rebuild_from_sources_with_gcc(fmu_path, tmp_path, fmpy_importer_rows):
    """Only what is inside the FMU: the sources it lists, compiled anew."""
    folder = tmp_path / "x"
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(folder)
    shutil.rmtree(folder / "binaries")
    md = fmpy.read_model_description(str(folder / "modelDescription.xml"))
    files = tuple(md.buildConfigurations[0].sourceFileSets[0].sourceFiles)
    so = folder / "binaries" / "linux64" / f"{tfmu.MODEL_IDENTIFIER}.so"
    tfmu.compile_sources(folder / "sources", so, source_files=files)
    rebuilt = _rezip(folder, tmp_path / "rebuilt.fmu")
    assert np.array_equal(_cs_rows(rebuilt), fmpy_importer_rows)


def test_rebuild_from_sources_with_fmpy_cmake(fmu_path, tmp_path, fmpy_importer_rows, monkeypatch):
    """FMPy's own builder (CMake) on the extracted FMU gives the same outputs."""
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
    assert (folder / "binaries" / "linux64" / f"{tfmu.MODEL_IDENTIFIER}.so").is_file()
    rebuilt = _rezip(folder, tmp_path / "rebuilt_cmake.fmu")
    assert np.array_equal(_cs_rows(rebuilt), fmpy_importer_rows)


# --------------------------------------------------------------- bad use


@pytest.fixture
def slave(fmu_path, tmp_path):
    logged = Logged()
    s = open_instance(fmu_path, FMU2Slave, tmp_path, logged)
    s.logged = logged
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    yield s
    s.freeInstance()


def _raises_error(call, logged: Logged, match: str):
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == fmi2Error
    assert re.search(match, logged.last_error()), logged.messages


def test_bad_inputs_are_errors_and_change_nothing(slave, vrs):
    slave.exitInitializationMode()
    q_vrs = [vrs[f"q[{i}]"] for i in range(9)]
    before = slave.getReal(q_vrs)
    for bad in (math.nan, math.inf, -math.inf):
        _raises_error(
            lambda bad=bad: slave.setReal([vrs["q_dot[0]"], vrs["q_dot[1]"]], [1.0, bad]),
            slave.logged,
            "non-finite",
        )
    assert slave.getReal([vrs["q_dot[0]"]]) == [0.0]  # the call was rejected as a whole
    slave.doStep(0.0, 1e-3)
    assert slave.getReal(q_vrs) == before  # q_dot is still 0


def test_bad_communication_steps_are_errors(slave, vrs):
    slave.exitInitializationMode()
    for h in (0.0, -1e-3, math.nan, math.inf):
        _raises_error(lambda h=h: slave.doStep(0.0, h), slave.logged, "communicationStepSize")
    _raises_error(lambda: slave.doStep(math.nan, 1e-3), slave.logged, "non-finite")
    slave.setReal([vrs["q_dot[0]"]], [2.0])
    slave.doStep(0.0, 0.5)  # still usable
    assert slave.getReal([vrs["q[0]"]]) == [51.0]


def test_parameters_are_fixed_after_initialization(slave, vrs):
    slave.setReal([vrs["psi_s[0]"]], [0.4])  # allowed during initialization
    slave.exitInitializationMode()
    _raises_error(lambda: slave.setReal([vrs["d"]], [5.0]), slave.logged, "fixed parameter")
    _raises_error(lambda: slave.setReal([vrs["psi_s[0]"]], [0.0]), slave.logged, "parameter")
    assert slave.getReal([vrs["psi[0]"], vrs["d"]]) == pytest.approx([0.4, 4.0], abs=1e-12)


def test_outputs_and_states_cannot_be_set(slave, vrs):
    for name in ("p[0]", "psi[3]", "q[2]", "der(q[1])"):
        _raises_error(lambda n=name: slave.setReal([vrs[n]], [1.0]), slave.logged, "cannot be set")


def test_unknown_value_references_are_errors(slave):
    slave.exitInitializationMode()
    _raises_error(lambda: slave.getReal([56]), slave.logged, "unknown value reference 56")
    _raises_error(lambda: slave.setReal([1000], [0.0]), slave.logged, "unknown value reference")
    _raises_error(lambda: slave.getInteger([0]), slave.logged, "only Real")
    _raises_error(lambda: slave.setBoolean([0], [True]), slave.logged, "only Real")


def test_invalid_parameters_fail_initialization(slave, vrs):
    slave.setReal([vrs["d"]], [-1.0])
    _raises_error(slave.exitInitializationMode, slave.logged, "d must be > 0")
    slave.setReal([vrs["gamma[1]"]], [2.0 * math.pi])  # the same hole as gamma[0] = 0
    slave.setReal([vrs["d"]], [4.0])
    _raises_error(slave.exitInitializationMode, slave.logged, "coincide")
    slave.setReal([vrs["gamma[1]"]], [2.0943951023931953])
    slave.exitInitializationMode()  # fixed parameters: initialization completes


def test_unsupported_capabilities_are_errors(slave):
    slave.exitInitializationMode()
    _raises_error(slave.getFMUstate, slave.logged, "canGetAndSetFMUstate")
    _raises_error(
        lambda: slave.getDirectionalDerivative([9], [18], [1.0]),
        slave.logged,
        "providesDirectionalDerivative",
    )
    _raises_error(
        lambda: slave.setRealInputDerivatives([0], [1], [1.0]), slave.logged, "canInterpolate"
    )


def test_calls_out_of_order_are_errors(fmu_path, tmp_path, vrs):
    logged = Logged()
    s = open_instance(fmu_path, FMU2Slave, tmp_path, logged)
    try:
        _raises_error(lambda: s.doStep(0.0, 1e-3), logged, "not allowed")
        _raises_error(lambda: s.getReal([vrs["p[0]"]]), logged, "not allowed")
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.terminate()
        _raises_error(lambda: s.doStep(0.0, 1e-3), logged, "not allowed")
        assert s.getReal([vrs["p[2]"]]) == [150.0]  # outputs stay readable
        s.reset()  # and the instance can start over
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.doStep(0.0, 1e-3)
    finally:
        s.freeInstance()


def test_me_non_finite_states_are_errors(fmu_path, tmp_path):
    logged = Logged()
    model = open_instance(fmu_path, FMU2Model, tmp_path, logged)
    try:
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        model.exitInitializationMode()
        model.enterContinuousTimeMode()
        x = (fmi2Real * 9)(*([50.0] * 8 + [math.nan]))
        _raises_error(lambda: model.setContinuousStates(x, 9), logged, "non-finite state")
        _raises_error(lambda: model.setContinuousStates(x, 8), logged, "expected 9")
    finally:
        model.freeInstance()


def test_null_pointers_are_errors_not_crashes(slave, binary):
    slave.exitInitializationMode()
    c = slave.component
    with pytest.raises(FMICallException):
        slave.fmi2GetReal(c, None, 1, None)
    with pytest.raises(FMICallException):
        slave.fmi2SetReal(c, None, 2, None)
    with pytest.raises(FMICallException):
        slave.fmi2DoStep(None, 0.0, 1e-3, 1)  # no instance at all
    lib = ctypes.CDLL(str(binary), mode=os.RTLD_NOW)
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    guid = fmpy.read_model_description(str(binary.parents[2])).guid.encode()
    assert lib.fmi2Instantiate(b"x", 1, guid, None, None, 0, 0) is None  # no callbacks
    lib.fmi2FreeInstance(None)


def test_wrong_guid_is_refused(fmu_path, tmp_path):
    md = fmpy.read_model_description(str(fmu_path))
    unzip = fmpy.extract(str(fmu_path), unzipdir=str(tmp_path / "g"))
    s = FMU2Slave(
        guid="{00000000-0000-0000-0000-000000000000}",
        unzipDirectory=unzip,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="g",
    )
    logged = Logged()
    with pytest.raises(Exception, match="instantiate"):
        s.instantiate(callbacks=logged.callbacks)
    assert "GUID" in logged.last_error()


# ------------------------------------------------------ build errors, CLI


def test_build_errors_are_clear(tmp_path):
    with pytest.raises(tfmu.FmuBuildError, match="not found"):
        tfmu.build_fmu(tmp_path / "a.fmu", compiler="no-such-cc-here")
    with pytest.raises(ValueError, match="3 segments"):
        tfmu.build_fmu(tmp_path / "b.fmu", robot=Robot(segment_lengths=(50.0, 50.0)))
    with pytest.raises(ValueError, match=r"\.fmu"):
        tfmu.build_fmu(tmp_path / "c.zip")
    broken = tmp_path / "src"
    broken.mkdir()
    (broken / "model.c").write_text("int f(void) { return missing; }\n")
    (broken / "fmi2.c").write_text("\n")
    with pytest.raises(RuntimeError, match="failed to compile"):
        tfmu.compile_sources(broken, tmp_path / "x.so")
    assert not (tmp_path / "a.fmu").exists()


def test_cli_build_and_check(tmp_path, capsys):
    from tdcr_sys.cli import main

    out = tmp_path / "cli" / "plant.fmu"
    assert main(["fmu", "build", "--out", str(out)]) == 0
    assert out.is_file() and str(out) in capsys.readouterr().out
    assert main(["fmu", "check", str(out)]) == 0
    text = capsys.readouterr().out
    assert "OK" in text and "ModelExchange: ok" in text and "CoSimulation: ok" in text
    assert main(["fmu", "check", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["problems"] == []
    assert main(["fmu", "check", str(tmp_path / "missing.fmu")]) == 2
    assert main(["fmu", "build", "--out", str(tmp_path / "x.txt")]) == 2
    assert "error" in capsys.readouterr().err


def test_default_and_folder_out_paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tfmu.build_fmu()
    assert path == tmp_path / "build" / "tdcr_plant.fmu" and path.is_file()
    assert tfmu.build_fmu(tmp_path) == tmp_path / "tdcr_plant.fmu"
    assert not list(tmp_path.rglob("*.partial"))
