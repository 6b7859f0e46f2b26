"""closed_loop(task=...): the orientation tasks' loop, its parameters, plants, metrics and
records, and that the position task's loop is the paper loop as before.

The orientation angle of the metrics is checked against an independent computation (the
arccos of the directions' dot product; scipy's rotation vector of R_d R^T), the running
metrics against the whole-run metrics, as tests/unit/test_recording.py does for the
position task.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdcr_sys.errors import ParameterError, UnreachableError
from tdcr_sys.loop import LOOP_OUTPUTS, LoopEvaluator, block_kind, closed_loop, loop_outputs
from tdcr_sys.parameters import BLOCK_PARAMS, loop_parameters
from tdcr_sys.plants.jacobi import JacobiPlant
from tdcr_sys.plants.lagged import LaggedPlant
from tdcr_sys.plants.system import SystemPlant
from tdcr_sys.recording import RunningMetrics, Signals, settling_keys
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import get_scenario
from tdcr_sys.simulate import compute_metrics, simulate
from tdcr_sys.so3 import orientation_angles
from tdcr_sys.workspace import orientation_scenario, reach_direction

ROBOT = Robot()
DT = 1e-3


@pytest.mark.parametrize("task, extra", [("pointing", 3), ("pose", 9)])
def test_the_orientation_loops_append_their_outputs(task, extra):
    loop = closed_loop(f"{task}-circle", dt=DT, task=task)
    position = closed_loop(dt=DT)
    n = position.noutputs
    assert loop.output_labels[:n] == position.output_labels  # the position loop's, first
    assert loop.noutputs == n + 3 + 9 + extra
    assert loop_outputs(task) == LOOP_OUTPUTS + ("e_o", "rot", "dir_d" if extra == 3 else "rot_d")
    assert loop.task == task and position.task == "position"
    assert dict(loop.context.parts)["controller"] == block_kind("controller", task)
    assert dict(loop.context.parts)["tendon_map"] == "tendon_map"
    assert set(loop.params) == set(loop_parameters(task))
    assert (
        set(position.params)
        == set(loop_parameters())
        == {k for values in BLOCK_PARAMS.values() for k in values}
    )


def test_the_task_parameters_reach_their_blocks_and_change_at_run_time():
    loop = closed_loop("pose-circle", dt=DT, task="pose", ko=5.0, orientation_weight=80.0)
    blocks = {s.name: s for s in loop.syslist}
    assert blocks["controller"].params["ko"] == 5.0
    assert blocks["ik"].params["orientation_weight"] == 80.0
    x = loop.initial_state([0.3, 0.2, 0.2, 1.0, 0.1, 2.0])
    w = [loop.output_labels.index(f"q_dot_cmd[{i}]") for i in range(9)]
    slow = LoopEvaluator(loop).output(0.0, x)[w]
    fast = LoopEvaluator(loop, {"ko": 50.0}).output(0.0, x)[w]
    assert not np.allclose(slow, fast)
    again = closed_loop("pose-circle", dt=DT, task="pose", ko=50.0, orientation_weight=80.0)
    assert np.array_equal(LoopEvaluator(again).output(0.0, x)[w], fast)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"ko": 3.0}, "ko apply to the orientation tasks"),
        ({"adaptive_damping": 1.0}, "adaptive_damping apply"),
        ({"task": "pointing", "ko": -1.0}, "ko must be >= 0"),
        ({"task": "twist"}, "task"),
        ({"task": "pointing", "orientation_weight": 0.0}, "orientation_weight"),
    ],
)
def test_bad_task_parameters_are_refused_by_name(kwargs, needle):
    kwargs = {"scenario": "pointing-circle", **kwargs}
    with pytest.raises(ParameterError, match=needle):
        closed_loop(dt=DT, **kwargs)


def test_the_task_is_the_loops_structure_not_a_run_time_parameter():
    position = closed_loop(dt=DT)
    with pytest.raises(ParameterError, match="ko apply to the orientation tasks"):
        position.check_params({"ko": 2.0})
    with pytest.raises(ParameterError, match="structure"):
        closed_loop("pointing-circle", dt=DT, task="pointing").check_params({"task": "pose"})


def test_an_orientation_task_needs_a_desired_orientation():
    with pytest.raises(ParameterError, match="needs a trajectory with a desired"):
        closed_loop("circle", dt=DT, task="pointing")
    with pytest.raises(ParameterError, match="rotation"):
        closed_loop("pointing-circle", dt=DT, task="pose")


@pytest.mark.parametrize("make", ["lagged", "jacobi", "custom"])
def test_the_plants_give_the_rotation_through_the_protocol(make):
    plants = {
        "lagged": LaggedPlant(ROBOT, 0.02),
        "jacobi": JacobiPlant(ROBOT),
        "custom": SystemPlant(ROBOT, closed_loop(dt=DT).plant.block(DT, orientation=True)),
    }
    loop = closed_loop("pointing-circle", dt=DT, task="pointing", plant=plants[make])
    x = loop.initial_state([0.3, 0.2, 0.2, 1.0, 0.1, 2.0])
    y = LoopEvaluator(loop).output(0.0, x)
    rot = y[[loop.output_labels.index(f"rot[{i}]") for i in range(9)]].reshape(3, 3)
    np.testing.assert_allclose(rot, ROBOT.forward([0.3, 0.2, 0.2, 1.0, 0.1, 2.0])[:3, :3])


def test_a_plant_without_the_rotation_is_refused_by_name():
    plain = SystemPlant(ROBOT, closed_loop(dt=DT).plant.block(DT))
    with pytest.raises(ParameterError, match="'custom' plant has no tip rotation"):
        closed_loop("pointing-circle", dt=DT, task="pointing", plant=plain)
    from tdcr_sys.plants.fmu import FmuFilePlant

    with pytest.raises(ParameterError, match="'fmu' plant has no tip rotation"):
        FmuFilePlant(ROBOT).block(DT, orientation=True)


def independent_angles(task, sig):
    """The orientation error, deg, by arccos of the directions' dot product or scipy."""
    rot = sig["rot"].T.reshape(-1, 3, 3)
    if task == "pointing":
        cos = np.einsum("ni,in->n", rot[:, :, 2], sig["dir_d"])
        return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    rot_d = sig["rot_d"].T.reshape(-1, 3, 3)
    vec = Rotation.from_matrix(rot_d @ rot.transpose(0, 2, 1)).as_rotvec()
    return np.degrees(np.linalg.norm(vec, axis=1))


