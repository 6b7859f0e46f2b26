"""The SSP package of the loop with the Cosserat plant FMU in libcosim and Ecos against Python.

``build_ssp(plant="cosserat")`` puts the Cosserat plant FMU where the CC plant FMU was;
the Python side is :func:`tdcr_sys.cosim.simulate_jacobi` with the Cosserat plant of the
same rod and load behind the master's coupling (``JacobiPlant(plant=...)``), on the
importer's clock.  Not bit for bit as the CC package: the C rod solver's round-off against
the Python one (5.9e-10 mm open loop, tests/unit/fmi/test_cosserat_fmu.py) goes round the
loop.  Measured over the first second of the circle (1000 steps, tip force 0.05 N across,
E = 60 GPa): 3.1e-8 mm in the tip in both libcosim and Ecos, 3.6e-8 N in the tensions;
the bound is :data:`tdcr_sys.fmi.ssp_rod.ROD_RUN_TOL_MM` = 1e-7 (mm and N).
"""

import importlib.util
import shutil
import zipfile

import numpy as np
import pytest

from tdcr_sys.cosim import plant_tip, run_ssp, simulate_jacobi
from tdcr_sys.errors import ParameterError
from tdcr_sys.fmi.ssp_rod import ROD_RUN_TOL_MM, TENSIONS

pytestmark = [
    pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the FMUs"),
    pytest.mark.skipif(importlib.util.find_spec("lxml") is None, reason="needs lxml"),
]

DT = 1e-3
STEPS = 1000
ROD = {"tip_force": [0.0, 0.05, 0.0], "youngs_modulus": 60.0}
ROD_PLANT = {"kind": "cosserat", "tip_force": [0.0, 0.05, 0.0], "youngs_modulus": 60.0}
RECORD = [("plant", [f"p[{i}]" for i in range(3)] + list(TENSIONS))]
MODULES = {"libcosim": "libcosimpy", "ecos": "ecospy"}


@pytest.fixture(scope="module")
def rod_ssp(tmp_path_factory):
    from tdcr_sys.fmi.ssp import build_ssp

    return build_ssp(tmp_path_factory.mktemp("rodssp") / "rod.ssp", plant="cosserat", rod=ROD)


@pytest.fixture(scope="module")
def python_runs():
    cache = {}

    def get(importer):
        if importer not in cache:
            cache[importer] = simulate_jacobi(
                "circle", "none", dt=DT, duration=STEPS * DT, clock=importer, plant=ROD_PLANT
            )
        return cache[importer]

    return get


def test_package_binds_the_rod_and_the_load_and_offers_the_tensions(rod_ssp):
    from tdcr_sys.fmi.ssp import SSD_NAME, check_ssp

    with zipfile.ZipFile(rod_ssp) as zf:
        names = zf.namelist()
        ssd = zf.read(SSD_NAME).decode()
    assert "resources/tdcr_cosserat_plant.fmu" in names
    assert '<ssv:Parameter name="youngs_modulus"><ssv:Real value="60.0"/>' in ssd
    assert '<ssv:Parameter name="tip_force[1]"><ssv:Real value="0.05"/>' in ssd
    assert '<ssv:Parameter name="discs_per_segment"><ssv:Integer value="10"/>' in ssd
    for name in TENSIONS:
        assert f'<ssd:Connector name="{name}" kind="output"><ssc:Real/></ssd:Connector>' in ssd
    report = check_ssp(rod_ssp)
    assert report["connections"] == 27


@pytest.mark.parametrize("importer", ["libcosim", "ecos"])
def test_importer_equals_the_python_jacobi_loop_through_the_rod(rod_ssp, python_runs, importer):
    if importlib.util.find_spec(MODULES[importer]) is None:
        pytest.skip(f"{MODULES[importer]} is not installed")
    co = run_ssp(rod_ssp, importer, steps=STEPS, dt=DT, record=RECORD)
    py = python_runs(importer)
    tip_err = np.abs(co.signal("plant", "p") - plant_tip(py)[:, 1:]).max()
    assert tip_err <= ROD_RUN_TOL_MM
    # the Python run's outputs are what the controller saw, one step late
    tension = np.asarray(py.outputs["tension"])
    assert np.abs(co.signal("plant", "tension")[:, :-1] - tension[:, 2:]).max() <= ROD_RUN_TOL_MM
    assert tension.max() > 0.1  # the tendons pull: the comparison is not of zeros


def test_fmu_check_runs_the_rod_package_against_the_python_loop(rod_ssp):
    if importlib.util.find_spec("libcosimpy") is None:
        pytest.skip("libcosimpy is not installed")
    from tdcr_sys.fmi.ssp_check import check_package

    report = check_package(rod_ssp, importer="libcosim", steps=200)
    assert report["ok"], report
    assert report["fmus"]["plant"]["modes"]["CoSimulation"]["max_error"] <= 1e-8
    assert report["run"]["max_error"] <= ROD_RUN_TOL_MM


def test_jacobi_coupling_takes_any_plant_and_the_compiled_engine_refuses_the_rod():
    from tdcr_sys import Robot
    from tdcr_sys.plants import as_plant
    from tdcr_sys.plants.jacobi import JacobiCoupledBlock, JacobiPlant

    robot = Robot()
    coupled = JacobiPlant(robot, plant=as_plant(ROD_PLANT, robot))
    assert coupled.kind == "jacobi-cosserat" and coupled.options() is None
    block = coupled.block(DT)
    assert isinstance(block, JacobiCoupledBlock) and "tension[0]" in block.output_labels
    q0 = robot.tendon_lengths(np.zeros(6))
    u = np.full(9, 1.0)
    q1 = block.updfcn(0.0, q0, u, {})
    # the outputs at q1 are those of q0: one step late
    assert np.array_equal(block.outfcn(DT, q1, u, {}), block.outfcn(0.0, q0, u, {}))
    with pytest.raises(ParameterError, match="compiled|replacement"):
        simulate_jacobi("circle", dt=DT, duration=0.01, plant=ROD_PLANT, engine="compiled")


def test_cli_build_ssp_cosserat_and_its_refusals(tmp_path, capsys):
    from tdcr_sys.cli.main import main

    argv = ["fmu", "build-ssp", "--out", str(tmp_path / "x.ssp"), "--tip-force", "0", "1", "0"]
    assert main(argv) == 2
    assert "--tip-force is a setting of --plant cosserat" in capsys.readouterr().err
    assert not (tmp_path / "x.ssp").exists()
    with pytest.raises(ParameterError, match="Cosserat plant FMU"):
        from tdcr_sys.fmi.build import build_fmu
        from tdcr_sys.fmi.ssp import build_ssp

        cc = build_fmu(tmp_path / "cc.fmu")
        build_ssp(tmp_path / "y.ssp", plant="cosserat", plant_fmu=cc)
