"""The Cosserat plant FMU (build_cosserat_fmu) for FMI 2.0 and 3.0: FMPy's validation, the FMU
Manipulation Toolbox's checker, FMPy simulations (CS and ME) against the Python CosseratPlant
under a tip-load step, the refusals of bad parameters and of a load the statics cannot solve.

The bound FMU vs Python: the C solver takes the Python solver's Newton steps, its sums in
another order (tests/unit/compiled/test_rod.py: a few times the Python tip's own sensitivity
to a 1e-15 change of its input, or 1e-9 mm).  Driven by the same inputs the two solve the same
sequence of (q, load) and warm-start from the same history, so the outputs differ by that
round-off propagated through Newton: measured 5.9e-10 mm (CS) and 7.8e-10 mm (ME) in p and
1.4e-9 N in the tensions over these runs; the bound is 1e-8 (mm and N), psi and q exactly equal.
"""

from __future__ import annotations

import ctypes
import importlib.util
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from support.fmu import (
    BINARY_DIRS,
    Fmi2Log,
    Fmi3Log,
    exported_symbols,
    fmi_api,
    open_fmi2,
    open_fmi3,
    unzip,
)

from tdcr_sys import Robot
from tdcr_sys.csources import SOURCE_DIR
from tdcr_sys.fmi.build import build_cosserat_fmu
from tdcr_sys.fmi.cosserat_description import (
    COSSERAT_IDENTIFIER,
    COSSERAT_INPUT_NAMES,
    COSSERAT_OUTPUT_NAMES,
    LOAD_NAMES,
    check_cosserat_c_layout,
    cosserat_start_values,
)
from tdcr_sys.plants.cosserat import CosseratPlant, TipLoad
from tdcr_sys.rod.model import RodModel

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Model, FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Model, FMU3Slave  # noqa: E402

TOL = 1e-8  # mm (p) and N (tensions): see the module docstring
DT = 1e-3
N_STEPS = 30
STEP_TIME = 0.01  # s, on a communication point
FORCE = np.array([0.05, -0.03, 0.0])  # N
MOMENT = np.array([0.0, 0.0, 0.5])  # N*mm
Q_DOT = np.array([-2.0, 1.0, 1.0, 0.5, -1.0, 0.5, 1.5, 0.2, -1.5])  # mm/s, never 0
# a tip moment the load continuation cannot follow (it stalls at once, in about 1 s)
HOPELESS_MOMENT = (1e6, 0.0, 0.0)  # N*mm
ERROR = 3  # fmi2Error and fmi3Error


@pytest.fixture(scope="module", params=["2.0", "3.0"])
def version(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def cosserat_fmu(version, tmp_path_factory):
    return build_cosserat_fmu(tmp_path_factory.mktemp(f"cosserat{version}"), fmi_version=version)


def _load_signal() -> np.ndarray:
    """FMPy's input table: the constant rate, and the tip load switched on at STEP_TIME."""
    stop = N_STEPS * DT
    zero = (0.0,) * 6
    on = (*FORCE, *MOMENT)
    rows = [(0.0, *Q_DOT, *zero), (STEP_TIME, *Q_DOT, *zero)]
    rows += [(STEP_TIME, *Q_DOT, *on), (stop, *Q_DOT, *on)]
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in COSSERAT_INPUT_NAMES])


def _reference(times, loads) -> np.ndarray:
    """The Python plant's outputs at each row: q stepped as the FMU does, the row's load.

    The load is the one the FMU had at the row (``loads``, recorded with the outputs):
    FMPy's CoSimulation sets the inputs of t_k before the step to t_k+1, its
    ModelExchange at t_k, and it interpolates its table (``w0 v + w1 v``, not ``v`` to the
    last bit).  The plant's load is a function of time, and its time here is the row.
    """
    robot = Robot()
    load = TipLoad(lambda j: loads[int(j)][:3], lambda j: loads[int(j)][3:])
    outputs = CosseratPlant(robot, load=load).outputs_of()
    q = robot.tendon_lengths(np.zeros(6))
    rows = []
    for j, t in enumerate(times):
        if j and t != times[j - 1]:  # ME records an event's time twice
            q = q + DT * Q_DOT
        rows.append(outputs(float(j), q))
    return np.array(rows)


