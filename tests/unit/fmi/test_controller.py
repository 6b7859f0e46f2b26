"""The controller FMU against the Python blocks: the chain trajectory -> controller -> ik ->
tendon_map -> motor of ``closed_loop`` on random inputs and parameter sets, in FMI 2.0 and
3.0, ModelExchange and CoSimulation; its waypoint paths against WaypointTrajectory; its
python-control block in a closed loop.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from support.fmu import loop_blocks_chain, replaced_member

from tdcr_sys import Robot, blocks
from tdcr_sys.errors import FmuError
from tdcr_sys.fmi.controller_description import controller_start_values
from tdcr_sys.loop import closed_loop
from tdcr_sys.scenarios import StaticPoint, WaypointTrajectory

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from tdcr_sys.fmi.controller import FmuController, fmu_controller_block  # noqa: E402

ROBOT = Robot()
N_INPUTS = 150
# loop settings (closed_loop's keywords), each run on the one default FMU by parameters
CASES = {
    "circle": {},
    "paper": {"disturbance": "paper", "damping": 0.2, "dist_phase": 0.3},
    "differential": {
        "disturbance": "differential",
        "saturation": "scale",
        "objective": "min-bending",
        "k0": 2.5,
        "psi0": [0.2, 0.1, 0.3, -1.0, 0.1, 2.0],
    },
    "spiral": {
        "scenario": "spiral",
        "kp": [[20.0, 1.0, 0.0], [0.0, 25.0, 0.5], [0.0, 0.0, 30.0]],
        "omega_max": 2.0,
        "pulley_radius": 8.0,
    },
    "point": {"trajectory": StaticPoint((30.0, 20.0, 100.0)), "hold": False, "k0": 0.0},
}


def runtime_parameters(**settings) -> dict:
    """The FMU parameters whose values differ from the default build's for these settings."""
    default, _ = controller_start_values()
    wanted, _ = controller_start_values(**settings)
    return {n: v for n, v in wanted.items() if v != default[n]}


def random_inputs(rng, straight: bool):
    """A measured (p, psi, q) near a random pose; straight: every segment unbent."""
    psi = np.empty(6)
    psi[0::2] = 0.0 if straight else rng.uniform(0.05, 1.2, 3)
    psi[1::2] = rng.uniform(-math.pi, math.pi, 3)
    p = ROBOT.tip(psi) + rng.normal(0.0, 2.0, 3)
    q = ROBOT.tendon_lengths(psi) + rng.normal(0.0, 4.0, 9) * (rng.uniform() < 0.3)
    return p, psi, q


@pytest.mark.parametrize("case", list(CASES))
def test_outputs_equal_the_python_blocks(path, case):
    """Bit for bit on bent poses (the same operations); 1e-12 relative on straight ones,
    where Python's IK falls back to numpy's pinv and the C to its own SVD."""
    settings = CASES[case]
    reference = loop_blocks_chain(closed_loop(robot=ROBOT, **settings))
    rng = np.random.default_rng(sum(map(ord, case)))
    with FmuController(path, parameters=runtime_parameters(**settings)) as fmu:
        for k in range(N_INPUTS):
            straight = k % 10 == 0
            p, psi, q = random_inputs(rng, straight)
            t = float(rng.uniform(0.0, 60.0))
            got, want = fmu.outputs(t, p, psi, q), reference(t, p, psi, q)
            if straight:
                assert np.all(np.abs(got - want) <= 1e-12 * np.maximum(1.0, np.abs(want)))
            else:
                assert np.array_equal(got, want), (k, np.max(np.abs(got - want)))