@pytest.fixture(scope="module", params=["pointing", "pose"])
def run(request):
    task = request.param
    return task, simulate(f"{task}-circle", task=task, duration=6.0)


def test_the_orientation_angle_is_measured_not_read_off_e_o(run):
    task, res = run
    desired = res.outputs["dir_d" if task == "pointing" else "rot_d"]
    mine = np.degrees(orientation_angles(res.outputs["rot"], desired))
    np.testing.assert_allclose(mine, independent_angles(task, res.outputs), atol=1e-6)
    e_o = np.linalg.norm(res.outputs["e_o"], axis=0)
    big = mine > 5.0
    assert big.any()
    if task == "pointing":
        # |e_o| is the sine of the angle, not the angle
        np.testing.assert_allclose(e_o[big], np.sin(np.radians(mine[big])), rtol=1e-9)
        assert np.all(np.degrees(e_o[big]) < mine[big])


def test_orientation_metrics_running_equal_whole_and_settle(run):
    task, res = run
    ref = compute_metrics(res.time, res.outputs, res.system.robot, res.system.params)
    got = {k: v for k, v in res.metrics.items() if k not in ("wall_time_s", "steps")}
    assert got == ref and list(got) == list(ref)
    keys = settling_keys("orientation", "deg")
    assert set(keys) <= set(ref)
    angle = independent_angles(task, res.outputs)
    settle = ref["orientation_settling_time_s"]
    assert 0.5 < settle < 3.0
    k = int(round(settle / DT))
    assert angle[k - 1] >= 1.0 - 1e-6 and np.all(angle[k:] < 1.0 + 1e-6)
    assert ref["max_orientation_error_deg"] == pytest.approx(angle.max(), abs=1e-6)
    assert ref["max_orientation_error_after_settling_deg"] < 1.0
    # chunk by chunk, in other chunks
    labels = res.system.output_labels
    y = np.vstack([res.outputs[lab] for lab in labels])
    rm = RunningMetrics(labels, res.system.robot, res.system.params)
    for a in range(0, y.shape[1], 777):
        rm.add(res.time[a : a + 777], y[:, a : a + 777])
    assert rm.result(DT) == ref


