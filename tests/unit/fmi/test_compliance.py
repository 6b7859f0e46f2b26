"""The plant FMU against the letter of FMI 2.0.5 and FMI 3.0.2, for both versions:
stopTime, the communication time line, non-finite outputs, the bending limit, states set
by value reference, and the FMI 3 state machine.
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil
import warnings

import numpy as np
import pytest
from support.fmu import Fmi2Log, Fmi3Log, open_fmi2, open_fmi3

from tdcr_sys import Robot
from tdcr_sys import fmi as tfmi

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Model, FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Model, FMU3Slave  # noqa: E402

OK, WARNING, ERROR = 0, 1, 3  # the same numbers in FMI 2 and FMI 3


class Instance:
    """One FMI 2 or FMI 3 instance of the plant FMU behind the calls both versions share.

    Every call returns the FMI status (an error status is returned, not raised),
    and ``last(status)`` is the FMU's last message of that status.
    """

    def __init__(self, version, fmu_path, unzipped, tmp_path, me=False):
        self.v3 = version == "3.0"
        if self.v3:
            self.logged = Fmi3Log()
            self.fmu = open_fmi3(unzipped, FMU3Model if me else FMU3Slave, self.logged)
        else:
            self.logged = Fmi2Log()
            self.fmu = open_fmi2(fmu_path, FMU2Model if me else FMU2Slave, tmp_path, self.logged)
        self.c = self.fmu.component

    def _status(self, call, *args):
        try:
            return call(*args)
        except FMICallException as exc:
            return exc.status

    def last(self, status=ERROR) -> str:
        said = [m for s, m in self.logged.messages if s == status]
        return said[-1] if said else ""

    def init(self, stop_time=None, **parameters):
        """Enter and leave initialization with ``parameters`` (name: value) set; the status."""
        f = self.fmu
        if self.v3:
            f.enterInitializationMode(startTime=0.0, stopTime=stop_time)
        else:
            f.setupExperiment(startTime=0.0, stopTime=stop_time)
            f.enterInitializationMode()
        for name, value in parameters.items():
            self.set([VRS[name]], [value])
        return self._status(
            f.fmi3ExitInitializationMode if self.v3 else f.fmi2ExitInitializationMode, self.c
        )

    def set(self, vrs, values):
        n = len(vrs)
        vr = (ctypes.c_uint * n)(*vrs)
        val = (ctypes.c_double * n)(*values)
        if self.v3:
            return self._status(self.fmu.fmi3SetFloat64, self.c, vr, n, val, n)
        return self._status(self.fmu.fmi2SetReal, self.c, vr, n, val)

    def get(self, names) -> list[float]:
        vrs = [VRS[n] for n in names]
        return self.fmu.getFloat64(vrs) if self.v3 else self.fmu.getReal(vrs)

    def do_step(self, t, h):
        if self.v3:
            flags = [ctypes.c_bool() for _ in range(3)]
            last = ctypes.c_double()
            refs = [ctypes.byref(b) for b in flags] + [ctypes.byref(last)]
            return self._status(self.fmu.fmi3DoStep, self.c, t, h, True, *refs)
        return self._status(self.fmu.fmi2DoStep, self.c, t, h, 1)

    def set_time(self, t):
        call = self.fmu.fmi3SetTime if self.v3 else self.fmu.fmi2SetTime
        return self._status(call, self.c, t)

    def enter_continuous_time_mode(self):
        self.fmu.enterContinuousTimeMode()  # from Event Mode, where initialization ends

    def free(self):
        self.fmu.freeInstance()


VRS = {name: vr for name, vr, _ in tfmi.description._layout()}


@pytest.fixture
def cs(fmi_version, fmu_path, unzipped3, tmp_path):
    inst = Instance(fmi_version, fmu_path, unzipped3, tmp_path)
    yield inst
    inst.free()


@pytest.fixture
def me(fmi_version, fmu_path, unzipped3, tmp_path):
    inst = Instance(fmi_version, fmu_path, unzipped3, tmp_path, me=True)
    yield inst
    inst.free()


PSI = [f"psi[{i}]" for i in range(6)]
OUTPUTS = list(tfmi.OUTPUT_NAMES)


# ------------------------------------------------------------------ stopTime


def test_steps_past_stop_time_are_errors(cs):
    """FMI 2.0.5 fmi2SetupExperiment / FMI 3.0.2 fmi3EnterInitializationMode."""
    assert cs.init(stop_time=1.0) == OK
    assert cs.do_step(0.0, 1.0) == OK  # up to stopTime
    assert cs.do_step(1.0, 0.5) == ERROR
    assert "passes stopTime" in cs.last()
    assert cs.get(["q[0]"]) == [50.0]


def test_me_time_past_stop_time_is_a_logged_warning(me):
    """A solver's evaluation past the end is no error (CVODE steps over it), but is said."""
    assert me.init(stop_time=1.0) == OK
    me.enter_continuous_time_mode()
    assert me.set_time(1.0) == OK
    assert me.set_time(1.0 + 1e-12) == OK  # round-off
    assert me.set_time(1.5) == WARNING
    assert "past stopTime" in me.last(WARNING)
    assert me.set_time(1.6) == WARNING  # every time, logged once
    assert sum("past stopTime" in m for _, m in me.logged.messages) == 1


