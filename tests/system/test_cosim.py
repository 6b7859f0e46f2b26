"""FMU co-simulation of the closed loop: the FMU replaces the python-control plant."""

import json
import shutil

import numpy as np
import pytest
from support.fmu import plant_fmu
from support.runs import run, sharing

from tdcr_sys.cli import main
from tdcr_sys.simulate import simulate

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the FMU")


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory):
    return plant_fmu("2.0", tmp_path_factory)


@pytest.mark.parametrize(
    "disturbance",
    [sharing("none", scenario="circle", disturbance="none"), "differential"],
)
def test_cosimulated_circle_reproduces_the_python_run(fmu_path, disturbance):
    from tdcr_sys.fmi.plant import fmu_plant_block

    plant = fmu_plant_block(fmu_path, dt=1e-3)
    # the whole circle undisturbed; the disturbed one for its first 10 s (the
    # disturbance path is the same from the first step)
    duration = 30.0 if disturbance == "none" else 10.0
    co = simulate("circle", disturbance, plant=plant, duration=duration)
    # the disturbed reference from the compiled engine (the Python engine's bits,
    # tests/unit/compiled): a whole Python run for 10 s of it would cost more
    extra = {} if disturbance == "none" else {"engine": "compiled"}
    ref = run("circle", disturbance, **extra)
    assert [s.name for s in co.system.syslist] == [s.name for s in ref.system.syslist]
    assert co.system.syslist[-1] is plant
    n = len(co.time)
    assert np.abs(co.outputs["p"] - ref.outputs["p"][:, :n]).max() <= 1e-6
    assert np.abs(co.outputs["q"] - ref.outputs["q"][:, :n]).max() <= 1e-6
    if n == len(ref.time):
        assert co.metrics["settling_time_s"] == ref.metrics["settling_time_s"]
    assert plant.fmu.steps == co.metrics["steps"] + 1


def test_cosimulated_loop_runs_on_the_fmi3_fmu(tmp_path_factory):
    from tdcr_sys.fmi.plant import fmu_plant_block

    fmu3 = plant_fmu("3.0", tmp_path_factory)
    co = simulate("circle", "none", duration=0.3, plant=fmu_plant_block(fmu3, 1e-3))
    assert co.system.syslist[-1].fmu.fmi3
    ref = simulate("circle", "none", duration=0.3)
    assert np.abs(co.outputs["p"] - ref.outputs["p"]).max() <= 1e-9


def test_fmu_plant_block_follows_python_control_engine(fmu_path):
    """python-control's own engine drives the same block: the FMU state stays in sync."""
    from tdcr_sys.fmi.plant import fmu_plant_block

    co = simulate(
        "spiral", "paper", duration=0.3, plant=fmu_plant_block(fmu_path, 1e-3), engine="control"
    )
    ref = simulate("spiral", "paper", duration=0.3)
    assert np.abs(co.outputs["p"] - ref.outputs["p"]).max() <= 1e-9


def test_fmu_plant_block_built_on_the_fly_leaves_no_files(tmp_path, monkeypatch):
    import tempfile

    from tdcr_sys.fmi.plant import fmu_plant_block

    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    plant = fmu_plant_block(dt=1e-3)  # no path: builds the FMU in a temporary folder
    assert plant.fmu.step(np.zeros(9)).shape == (18,)
    plant.fmu.close()
    assert list(scratch.iterdir()) == []


def test_cli_plant_fmu_writes_the_same_results(fmu_path, tmp_path):
    a, b = tmp_path / "fmu", tmp_path / "py"
    args = ["simulate", "--duration", "3", "--no-companion"]
    fmu = ["--plant", "fmu", "--fmu", str(fmu_path), "--dpi", "50"]
    assert main(args + fmu + ["--out", str(a)]) == 0
    assert main(args + ["--no-figures", "--out", str(b)]) == 0  # the figures: run a
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    for key in ("settling_time_s", "max_error_after_settling_mm", "saturation_fraction"):
        assert sa[key] == sb[key]
    ca = np.loadtxt(a / "result.csv", delimiter=",", skiprows=1)
    cb = np.loadtxt(b / "result.csv", delimiter=",", skiprows=1)
    assert np.abs(ca - cb).max() <= 1e-6
    assert (a / "circle_figure.png").exists()
