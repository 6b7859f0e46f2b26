"""The compiled engine (fmu/engine.c through tdcr_sys.compiled.engine) against simulate().

Every comparison runs the same loop twice through :func:`tdcr_sys.simulate.simulate`,
with ``engine="fast"`` (the Python blocks, the reference) and ``engine="compiled"``
(the C mirror), and asks for the tip within 1e-9 mm at every step: short runs from
straight (over their first second) and from bent starts (psi_s away from straight),
over circle, spiral, the three disturbances, both saturations and objectives, damping,
a Kp matrix, a model robot other than the robot, fixed points and waypoints.  The
errors (what the engine refuses, a non-finite value, a path that ended, no compiler)
must be the Python engine's, in type and message.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdcr_sys import blocks
from tdcr_sys.compiled import engine
from tdcr_sys.errors import (
    NonFiniteError,
    ParameterError,
    SolverError,
    ToolNotFoundError,
    UnreachableError,
)
from tdcr_sys.loop import LoopEvaluator, closed_loop, initial_state
from tdcr_sys.recording import Keeper, Recorder, RunningMetrics
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import WaypointTrajectory
from tdcr_sys.simulate import SUMMARY_KEYS, simulate

TIP_TOL = 1e-9  # mm
BENT = [0.35, 0.6, 0.25, -1.2, 0.4, 2.5]  # rad: every segment bent, phi all different
DURATION = 0.4  # s per comparison: 400 steps, ~0.06 s of Python each


def both(duration=DURATION, **kw):
    """(fast, compiled) results of the same run."""
    return (
        simulate(duration=duration, engine="fast", **kw),
        simulate(duration=duration, engine="compiled", **kw),
    )


def assert_same_run(fast, comp, tol=TIP_TOL):
    """Tip within tol mm at every step; every output and state within 1e-9 relative."""
    assert comp.params["engine"] == "compiled" and fast.params["engine"] == "fast"
    assert comp.outputs.keys() == fast.outputs.keys()
    np.testing.assert_array_equal(comp.time, fast.time)
    tip = np.max(np.abs(comp.outputs["p"] - fast.outputs["p"]))
    assert tip <= tol, f"tip differs by {tip:.3g} mm"
    for key in fast.outputs:
        np.testing.assert_allclose(comp.outputs[key], fast.outputs[key], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(comp.states, fast.states, rtol=0, atol=1e-9)


def assert_same_metrics(fast, comp):
    """Every metric equal (floats to 1e-9 relative), except the wall time."""
    assert fast.metrics.keys() == comp.metrics.keys()
    for key, val in fast.metrics.items():
        if key == "wall_time_s":
            continue
        got = comp.metrics[key]
        if isinstance(val, float):
            assert got == pytest.approx(val, rel=1e-9, abs=1e-12), key
        else:
            assert (
                got == pytest.approx(val, rel=1e-9, abs=1e-12) if val is not None else got is None
            )


CASES = {
    "circle": dict(scenario="circle"),
    "circle-paper": dict(scenario="circle", disturbance="paper"),
    "circle-differential": dict(scenario="circle", disturbance="differential"),
    "spiral": dict(scenario="spiral"),
    "spiral-paper": dict(scenario="spiral", disturbance="paper"),
    "scale": dict(scenario="circle", saturation="scale"),
    "min-bending": dict(scenario="circle", objective="min-bending"),
    "damping": dict(scenario="circle", damping=0.7),
    "kp-matrix": dict(scenario="circle", kp=[[30.0, 2.0, 0.0], [-1.0, 20.0, 0.0], [0, 0, 45.0]]),
    "k0-zero": dict(scenario="circle", k0=0.0),
    "psi0": dict(scenario="circle", psi0=[0.2, 0.4, 0.1, -0.3, 0.05, 3.0]),
    "no-hold-fast-motors": dict(scenario="circle", hold=False, omega_max=2.0),
    "half-compensated": dict(scenario="spiral", disturbance="paper", compensation=0.5),
    "model-error": dict(scenario="circle", model_robot=Robot(d=4.3, segment_lengths=(49, 51, 50))),
    # the plant's segment lengths: the engine shares one chain pass between plant and IK
    "model-d-error": dict(scenario="circle", model_robot=Robot(d=4.3, segment_offset=0.2)),
    "robot": dict(scenario="circle", robot=Robot(d=3.5, segment_offset=0.3)),
    "point": dict(scenario="circle", trajectory=(20.0, -15.0, 130.0)),
    "coarse-dt": dict(scenario="spiral", disturbance="differential", dt=4e-3),
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_equals_fast_from_straight(case):
    fast, comp = both(**CASES[case])
    assert_same_run(fast, comp)


@pytest.mark.parametrize(
    "case", ["circle", "circle-differential", "spiral", "scale", "min-bending", "model-error"]
)
def test_compiled_equals_fast_from_a_bent_start(case):
    fast, comp = both(psi_s=BENT, **CASES[case])
    assert_same_run(fast, comp)


def test_metrics_and_summary_are_the_fast_engines(tmp_path):
    fast, comp = both(scenario="circle", disturbance="paper", duration=1.0, omega_max=0.3)
    assert fast.metrics["saturation_fraction"] > 0  # the case exercises the limits
    assert_same_metrics(fast, comp)
    assert set(SUMMARY_KEYS) <= set(comp.metrics)
    # the result object carries the same system and params (engine aside)
    assert {k: v for k, v in comp.params.items() if k != "engine"} == {
        k: v for k, v in fast.params.items() if k != "engine"
    }
    assert comp.system.output_labels == fast.system.output_labels


def test_bounded_copy_and_stream_are_the_fast_engines(tmp_path):
    from tdcr_sys.recording import ResultStream

    out = {}
    for eng in ("fast", "compiled"):
        stream = ResultStream(tmp_path / f"{eng}.csv", "csv", 7)
        out[eng] = simulate("circle", duration=0.5, engine=eng, stream=stream, max_points=40)
        assert out[eng].stride > 1
    fast, comp = out["fast"], out["compiled"]
    np.testing.assert_array_equal(comp.time, fast.time)
    assert_same_run(fast, comp)
    assert comp.result_file["rows"] == fast.result_file["rows"]


def waypoints(end):
    return WaypointTrajectory(
        [0.0, 0.2, 0.45], [[40.0, 0.0, 120.0], [30.0, 20.0, 125.0], [10.0, 30.0, 118.0]], end=end
    )


def test_waypoints_and_their_held_end():
    fast, comp = both(trajectory=waypoints("hold"), duration=0.55)
    assert_same_run(fast, comp)
    # past the path's end the target is the last waypoint itself
    np.testing.assert_array_equal(comp.outputs["p_d"][:, -1], [10.0, 30.0, 118.0])


def test_waypoint_csv_past_its_end_is_refused_as_by_the_fast_engine(tmp_path):
    csv = tmp_path / "hook.csv"
    csv.write_text("t,x,y,z\n0,40,0,120\n0.2,30,20,125\n0.45,10,30,118\n")
    traj = WaypointTrajectory.from_csv(csv)
    errors = []
    for eng in ("fast", "compiled"):
        with pytest.raises(ParameterError) as info:
            simulate(trajectory=traj, duration=0.6, engine=eng)
        errors.append(str(info.value))
    assert errors[0] == errors[1] and "ends at 0.45 s" in errors[0]
    # within its span the path runs
    assert_same_run(*both(trajectory=traj, duration=0.45))


def _recorder(sys, steps):
    metrics = RunningMetrics(sys.output_labels, sys.robot, sys.params)
    return Recorder(sys.output_labels, metrics, Keeper(steps + 1, sys.noutputs, 9, None))


def test_a_path_ending_inside_the_c_run_raises_the_trajectorys_own_error():
    # past the up-front check (called directly): the C trajectory reports the end
    sys = closed_loop(trajectory=waypoints("error"), dt=1e-3)
    x0 = initial_state(sys)
    with pytest.raises(ParameterError) as ref:
        LoopEvaluator(sys).step(0.451, x0)
    with pytest.raises(ParameterError) as got:
        engine.run_compiled(sys, 600, 1e-3, x0, False, _recorder(sys, 600))
    assert str(got.value) == str(ref.value)
    assert "asked for t = 0.451 s" in str(got.value)


def test_a_non_finite_value_names_block_signal_and_time_as_python():
    got = []
    for eng in ("fast", "compiled"):
        with pytest.raises(NonFiniteError) as info:
            simulate("circle", duration=0.05, engine=eng, kp=1e308)
        e = info.value
        got.append((str(e), e.block, e.signal, e.time))
    assert got[0] == got[1]
    assert got[0][1:] == ("controller", "v_cmd[0]", 0.0)


def test_a_non_finite_plant_output_later_in_a_run_names_the_plant():
    # motors without a speed or length limit and a huge gain: the tendons run
    # away until the plant's configuration overflows
    with pytest.raises(NonFiniteError) as info:
        simulate("circle", engine="compiled", omega_max=1e300, hold=False, kp=1e3, duration=0.2)
    e = info.value
    assert e.block == "plant" and e.signal.startswith(("p[", "psi[")) and 0.0 < e.time < 0.2
    assert f"at t = {e.time:.6g} s" in str(e)
    # the Python engine stops at the same step with the same words (it raised
    # math.sin's "math domain error" once theta had overflowed)
    with pytest.raises(NonFiniteError) as fast:
        simulate("circle", omega_max=1e300, hold=False, kp=1e3, duration=0.2)
    assert str(fast.value) == str(e)


def test_unreachable_points_are_refused_as_by_the_fast_engine():
    got = []
    for eng in ("fast", "compiled"):
        with pytest.raises(UnreachableError) as info:
            simulate(
                trajectory=waypoints("hold"), duration=0.3, engine=eng, segment_lengths=(40, 40, 40)
            )
        got.append(str(info.value))
    assert got[0] == got[1]


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"plant": "plant"}, r"replacement plant.*engine='fast'"),
        ({"trajectory": lambda t: (40.0, 0.0, 120.0 + t)}, r"built-in trajectories.*FunctionTr"),
        ({"robot": Robot(segment_lengths=(50, 50))}, r"3 segments of 3 tendons"),
    ],
)
def test_what_the_compiled_engine_does_not_run_is_refused(kwargs, needle):
    if kwargs.get("plant") == "plant":
        kwargs = {"plant": blocks.plant_block(Robot(), 1e-3)}
    with pytest.raises(ParameterError, match=needle):
        simulate("circle", duration=0.01, engine="compiled", **kwargs)


def test_no_compiler_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-c-compiler-tdcr")
    monkeypatch.setenv("TDCR_SYS_CACHE", str(tmp_path))
    with pytest.raises(ToolNotFoundError, match=r"no-such-c-compiler-tdcr.*not found"):
        simulate("circle", duration=0.01, engine="compiled")


def test_library_is_built_once_and_reports_its_layout():
    lib = engine.engine_library()
    assert engine.engine_library() is lib
    assert lib.tdcr_engine_noutputs(0) == closed_loop(dt=1e-3).noutputs


def test_the_benchs_floor_runs_the_same_steps():
    import ctypes

    lib = engine.engine_library()
    sys = closed_loop("circle", "paper", dt=1e-3)
    loop = engine.LoopStructs.of(sys)
    st = engine.Status()
    x_run, x_floor = initial_state(sys), initial_state(sys)
    assert lib.tdcr_engine_run(*loop.pointers, 1e-3, 0, 300, x_run, None, None, st) == 0
    assert lib.tdcr_engine_floor(*loop.pointers, 1e-3, 0, 300, x_floor, ctypes.byref(st)) == 0
    np.testing.assert_array_equal(x_floor, x_run)
    assert not np.array_equal(x_run, initial_state(sys))
    assert math.isfinite(engine.floor_seconds(sys, 300, 1e-3, initial_state(sys), repeat=1))


@pytest.mark.parametrize(
    "scenario, disturbance, psi_s",
    [
        ("circle", "none", None),
        ("spiral", "paper", None),
        ("circle", "differential", [0.3, 0.5, 0.2, -1.0, 0.1, 2.0]),
    ],
)
def test_adaptive_solver_in_c_equals_the_python_blocks(scenario, disturbance, psi_s):
    """LSODA on the C blocks' right-hand side takes the Python blocks' steps."""
    kw = dict(solver="adaptive", duration=1.0, psi_s=psi_s)
    fast = simulate(scenario, disturbance, **kw)
    got = simulate(scenario, disturbance, engine="compiled", **kw)
    assert got.params["engine"] == "compiled" and got.params["solver"] == "adaptive"
    np.testing.assert_array_equal(got.time, fast.time)
    assert np.abs(got.outputs["p"] - fast.outputs["p"]).max() <= TIP_TOL
    np.testing.assert_allclose(got.outputs["q_dot"], fast.outputs["q_dot"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.states, fast.states, rtol=0, atol=1e-9)


@pytest.mark.filterwarnings("ignore:lsoda")
def test_a_run_away_continuous_loop_fails_as_on_the_python_blocks():
    # unlimited motors, no hold, a huge gain: LSODA gives up on both engines alike
    kw = dict(solver="adaptive", duration=0.2, omega_max=1e300, hold=False, kp=1e3)
    errors = []
    for eng in ("fast", "compiled"):
        with pytest.raises((NonFiniteError, SolverError)) as info:
            simulate("circle", engine=eng, **kw)
        errors.append(info.value)
    assert type(errors[0]) is type(errors[1]) and str(errors[0]) == str(errors[1])
