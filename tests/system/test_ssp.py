"""The SSP package of the whole loop in libcosim and Ecos against the Python loop.

Each importer runs the 30 s circle once (module fixtures, in a subprocess);
the run with the masters' semantics (tdcr_sys.cosim.simulate_jacobi on the
importer's clock) once per importer, in the compiled engine (0.1 s instead
of 8 s of Python blocks; tests/unit/compiled/test_jacobi.py shows it equal
to the Python Jacobi run); the all-Python loop is the shared run of
support.runs.  What is shown:

* libcosim and Ecos equal the Jacobi run on their clock bit for bit
  (the plant's tip at every one of the 30 000 steps).  The clock matters:
  the third segment passes within 2e-6 rad of straight at t = 15.4 s,
  where the loop amplifies a 1e-16 s difference of time to 2e-4 mm; on
  the plain ``k dt`` clock the importers differ by that much from Python
  and from each other.
* The plant's rate in the SSP run is the controller's output of the Jacobi
  run at the same step, in both importers.
* The SSP run differs from the all-Python loop by what the delay explains:
  after the approach (t >= 2 s) by v dt (the tip's travel in one step).
* The parameter set of the .ssd is applied: an SSP whose controller FMU
  was built for another disturbance and start runs those of its set.
"""

import importlib.util
import math
import shutil

import numpy as np
import pytest
from support.runs import run, shares

from tdcr_sys.cosim import plant_tip, run_ssp, simulate_jacobi

pytestmark = [
    pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the FMUs"),
    pytest.mark.skipif(importlib.util.find_spec("lxml") is None, reason="needs lxml"),
    shares("circle"),  # with the all-Python circle's worker: that run is made once
]

DT = 1e-3
STEPS = 30_000
RECORD = [
    ("plant", [f"p[{i}]" for i in range(3)] + [f"q_dot[{i}]" for i in range(9)]),
    ("controller", [f"q_dot[{i}]" for i in range(9)]),
]
MODULES = {"libcosim": "libcosimpy", "ecos": "ecospy"}


def _need(module):
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed (pip install -e '.[test]')")


@pytest.fixture(scope="module")
def ssp(tmp_path_factory):
    from tdcr_sys.fmi.ssp import build_ssp

    return build_ssp(tmp_path_factory.mktemp("ssp") / "tdcr_loop.ssp")


@pytest.fixture(scope="module")
def runs(ssp):
    """``runs(importer)``: the SSP run and the (compiled) Jacobi run on its clock, made once."""
    cache = {}

    def get(importer):
        if importer not in cache:
            _need(MODULES[importer])
            co = run_ssp(ssp, importer, steps=STEPS, dt=DT, record=RECORD)
            py = simulate_jacobi(
                "circle", "none", dt=DT, duration=STEPS * DT, clock=importer, engine="compiled"
            )
            cache[importer] = co, py, plant_tip(py)
        return cache[importer]

    return get


@pytest.fixture(params=["libcosim", "ecos"])
def importer(request):
    return request.param


def test_ssp_run_equals_the_jacobi_run_on_the_masters_clock(runs, importer):
    co, py, tip = runs(importer)
    got = co.signal("plant", "p")
    assert got.shape == (3, STEPS)
    assert np.array_equal(co.time, py.time[1:])
    assert np.array_equal(got, tip[:, 1:])  # the rows are after each step: t_1 .. t_N


def test_plant_rate_is_the_controller_output_of_the_jacobi_run(runs, importer):
    """What each importer hands the plant over [t_k, t_k+1] is the Jacobi run's q_dot(t_k)."""
    co, py, _ = runs(importer)
    if importer == "libcosim":  # read after step k: the input the plant held in it
        held = co.signal("plant", "q_dot")[:, 1:]
        assert np.array_equal(held, co.signal("controller", "q_dot")[:, :-1])
    else:  # Ecos passes the values on before it returns: the input for the next step
        held = co.signal("plant", "q_dot")[:, :-1]
    assert np.array_equal(held, py.outputs["q_dot"][:, 1:-1])


