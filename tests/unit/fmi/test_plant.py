"""FmuPlant and FmuPlantBlock: the FMU stepped from Python, for FMI 2.0 and FMI 3.0."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from support.fmu import (
    DT,
    N_STEPS,
    TOL,
    check_failed_instantiation,
    configurations,
    input_sequence,
    reference_plant,
    step_times,
)

from tdcr_sys import fmi as tfmi
from tdcr_sys.blocks import Block
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi.plant import FmuPlant, FmuPlantBlock, fmu_plant_block

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")

INSTANTIATION_MESSAGES = {
    "2.0": "missing instance name",
    "3.0": "fmi3InstantiateCoSimulation: missing instance name",
}


def test_fmu_plant_api(fmu_path, robot):
    psi_s = configurations()[4]
    q_dots = input_sequence(np.random.default_rng(5))
    times = step_times()
    with FmuPlant(fmu_path, dt=DT) as plant:
        y0 = plant.reset(psi_s=psi_s)
        assert plant.time == 0.0 and plant.steps == 0
        got = [y0] + [plant.step(u) for u in q_dots]
        assert plant.steps == N_STEPS and plant.time == N_STEPS * DT
        assert np.max(np.abs(np.array(got) - reference_plant(robot, psi_s, q_dots, times))) <= TOL
        named = plant.named_outputs()
        assert list(named) == list(tfmi.OUTPUT_NAMES) and named["q[8]"] == got[-1][17]
        # default reset: the FMU's psi_s start values (straight)
        assert np.array_equal(plant.reset()[9:], robot.tendon_lengths(np.zeros(6)))
        # reset from tendon lengths that are a tendon map
        q0 = robot.tendon_lengths(configurations()[1])
        assert np.max(np.abs(plant.reset(q0=q0)[9:] - q0)) <= 1e-9
        with pytest.raises(ParameterError, match="tendon map"):
            plant.reset(q0=q0 + np.r_[1.0, 1.0, 1.0, np.zeros(6)])  # common mode
        with pytest.raises(ParameterError):
            plant.step(np.zeros(8))
        with pytest.raises(FmuError, match="non-finite"):  # the FMU's own message
            plant.step(np.r_[np.zeros(8), np.nan])
        with pytest.raises(ParameterError, match="psi_s"):
            plant.reset(psi_s=[0.0] * 5)
    with pytest.raises(FmuError, match="closed"):
        plant.outputs()
    with pytest.raises(ParameterError, match="dt"):
        FmuPlant(fmu_path, dt=0.0)


def test_fmu_plant_errors_carry_the_fmi_call(fmu_path):
    with FmuPlant(fmu_path, dt=DT) as plant:
        with pytest.raises(FmuError) as info:
            plant.step(np.r_[np.zeros(8), np.nan])
    assert info.value.function.startswith(("fmi2SetReal", "fmi3SetFloat64"))
    assert info.value.status == 3 and info.value.path == str(fmu_path)


def test_fmu_plant_step_rejects_wrong_shapes(fmu_path):
    with FmuPlant(fmu_path, dt=DT) as plant:
        y0 = plant.outputs()
        for bad in (5.0, [5.0], np.ones((1, 9)), np.ones((9, 1))):
            with pytest.raises(ValueError, match="q_dot must be 9 tendon rates"):
                plant.step(bad)  # a scalar or a (1,) array must not be broadcast to all nine
        assert plant.steps == 0 and np.array_equal(plant.outputs(), y0)


def test_fmu_plant_failing_instantiation_says_why_and_leaves_no_files(
    fmu_path, fmi_version, tmp_path, monkeypatch
):
    message = INSTANTIATION_MESSAGES[fmi_version]
    check_failed_instantiation(fmu_path, tmp_path, monkeypatch, message)


def test_fmi3_and_fmi2_fmus_agree_bit_for_bit(fmu3_path, fmu2_path, robot):
    """One model.c: the FMI 3 and FMI 2 FMUs give identical outputs."""
    psi_s = configurations()[1]
    q_dots = input_sequence(np.random.default_rng(99))
    rows = []
    for path in (fmu3_path, fmu2_path):
        with FmuPlant(path, dt=DT) as plant:
            rows.append(np.array([plant.reset(psi_s=psi_s)] + [plant.step(u) for u in q_dots]))
    assert np.array_equal(rows[0], rows[1])
    assert np.max(np.abs(rows[0] - reference_plant(robot, psi_s, q_dots, step_times()))) <= TOL


def test_fmu_plant_block_declares_its_fmu_and_no_feedthrough(fmu_path):
    block = fmu_plant_block(fmu_path, dt=DT)
    assert isinstance(block, FmuPlantBlock) and isinstance(block, Block)
    assert isinstance(block.fmu, FmuPlant) and block.fmu.dt == block.dt == DT
    assert block.feedthrough is False and block.name == "plant"
    assert tuple(block.input_labels) == tfmi.INPUT_NAMES
    assert tuple(block.output_labels) == tfmi.OUTPUT_NAMES
    with pytest.raises(ParameterError, match="FmuPlant"):
        FmuPlantBlock(fmu_path)
    block.fmu.close()