def test_co_simulation_equals_model_exchange_bit_for_bit(path, version, tmp_path):
    """doStep to t_k + dt gives the outputs at that time for the inputs set before it."""
    from support.fmu import open_fmi2, open_fmi3

    from tdcr_sys.fmi.controller_description import (
        CONTROLLER_INPUT_NAMES,
        CONTROLLER_OUTPUT_NAMES,
    )

    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [vr[n] for n in CONTROLLER_INPUT_NAMES]
    outs = [vr[n] for n in CONTROLLER_OUTPUT_NAMES]
    rng = np.random.default_rng(5)
    dt = 1e-3
    if version == "3.0":
        from fmpy.fmi3 import FMU3Slave

        unzipped = fmpy.extract(str(path), unzipdir=str(tmp_path / "unzipped"))
        cs = open_fmi3(unzipped, FMU3Slave)
        cs.enterInitializationMode(startTime=0.0)
        cs.exitInitializationMode()
        setter, getter = cs.setFloat64, cs.getFloat64
    else:
        from fmpy.fmi2 import FMU2Slave

        cs = open_fmi2(path, FMU2Slave, tmp_path)
        cs.setupExperiment(startTime=0.0)
        cs.enterInitializationMode()
        cs.exitInitializationMode()
        setter, getter = cs.setReal, cs.getReal
    try:
        with FmuController(path) as me:
            for k in range(40):
                p, psi, q = random_inputs(rng, straight=False)
                setter(ins, np.r_[p, psi, q].tolist())
                cs.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
                got = np.array(getter(outs))
                assert np.array_equal(got, me.outputs(k * dt + dt, p, psi, q))
    finally:
        cs.terminate()
        cs.freeInstance()


def waypoint_sets():
    rng = np.random.default_rng(11)
    out = [(np.array([0.0, 2.0]), rng.uniform(-40, 40, (2, 3)) + [0, 0, 100])]
    for n in (3, 7, 32):
        t = np.cumsum(rng.uniform(0.05, 2.0, n)) - 0.5
        out.append((t, rng.uniform(-40, 40, (n, 3)) + [0, 0, 100]))
    return out


@pytest.mark.parametrize("where", ["parameters", "resource file"])
def test_waypoint_paths_equal_waypoint_trajectory(path, file_path, where, tmp_path):
    """p_d is the scipy spline's position (1e-12 relative), the chain's q_dot_cmd its
    velocity; before the first waypoint the first is held, after the last one the last
    (end=hold) or the path has ended (end=error).  The resource file is read at
    initialization: a copy of the FMU with another file follows that file."""
    for i, (t, pts) in enumerate(waypoint_sets()):
        for end in ("hold", "error"):
            traj = WaypointTrajectory(t, pts, end=end)
            if where == "parameters":
                fmu_path, params = path, runtime_parameters(trajectory=traj)
            else:
                rows = "".join(
                    ",".join(map(repr, (a, *b))) + "\n" for a, b in zip(t.tolist(), pts.tolist())
                )
                fmu_path = replaced_member(
                    file_path,
                    tmp_path / f"w{i}.fmu",
                    "resources/waypoints.csv",
                    ("t,x,y,z\n" + rows).encode(),
                )
                params = {"trajectory_end": 1 if end == "hold" else 0}
            reference = loop_blocks_chain(closed_loop(robot=ROBOT, trajectory=traj))
            p, psi, q = random_inputs(np.random.default_rng(len(t)), straight=False)
            times = np.r_[t[0] - 0.3, np.linspace(t[0], t[-1], 23), t[-1]]
            with FmuController(fmu_path, parameters=params) as fmu:
                for s in times:
                    got, want = fmu.outputs(s, p, psi, q), reference(s, p, psi, q)
                    assert np.all(np.abs(got - want) <= 1e-12 * np.maximum(1.0, np.abs(want)))
                late = t[-1] + 0.5
                if end == "hold":
                    assert np.array_equal(fmu.outputs(late, p, psi, q)[9:12], pts[-1])
                else:
                    with pytest.raises(FmuError, match="path ends at t = "):
                        fmu.outputs(late, p, psi, q)


@pytest.mark.filterwarnings("ignore:Unused output")
def test_block_closes_the_loop_as_the_python_blocks(path):
    """The FMU block with the Python plant: the tip of closed_loop's run within 1e-9 mm."""
    import control as ct

    dt, n = 1e-3, 150
    block = fmu_controller_block(path, dt=dt, parameters=runtime_parameters(disturbance="paper"))
    try:
        assert block.fmu.output_names[0] == "q_dot[0]"
        loop = ct.interconnect(
            [block, blocks.plant_block(ROBOT, dt)],
            inplist=[],
            outlist=blocks.signal("p", 3),
            outputs=blocks.signal("p", 3),
            dt=dt,
        )
        x0 = ROBOT.tendon_lengths(np.zeros(6))
        times = np.arange(n + 1) * dt
        got = ct.input_output_response(loop, times, 0, x0).outputs
    finally:
        block.fmu.close()
    ref_sys = closed_loop(robot=ROBOT, disturbance="paper")
    want = ct.input_output_response(ref_sys, times, 0, x0).outputs[:3]
    assert np.max(np.abs(got - want)) <= 1e-9