def test_position_metrics_have_no_orientation_keys():
    res = simulate("circle", duration=0.2)
    assert not set(settling_keys("orientation", "deg")) & set(res.metrics)
    assert "task" not in res.params and "pointing_target_mm" not in res.params


def test_the_summary_records_task_and_pointing_target(tmp_path):
    res = simulate("pointing-circle", task="pointing", duration=0.2)
    res.write(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["params"]["pointing_target_mm"] == [0.0, 0.0, 250.0]
    assert summary["params"]["task"] == "pointing" and summary["params"]["ko"] == 30.0
    assert "orientation_settling_time_s" in summary
    header = (tmp_path / "result.csv").read_text().splitlines()[0].split(",")
    assert header[1:] == res.system.output_labels and header[-1] == "dir_d[2]"


def test_a_robot_that_cannot_point_at_the_default_target_gets_the_nearest():
    """theta_max = 2 rad: the tip on the circle cannot point at (0, 0, 250); the loop's
    scenario moves the target down its vertical to one it can point at from every point of
    the check (verified here by reach_direction at other points too)."""
    robot = Robot(theta_max=2.0)
    scen = orientation_scenario(get_scenario("pointing-circle"), robot)
    target = np.array(scen.pointing_target_mm)
    assert target[:2].tolist() == [0.0, 0.0] and target[2] < 250.0
    assert scen.trajectory.target == tuple(target)
    path = scen.trajectory.path
    for t in (1.3, 11.0, 23.7):
        p = np.array(path.position(t))
        assert reach_direction(robot, p, target - p) is not None
    assert orientation_scenario(get_scenario("pointing-circle"), ROBOT) is get_scenario(
        "pointing-circle"
    )
    loop = closed_loop("pose-circle", dt=DT, task="pose", robot=robot)
    assert loop.scenario.pointing_target_mm == tuple(target)
    res = simulate("pointing-circle", task="pointing", duration=0.01, robot=robot)
    assert res.params["pointing_target_mm"] == target.tolist()
    with pytest.raises(UnreachableError, match="no pointing target"):
        orientation_scenario(get_scenario("pointing-circle"), Robot(theta_max=0.3))


def test_position_metrics_are_unchanged_by_the_orientation_code():
    """Signals without rot give exactly the position keys, in the old order."""
    t = np.arange(10) * DT
    sig = Signals()
    for name, n in (("e", 3), ("q", 9), ("omega", 9), ("hold", 9)):
        for i in range(n):
            sig[f"{name}[{i}]"] = np.full(10, 50.0 if name == "q" else 0.0)
    m = compute_metrics(t, sig, Robot(), {"omega_max": 0.5})
    assert list(m)[:6] == list(settling_keys())
    assert list(m)[6] == "max_tendon_limit_violation_mm"


def test_an_orientation_that_never_settles_is_printed_so():
    from tdcr_sys.run_report import format_metrics

    text = format_metrics(
        {"orientation_settling_time_s": None, "max_orientation_error_after_settling_deg": None}
    )
    assert "orientation_settling_time_s               never" in text
    assert text.rstrip().endswith("n/a")
