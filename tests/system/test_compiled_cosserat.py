"""The compiled engine on the Cosserat plant against the Python loop on it.

The C loop calls the C rod solver (fmu/rod.c) where the Python loop calls
tdcr_sys.rod.RodSolver.  Two references:

* the Python loop with the C solver in its plant: the same solves in the
  same order, so the same tips and tensions (the blocks' C twins round as
  the Python blocks do, to 1e-15 of a rate);
* the Python loop as it is: the two solvers sum in their own orders
  (tests/unit/compiled/test_rod.py), a few 1e-8 mm of a warm-started tip,
  which the loop carries on.  The bound is the Python loop's own spread:
  the same run with the rod's modulus changed by one part in 1e15 (measured
  6e-8 mm on this run, the C loop 4e-8 mm from the Python one).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tdcr_sys.compiled.rod import CompiledRodSolver
from tdcr_sys.compiled.rod_plant import CompiledRodPlant
from tdcr_sys.errors import ConvergenceError, ParameterError
from tdcr_sys.plants import cosserat
from tdcr_sys.plants.cosserat import CosseratPlant, TipLoad
from tdcr_sys.robot import Robot
from tdcr_sys.rod.model import RodModel
from tdcr_sys.simulate import simulate

pytestmark = pytest.mark.xdist_group("compiled_cosserat")

ROD_PLANT = {"kind": "cosserat", "tip_force": [0.0, 0.5, 0.0], "tip_force_time": 1.0}
RUN = {"duration": 2.0, "dt": 1e-3}


def _tip_gap(a, b) -> float:
    """Largest distance of two runs' tips over the run, mm."""
    return float(np.max(np.linalg.norm(a.outputs["p"] - b.outputs["p"], axis=0)))


@pytest.fixture(scope="module")
def runs():
    """The 2 s circle with a 0.5 N step at 1 s: compiled, Python, and Python's own spread."""
    comp = simulate("circle", plant=ROD_PLANT, engine="compiled", **RUN)
    fast = simulate("circle", plant=ROD_PLANT, **RUN)
    modulus = RodModel().youngs_modulus * (1.0 + 1e-15)
    own = simulate("circle", plant={**ROD_PLANT, "youngs_modulus": modulus}, **RUN)
    return comp, fast, own


