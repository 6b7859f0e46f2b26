"""The controller FMU of the orientation tasks (task "pointing" and "pose") against the Python
blocks of closed_loop(task=...): the chain trajectory -> controller -> ik -> tendon_map ->
motor on random inputs and parameter sets, in FMI 2.0 and 3.0; FMPy's validation and
check_fmu; its block closing the loop with the Python plant; the checks of its parameters as
the Python loop's.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from support.fmu import controller_fmu, task_blocks_chain

from tdcr_sys import Robot, blocks
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi.controller_description import controller_names, controller_start_values
from tdcr_sys.loop import closed_loop
from tdcr_sys.orientation_paths import PointAt, TurningPose
from tdcr_sys.scenarios import Circle, Spiral

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from tdcr_sys.fmi.check import check_fmu  # noqa: E402
from tdcr_sys.fmi.controller import FmuController, fmu_controller_block  # noqa: E402

ROBOT = Robot()
N_INPUTS = 120


@pytest.fixture(scope="module", params=["pointing", "pose"])
def task(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def task_path(version, task, tmp_path_factory):
    """The controller FMU of the task's scenario (built once per session)."""
    return controller_fmu(version, tmp_path_factory, scenario=f"{task}-circle", task=task)


def runtime_parameters(task: str, **settings) -> dict:
    """The FMU parameters whose values differ from the task's default build for these settings."""
    scenario = f"{task}-circle"
    default, _ = controller_start_values(scenario=scenario, task=task)
    wanted, _ = controller_start_values(scenario=scenario, task=task, **settings)
    return {n: v for n, v in wanted.items() if v != default[n]}


def random_inputs(rng, straight: bool):
    """A measured (p, psi, q, rot) near a random pose (rot a nearby pose's: an orientation
    error)."""
    psi = np.empty(6)
    psi[0::2] = 0.0 if straight else rng.uniform(0.05, 1.2, 3)
    psi[1::2] = rng.uniform(-math.pi, math.pi, 3)
    p = ROBOT.tip(psi) + rng.normal(0.0, 2.0, 3)
    q = ROBOT.tendon_lengths(psi) + rng.normal(0.0, 4.0, 9) * (rng.uniform() < 0.3)
    rot = ROBOT.forward(psi + rng.normal(0.0, 0.1, 6))[:3, :3].ravel()
    return p, psi, q, rot


CASES = {
    "defaults": {},
    "gains": {"ko": 12.0, "kp": [[20.0, 1.0, 0.0], [0.0, 25.0, 0.5], [0.0, 0.0, 30.0]]},
    "ko-matrix": {"ko": [[10.0, 1.0, 0.0], [1.0, 20.0, 0.0], [0.0, 0.0, 5.0]]},
    "weight-damping": {"orientation_weight": 80.0, "adaptive_damping": 20.0, "damping": 0.3},
    "undamped": {"adaptive_damping": 0.0, "disturbance": "paper"},
    "null-space": {"objective": "min-bending", "k0": 2.0, "psi0": [0.2, 0.1, 0.3, -1, 0.1, 2]},
}


@pytest.mark.parametrize("case", list(CASES))
def test_outputs_equal_the_python_blocks(task_path, task, case):
    """Bit for bit where the IK takes the same operations; 1e-12 relative (of the largest
    output) where Python's IK falls back to numpy's pinv (straight poses without damping)."""
    settings = CASES[case]
    loop = closed_loop(f"{task}-circle", robot=ROBOT, task=task, **settings)
    reference = task_blocks_chain(loop)
    rng = np.random.default_rng(sum(map(ord, case + task)))
    with FmuController(task_path, parameters=runtime_parameters(task, **settings)) as fmu:
        assert fmu.task == task and fmu.input_names[-1] == "rot[8]"
        assert fmu.output_names == controller_names(task)[1]
        for k in range(N_INPUTS):
            straight = k % 10 == 0
            p, psi, q, rot = random_inputs(rng, straight)
            t = float(rng.uniform(0.0, 60.0))
            got, want = fmu.outputs(t, p, psi, q, rot), reference(t, p, psi, q, rot)
            if straight and settings.get("adaptive_damping") == 0.0:
                assert np.all(np.abs(got - want) <= 1e-12 * np.maximum(1.0, np.abs(want).max()))
            else:
                assert np.array_equal(got, want), (k, np.max(np.abs(got - want)))


@pytest.mark.parametrize(
    "orientation",
    [
        PointAt(Spiral(), (20.0, -10.0, 300.0)),
        TurningPose(Circle(40.0, 20.0, 100.0), np.eye(3), -0.3),
    ],
    ids=["point-at-spiral", "turning"],
)
def test_other_desired_orientations_by_their_parameters(task_path, task, orientation):
    if task == "pose" and isinstance(orientation, PointAt):
        pytest.skip("a pose needs a frame")
    loop = closed_loop(trajectory=orientation, robot=ROBOT, task=task)
    reference = task_blocks_chain(loop)
    base, _ = controller_start_values(scenario=f"{task}-circle", task=task)
    mine, _ = controller_start_values(trajectory=orientation, task=task)
    changed = {n: v for n, v in mine.items() if v != base[n]}
    rng = np.random.default_rng(7)
    with FmuController(task_path, parameters=changed) as fmu:
        for _ in range(40):
            p, psi, q, rot = random_inputs(rng, False)
            t = float(rng.uniform(0.0, 40.0))
            assert np.array_equal(fmu.outputs(t, p, psi, q, rot), reference(t, p, psi, q, rot))