# ------------------------------------------------------- communication time


def test_do_step_must_start_where_the_last_step_ended(cs):
    assert cs.init() == OK
    assert cs.set([VRS["q_dot[0]"]], [2.0]) == OK
    assert cs.do_step(0.0, 1.0) == OK
    for t in (0.2, 0.0, 1.5):  # back in time, and a gap
        assert cs.do_step(t, 0.5) == ERROR
        assert "not where the last step ended" in cs.last()
        if cs.v3:  # fmi3Error terminates (FMI 3.0.2, 2.3); start over
            cs.fmu.reset()
            assert cs.init() == OK and cs.set([VRS["q_dot[0]"]], [2.0]) == OK
            assert cs.do_step(0.0, 1.0) == OK
    assert cs.get(["q[0]"]) == [52.0]  # no refused step changed the state
    assert cs.do_step(1.0 + 1e-15, 0.5) == OK  # the importer's round-off is fine


# ------------------------------------------------------- no NaN or infinity


def _finite_outputs(inst):
    assert all(math.isfinite(x) for x in inst.get(OUTPUTS))


def test_a_step_to_non_finite_outputs_is_an_error(cs):
    assert cs.init() == OK
    assert cs.set([VRS["q_dot[0]"]], [1e-10]) == OK
    before = cs.get(OUTPUTS)
    assert cs.do_step(0.0, 1e300) == ERROR  # q[0] = 1e290 mm: psi would be inf
    assert "not finite" in cs.last()
    if cs.v3:
        assert cs.fmu.getFloat64([VRS[n] for n in OUTPUTS]) == before  # Terminated, readable
    else:
        assert cs.get(OUTPUTS) == before
        assert cs.do_step(0.0, 1e-3) == OK  # FMI 2: the instance goes on


@pytest.mark.parametrize(
    ("parameter", "value", "match"),
    [
        ("S[0]", 1e308, "not finite"),
        ("d", 1e300, "singular|not finite"),
        ("psi_s[0]", 1e300, "not finite|past the bending limit"),
        ("psi_s[0]", 4.0, r"psi_s is past the bending limit: tendon q\[\d\]"),
        ("psi_s[2]", -4.0, "psi_s is past the bending limit"),
    ],
)
def test_parameters_with_non_finite_or_out_of_limit_starts_fail_initialization(
    cs, parameter, value, match
):
    assert cs.init(**{parameter: value}) == ERROR
    assert re.search(match, cs.last()), cs.logged.messages


def test_a_start_the_python_runs_accept_initializes(cs, robot):
    """The bending limit is the Python runs' rule: this psi_s is within it."""
    psi_s = [1.2, 0.3, 0.0, 0.0, 2.9, -1.0]
    lo, hi = robot.tendon_limits()
    q0 = robot.tendon_lengths(psi_s)
    assert np.all((lo <= q0) & (q0 <= hi))
    assert cs.init(**{f"psi_s[{i}]": x for i, x in enumerate(psi_s)}) == OK
    _finite_outputs(cs)


