"""The controller FMU in the checks the plant FMU passes: FMPy's validation (the FMI
schemas), the FMU Manipulation Toolbox's checker, check_fmu and ``tdcr-sys fmu``, the
independent importers libcosim and Ecos, and broken or foreign archives.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from support.fmu import controller_fmu, edited_fmu, replaced_member, run_importer

from tdcr_sys import Robot
from tdcr_sys import fmi as tfmi
from tdcr_sys.cosim import importer_env
from tdcr_sys.errors import FmuError, ToolNotFoundError
from tdcr_sys.fmi.controller_description import CONTROLLER_INPUT_NAMES, CONTROLLER_OUTPUT_NAMES

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from tdcr_sys.fmi.controller import FmuController  # noqa: E402

DT = 1e-3


def test_fmpy_validation_and_check_fmu_pass(path, file_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(file_path)) == []  # the FMI schemas among others
    report = tfmi.check_fmu(path)
    assert report["ok"] and report["problems"] == [], report
    # bit for bit: the inputs reach the FMU exactly (a one-row signal, which FMPy does not
    # interpolate; two rows gave inputs off by an ulp and outputs off by 8e-13 relative)
    assert all(m["steps"] == 200 and m["max_error"] == 0.0 for m in report["modes"].values())


def test_check_fmu_finds_a_controller_that_differs_from_python(tmp_path_factory, tmp_path):
    """A model description whose start values are not the binary's: check_fmu fails it."""
    path = controller_fmu("2.0", tmp_path_factory)
    edited = edited_fmu(
        path, tmp_path / "e.fmu", lambda x: x.replace('start="30.0"', 'start="3.0"')
    )
    report = tfmi.check_fmu(edited)
    assert not report["ok"]


def test_cli_builds_and_checks_the_controller(tmp_path, capsys):
    from tdcr_sys.cli import main

    version = "3.0"

    out = tmp_path / "c.fmu"
    argv = ["fmu", "build", "--model", "controller", "--out", str(out)]
    argv += ["--fmi-version", version, "--scenario", "spiral", "--kp", "20"]
    assert main(argv) == 0
    assert main(["fmu", "check", str(out)]) == 0
    assert "OK" in capsys.readouterr().out
    md = fmpy.read_model_description(str(out))
    starts = {v.name: v.start for v in md.modelVariables}
    assert float(starts["kp"]) == 20.0 and float(starts["period"]) == 50.0  # the spiral's T


def _fmutool(fmu: Path) -> subprocess.CompletedProcess:
    code = "import sys; from fmu_manipulation_toolbox.cli.fmutool import fmutool; fmutool()"
    return subprocess.run(
        [sys.executable, "-c", code, "-input", str(fmu), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_fmu_manipulation_toolbox_checker(path, version):
    if importlib.util.find_spec("fmu_manipulation_toolbox") is None:
        pytest.skip("fmu-manipulation-toolbox is not installed (pip install -e '.[test]')")
    proc = _fmutool(path)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert f"compliant with FMI-{version}" in log and "No semantic error" in log
    assert "ERROR" not in log


def test_broken_or_foreign_archives_are_fmu_errors(path, version, tmp_path, built_fmu):
    sub = "binaries/linux64" if version == "2.0" else "binaries/x86_64-linux"
    junk = replaced_member(path, tmp_path / "j.fmu", f"{sub}/tdcr_controller.so", b"\x7fELF junk")
    with pytest.raises(FmuError, match="cannot load the FMU's binary"):
        FmuController(junk)
    with pytest.raises(FmuError, match="no tdcr_controller FMU"):
        FmuController(built_fmu(version))  # the plant
    token = edited_fmu(path, tmp_path / "t.fmu", lambda x: x.replace("{", "{0", 1))
    with pytest.raises(FmuError, match="does not match this binary"):
        FmuController(token)


# ------------------------------------------------- independent importers


def importer_case() -> dict:
    """Inputs per step (bent poses near the paper's circle start) and the FMU's names."""
    rng = np.random.default_rng(8)
    robot, rows = Robot(), []
    for _ in range(25):
        psi = np.empty(6)
        psi[0::2] = rng.uniform(0.1, 1.0, 3)
        psi[1::2] = rng.uniform(-3.0, 3.0, 3)
        rows.append(np.r_[robot.tip(psi) + rng.normal(0, 1, 3), psi, robot.tendon_lengths(psi)])
    return {
        "dt": DT,
        "u": np.array(rows).tolist(),
        "inputs": list(CONTROLLER_INPUT_NAMES),
        "outputs": list(CONTROLLER_OUTPUT_NAMES),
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
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu, instance_name="ctrl"))
    ref = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    manip = CosimManipulator.create_override()
    ex.add_manipulator(manipulator=manip)
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    ins = [ref[n] for n in case["inputs"]]
    outs = [ref[n] for n in case["outputs"]]
    rows = []
    for u in case["u"]:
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
    ss.add_model("ctrl", fmu)
    sim = EcosSimulation(structure=ss, step_size=case["dt"])
    assert sim.init()
    rows = []
    for u in case["u"]:
        for name, x in zip(case["inputs"], u):
            sim.set_real("ctrl::" + name, x)
        sim.step()
        rows.append([sim.get_real("ctrl::" + n) for n in case["outputs"]])
    sim.terminate()
    print(json.dumps(rows))
    """
)


def fmpy_rows(fmu: Path, case: dict) -> np.ndarray:
    """The outputs after each step: at t_k+1 for the inputs set before it (ModelExchange)."""
    u = np.array(case["u"])
    with FmuController(fmu) as c:
        return np.array([c.outputs((k + 1) * DT, r[:3], r[3:9], r[9:]) for k, r in enumerate(u)])


@pytest.mark.parametrize("importer", ["libcosim", "ecos"])
def test_importers_step_like_fmpy(importer, file_path, version, tmp_path):
    """A step gives the outputs at its end for the inputs set before it, in every importer
    (time round-off of the masters aside: 1e-9)."""
    env = None
    if importer == "libcosim":
        if importlib.util.find_spec("libcosimpy") is None:
            pytest.skip("libcosimpy is not installed (pip install -e '.[test]')")
        if version == "3.0":
            pytest.skip("libcosim imports FMI 2.0 FMUs only")
        script = LIBCOSIM_SCRIPT
    else:
        try:
            env = importer_env("ecos")  # ecospy and the tbb library it loads
        except ToolNotFoundError as exc:
            pytest.skip(str(exc))
        script = ECOS_SCRIPT
    case = importer_case()
    rows = run_importer(script, file_path, tmp_path, case, env=env)
    expected = fmpy_rows(file_path, case)
    assert rows.shape == expected.shape
    assert np.max(np.abs(rows - expected)) <= 1e-9
