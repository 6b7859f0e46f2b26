"""The FMI 3.0 plant FMU used wrongly: every bad call is an fmi3Error with a message that
says why (when logging is on), after which the instance is Terminated and reset helps.
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil

import pytest
from support.fmu import ZERO_TOKEN, Fmi3Log, open_fmi3

from tdcr_sys import fmi as tfmi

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

Logged = Fmi3Log


@pytest.fixture(scope="module")
def unzipped(unzipped3):
    return unzipped3


@pytest.fixture(scope="module")
def vrs(vrs3):
    return vrs3


def open_instance(unzipped, kind, logged=None, logging_on=True, token=None, **kwargs):
    return open_fmi3(unzipped, kind, logged, logging_on, token, **kwargs)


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
        lambda: slave.setFloat64([tfmi.TIME_VALUE_REFERENCE], [1.0]),
        slave.logged,
        "independent variable",
    )


def test_unknown_value_references_are_errors(slave, vrs):
    slave.exitInitializationMode()
    bad = tfmi.TIME_VALUE_REFERENCE + 1
    _raises_error(lambda: slave.getFloat64([bad]), slave.logged, f"unknown value reference {bad}")
    slave.reset()
    _raises_error(lambda: slave.setFloat64([1000], [0.0]), slave.logged, "unknown value reference")
    slave.reset()
    slave.enterInitializationMode(startTime=0.0)  # no getter in Instantiated
    _raises_error(lambda: slave.getInt32([0]), slave.logged, "only Float64")
    slave.reset()
    _raises_error(lambda: slave.setBoolean([0], [True]), slave.logged, "only Float64")
    slave.reset()
    slave.enterInitializationMode(startTime=0.0)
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
    slave.enterInitializationMode(startTime=0.0)
    assert slave.getFloat64([vrs["d"]]) == [4.0]
    slave.setFloat64([vrs["gamma[1]"]], [2.0 * math.pi])  # the same hole as gamma[0] = 0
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
        # FMI 3.0.2, 2.3: no getter in Instantiated, not even of a start value
        for name in ("psi_s[0]", "p[0]"):
            _raises_error(
                lambda n=name: s.getFloat64([vrs[n]]), logged, "not allowed in state Instantiated"
            )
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
            ZERO_TOKEN.encode(),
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
        open_instance(unzipped, FMU3Slave, logged, token=ZERO_TOKEN)
    assert "instantiationToken" in logged.last_error()
