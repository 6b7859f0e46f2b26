"""The plant FMU simulated: FMPy in CoSimulation and ModelExchange against the Python plant,
the ME interface point by point, and independent importers (libcosim, Ecos, the FMU
Manipulation Toolbox's checker), for FMI 2.0 and FMI 3.0.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
import importlib.util
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support.fmu import (
    DT,
    IMPORTER_CASE,
    TOL,
    configurations,
    fmpy_outputs,
    held_signal,
    input_sequence,
    open_fmi2,
    open_fmi3,
    plant_rows,
    psi_start_values,
    reference_plant,
    run_importer,
    step_times,
)

from tdcr_sys import Robot
from tdcr_sys import fmi as tfmi
from tdcr_sys.cosim import importer_env
from tdcr_sys.errors import ToolNotFoundError

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi2 import FMU2Model, fmi2EventInfo, fmi2Real  # noqa: E402
from fmpy.fmi3 import FMU3Model, fmi3Float64  # noqa: E402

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
        output=list(tfmi.OUTPUT_NAMES),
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
        output=list(tfmi.OUTPUT_NAMES),
    )
    euler = fmpy.simulate_fmu(str(fmu_path), solver="Euler", step_size=DT, **kwargs)
    assert euler["time"][-1] == times[-1] == 0.04
    ref = reference_plant(robot, psi_s, np.tile(q_dot, (len(euler) - 1, 1)), euler["time"])
    assert np.max(np.abs(fmpy_outputs(euler) - ref)) <= TOL
    cvode = fmpy.simulate_fmu(str(fmu_path), **kwargs)  # variable step: exact for dq/dt = const
    ref = reference_plant(robot, psi_s, np.tile(q_dot, (len(cvode) - 1, 1)), cvode["time"])
    assert np.max(np.abs(fmpy_outputs(cvode) - ref)) <= 1e-6


def test_hole_angles_set_at_run_time_use_the_c_inverse(fmu_path):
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
        output=list(tfmi.OUTPUT_NAMES),
    )
    ref = reference_plant(other, psi_s, q_dots, times)
    assert np.max(np.abs(fmpy_outputs(res) - ref)) <= TOL


# ------------------------------------------------- ME interface, by point


def test_fmi2_me_point_by_point(fmu2_path, robot, vrs2, tmp_path):
    """Set states and inputs through the ME interface; derivatives and outputs match."""
    vrs = vrs2
    model = open_fmi2(fmu2_path, FMU2Model, tmp_path)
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
        out_vrs = [vrs[n] for n in tfmi.OUTPUT_NAMES]
        der_vrs = [vrs[f"der(q[{i}])"] for i in range(9)]
        in_vrs = [vrs[n] for n in tfmi.INPUT_NAMES]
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
            assert np.max(np.abs(got - tfmi.reference_outputs(robot, q))) <= TOL
            if n % 2 == 0:  # q is the tendon map of psi: the tip is psi's tip
                assert np.max(np.abs(got[:3] - robot.tip(psi))) <= 1e-9
        model.terminate()
    finally:
        model.freeInstance()


def test_fmi3_me_point_by_point(unzipped3, robot, vrs3):
    """States and inputs through the ME interface: derivatives exact, outputs the Python ones."""
    vrs = vrs3
    model = open_fmi3(unzipped3, FMU3Model)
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
        out_vrs = [vrs[n] for n in tfmi.OUTPUT_NAMES]
        der_vrs = [vrs[f"der(q[{i}])"] for i in range(9)]
        in_vrs = [vrs[n] for n in tfmi.INPUT_NAMES]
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
            assert model.getFloat64([tfmi.TIME_VALUE_REFERENCE]) == [0.1 * n]
            got = np.array(model.getFloat64(out_vrs))
            assert np.max(np.abs(got - tfmi.reference_outputs(robot, q))) <= TOL
        model.enterEventMode()
        model.terminate()
        assert model.getFloat64([vrs["q[0]"]]) == [x[0]]  # readable when terminated
    finally:
        model.freeInstance()


# ------------------------------------------------- independent importers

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


# what the importer scripts run: the importer case, every plant output
CASE = IMPORTER_CASE | {"outputs": list(tfmi.OUTPUT_NAMES)}


@pytest.fixture(scope="module")
def fmpy_importer_rows(fmu_path) -> np.ndarray:
    """FmuPlant's outputs after each step of the importer case."""
    return plant_rows(fmu_path)[1:]


def test_libcosim_steps_like_fmpy(fmu2_path, tmp_path):
    if importlib.util.find_spec("libcosimpy") is None:
        pytest.skip("libcosimpy is not installed (pip install -e '.[test]')")
    rows = run_importer(LIBCOSIM_SCRIPT, fmu2_path, tmp_path, CASE)
    expected = plant_rows(fmu2_path)[1:]
    assert rows.shape == expected.shape
    assert np.max(np.abs(rows - expected)) <= TOL


def test_ecos_steps_like_fmpy(fmu_path, tmp_path, fmpy_importer_rows):
    """Ecos (fmi4c inside, an importer independent of FMPy) runs the FMU alike."""
    try:
        # ecospy and the tbb library it loads, on the subprocess's loader path
        env = importer_env("ecos")
    except ToolNotFoundError as exc:
        pytest.skip(str(exc))
    rows = run_importer(ECOS_SCRIPT, fmu_path, tmp_path, CASE, env=env)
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


def test_fmu_manipulation_toolbox_checker(fmu_path, fmi_version, tmp_path):
    if importlib.util.find_spec("fmu_manipulation_toolbox") is None:
        pytest.skip("fmu-manipulation-toolbox is not installed (pip install -e '.[test]')")
    proc = _fmutool(fmu_path)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert f"compliant with FMI-{fmi_version}" in log and "No semantic error" in log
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


def test_importer_rows_are_found_among_the_importers_own_lines(tmp_path):
    """Ecos's C code prints "Loading FMI version 3..." from its own stdio buffer, flushed at
    exit: sometimes after the script's JSON line, which then was not the last line."""
    from support.fmu import run_importer

    script = textwrap.dedent(
        """
        import ctypes, json, sys
        print(json.dumps([[1.0, 2.0], [3.0, 4.0]]), flush=True)
        # C stdio, buffered, written at exit as Ecos's loader message is
        libc = ctypes.CDLL(None)
        libc.printf(b"Loading FMI version 3...\\n")
        """
    )
    rows = run_importer(script, tmp_path / "none.fmu", tmp_path, {})
    assert rows.tolist() == [[1.0, 2.0], [3.0, 4.0]]