@pytest.mark.parametrize("mode", ["CoSimulation", "ModelExchange"])
def test_fmpy_run_equals_the_python_cosserat_plant(cosserat_fmu, mode):
    kw = {"solver": "Euler", "step_size": DT} if mode == "ModelExchange" else {}
    res = fmpy.simulate_fmu(
        str(cosserat_fmu),
        fmi_type=mode,
        stop_time=N_STEPS * DT,
        output_interval=DT,
        input=_load_signal(),
        output=list(COSSERAT_OUTPUT_NAMES) + list(LOAD_NAMES),
        **kw,
    )
    got = np.array([res[n] for n in COSSERAT_OUTPUT_NAMES]).T
    loads = np.array([res[n] for n in LOAD_NAMES]).T
    on = np.concatenate([FORCE, MOMENT])
    loaded = np.all(np.abs(loads - on) <= 1e-15, axis=1)
    assert np.all(loaded | np.all(loads == 0.0, axis=1))
    # the step reached the FMU within one communication step of STEP_TIME
    first = res["time"][np.argmax(loaded)]
    assert STEP_TIME - 1e-12 <= first <= STEP_TIME + DT + 1e-12
    ref = _reference(res["time"], loads)
    assert np.all(np.isfinite(got))
    assert np.array_equal(got[:, 3:18], ref[:, 3:18])  # psi and q
    assert np.max(np.abs(got[:, :3] - ref[:, :3])) <= TOL
    assert np.max(np.abs(got[:, 18:] - ref[:, 18:])) <= TOL
    # the load moved the tip: the test compares loaded statics, not only the free rod
    free = _reference(res["time"][-1:], np.zeros((1, 6)))[0, :3]
    assert np.max(np.abs(got[-1, :3] - free)) > 0.1


def test_fmpy_validation_finds_no_problem(cosserat_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(cosserat_fmu)) == []