def test_the_compiled_loop_is_the_python_loop_with_the_c_solver(monkeypatch):
    comp = simulate("circle", plant=ROD_PLANT, engine="compiled", duration=1.2)
    monkeypatch.setattr(cosserat, "RodSolver", CompiledRodSolver)
    ref = simulate("circle", plant=ROD_PLANT, duration=1.2)
    assert comp.outputs.keys() == ref.outputs.keys()
    assert _tip_gap(comp, ref) <= 1e-12
    np.testing.assert_allclose(comp.outputs["tension"], ref.outputs["tension"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(comp.states, ref.states, rtol=0, atol=1e-12)
    for key in comp.outputs:
        np.testing.assert_allclose(comp.outputs[key], ref.outputs[key], rtol=1e-9, atol=1e-9)


def test_the_compiled_loop_is_as_near_the_python_loop_as_that_is_to_itself(runs):
    comp, fast, own = runs
    spread = _tip_gap(own, fast)
    gap = _tip_gap(comp, fast)
    assert gap <= max(4.0 * spread, 1e-9), (gap, spread)
    assert gap <= 2e-7
    # the same signals, the rod's tensions among them
    assert comp.outputs.keys() == fast.outputs.keys()
    assert comp.outputs["tension"].shape == (9, 2001)
    np.testing.assert_allclose(comp.outputs["tension"], fast.outputs["tension"], atol=1e-6)
    np.testing.assert_allclose(comp.states, fast.states, rtol=0, atol=1e-7)


def test_the_metrics_are_the_python_ones(runs):
    comp, fast, _ = runs
    assert comp.metrics.keys() == fast.metrics.keys()
    for key in ("max_tension_N", "max_cc_gap_mm", "max_cc_gap_time_s", "final_error_mm"):
        assert comp.metrics[key] == pytest.approx(fast.metrics[key], rel=1e-6, abs=1e-9), key
    key = "max_tension_per_tendon_N"
    np.testing.assert_allclose(comp.metrics[key], fast.metrics[key], rtol=0, atol=1e-6)
    assert comp.params["plant"] == fast.params["plant"] == "cosserat"
    assert comp.params["engine"] == "compiled"


def test_the_plant_counts_the_c_solves():
    plant = CosseratPlant(Robot())
    simulate("circle", plant=plant, engine="compiled", duration=0.05)
    stats = plant.solver_stats
    assert stats["solves"] == 51
    assert stats["solves"] <= stats["iterations"] <= 10 * stats["solves"]


def test_the_adaptive_solver_runs_the_rod_in_c():
    spec = {**ROD_PLANT, "tip_force_time": 0.05}
    comp = simulate("circle", plant=spec, engine="compiled", solver="adaptive", duration=0.1)
    fast = simulate("circle", plant=spec, solver="adaptive", duration=0.1)
    assert _tip_gap(comp, fast) <= 1e-7
    np.testing.assert_allclose(comp.states, fast.states, rtol=0, atol=1e-7)


def test_an_orientation_task_feeds_back_the_rods_tip_frame():
    kw = {"task": "pointing", "duration": 0.1, "plant": {**ROD_PLANT, "tip_force_time": 0.05}}
    comp = simulate("pointing-circle", engine="compiled", **kw)
    fast = simulate("pointing-circle", **kw)
    assert _tip_gap(comp, fast) <= 1e-7
    np.testing.assert_allclose(comp.outputs["rot"], fast.outputs["rot"], atol=1e-9)
    np.testing.assert_allclose(comp.outputs["tension"], fast.outputs["tension"], atol=1e-6)


def _error(**kw):
    with pytest.raises((ConvergenceError, ParameterError)) as info:
        simulate("circle", duration=0.02, **kw)
    return info.value


def test_a_solve_that_does_not_converge_is_the_python_error():
    spec = {"kind": "cosserat", "tip_force": [0.0, 0.0, -40.0], "tip_force_time": 0.01}
    a = _error(plant=spec)
    b = _error(plant=spec, engine="compiled")
    assert type(b) is type(a) is ConvergenceError
    assert str(b) == str(a)
    assert str(a).startswith("the rod plant at t = 0.01 s, tendon lengths q = (")
    assert b.fraction == a.fraction
    # a continuation of some 360 Newton steps towards a snap-through decides its
    # chord steps and refreshes on round-off: a few of them go the other way
    assert abs(b.iterations - a.iterations) <= max(2, 0.02 * a.iterations)


def test_lengths_no_rod_takes_are_refused_as_by_the_python_solver():
    plant = CosseratPlant(Robot(), load=cosserat.step_load((0.0, 0.5, 0.0), 1.0))
    c = CompiledRodPlant(plant)
    q = np.full(9, 50.0)
    q[4] = 0.0  # no length left
    ref = pytest.raises(ParameterError, c.solver.solve_displacements, c.straight - q)
    tip, rot, tension = np.empty(3), np.empty(9), np.empty(9)
    rc = c.solver._lib.tdcr_rod_plant_outputs(
        c.ext.ctx, 2.0, q.ctypes.data, tip.ctypes.data, rot.ctypes.data, tension.ctypes.data
    )
    assert rc == 3  # TDCR_ROD_BAD_ARGS
    with pytest.raises(ParameterError) as info:
        c.raise_failure(2.0, q)
    assert str(info.value) == str(ref.value)


def test_what_has_no_c_twin_is_refused_by_name():
    robot = Robot()
    wobble = CosseratPlant(robot, load=TipLoad(force=lambda t: (0.0, 0.1 * t, 0.0)))
    with pytest.raises(ParameterError, match="function of time needs engine='fast'"):
        simulate("circle", plant=wobble, engine="compiled", duration=0.01)
    discrete = CosseratPlant(robot, RodModel(robot=robot, tendon_model="discrete"))
    with pytest.raises(ParameterError, match="no C twin of this rod plant.*continuous"):
        simulate("circle", plant=discrete, engine="compiled", duration=0.01)


def test_cli_runs_the_rod_in_c(cli, tmp_path):
    out = tmp_path / "run"
    ok = cli(
        "simulate", "--engine", "compiled", "--plant", "cosserat", "--duration", "0.05",
        "--tip-force", "0", "0.5", "0", "--tip-force-time", "0.02", "--no-figures",
        "--out", str(out),
    )  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["engine"] == "compiled"
    assert summary["params"]["tip_force_N"] == [0.0, 0.5, 0.0]
    assert summary["max_tension_N"] > 0.0
    # the companion ran the same rod: it has the rod's metrics
    assert "max_tension_N" in summary["companion"]["metrics"]
    bad = cli("simulate", "--engine", "compiled", "--plant", "fmu", "--duration", "0.01")
    assert bad.returncode == 2 and "--plant fmu" in bad.stderr


def test_the_rod_solver_on_two_threads_runs_the_same_loop_bit_for_bit():
    one = simulate("circle", plant=ROD_PLANT, engine="compiled", duration=1.2)
    two = simulate("circle", plant={**ROD_PLANT, "threads": 2}, engine="compiled", duration=1.2)
    assert np.array_equal(one.outputs["p"], two.outputs["p"])
    assert np.array_equal(one.outputs["tension"], two.outputs["tension"])
    assert np.array_equal(one.states, two.states)
    # the spec keeps the count (a result rebuilds its plant)
    from tdcr_sys.plants import as_plant, plant_spec

    assert plant_spec(as_plant({**ROD_PLANT, "threads": 2}, Robot()))["threads"] == 2


@pytest.mark.parametrize("threads", [0, 9, 2.5])
def test_a_thread_count_out_of_range_is_refused_by_the_plant(threads):
    with pytest.raises(ParameterError, match="threads"):
        CosseratPlant(Robot(), threads=threads)


def test_the_compiled_cc_tips_of_the_gap_metric_are_the_python_ones():
    """The compiled run's gap metric takes its CC tips from the C kinematics in a batch."""
    from tdcr_sys.plants.cosserat import RodMetrics

    labels = [f"p[{i}]" for i in range(3)] + [f"psi[{i}]" for i in range(6)]
    labels += [f"tension[{i}]" for i in range(9)]
    rng = np.random.default_rng(7)
    y = np.zeros((len(labels), 200))
    y[3:9] = rng.uniform(-0.6, 0.6, (6, 200)) * np.array([[3.0], [1.0]] * 3)
    y[:3] = rng.uniform(-20.0, 20.0, (3, 200)) + np.array([[0.0], [0.0], [150.0]])
    times = np.arange(200) * 1e-3
    robot = Robot()
    fast, comp = RodMetrics(labels, robot), RodMetrics(labels, robot, engine="compiled")
    for m in (fast, comp):
        m.add(times, y)
    np.testing.assert_allclose(comp._cc_tips(y[3:9]), fast._cc_tips(y[3:9]), rtol=0, atol=1e-9)
    assert comp.result()["max_cc_gap_mm"] == pytest.approx(fast.result()["max_cc_gap_mm"], abs=1e-9)
    assert comp.result()["max_cc_gap_time_s"] == fast.result()["max_cc_gap_time_s"]