def test_ssp_differs_from_the_all_python_loop_by_the_delay(runs, importer):
    co, _, _ = runs(importer)
    ref = run("circle")
    diff = np.linalg.norm(co.signal("plant", "p") - ref.outputs["p"][:, 1:], axis=0)
    v_dt = 2.0 * math.pi * 50.0 / 30.0 * DT  # the circle's speed times the step: 0.0105 mm
    late = diff[2000:]  # after the approach from straight (settled at ~1.7 s)
    assert 0.97 * v_dt <= late.min() and late.max() <= 1.03 * v_dt
    # during the saturated approach the tip moves up to 0.2 mm a step; the
    # delayed loop is off by up to 1.2 such steps there (0.24 mm at 0.55 s)
    step = np.linalg.norm(np.diff(ref.outputs["p"], axis=1), axis=0)
    assert diff.max() <= 1.5 * step.max()
    assert diff.max() > 0.5 * step.max()  # the delay does show


def test_parameter_set_of_the_ssd_is_applied(ssp, tmp_path):
    """A controller FMU built for no disturbance runs the paper disturbance of its set."""
    import zipfile

    from tdcr_sys.fmi.ssp import build_ssp, check_ssp

    _need("libcosimpy")
    _need("ecospy")
    folder = tmp_path / "fmus"
    with zipfile.ZipFile(ssp) as zf:
        zf.extractall(folder)
    disturbed = build_ssp(
        tmp_path / "paper.ssp",
        disturbance="paper",
        psi_s=[0.35, 0.6, 0.25, -1.2, 0.4, 2.5],
        plant_fmu=folder / "resources" / "tdcr_plant.fmu",
        controller_fmu=folder / "resources" / "tdcr_controller.fmu",
    )
    assert check_ssp(disturbed)["parameters"]["plant"] == 6
    steps = 500
    bent = [0.35, 0.6, 0.25, -1.2, 0.4, 2.5]
    ref = simulate_jacobi(
        "circle", "paper", dt=DT, duration=steps * DT, psi_s=bent, engine="compiled"
    )
    undisturbed = simulate_jacobi(
        "circle", dt=DT, duration=steps * DT, psi_s=bent, engine="compiled"
    )
    tip, other = plant_tip(ref)[:, 1:], plant_tip(undisturbed)[:, 1:]
    assert np.abs(tip - other).max() > 1e-2  # the disturbance shows within 0.5 s
    for importer in ("libcosim", "ecos"):
        got = run_ssp(disturbed, importer, steps=steps, dt=DT, record=RECORD[:1])
        assert np.abs(got.signal("plant", "p") - tip).max() <= 1e-9, importer


def test_disturbed_circle_from_the_parameter_set_in_both_importers(ssp, tmp_path):
    """The paper disturbance, set by the .ssd only, over the first 5 s from straight."""
    import zipfile

    from tdcr_sys.fmi.ssp import build_ssp

    _need("libcosimpy")
    _need("ecospy")
    with zipfile.ZipFile(ssp) as zf:
        zf.extractall(tmp_path)
    disturbed = build_ssp(
        tmp_path / "paper.ssp",
        disturbance="paper",
        plant_fmu=tmp_path / "resources" / "tdcr_plant.fmu",
        controller_fmu=tmp_path / "resources" / "tdcr_controller.fmu",  # built for "none"
    )
    steps = 5_000
    jacobi = simulate_jacobi("circle", "paper", dt=DT, duration=steps * DT, engine="compiled")
    tip = plant_tip(jacobi)[:, 1:]
    for importer in ("libcosim", "ecos"):
        got = run_ssp(disturbed, importer, steps=steps, dt=DT, record=RECORD[:1])
        assert np.abs(got.signal("plant", "p") - tip).max() <= 1e-9, importer


def test_fmi3_package_runs_in_ecos(tmp_path):
    """Ecos runs the FMI 3.0 FMUs too (libcosim 0.0.6 loads FMI 1.0 and 2.0 only)."""
    from tdcr_sys.fmi.ssp import build_ssp

    _need("ecospy")
    ssp3 = build_ssp(tmp_path / "loop3.ssp", fmi_version="3.0", duration=0.5)
    jacobi = simulate_jacobi("circle", dt=DT, duration=0.5, clock="ecos", engine="compiled")
    tip = plant_tip(jacobi)[:, 1:]
    got = run_ssp(ssp3, "ecos", steps=500, dt=DT, record=RECORD[:1])
    assert np.array_equal(got.signal("plant", "p"), tip)
