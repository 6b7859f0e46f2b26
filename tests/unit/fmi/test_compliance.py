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


# ------------------------------------------- trial states (Model Exchange)


def _set_states(me, q):
    arr = (ctypes.c_double * 9)(*q)
    call = me.fmu.fmi3SetContinuousStates if me.v3 else me.fmu.fmi2SetContinuousStates
    return me._status(call, me.c, arr, 9)


def _completed(me):
    flags = [ctypes.c_bool() if me.v3 else ctypes.c_int() for _ in range(2)]
    call = me.fmu.fmi3CompletedIntegratorStep if me.v3 else me.fmu.fmi2CompletedIntegratorStep
    return me._status(call, me.c, True, *[ctypes.byref(f) for f in flags])


def test_trial_states_past_theta_max_are_no_warning_the_accepted_ones_are(me, robot):
    """CVODE (fmusim) tries states past theta_max and steps back; a warning from
    SetContinuousStates stopped it ("right-hand side routine failed"). The state it
    accepts (CompletedIntegratorStep) is warned of, once per excursion."""
    assert me.init(**{"psi_s[0]": 3.0}) == OK
    me.enter_continuous_time_mode()
    lo, _ = robot.tendon_limits()
    inside = robot.tendon_lengths([3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    past = inside.copy()
    past[0] = lo[0] - 0.5
    for q in (past, inside, past, past):  # the integrator's trials
        assert _set_states(me, q) == OK
    assert sum("length limits" in m for _, m in me.logged.messages) == 0
    assert _completed(me) == WARNING  # the accepted state is past the limit
    assert "CompletedIntegratorStep" in me.last(WARNING) and "q[0]" in me.last(WARNING)
    assert _set_states(me, past) == OK
    assert _completed(me) == OK  # the same excursion: said once
    assert _set_states(me, inside) == OK and _completed(me) == OK  # back within
    assert _set_states(me, past) == OK and _completed(me) == WARNING  # a new excursion
    assert me.get(["q[0]"]) == [past[0]]  # the state is set all the same


# ------------------------------------------------------ a freed instance

_FREED = """
import ctypes, sys
import fmpy
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

fmu, version = sys.argv[1], sys.argv[2]
md = fmpy.read_model_description(fmu)
unzipped = fmpy.extract(fmu, unzipdir=sys.argv[3])
kind = FMU3Slave if version == "3.0" else FMU2Slave
inst = kind(guid=md.guid, unzipDirectory=unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
inst.instantiate()
c = inst.component
lib = inst.dll
if version == "3.0":
    lib.fmi3FreeInstance(c)
    lib.fmi3FreeInstance(c)  # twice
    status = lib.fmi3EnterInitializationMode(c, False, 0.0, ctypes.c_double(0.0), False,
                                             ctypes.c_double(0.0))
    status2 = lib.fmi3Terminate(c)
else:
    lib.fmi2FreeInstance(c)
    lib.fmi2FreeInstance(c)  # twice: "double free" aborted the process
    status = lib.fmi2SetupExperiment(c, 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0,
                                     ctypes.c_double(0.0))
    status2 = lib.fmi2Terminate(c)
# a new instance works (it may reuse the freed one's memory)
again = kind(guid=md.guid, unzipDirectory=unzipped,
             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="u")
again.instantiate()
again.freeInstance()
print(status, status2)
"""


@pytest.mark.parametrize("model", ["plant", "controller"])
def test_a_freed_instance_is_harmless(model, fmi_version, fmu_path, tmp_path_factory, tmp_path):
    """Undefined by the standard, but cheap to make harmless: a call after freeInstance
    (it segfaulted in the FMI 3 controller) and a second freeInstance (FMI 2: "double
    free", abort) return an error or do nothing, in a process of their own."""
    import subprocess
    import sys

    if model == "plant":
        path = fmu_path
    else:
        from support.fmu import controller_fmu

        path = controller_fmu(fmi_version, tmp_path_factory)
    script = tmp_path / "freed.py"
    script.write_text(_FREED)
    proc = subprocess.run(
        [sys.executable, str(script), str(path), fmi_version, str(tmp_path / "unzipped")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == [str(ERROR), str(ERROR)]
