"""The compiled engine's orientation tasks (fmu/engine.c with fmu/orientation.c) against the
Python blocks of tdcr_sys.task_blocks, run by simulate() with engine="fast".

As tests/unit/compiled/test_engine.py does for the position task: the same loop twice,
the tip within 1e-9 mm and the orientation error e_o within 1e-9 rad at every step, every
other output within 1e-9, the metrics equal; over the pointing and pose scenarios, other
desired orientations (a fixed point, waypoint directions, a turning frame on the spiral),
gains, weights and damping, a bent start, the Jacobi plant and the continuous loop.  The
errors (a trajectory without a C twin, a path reaching its pointing target) must be the
Python engine's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdcr_sys.compiled import engine
from tdcr_sys.errors import NonFiniteError, ParameterError
from tdcr_sys.orientation_paths import OrientedWaypoints, PointAt, TurningPose
from tdcr_sys.plants.jacobi import JacobiPlant
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle, Spiral, StaticPoint, WaypointTrajectory
from tdcr_sys.simulate import simulate

from .test_engine import BENT, assert_same_metrics

TIP_TOL = 1e-9  # mm
ANGLE_TOL = 1e-9  # rad
DURATION = 0.6  # s


def both(duration=DURATION, **kw):
    """(fast, compiled) results of the same run."""
    return (
        simulate(duration=duration, engine="fast", **kw),
        simulate(duration=duration, engine="compiled", **kw),
    )


def assert_same_task_run(fast, comp):
    """Tip within 1e-9 mm and e_o within 1e-9 rad at every step; the rest within 1e-9."""
    assert comp.outputs.keys() == fast.outputs.keys()
    assert list(fast.outputs)[-3:] != list(fast.outputs)[:3]
    np.testing.assert_array_equal(comp.time, fast.time)
    tip = np.max(np.abs(comp.outputs["p"] - fast.outputs["p"]))
    assert tip <= TIP_TOL, f"tip differs by {tip:.3g} mm"
    e_o = np.max(np.abs(comp.outputs["e_o"] - fast.outputs["e_o"]))
    assert e_o <= ANGLE_TOL, f"e_o differs by {e_o:.3g} rad"
    for key in fast.outputs:
        np.testing.assert_allclose(comp.outputs[key], fast.outputs[key], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(comp.states, fast.states, rtol=0, atol=1e-9)


def turning_spiral():
    return TurningPose(Spiral(), Rotation.from_rotvec([0.3, -0.4, 0.1]).as_matrix(), 0.4)


def direction_waypoints():
    t = np.linspace(0.0, 1.0, 6)
    pts = np.c_[40.0 * np.cos(t), 30.0 * np.sin(t), 110.0 + 5.0 * t]
    dirs = np.c_[0.3 * np.sin(2 * t), 0.2 * np.cos(t), 1.0 + 0 * t]
    return OrientedWaypoints(WaypointTrajectory(t, pts, end="hold"), directions=dirs)


CASES = {
    "pointing-circle": dict(scenario="pointing-circle", task="pointing"),
    "pose-circle": dict(scenario="pose-circle", task="pose"),
    "pointing-on-the-pose-circle": dict(scenario="pose-circle", task="pointing"),
    "position-on-the-pointing-circle": dict(scenario="pointing-circle", task="position"),
    "paper-disturbance": dict(scenario="pointing-circle", task="pointing", disturbance="paper"),
    "ko-matrix": dict(
        scenario="pose-circle", task="pose", ko=[[20.0, 1.0, 0], [1.0, 25.0, 0], [0, 0, 10.0]]
    ),
    "weight-and-damping": dict(
        scenario="pointing-circle",
        task="pointing",
        orientation_weight=60.0,
        adaptive_damping=20.0,
        damping=0.3,
    ),
    "undamped": dict(scenario="pose-circle", task="pose", adaptive_damping=0.0, psi_s=BENT),
    "min-bending": dict(
        scenario="pointing-circle", task="pointing", objective="min-bending", k0=0.5
    ),
    "fixed-point": dict(
        task="pointing", trajectory=PointAt(StaticPoint((30.0, 20.0, 120.0)), (0.0, 0.0, 300.0))
    ),
    "turning-spiral": dict(scenario="spiral", task="pose", trajectory=turning_spiral()),
    "waypoint-directions": dict(task="pointing", trajectory=direction_waypoints(), duration=1.2),
    "coarse-dt": dict(scenario="pose-circle", task="pose", dt=4e-3),
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_orientation_tasks_equal_the_python_blocks(case):
    kw = dict(CASES[case])
    fast, comp = both(**{"duration": DURATION, **kw})
    assert_same_task_run(fast, comp) if kw.get("task") != "position" else None
    assert_same_metrics(fast, comp)


@pytest.mark.parametrize("task", ["pointing", "pose"])
def test_from_a_bent_start(task):
    fast, comp = both(scenario=f"{task}-circle", task=task, psi_s=BENT)
    assert_same_task_run(fast, comp)


def test_the_orientation_metrics_come_along():
    fast, comp = both(scenario="pointing-circle", task="pointing", duration=2.0)
    assert fast.metrics["orientation_settling_time_s"] is not None
    assert_same_metrics(fast, comp)


@pytest.mark.parametrize("task", ["pointing", "pose"])
def test_the_jacobi_plant(task):
    robot = Robot()
    out = []
    for eng in ("fast", "compiled"):
        out.append(
            simulate(
                f"{task}-circle",
                task=task,
                duration=DURATION,
                engine=eng,
                robot=robot,
                plant=JacobiPlant(robot),
            )
        )
    assert_same_task_run(*out)


def test_the_continuous_loop_of_the_adaptive_solver():
    fast, comp = both(
        scenario="pointing-circle", task="pointing", solver="adaptive", duration=0.2, dt=1e-2
    )
    tip = np.max(np.abs(comp.outputs["p"] - fast.outputs["p"]))
    assert tip <= 1e-7  # two LSODA runs on right-hand sides equal to round-off
    np.testing.assert_allclose(comp.outputs["e_o"], fast.outputs["e_o"], rtol=0, atol=1e-9)


def test_output_counts_of_the_engine():
    lib = engine.engine_library()
    assert [lib.tdcr_engine_noutputs(t) for t in (0, 1, 2, 3, -1)] == [60, 75, 81, -1, -1]


def test_quaternion_waypoints_are_refused_by_name_before_the_run():
    path = WaypointTrajectory([0.0, 1.0], [[40.0, 0.0, 120.0], [30.0, 10.0, 120.0]])
    quat = OrientedWaypoints(path, quaternions=[[1, 0, 0, 0], [1, 0.1, 0, 0]])
    with pytest.raises(ParameterError, match="quaternion waypoints.*engine='fast'"):
        simulate(trajectory=quat, task="pose", duration=0.5, engine="compiled")
    # the Python engine runs it
    simulate(trajectory=quat, task="pose", duration=0.05)


def test_a_path_reaching_its_pointing_target_raises_the_pythons_error():
    """A fixed point that is its own pointing target has no direction at all; a circle
    through its target reaches it at t = 0 in both engines alike."""
    through = PointAt(Circle(), Circle().position(0.3))
    errors = []
    for eng in ("fast", "compiled"):
        with pytest.raises(ParameterError) as info:
            simulate(trajectory=through, task="pointing", duration=0.5, engine=eng)
        errors.append(str(info.value))
    assert errors[0] == errors[1] and "reaches the pointing target" in errors[0]
    assert "t = 0.3 s" in errors[0]


def test_a_non_finite_value_of_the_task_ik_names_block_signal_and_time_as_python():
    """w_cmd = Ko e_o stays finite (|e_o| <= 1), the IK's weighted rows overflow."""
    got = []
    for eng in ("fast", "compiled"):
        with pytest.raises(NonFiniteError) as info:
            simulate("pointing-circle", task="pointing", duration=0.05, engine=eng, ko=1e308)
        e = info.value
        got.append((str(e), e.block, e.signal, e.time))
    assert got[0] == got[1]
    assert got[0][1] == "ik" and got[0][2].startswith("psi_dot[")
    assert not math.isnan(got[0][3])
