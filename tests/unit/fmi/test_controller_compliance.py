"""Bad input to the controller FMU, FMI 2.0 and 3.0: parameters out of range (refused by the
Python loop alike), malformed waypoint resources (refused by WaypointTrajectory.from_csv
alike), non-finite inputs, steps past stopTime or past the end of the path, parameters after
initialization, unknown variables: an error status with a message, never a NaN output.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from support.fmu import (
    Fmi2Log,
    Fmi3Log,
    open_fmi2,
    open_fmi3,
    replaced_member,
)

from tdcr_sys import Robot
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi.controller_description import controller_start_values
from tdcr_sys.scenarios import Circle, WaypointTrajectory

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402

from tdcr_sys.fmi.controller import FmuController  # noqa: E402

STRAIGHT = Robot().tip(np.zeros(6)), np.zeros(6), Robot().tendon_lengths(np.zeros(6))
WAYPOINTS_3 = {"trajectory": 3, "n_waypoints": 3, "waypoint_t[0]": 0.0, "waypoint_t[1]": 1.0}
WAYPOINTS_3 |= {"waypoint_t[2]": 2.0}


def python_refuses(settings):
    with pytest.raises(ParameterError):
        settings()


# (FMU parameters, the FMU's message, the same setting in Python)
PARAMETER_CASES = {
    "kp < 0": ({"kp": -1.0}, "kp must be >= 0", lambda: controller_start_values(kp=-1.0)),
    "Kp not PSD": (
        {"use_kp_matrix": True, "kp_matrix[1]": 100.0},
        "kp_matrix must be positive semidefinite",
        lambda: controller_start_values(kp=[[30, 100, 0], [0, 30, 0], [0, 0, 30]]),
    ),
    "k0 < 0": ({"k0": -0.5}, "k0 must be >= 0", lambda: controller_start_values(k0=-0.5)),
    "damping < 0": ({"damping": -1.0}, "damping", lambda: controller_start_values(damping=-1)),
    "damping too small to square": (
        {"damping": 1e-200},
        "damping must be 0 or >= 1e-100",
        lambda: controller_start_values(damping=1e-200),
    ),
    "omega_max 0": (
        {"omega_max": 0.0},
        "omega_max must be > 0",
        lambda: controller_start_values(omega_max=0.0),
    ),
    "pulley_radius < 0": (
        {"pulley_radius": -2.0},
        "pulley_radius must be > 0",
        lambda: controller_start_values(pulley_radius=-2.0),
    ),
    "compensation > 1": (
        {"compensation": 1.5},
        r"compensation must be in \[0, 1\]",
        lambda: controller_start_values(compensation=1.5),
    ),
    "objective unknown": (
        {"objective": 2},
        "objective must be 0",
        lambda: controller_start_values(objective="other"),
    ),
    "saturation unknown": (
        {"saturation": 5},
        "saturation must be 0",
        lambda: controller_start_values(saturation="none"),
    ),
    "trajectory unknown": ({"trajectory": 9}, "trajectory must be 0", None),
    "trajectory_end unknown": ({"trajectory_end": 2}, "trajectory_end must be 0", None),
    "theta_max > pi": (
        {"theta_max": 4.0},
        r"theta_max must be in \(0, pi\]",
        lambda: Robot(theta_max=4.0),
    ),
    "theta_max 0": ({"theta_max": 0.0}, "theta_max must be in", lambda: Robot(theta_max=0.0)),
    "S <= 0": (
        {"S[1]": 0.0},
        r"S\[1\] must be > 0",
        lambda: Robot(segment_lengths=(50.0, 0.0, 50.0)),
    ),
    "d 0": ({"d": 0.0}, "d must be > 0", lambda: Robot(d=0.0)),
    "holes coincide": (
        {"gamma[1]": 2.0 * math.pi},
        "coincide modulo 2",
        lambda: Robot(hole_angles=((0.0, 2.0 * math.pi, 4.0), (0.7, 2.8, 4.9), (1.4, 3.5, 5.6))),
    ),
    "radius 0": ({"radius": 0.0}, "radius must be > 0", lambda: Circle(radius=0.0)),
    "period < 0": ({"period": -1.0}, "period must be > 0", lambda: Circle(period=-1.0)),
    "one waypoint": (
        {"trajectory": 3, "n_waypoints": 1},
        r"n_waypoints must be in \[2, 32\]",
        lambda: WaypointTrajectory([0.0], [[0.0, 0.0, 100.0]]),
    ),
    "times not increasing": (
        WAYPOINTS_3 | {"waypoint_t[2]": 1.0},
        "strictly increasing",
        lambda: WaypointTrajectory([0.0, 1.0, 1.0], np.zeros((3, 3))),
    ),
}


@pytest.mark.parametrize("case", list(PARAMETER_CASES))
def test_parameters_out_of_range_fail_initialization(path, case):
    parameters, message, python = PARAMETER_CASES[case]
    with pytest.raises(FmuError, match=message):
        FmuController(path, parameters=parameters)
    if python is not None:
        python_refuses(python)


BAD_FILES = {
    "a column missing": (b"t,x,y\n0,1,2\n1,2,3\n", "lacks column z"),
    "a column twice": (b"t,x,t,y,z\n0,1,0,2,3\n1,2,1,3,4\n", "column t more than once"),
    "no number": (b"t,x,y,z\n0,1,2,3\n1,a,2,3\n", "line 3: x must be a finite number"),
    "nan": (b"t,x,y,z\n0,1,2,nan\n1,2,3,4\n", "line 2: z must be a finite number"),
    "a short row": (b"t,x,y,z\n0,1,2,3\n1,2\n", "line 3: fewer fields"),
    "one row": (b"t,x,y,z\n0,1,2,3\n", "at least 2"),
    "times repeat": (b"t,x,y,z\n0,1,2,3\n0,2,3,4\n", "strictly increasing"),
    "empty": (b"", "is empty"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_malformed_waypoint_resources_fail_initialization(file_path, case, tmp_path):
    data, message = BAD_FILES[case]
    broken = replaced_member(file_path, tmp_path / "b.fmu", "resources/waypoints.csv", data)
    with pytest.raises(FmuError, match=message):
        FmuController(broken)
    csv = tmp_path / "waypoints.csv"
    csv.write_bytes(data)
    python_refuses(lambda: WaypointTrajectory.from_csv(csv))


def test_a_missing_resource_or_a_file_python_reads_alike(file_path, tmp_path):
    gone = replaced_member(file_path, tmp_path / "g.fmu", "resources/waypoints.csv", None)
    with pytest.raises(FmuError, match="cannot open the waypoint file"):
        FmuController(gone)
    # a byte order mark, other column order, an extra column and a blank line are fine
    data = "\ufeffz, t ,note,x,y\n90,0,a,40,0\n\n95,1,b,45,5\n90,2,c,40,10\n".encode()
    odd = replaced_member(file_path, tmp_path / "o.fmu", "resources/waypoints.csv", data)
    with FmuController(odd) as a, FmuController(file_path) as b:
        for t in (0.0, 0.4, 1.3, 2.0):
            assert np.array_equal(a.outputs(t, *STRAIGHT), b.outputs(t, *STRAIGHT))


def test_non_finite_inputs_are_errors(path, version):
    with FmuController(path) as fmu:
        good = fmu.outputs(0.5, *STRAIGHT)
        for bad in (math.nan, math.inf):
            p = STRAIGHT[0].copy()
            p[1] = bad
            with pytest.raises(FmuError, match="non-finite value"):
                fmu.outputs(0.5, p, *STRAIGHT[1:])
            if version == "3.0":  # fmi3Error terminates the instance: start over
                fmu.reset()
        assert np.array_equal(fmu.outputs(0.5, *STRAIGHT), good)


class Slave:
    """A CoSimulation instance of either version; calls return the FMI status."""

    def __init__(self, version, path, tmp_path):
        self.v3 = version == "3.0"
        self.logged = Fmi3Log() if self.v3 else Fmi2Log()
        if self.v3:
            self.fmu = open_fmi3(
                fmpy.extract(str(path), unzipdir=str(tmp_path / "u")), FMU3Slave, self.logged
            )
        else:
            self.fmu = open_fmi2(path, FMU2Slave, tmp_path, self.logged)
        md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

    def call(self, f, *args, **kw):
        try:
            f(*args, **kw)
            return 0
        except FMICallException as exc:
            return exc.status

    def init(self, stop_time=None, **parameters):
        f = self.fmu
        if self.v3:
            f.enterInitializationMode(startTime=0.0, stopTime=stop_time)
        else:
            f.setupExperiment(startTime=0.0, stopTime=stop_time)
            f.enterInitializationMode()
        for name, value in parameters.items():
            vr = [self.vr[name]]
            if isinstance(value, bool):
                f.setBoolean(vr, [value])
            elif isinstance(value, int):
                (f.setInt32 if self.v3 else f.setInteger)(vr, [value])
            else:
                (f.setFloat64 if self.v3 else f.setReal)(vr, [value])
        return self.call(f.exitInitializationMode)

    def step(self, t, h):
        return self.call(self.fmu.doStep, currentCommunicationPoint=t, communicationStepSize=h)

    def get(self, names):
        f = self.fmu
        return (f.getFloat64 if self.v3 else f.getReal)([self.vr[n] for n in names])

    def last_error(self):
        return self.logged.last_error()

    def free(self):
        self.call(self.fmu.terminate)
        self.fmu.freeInstance()


@pytest.fixture
def slave(version, path, tmp_path):
    s = Slave(version, path, tmp_path)
    yield s
    s.free()


def test_steps_past_stop_time_are_errors(slave):
    assert slave.init(stop_time=1.0) == 0
    assert slave.step(0.0, 1.0) == 0
    assert slave.step(1.0, 0.5) == 3
    assert "passes stopTime" in slave.last_error()


def test_a_step_past_the_end_of_the_path_is_an_error(slave):
    assert slave.init(**WAYPOINTS_3) == 0
    assert slave.step(0.0, 2.0) == 0  # up to the last waypoint
    p_d = slave.get(["p_d[0]", "p_d[1]", "p_d[2]"])
    assert all(math.isfinite(x) for x in p_d)
    assert slave.step(2.0, 0.5) == 3
    assert "the path ends at t = 2 s" in slave.last_error()
    if not slave.v3:  # FMI 2: the refused step changed nothing
        assert slave.get(["p_d[0]", "p_d[1]", "p_d[2]"]) == p_d


def test_integer_and_boolean_parameters_read_back_and_are_fixed_after_initialization(slave):
    f = slave.fmu
    assert slave.init(saturation=1, hold_at_limits=False) == 0
    get_int = f.getInt32 if slave.v3 else f.getInteger
    assert get_int([slave.vr["saturation"], slave.vr["trajectory"]]) == [1, 0]
    assert f.getBoolean([slave.vr["hold_at_limits"]]) == [False]
    set_int = f.setInt32 if slave.v3 else f.setInteger
    assert slave.call(set_int, [slave.vr["objective"]], [1]) == 3
    assert "fixed parameter" in slave.last_error()
    if not slave.v3:  # FMI 2: the instance goes on after the refused calls
        assert slave.call(f.setBoolean, [slave.vr["hold_at_limits"]], [True]) == 3
        assert slave.call(f.setReal, [slave.vr["kp"]], [10.0]) == 3
        assert slave.call(get_int, [slave.vr["kp"]]) == 3  # a Real is no Integer
        assert "no Integer variable" in slave.last_error()
        assert slave.call(f.getReal, [slave.vr["trajectory"]]) == 3
        assert slave.call(f.getString, [0]) == 3


def test_no_output_is_ever_nan(path):
    """A huge but finite input: every output finite, or an error; never NaN with OK."""
    with FmuController(path) as fmu:
        for scale in (1e3, 1e100, 1e300):
            p, psi, q = (x * 1.0 for x in STRAIGHT)
            try:
                out = fmu.outputs(1.0, p * scale, psi + 1.0, q * scale)
            except FmuError as exc:
                assert "not finite" in str(exc)
                fmu.reset()
            else:
                assert np.all(np.isfinite(out))


def test_fmu_controller_refuses_names_that_are_no_parameters(path):
    for name in ("kpp", "p[0]", "q_dot[1]"):
        with pytest.raises(ParameterError, match="is no parameter of the controller FMU"):
            FmuController(path, parameters={name: 1.0})