def test_bending_past_theta_max_during_a_run_is_a_warning_once(cs):
    robot = Robot()
    lo, _ = robot.tendon_limits()
    assert cs.init(**{"psi_s[0]": 3.0}) == OK  # q[0] = 38 mm, 0.57 mm above its limit
    assert cs.set([VRS["q_dot[0]"]], [-1000.0]) == OK
    assert cs.do_step(0.0, 1e-3) == WARNING  # q[0] = 37 mm < lo[0] = 37.43 mm
    assert "q[0]" in cs.last(WARNING) and "length limits" in cs.last(WARNING)
    assert cs.get(["q[0]"])[0] < lo[0]  # the run goes on: the step was taken
    assert cs.do_step(1e-3, 1e-3) == OK  # still past the limit: said once per excursion
    assert cs.set([VRS["q_dot[0]"]], [+1000.0]) == OK
    assert cs.do_step(2e-3, 3e-3) == OK  # back within
    assert cs.set([VRS["q_dot[0]"]], [-1000.0]) == OK
    assert cs.do_step(5e-3, 3e-3) == WARNING  # a new excursion
    _finite_outputs(cs)


def test_fmu_plant_warns_when_bending_past_theta_max(fmu_path):
    from tdcr_sys.fmi.plant import FmuPlant

    with FmuPlant(fmu_path, dt=1e-3) as plant:
        plant.reset(psi_s=[3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        push = np.r_[-1000.0, np.zeros(8)]
        with pytest.warns(RuntimeWarning, match=r"t = 0\.0 s: .*q\[0\].*length limits"):
            plant.step(push)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            plant.step(push)  # once per excursion


# ------------------------------------------- states by value reference (ME)


def test_states_can_be_set_by_value_reference_in_continuous_time_mode(me, robot):
    """FMI 2.0.5 (ME state table, rule 5) and FMI 3.0.2 (3.2): continuous-time states."""
    assert me.init() == OK
    me.enter_continuous_time_mode()
    q = robot.tendon_lengths([0.4, 1.0, 0.2, -0.5, 0.0, 0.0]) + np.linspace(0.0, 0.8, 9)
    vrs = [VRS[f"q[{i}]"] for i in range(9)]
    assert me.set(vrs[:4], q[:4].tolist()) == OK  # a part of them
    assert me.set(vrs[4:] + [VRS["q_dot[1]"]], q[4:].tolist() + [3.0]) == OK  # with an input
    got = np.array(me.get(OUTPUTS))
    assert np.max(np.abs(got - tfmi.reference_outputs(robot, q))) <= 1e-9
    assert me.get(["der(q[1])"]) == [3.0]
    assert me.set([vrs[0]], [math.inf]) == ERROR  # checked like fmi*SetContinuousStates
    if not me.v3:  # (an FMI 3 error terminates the instance)
        assert me.get(["q[0]"]) == [q[0]]
        assert me.set([vrs[0]], [1e300]) == ERROR and "not finite" in me.last()


def test_states_by_value_reference_follow_each_version_s_event_mode_rule(me):
    """FMI 3.0.2 allows them in Event Mode, FMI 2.0.5 only in Continuous-Time Mode."""
    assert me.init() == OK  # Event Mode
    status = me.set([VRS["q[0]"]], [51.0])
    if me.v3:
        assert status == OK and me.get(["q[0]"]) == [51.0]
    else:
        assert status == ERROR and "ContinuousTimeMode" in me.last()


def test_states_cannot_be_set_by_value_reference_in_co_simulation(cs):
    assert cs.init() == OK
    assert cs.set([VRS["q[0]"]], [51.0]) == ERROR
    assert "continuous-time state" in cs.last()


# ------------------------------------------------- FMI 3 state machine


def test_fmi3_has_no_getter_in_instantiated(unzipped3):
    """FMI 3.0.2, 2.3.3: no fmi3Get{VariableType} before fmi3EnterInitializationMode."""
    logged = Fmi3Log()
    s = open_fmi3(unzipped3, FMU3Slave, logged)
    try:
        with pytest.raises(FMICallException):
            s.getFloat64([VRS["S[0]"]])
        assert "not allowed in state Instantiated" in logged.last_error()
        s.reset()
        s.enterInitializationMode(startTime=0.0)
        assert s.getFloat64([VRS["S[0]"]]) == [50.0]  # from Initialization Mode on
    finally:
        s.freeInstance()
