"""The Cosserat-rod plant in the loop: its block against cold statics solves, its spec, the
equilibrium of the loop through it, the comparison of the linearized loops, the disturbance
and robustness analyses of that equilibrium, the CLI.

Independent references: ``tdcr_sys.rod.statics`` solved cold from the unloaded robot
for the block's outputs and for the equilibrium's tip; ``analyze`` (the CC loop's own
linearization) for the CC loop of the comparison; finite differences of the
nonlinear rod loop for its linearization.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import LoopEvaluator
from tdcr_sys.plants import as_plant, plant_spec
from tdcr_sys.plants.cosserat import CosseratPlant, TipLoad, step_load
from tdcr_sys.robot import Robot
from tdcr_sys.rod import statics
from tdcr_sys.rod.model import RodModel
from tdcr_sys.simulate import simulate

pytestmark = pytest.mark.xdist_group("cosserat_loop")

ROBOT = Robot()
FORCE = (0.0, 0.5, 0.0)


def _bent_q():
    """Tendon lengths of a bent, CC-consistent configuration (mm)."""
    return np.asarray(ROBOT.tendon_lengths([0.6, 0.3, 0.5, -1.0, 0.4, 2.0]), dtype=float)


def test_block_outputs_are_the_statics_of_the_tendon_lengths():
    plant = CosseratPlant(ROBOT, load=step_load(FORCE, 1.0))
    out = plant.outputs_of(orientation=True)
    q = _bent_q()
    straight = RodModel(robot=ROBOT).straight_lengths()
    for t, force in ((0.5, (0.0, 0.0, 0.0)), (1.5, FORCE)):
        y = np.array(out(t, q))
        cold = statics(displacements=straight - q, tip_force=force)
        np.testing.assert_allclose(y[:3], cold.tip_mm, atol=1e-6)
        np.testing.assert_allclose(y[3:9], ROBOT.config_from_tendons(q), atol=0)
        np.testing.assert_allclose(y[9:18], q, atol=0)
        np.testing.assert_allclose(y[18:27], cold.tensions_N, atol=1e-6)
        np.testing.assert_allclose(y[27:].reshape(3, 3), cold.tip_rotation, atol=1e-9)
    # the load moves the tip: the plant is not the CC model
    assert np.linalg.norm(np.array(out(1.5, q))[:3] - np.array(out(0.5, q))[:3]) > 1.0


def test_spec_rebuilds_the_plant():
    plant = CosseratPlant.from_options(
        ROBOT, tip_force=FORCE, tip_force_time=10.0, gravity=(9.81, 0, 0), youngs_modulus=40.0
    )
    spec = plant_spec(plant)
    assert spec == {
        "kind": "cosserat",
        "tip_force": list(FORCE),
        "tip_force_time": 10.0,
        "tip_moment": [0.0, 0.0, 0.0],
        "gravity": [9.81, 0.0, 0.0],
        "youngs_modulus": 40.0,
    }
    again = as_plant(json.loads(json.dumps(spec)), ROBOT)
    assert isinstance(again, CosseratPlant) and plant_spec(again) == spec
    assert again.rod == plant.rod
    # a load of time is no spec; a typo is named
    assert CosseratPlant(ROBOT, load=TipLoad(lambda t: (0.0, t, 0.0))).options() is None
    with pytest.raises(ParameterError, match="youngs_moduls"):
        as_plant({"kind": "cosserat", "youngs_moduls": 40.0}, ROBOT)
    with pytest.raises(ParameterError, match="names its kind"):
        as_plant({"tip_force": FORCE}, ROBOT)


def test_loop_run_records_the_rod_and_tracks():
    res = simulate("circle", plant={"kind": "cosserat"}, duration=0.05)
    assert res.params["plant"] == "cosserat"
    for key in ("max_tension_N", "max_cc_gap_mm", "max_tension_per_tendon_N"):
        assert key in res.metrics
    y = res.outputs
    # the gap metric is the distance of the recorded tip to the CC tip of psi
    psi = np.array([y[f"psi[{i}]"] for i in range(6)])
    p = np.array([y[f"p[{i}]"] for i in range(3)])
    gap = max(np.linalg.norm(p[:, k] - ROBOT.tip(psi[:, k])) for k in range(p.shape[1]))
    assert res.metrics["max_cc_gap_mm"] == pytest.approx(gap, rel=1e-9)
    tension = np.array([y[f"tension[{i}]"] for i in range(9)])
    assert res.metrics["max_tension_N"] == pytest.approx(tension.max(), rel=1e-12)
    assert np.all(tension >= 0.0)


@pytest.fixture(scope="module")
def rod_equilibrium():
    from tdcr_sys.stability.equilibrium import find_equilibrium

    return find_equilibrium(plant={"kind": "cosserat", "tip_force": list(FORCE)})


def test_equilibrium_puts_the_rods_tip_on_target(rod_equilibrium):
    eq = rod_equilibrium
    cold = statics(displacements=RodModel(robot=ROBOT).straight_lengths() - eq.q, tip_force=FORCE)
    np.testing.assert_allclose(cold.tip_mm, eq.target, atol=1e-5)
    assert eq.rate_residual < 1e-6
    # not the CC plant's equilibrium: the CC tip of these lengths is elsewhere
    assert np.linalg.norm(ROBOT.tip(ROBOT.config_from_tendons(eq.q)) - eq.target) > 1.0
    assert eq.to_dict()["plant"]["tip_force"] == list(FORCE)


def test_linearization_matches_differences_of_the_nonlinear_loop(rod_equilibrium):
    from tdcr_sys.stability.linear import linearize_system

    eq = rod_equilibrium
    loop = eq.loop(0)
    lin = linearize_system(loop, eq.q, np.zeros(0), eps=1e-4)
    ev = LoopEvaluator(loop)
    h = 1e-3
    rng = np.random.default_rng(3)
    for _ in range(3):
        d = rng.normal(size=9)
        d /= np.linalg.norm(d)
        fd = (ev.rhs(0.0, eq.q + h * d) - ev.rhs(0.0, eq.q - h * d)) / (2 * h)
        np.testing.assert_allclose(lin.A @ d, fd, atol=1e-3 * np.abs(fd).max() + 1e-6)


def test_comparison_keeps_the_cc_loop_and_answers_the_protocol(tmp_path):
    from tdcr_sys.stability import analyze
    from tdcr_sys.stability.plants import compare_plants

    cmp = compare_plants([{"kind": "cosserat"}])
    d = json.loads(json.dumps(cmp.to_dict()))
    cc, rod = d["loops"]
    ref = np.sort_complex(np.linalg.eigvals(analyze().a_matrix))
    got = np.sort_complex(np.array([complex(*z) for z in cc["eigenvalues"]]))
    np.testing.assert_allclose(got, ref, atol=1e-6)
    assert cc["plant"] == "cc" and rod["plant"] == "cosserat"
    assert rod["unstable_eigenvalues"] == 0
    # the rod loop is another loop: its eigenvalues are not the CC loop's
    rod_ev = np.sort_complex(np.array([complex(*z) for z in rod["eigenvalues"]]))
    assert np.max(np.abs(rod_ev - got)) > 1.0
    assert "plant: cosserat" in cmp.report()
    paths = cmp.save(tmp_path, formats=("png",))
    assert [p.name for p in paths] == ["plant_eigenvalues.png"]


def test_cli_loads_only_the_rod(cli, tmp_path):
    bad = cli("simulate", "--tip-force", "0", "1", "0", "--duration", "0.01")
    assert bad.returncode == 2 and "--plant cosserat" in bad.stderr
    out = tmp_path / "run"
    ok = cli(
        "simulate", "--plant", "cosserat", "--duration", "0.02", "--tip-force", "0", "0.5", "0",
        "--tip-force-time", "0.01", "--no-figures", "--out", str(out),
    )  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["tip_force_N"] == list(FORCE)
    assert summary["params"]["tip_force_time_s"] == 0.01
    # the companion ran the same rod: it has the rod's metrics
    assert "max_tension_N" in summary["companion"]["metrics"]


def test_disturbance_analysis_runs_through_the_rod(rod_equilibrium):
    from tdcr_sys.stability.disturbance import disturbance_analysis

    eq = rod_equilibrium
    # a small disturbance: a common-mode shortening compresses the backbone
    # stiffly (no slack to take it up), so a large one is far from linear
    da = disturbance_analysis(
        eq, dt=0.01, compensations=(0.0,), cases=("constant",), amplitude=[0.01] * 3, duration=1.0
    )
    d = json.loads(json.dumps(da.to_dict()))
    assert d["plant"].startswith("cosserat (tip force")
    assert "the loop through the plant cosserat" in da.report()
    (run,) = d["runs"]
    # the rod loop's linearization predicts its nonlinear run
    np.testing.assert_allclose(run["peak_drift_sim_mm"], run["peak_drift_lin_mm"], rtol=0.02)
    assert run["max_error_sim_mm"] == pytest.approx(run["max_error_lin_mm"], rel=0.1)
    # On the rod the segments' mean tendon lengths reach the tip (they compress
    # the backbone), which on the CC model they never do: cold statics say so.
    assert d["integrator"][0]["to_e_mm_per_mm_s"] > 1e-3
    straight = RodModel(robot=ROBOT).straight_lengths()
    shorter = eq.q - np.r_[np.full(3, 0.1), np.zeros(6)]
    tips = [statics(displacements=straight - q, tip_force=FORCE).tip_mm for q in (eq.q, shorter)]
    assert np.linalg.norm(tips[1] - tips[0]) > 1e-3
    cc = [ROBOT.tip(ROBOT.config_from_tendons(q)) for q in (eq.q, shorter)]
    np.testing.assert_allclose(cc[1], cc[0], atol=1e-9)


def test_robustness_keeps_the_rod_and_refuses_the_motor_lag(rod_equilibrium):
    from tdcr_sys.stability.robustness import robustness_study

    eq = rod_equilibrium
    study = robustness_study(eq, 0.0, kinds=("d",), confirm_runs=False)
    d = json.loads(json.dumps(study.to_dict()))
    assert d["plant"].startswith("cosserat (tip force")
    assert "the loop through the plant cosserat" in study.report()
    rng = d["ranges"]["d"]
    # the nominal model (factor 1) is inside the stable range of the rod loop
    assert rng["lower"] < 1.0 < rng["upper"]
    with pytest.raises(ParameterError, match="cosserat"):
        robustness_study(eq, 0.0, kinds=("tau",), confirm_runs=False)


def test_cli_compares_the_rod_loop_with_the_cc_loop(cli, tmp_path):
    # k0 = 0: no null-space pull, so both searches end once the task modes
    # settle (the rod's slowest null-space mode takes minutes of loop time)
    args = ["stability", "--json", "--k0", "0", "--plant", "cosserat"]
    args += ["--tip-force", *map(str, FORCE)]
    out = tmp_path / "plots"
    proc = cli(*args, "--plot", str(out), "--dpi", "50", timeout=900)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    cc, rod = data["studies"]["plants"]["loops"]
    assert cc["plant"] == "cc" and rod["plant"] == "cosserat (tip force (0, 0.5, 0) N)"
    # the CC side is the CC analysis the command prints anyway
    ref = np.sort_complex(np.array([complex(*z) for z in data["eigenvalues"]]))
    got = np.sort_complex(np.array([complex(*z) for z in cc["eigenvalues"]]))
    np.testing.assert_allclose(got, ref, atol=1e-6)
    assert rod["unstable_eigenvalues"] == 0
    assert (out / "plant_eigenvalues.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--tip-force", "0", "0.5", "0"], "--plant cosserat"),
        (["--plant", "cosserat", "--task", "pointing"], "--task position"),
        (["--plant", "cosserat", "--tip-force", "0", "nan", "0"], "--tip-force"),
    ],
)
def test_cli_refuses_what_the_comparison_cannot_take(cli, args, named):
    proc = cli("stability", *args)
    assert proc.returncode == 2
    assert named in proc.stderr and "Traceback" not in proc.stderr