def test_fmu_manipulation_toolbox_checker(cosserat_fmu, version):
    if importlib.util.find_spec("fmu_manipulation_toolbox") is None:
        pytest.skip("fmu-manipulation-toolbox is not installed (pip install -e '.[test]')")
    code = "import sys; from fmu_manipulation_toolbox.cli.fmutool import fmutool; fmutool()"
    proc = subprocess.run(
        [sys.executable, "-c", code, "-input", str(cosserat_fmu), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert f"compliant with FMI-{version}" in log and "No semantic error" in log
    assert "ERROR" not in log


def test_the_fmu_ships_its_model_file_as_plant_c_and_exports_fmi_only(
    cosserat_fmu, version, tmp_path
):
    with zipfile.ZipFile(cosserat_fmu) as zf:
        names = set(zf.namelist())
        assert zf.read("sources/plant.c") == (SOURCE_DIR / "cosserat_plant.c").read_bytes()
        glue = "fmi2.c" if version == "2.0" else "fmi3.c"
        assert zf.read(f"sources/{glue}") == (SOURCE_DIR / glue).read_bytes()
    assert {"sources/rod.c", "sources/model.c", "sources/tdcr_config.h"} <= names
    so = unzip(cosserat_fmu, tmp_path) / BINARY_DIRS[version] / f"{COSSERAT_IDENTIFIER}.so"
    assert exported_symbols(so) <= fmi_api(version)


def test_the_variables_are_the_cc_plants_plus_the_rods(cosserat_fmu, version):
    md = fmpy.read_model_description(str(cosserat_fmu))
    by_name = {v.name: v for v in md.modelVariables}
    for name in COSSERAT_INPUT_NAMES:
        assert by_name[name].causality == "input"
    for name in COSSERAT_OUTPUT_NAMES:
        assert by_name[name].causality == "output"
    discs = by_name["discs_per_segment"]
    assert discs.type == ("Integer" if version == "2.0" else "Int32") and int(discs.start) == 10
    assert float(by_name["youngs_modulus"].start) == 54.0
    assert by_name["tip_moment[0]"].unit == "N.mm"
    # the tip and the tensions depend directly on the load inputs, psi does not
    outputs = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert set(LOAD_NAMES) <= outputs["p[0]"] and set(LOAD_NAMES) <= outputs["tension[8]"]
    assert not set(LOAD_NAMES) & outputs["psi[0]"]


def test_the_c_layout_is_the_python_one():
    check_cosserat_c_layout(SOURCE_DIR / "model.h", SOURCE_DIR / "cosserat_plant.c")


def test_start_values_come_from_the_rod_model():
    starts = cosserat_start_values(RodModel(youngs_modulus=60.0, discs_per_segment=4), (0, 0, 9.81))
    assert starts["youngs_modulus"] == 60.0 and starts["discs_per_segment"] == 4
    assert starts["gravity[2]"] == 9.81 and starts["tip_force[0]"] == 0.0
    with pytest.raises(Exception, match="continuous tendon model"):
        cosserat_start_values(RodModel(tendon_model="discrete"))


# ------------------------------------------------------------- refusals


class _Inst:
    """A CoSimulation (or ModelExchange) instance of the FMU, its calls' statuses returned."""

    def __init__(self, version, path, tmp_path, me=False):
        self.v3 = version == "3.0"
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        if self.v3:
            self.log = Fmi3Log()
            kind = FMU3Model if me else FMU3Slave
            self.fmu = open_fmi3(unzip(path, tmp_path / "u3"), kind, self.log)
        else:
            self.log = Fmi2Log()
            self.fmu = open_fmi2(path, FMU2Model if me else FMU2Slave, tmp_path, self.log)
        self.c = self.fmu.component

    def status(self, call, *args):
        try:
            call(*args)
            return 0
        except FMICallException as exc:
            return exc.status

    def set(self, name, value):
        vr = (ctypes.c_uint * 1)(self.vr[name])
        if name == "discs_per_segment":
            val = (ctypes.c_int * 1)(value)
            if self.v3:
                return self.status(self.fmu.fmi3SetInt32, self.c, vr, 1, val, 1)
            return self.status(self.fmu.fmi2SetInteger, self.c, vr, 1, val)
        val = (ctypes.c_double * 1)(value)
        if self.v3:
            return self.status(self.fmu.fmi3SetFloat64, self.c, vr, 1, val, 1)
        return self.status(self.fmu.fmi2SetReal, self.c, vr, 1, val)

    def init(self, **params):
        if self.v3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        for name, value in params.items():
            assert self.set(name, value) == 0
        exit_init = self.fmu.fmi3ExitInitializationMode if self.v3 else None
        return self.status(exit_init or self.fmu.fmi2ExitInitializationMode, self.c)

    def get(self, names):
        vrs = [self.vr[n] for n in names]
        return self.fmu.getFloat64(vrs) if self.v3 else self.fmu.getReal(vrs)

    def step(self, t, h):
        if self.v3:
            flags = [ctypes.byref(ctypes.c_bool()) for _ in range(3)]
            last = ctypes.byref(ctypes.c_double())
            return self.status(self.fmu.fmi3DoStep, self.c, t, h, True, *flags, last)
        return self.status(self.fmu.fmi2DoStep, self.c, t, h, 1)

    def last_error(self):
        return self.log.last_error()


@pytest.mark.parametrize(
    "name, value, words",
    [
        ("poisson", 0.7, "poisson must be in (-1, 0.5]"),
        ("youngs_modulus", 0.0, "youngs_modulus must be finite and > 0 GPa"),
        ("backbone_radius", 4.0, "backbone_radius must be in (0, d)"),
        ("backbone_density", -1.0, "backbone_density must be finite and >= 0"),
        ("disc_mass", -0.5, "disc_mass must be finite and >= 0 g"),
        ("discs_per_segment", 0, "discs_per_segment must be in 1 .. 10000"),
    ],
)
def test_out_of_range_parameters_fail_initialization(
    cosserat_fmu, version, tmp_path, name, value, words
):
    inst = _Inst(version, cosserat_fmu, tmp_path)
    assert inst.init(**{name: value}) == ERROR
    assert "invalid parameters" in inst.last_error() and words in inst.last_error()


@pytest.mark.parametrize("name", ["youngs_modulus", "gravity[1]", "tip_force[0]"])
def test_non_finite_values_are_refused_when_set(cosserat_fmu, version, tmp_path, name):
    inst = _Inst(version, cosserat_fmu, tmp_path)
    assert inst.set(name, float("nan")) == ERROR
    assert "non-finite value" in inst.last_error()
    if not inst.v3:  # FMI 3: an error leaves the instance Terminated (the standard)
        assert inst.init() == 0  # the instance is as it was: the defaults


def test_a_load_the_statics_cannot_follow_is_an_error_not_nan(cosserat_fmu, version, tmp_path):
    inst = _Inst(version, cosserat_fmu, tmp_path)
    assert inst.init() == 0
    tip = inst.get(["p[0]", "p[1]", "p[2]"])
    assert tip[2] == pytest.approx(150.0, abs=1e-9)  # straight, free
    for i, m in enumerate(HOPELESS_MOMENT):
        assert inst.set(f"tip_moment[{i}]", m) == 0
    assert inst.step(0.0, DT) == ERROR
    assert "did not converge" in inst.last_error() and "tip moment" in inst.last_error()


def test_a_failed_solve_on_get_is_an_error(cosserat_fmu, version, tmp_path):
    inst = _Inst(version, cosserat_fmu, tmp_path, me=True)
    assert inst.init() == 0
    for i, m in enumerate(HOPELESS_MOMENT):
        assert inst.set(f"tip_moment[{i}]", m) == 0
    with pytest.raises(FMICallException) as info:
        inst.get(["p[0]", "tension[0]"])
    assert info.value.status == ERROR
    assert "the rod plant at t = 0 s" in inst.last_error()


def test_the_command_line_builds_it_with_the_rods_start_values(tmp_path, capsys):
    from tdcr_sys.cli.main import main

    out = tmp_path / "rod.fmu"
    argv = ["fmu", "build", "--plant", "cosserat", "--out", str(out), "--poisson", "0.35"]
    assert main(argv + ["--discs-per-segment", "5", "--gravity", "0", "0", "-9.81"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    starts = {v.name: v.start for v in fmpy.read_model_description(str(out)).modelVariables}
    assert float(starts["poisson"]) == 0.35 and int(starts["discs_per_segment"]) == 5
    assert float(starts["gravity[2]"]) == -9.81
    assert main(["fmu", "build", "--out", str(tmp_path / "cc.fmu"), "--poisson", "0.3"]) == 2
    assert "--poisson is a setting of --plant cosserat" in capsys.readouterr().err
