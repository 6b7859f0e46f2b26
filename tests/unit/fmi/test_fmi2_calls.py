"""The FMI 2.0 plant FMU used wrongly: every bad call is an fmi2Error with a message that
says why, and the instance stays usable where FMI 2 allows it.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil

import pytest
from support.fmu import ZERO_TOKEN, Fmi2Log, open_fmi2, unzip

from tdcr_sys import fmi as tfmi

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2Error, fmi2Real  # noqa: E402

Logged = Fmi2Log


@pytest.fixture(scope="module")
def fmu_path(fmu2_path):
    return fmu2_path


@pytest.fixture(scope="module")
def vrs(vrs2):
    return vrs2


@pytest.fixture(scope="module")
def binary(fmu2_path, tmp_path_factory):
    out = unzip(fmu2_path, tmp_path_factory.mktemp("bin2"))
    return out / "binaries" / "linux64" / f"{tfmi.MODEL_IDENTIFIER}.so"


def open_instance(fmu_path, kind, tmp_path, logged=None):
    return open_fmi2(fmu_path, kind, tmp_path, logged)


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
        guid=ZERO_TOKEN,
        unzipDirectory=unzip,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="g",
    )
    logged = Logged()
    with pytest.raises(Exception, match="instantiate"):
        s.instantiate(callbacks=logged.callbacks)
    assert "GUID" in logged.last_error()