def test_validation_and_check_fmu_pass(task_path):
    report = check_fmu(task_path)
    assert report["ok"], report
    assert all(m["max_error"] <= 1e-9 for m in report["modes"].values())


@pytest.mark.filterwarnings("ignore:Unused output")
def test_block_closes_the_loop_as_the_python_blocks(task_path, task):
    """The FMU block with the Python plant's rotation: the tip and the orientation error of
    closed_loop(task=...)'s run within 1e-9."""
    import control as ct

    dt, n = 1e-3, 150
    block = fmu_controller_block(task_path, dt=dt)
    outs = blocks.signal("p", 3) + blocks.signal("e_o", 3)
    try:
        loop = ct.interconnect(
            [block, blocks.plant_block(ROBOT, dt, orientation=True)],
            inplist=[],
            outlist=outs,
            outputs=outs,
            dt=dt,
        )
        x0 = ROBOT.tendon_lengths(np.zeros(6))
        times = np.arange(n + 1) * dt
        got = ct.input_output_response(loop, times, 0, x0).outputs
    finally:
        block.fmu.close()
    ref_sys = closed_loop(f"{task}-circle", robot=ROBOT, task=task, dt=dt)
    rows = [ref_sys.output_labels.index(lab) for lab in outs]
    want = ct.input_output_response(ref_sys, times, 0, x0).outputs[rows]
    assert np.max(np.abs(got - want)) <= 1e-9
    assert np.max(np.abs(want[3:])) > 0.1  # an orientation error to remove


@pytest.mark.parametrize(
    "parameters, message",
    [
        ({"task": 1}, None),  # the task the FMU is built for (1 or 2): checked below
        ({"ko": -1.0}, "ko must be >= 0"),
        ({"use_ko_matrix": True, "ko_matrix[0]": -5.0}, "ko_matrix must be positive semidefinite"),
        ({"orientation_weight": 0.0}, "orientation_weight must be > 0"),
        ({"adaptive_damping": -1.0}, "adaptive_damping must be >= 0"),
        ({"orientation": 2}, "orientation must be 0"),
        ({"orientation": 1, "rotation0[0]": 2.0}, "rotation0 must be a rotation matrix"),
        ({"orientation": 1, "rate": math.inf}, "non-finite value inf"),
    ],
)
def test_bad_task_parameters_fail_initialization(task_path, task, parameters, message):
    if parameters == {"task": 1}:
        other = 2 if task == "pointing" else 1
        with pytest.raises(FmuError, match=f"task is {other}, but this FMU is built for task"):
            FmuController(task_path, parameters={"task": other})
        return
    with pytest.raises(FmuError, match=message):
        FmuController(task_path, parameters=parameters)


def test_a_pose_fmu_needs_a_frame_and_python_agrees(version, tmp_path_factory):
    path = controller_fmu(version, tmp_path_factory, scenario="pose-circle", task="pose")
    with pytest.raises(FmuError, match="task pose needs a frame"):
        FmuController(path, parameters={"orientation": 0})
    with pytest.raises(ParameterError, match="rotation"):
        closed_loop("pointing-circle", task="pose")


def test_rot_is_an_input_of_the_task_fmu_only(task_path, task, version):
    rng = np.random.default_rng(3)
    p, psi, q, rot = random_inputs(rng, False)
    with FmuController(task_path) as fmu:
        with pytest.raises(ParameterError, match="takes the measured tip rotation"):
            fmu.outputs(0.1, p, psi, q)
        good = fmu.outputs(0.2, p, psi, q, rot)
        bad = rot.copy()
        bad[4] = math.nan
        with pytest.raises(FmuError, match="non-finite value"):
            fmu.outputs(0.2, p, psi, q, bad)
        if version == "3.0":  # fmi3Error terminates the instance: start over
            fmu.reset()
        assert np.array_equal(fmu.outputs(0.2, p, psi, q, rot), good)
        assert np.all(np.isfinite(good))


def test_a_path_through_its_pointing_target_is_an_error(version, tmp_path_factory):
    """The FMU refuses the time the path reaches its target, as the Python PointAt does."""
    path = controller_fmu(version, tmp_path_factory, scenario="pointing-circle", task="pointing")
    through = {f"pointing_target[{i}]": v for i, v in enumerate(Circle().position(0.0))}
    rng = np.random.default_rng(4)
    p, psi, q, rot = random_inputs(rng, False)
    with FmuController(path, parameters=through) as fmu:
        assert np.all(np.isfinite(fmu.outputs(1.0, p, psi, q, rot)))
        with pytest.raises(FmuError, match="reaches its pointing target"):
            fmu.outputs(0.0, p, psi, q, rot)
    with pytest.raises(ParameterError, match="reaches the pointing target"):
        PointAt(Circle(), Circle().position(0.0)).direction(0.0)


def test_the_position_fmu_has_no_task_variables(path):
    with FmuController(path) as fmu:
        assert fmu.task == "position" and "rot[0]" not in fmu.input_names
        with pytest.raises(ParameterError, match="takes no rot"):
            fmu.outputs(0.0, np.zeros(3), np.zeros(6), np.full(9, 50.0), np.eye(3).ravel())
    with pytest.raises(ParameterError, match="ko apply to the orientation tasks' controller"):
        controller_start_values(ko=3.0)
