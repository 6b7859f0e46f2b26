"""The plants' protocol: kinds, couplings, states, what as_plant makes of a given plant."""

import numpy as np
import pytest

from tdcr_sys.blocks import plant_block
from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import closed_loop
from tdcr_sys.plants import PLANTS, Plant, as_plant, plant_class
from tdcr_sys.plants.jacobi import JacobiPlant, JacobiPlantBlock, MasterClock
from tdcr_sys.plants.lagged import LaggedPlant
from tdcr_sys.plants.system import SystemPlant
from tdcr_sys.robot import Robot

ROBOT = Robot()


@pytest.mark.parametrize("kind", sorted(PLANTS))
def test_every_registered_plant_is_a_plant_of_its_kind(kind):
    cls = plant_class(kind)
    assert issubclass(cls, Plant) and cls.kind == kind


def test_as_plant_knows_what_a_loop_is_given():
    assert as_plant(None, ROBOT).kind == "cc"
    assert as_plant("jacobi", ROBOT).coupling == "jacobi"
    block = JacobiPlantBlock(ROBOT, 1e-3)
    jac = as_plant(block, ROBOT)
    assert isinstance(jac, JacobiPlant) and jac.block(1e-3) is block
    custom = as_plant(plant_block(ROBOT, 1e-3), ROBOT)
    assert isinstance(custom, SystemPlant) and custom.kind == "custom"
    with pytest.raises(ParameterError, match="plant must be a python-control system"):
        as_plant("rubber", ROBOT)
    with pytest.raises(ParameterError, match="needs more than a robot"):
        as_plant("lagged", ROBOT)


def test_a_lagged_plant_starts_at_rest():
    plant = LaggedPlant(ROBOT, 0.05)
    q0 = ROBOT.tendon_lengths(np.full(6, 0.2))
    x0 = plant.initial_state(q0)
    assert np.array_equal(x0[:9], q0) and np.array_equal(x0[9:], np.zeros(9))
    loop = closed_loop(dt=1e-3, plant=plant)
    assert loop.nstates == 18 and loop.plant is plant
    assert np.array_equal(loop.initial_state(np.full(6, 0.2)), x0)


@pytest.mark.parametrize(
    "plant_dt, loop_dt, needle",
    [
        (1e-3, 0.0, "needs solver='fixed'"),
        (0.0, 1e-3, "needs solver='adaptive'"),
        (2e-3, 1e-3, "differs from the loop's"),
    ],
)
def test_a_plant_of_another_timebase_is_refused_in_words(plant_dt, loop_dt, needle):
    with pytest.raises(ParameterError, match=needle):
        closed_loop(dt=loop_dt, plant=plant_block(ROBOT, plant_dt))


def test_a_master_clock_reaches_the_trajectory_and_the_plant():
    times = np.arange(11) * 1e-3 + 1e-9
    sizes = np.full(10, 1e-3)
    loop = closed_loop(dt=1e-3, plant=JacobiPlant(ROBOT, MasterClock(times, sizes)))
    assert np.array_equal(loop.context.clock_times, times)
    assert type(loop.trajectory).__name__ == "ClockTrajectory"
    assert loop.path is loop.scenario.trajectory
    assert loop.trajectory.position(2e-3) == pytest.approx(loop.path.position(2e-3 + 1e-9))


def test_the_plant_tip_is_the_plant_output_of_the_states():
    psi = np.array([0.3, 0.2, 0.25, 1.0, 0.2, 2.0])
    q = ROBOT.tendon_lengths(psi)[:, None]
    assert np.allclose(as_plant(None, ROBOT).tip(q)[:, 0], ROBOT.tip(psi), atol=1e-12)
